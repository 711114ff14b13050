"""The band check (harness.band): it holds the reference, never spreads a step across it, is
fmpy's Cross-Check band on a smooth signal, and passes the servo set-point step of issue 20 that
fmpy's validate_signal failed."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness.band import band, breakpoints, first_and_worst, half_height, reference_steps
from harness.cli import main
from reference.generate import main as generate

H = 0.001


def grid(n, h=H):
    return np.arange(n) * h


@settings(derandomize=True, max_examples=200, deadline=None, database=None)
@given(st.lists(st.floats(-1e3, 1e3, allow_subnormal=False), min_size=2, max_size=300),
       st.lists(st.integers(0, 299), max_size=6))
def test_the_band_holds_the_reference_at_every_row(values, break_rows):
    y = np.array(values)
    t = grid(len(y))
    tube = band(t, y, [t[k] for k in break_rows if k < len(t)], H)
    assert np.all(tube.low <= y) and np.all(y <= tube.high)
    assert first_and_worst(t, y, y, tube.low, tube.high)[0] == 0


def step_signal(n=2000, at=1000):
    t = grid(n)
    return t, np.where(np.arange(n) < at, 0.0, 1.0)


def test_a_step_is_not_spread_over_its_neighbours():
    """A trace that steps one row late is inside fmpy's band (which spreads the step over +-1 %
    of the run) but outside the split band: the value before the step is not allowed after it."""
    from fmpy.util import validate_signal

    t, y_ref = step_signal()
    late = y_ref.copy()
    late[1000] = 0.0
    assert not np.any(validate_signal(t.copy(), late, t.copy(), y_ref)[3])
    breaks = reference_steps(t, [y_ref])
    assert breaks == [t[1000]]
    tube = band(t, y_ref, breaks, H)
    count, first, worst = first_and_worst(t, late, y_ref, tube.low, tube.high)
    assert count == 1 and first == worst and first.time == t[1000]
    assert (first.value, first.ref, first.low, first.high) == (0.0, 1.0, 0.9, 1.1)
    # unsplit, the level before the step is allowed for +-20 rows after it (fmpy's spreading)
    assert np.all(band(t, y_ref, [], H).low[995:1006] == -0.1)


def test_input_steps_and_supply_edges_split_the_band_between_grid_points():
    t = grid(2001, 0.002)  # stored rows every 2 ms over 4 s: the window is +-20 rows
    ref = np.zeros(2001, dtype=[("e", float), ("y", float)])
    # 5 V, then clipped at the 24 V limit from 2 s, leaving it at 2.2 s down to 10 V at 2.4 s
    ref["e"] = np.interp(t, [0, 1.999, 2.0, 2.2, 2.4, 4.0], [5, 5, 24, 24, 10, 10])
    inputs = {"plant.f_d": ((0.0, 0.0), (3.0005, 0.1))}
    found = breakpoints(t, ref, ["e", "y"], inputs=inputs, limits=(0.0, 24.0))
    # e steps at 2 s (a step of the reference itself, also the limit reached), leaves the limit
    # after 2.2 s (the first row off it, 2.202 s; a kink: found by the limit only); f_d steps
    # between rows (3.0005 s)
    assert found == pytest.approx([0.0, 2.0, 2.202, 3.0005], rel=1e-12, abs=0)
    assert breakpoints(t, ref, ["e"]) == pytest.approx([2.0], rel=1e-12)
    w = half_height(ref["e"])
    tube = band(t, ref["e"], found, 0.002)
    assert tube.high[1099] == 24 + w and tube.high[1100] == 24 + w  # the last row at 24 V
    assert tube.high[1101] == pytest.approx(ref["e"][1101] + w)  # after it: no 24 V allowed
    assert band(t, ref["e"], [], 0.002).high[1101] == 24 + w  # unsplit: 24 V still allowed
    assert tube.low[999] == 5 - w and tube.low[1000] == 24 - w  # the step at 2 s: not spread


def test_on_a_smooth_signal_it_is_fmpys_band():
    from fmpy.util import validate_signal

    t = grid(8001)
    y = np.sin(2 * np.pi * t / 3.0)
    t_band, y_min, y_max, _ = validate_signal(t.copy(), y, t.copy(), y)
    tube = band(t, y, [], H)
    # fmpy's limits interpolated at the rows: the same but for fmpy's off-centre window and
    # its resampling, half a step of 8 ms: 2 pi / 3 * 4 ms = 0.0084 (0.4 % of the range)
    for fmpy_limit, ours in ((y_min, tube.low), (y_max, tube.high)):
        gap = np.abs(np.interp(t, t_band, fmpy_limit) - ours)[200:-200]
        assert np.max(gap) < 0.009


SERVO_STEP = """description = "Servo: y_ref 0.06 -> 0.065 m at 1 s, f_d = 0.1 N from 3 s."
stop_time = 15.0
step = 0.001

