"""Property: a random scenario with steps at random instants (grid points, exact multiples of h
written as decimals, between grid points, anywhere) never fails against its own reference, and
fails when its trace is off by 1e-6 of a signal's range at one row of one signal.

The references are made in-process by reference.generate's functions; the traces by the FMUs.
Derandomized and bounded (about half a second a case)."""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.check import check_result, format_table, load_reference
from harness.scenario import load_scenario
from harness.session import simulate
from reference.generate import build_reference, render_files, write_files
from reference.scenario import load_scenario as load_reference_scenario

CASES = 24
COUNTS = {"cases": 0, "long": 0, "steps": 0, "at grid points": 0, "between": 0}


@st.composite
def step_times(draw, h: float, n: int, count: int) -> list[float]:
    """Step instants inside the run: a grid point t_k written as a decimal (an exact multiple
    of h), t_k computed as k * h, half-way between two grid points, or anywhere."""
    times = set()
    for _ in range(count):
        k = draw(st.integers(1, n - 1))
        kind = draw(st.sampled_from(["decimal", "product", "between", "anywhere"]))
        times.add({"decimal": round(k * h, 9), "product": k * h, "between": (k + 0.5) * h,
                   "anywhere": draw(st.floats(h / 7, (n - 1) * h))}[kind])
    return sorted(times)


def steps_text(times: list[float], values: list[float]) -> str:
    return ", ".join(f"[{t!r}, {v!r}]" for t, v in zip(times, values, strict=True))


@st.composite
def scenarios(draw) -> str:
    """The text of a scenario file: the servo on the linear or the nonlinear plant (or the LQR
    on the linear plant) with steps of y_ref and of the force f_d."""
    h = draw(st.sampled_from([0.001, 0.002, 0.0005, 0.005, 0.01]))
    # 2000 steps of 5 or 10 ms: a run so long that fmpy's band (1000 samples) loses the
    # voltage's dip after a set-point step between grid points (the band check's old failure)
    n = draw(st.integers(150, 600) | st.just(2000)) if h >= 0.005 else draw(st.integers(150, 600))
    plant = draw(st.sampled_from(["MaglevLinearPlant", "MaglevPlant"]))
    servo = plant == "MaglevPlant" or draw(st.booleans())
    lines = ['description = "random steps"', f"stop_time = {n * h!r}", f"step = {h!r}",
             f'algorithm = "{draw(st.sampled_from(["gauss-seidel", "jacobi"]))}"',
             "[plant]", f'fmu = "{plant}"', "[controller]",
             f'fmu = "{"MaglevServoController" if servo else "MaglevLQR"}"']
    if servo and draw(st.booleans()):
        lines += ["[controller.parameters]", "limit_voltage = true", "e_min = -24.0"]
    lines.append("[inputs]")
    t_f = draw(step_times(h, n, draw(st.integers(1, 3))))
    f_d = [draw(st.sampled_from([-1, 1])) * draw(st.floats(0.01, 0.3).map(lambda v: round(v, 4)))
           for _ in t_f]
    lines.append(f'"plant.f_d" = {{ steps = [[0.0, 0.0], {steps_text(t_f, f_d)}] }}')
    if servo:
        t_y = draw(step_times(h, n, draw(st.integers(1, 3))))
        y = [draw(st.floats(0.055, 0.065).map(lambda v: round(v, 5))) for _ in t_y]
        lines.append(f'"controller.y_ref" = {{ steps = [[0.0, 0.06], {steps_text(t_y, y)}] }}')
    return "\n".join(lines) + "\n"


def count_steps(scenario, h: float) -> None:
    for steps in scenario.inputs.values():
        for t, _ in steps[1:]:
            COUNTS["steps"] += 1
            on_grid = abs(t / h - round(t / h)) < 1e-9
            COUNTS["at grid points" if on_grid else "between"] += 1


@pytest.mark.slow  # hypothesis: 24 scenarios with their references
@settings(derandomize=True, max_examples=CASES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(text=scenarios(), data=st.data())
def test_own_reference_passes_and_a_perturbation_fails(text, data, built_fmus):
    with tempfile.TemporaryDirectory() as tmp:
        check_case(text, data, built_fmus, Path(tmp))


def check_case(text, data, built_fmus, folder: Path) -> None:
    path = folder / "case.toml"
    path.write_text(text)
    write_files(render_files(build_reference(load_reference_scenario(path))), folder)
    scenario, stored = load_scenario(path), load_reference("case", folder)
    result = simulate(scenario, fmu_paths=built_fmus)
    check = check_result(result, scenario=scenario, stored=stored)
    assert check.passed, text + format_table([check])
    # one row (a random one, or the row of a step or the one before it), one signal
    signals = [s for s in stored.opt["Signals"] if stored.opt["signals"][s]["range"] > 0]
    signal = data.draw(st.sampled_from(signals))
    rows = np.rint((stored.ref["time"] - scenario.start_time) / scenario.step).astype(int)
    step_rows = [int(np.searchsorted(stored.ref["time"], t)) for steps in
                 scenario.inputs.values() for t, _ in steps[1:]]
    choices = [i for r in step_rows for i in (r - 1, r) if 0 <= i < len(rows)]
    index = data.draw(st.integers(0, len(rows) - 1) | st.sampled_from(choices))
    sign = data.draw(st.sampled_from([-1.0, 1.0]))
    array = result.array.copy()
    array[signal][rows[index]] += sign * 1e-6 * stored.opt["signals"][signal]["range"]
    off = check_result(dataclasses.replace(result, array=array), scenario=scenario,
                       stored=stored)
    failed = [s for s in off.signals if not s.passed]
    assert [s.signal for s in failed] == [signal], format_table([off])
    assert failed[0].tight_first.time == stored.ref["time"][index]
    COUNTS["cases"] += 1  # a case hypothesis discards half-way (too much data drawn) is not one
    COUNTS["long"] += len(rows) >= 1000
    count_steps(scenario, scenario.step)


def test_the_property_ran_its_cases():
    """Runs after the property (file order): every case passed its own reference and failed
    once perturbed; steps on and between grid points, runs of 1000 stored rows or more."""
    if COUNTS["cases"] == 0:
        pytest.skip("the property test did not run in this session")
    print(f"\nproperty cases: {COUNTS}")
    assert COUNTS["cases"] == CASES
    assert COUNTS["at grid points"] > 0 and COUNTS["between"] > 0 and COUNTS["long"] > 0