[plant]
fmu = "MaglevPlant"
[plant.parameters]
i_start = 0.84

[controller]
fmu = "MaglevServoController"

[inputs]
"controller.y_ref" = { steps = [[0.0, 0.06], [1.0, 0.065]] }
"plant.f_d" = { steps = [[0.0, 0.0], [3.0, 0.1]] }
"""


@pytest.fixture(scope="module")
def servo_step(tmp_path_factory):
    folder = tmp_path_factory.mktemp("servo_step")
    path = folder / "servo_step.toml"
    path.write_text(SERVO_STEP)
    assert generate([str(path), "--out", str(folder / "refs")]) == 0
    return path, folder / "refs"


@pytest.mark.slow  # a 15 s servo run and its reference
def test_the_servo_set_point_step_passes_where_fmpys_band_failed(servo_step, fmu_dir,
                                                                  monkeypatch, capsys):
    from fmpy.util import read_csv, validate_signal

    path, refs = servo_step
    ref = read_csv(str(refs / "servo_step_ref.csv"))
    t = ref["time"]
    # fmpy's band does not hold the reference itself at the step: -15.9 V at t = 1 s
    outliers = validate_signal(t.copy(), ref["e"], t.copy(), ref["e"])[3]
    assert t[outliers][0] == 1.0 and ref["e"][t == 1.0][0] < -15
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))
    capsys.readouterr()
    assert main(["check", str(path), "--references", str(refs)]) == 0, capsys.readouterr().out
    out = capsys.readouterr().out
    assert "1 passed, 0 failed" in out and "FAIL" not in out


LONG_STEP = """description = "Servo: a set-point step between grid points in a run of 2000 steps."
stop_time = 10.0
step = 0.005
algorithm = "{algorithm}"
[plant]
fmu = "{plant}"
[controller]
fmu = "MaglevServoController"
[inputs]
"controller.y_ref" = {{ steps = [[0.0, 0.06], [1.003, 0.065]] }}
"""


@pytest.mark.parametrize("plant, algorithm", [("MaglevLinearPlant", "gauss-seidel"),
                                               ("MaglevPlant", "gauss-seidel")])
def test_a_step_between_grid_points_passes_where_fmpys_band_failed(plant, algorithm, tmp_path,
                                                                    built_fmus):
    from fmpy.util import validate_signal

    from harness.check import check_result, format_table, load_reference
    from harness.scenario import load_scenario
    from harness.session import simulate
    from reference.generate import build_reference, render_files, write_files
    from reference.scenario import load_scenario as load_reference_scenario

    path = tmp_path / "long_step.toml"
    path.write_text(LONG_STEP.format(plant=plant, algorithm=algorithm))
    write_files(render_files(build_reference(load_reference_scenario(path))), tmp_path)
    stored = load_reference("long_step", tmp_path)
    t, e = stored.ref["time"], stored.ref["e"]
    assert np.sum(validate_signal(t.copy(), e, t.copy(), e)[3]) == 1  # fmpy: the ref is out
    scenario = load_scenario(path)
    check = check_result(simulate(scenario, fmu_paths=built_fmus), scenario=scenario,
                         stored=stored)
    assert check.passed, format_table([check])
