"""The compiled loop (harness.cloop) against the Python loop (harness.loop): the same trace bit
for bit, statuses, messages, end times, row counts, logs; every shipped scenario, both
algorithms, both FMI versions (pythonfmu FMUs), and a pair of tiny native C FMUs (no Python in
them: the GIL released) with every end condition.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest
from cloop_native import build_native_pair

from harness.cloop.library import compiler
from harness.scenario import FMUSpec, load_scenario, scenario_names
from harness.session import Session

ALGORITHMS = ("gauss-seidel", "jacobi")


def assert_same(a, b) -> None:
    """Two results of one run by both engines: identical in everything but time and engine."""
    assert (a.engine, b.engine) == ("python", "compiled")
    assert a.array.dtype == b.array.dtype
    assert a.array.tobytes() == b.array.tobytes()  # bit for bit, NaN-proof
    assert (a.status, a.message, len(a.array), a.end_time) == (b.status, b.message,
                                                                len(b.array), b.end_time)
    assert a.log == b.log
    assert a.parameters.keys() == b.parameters.keys()
    for role in a.parameters:
        assert np.array_equal(list(a.parameters[role].values()),
                              list(b.parameters[role].values()), equal_nan=True)


def both(session: Session, overrides=None, **settings):
    """The run by the Python loop, then the same run by the compiled loop (same session)."""
    return (session.run(overrides, engine="python", **settings),
            session.run(overrides, engine="compiled", **settings))


needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler ($CC, cc, gcc, clang) here")


@pytest.fixture(scope="module")
def native(tmp_path_factory) -> dict[str, Path]:
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) here to build the tiny native FMUs")
    return build_native_pair(tmp_path_factory.mktemp("native"))


def native_scenario(stop_time: float = 2.0, **changes):
    base = load_scenario("nonlinear_state_feedback")
    return dataclasses.replace(base, plant=FMUSpec("CloopPlant", {}),
                               controller=FMUSpec("CloopController", {}), stop_time=stop_time,
                               **changes)


# -- every shipped scenario ---------------------------------------------------------------------

#: Whole runs on the pythonfmu FMUs (about 5 s each): one scenario of each plant-controller
#: kind, the supply limit and the servo's [inputs]; every shipped scenario runs whole on the
#: native FMUs (tests/test_cloop_native.py) and over its first steps here.
WHOLE_RUNS = ("linear_state_feedback", "linear_observer", "nonlinear_lqr_keep_gap",
              "nonlinear_state_feedback_keep_gap_saturated", "servo_setpoint_steps")


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", (2, 3))
@pytest.mark.parametrize("name", WHOLE_RUNS)
@needs_cc
def test_shipped_scenarios_are_bit_for_bit_the_python_loop(name, fmi_version, fmu_dir):
    scenario = load_scenario(name).with_overrides(fmi_version=fmi_version)
    with Session(scenario, fmu_dir=fmu_dir, engine="compiled") as session:
        assert session.engine == "compiled"
        for algorithm in ALGORITHMS:
            assert_same(*both(session, algorithm=algorithm))


@needs_cc
@pytest.mark.parametrize("fmi_version", (2, 3))
def test_every_shipped_scenario_over_its_first_steps(fmi_version, fmu_dir):
    """A quick run of the same comparison: 150 steps of each scenario, both algorithms."""
    for name in scenario_names():
        scenario = load_scenario(name).with_overrides(fmi_version=fmi_version)
        with Session(scenario, fmu_dir=fmu_dir, engine="compiled") as session:
            stop = scenario.start_time + 150 * scenario.step
            for algorithm in ALGORITHMS:
                assert_same(*both(session, algorithm=algorithm, stop_time=stop))


@needs_cc
def test_an_early_end_and_a_rewiring_on_pythonfmu(fmu_dir):
    """A bound crossed and a contact, run to their end (a few seconds); a wiring that is not
    one contiguous block of the outputs (the inputs gathered)."""
    for name in ("nonlinear_state_feedback_keep_gap_saturation_lost", "nonlinear_observer"):
        with Session(load_scenario(name), fmu_dir=fmu_dir, engine="compiled") as session:
            a, b = both(session)
            assert_same(a, b)
            assert b.status in ("bound", "contact")
    rewired = dataclasses.replace(load_scenario("nonlinear_state_feedback_keep_gap"),
                                  connections={"controller.v": "plant.i",
                                               "controller.i": "plant.v"})
    with Session(rewired, fmu_dir=fmu_dir, engine="compiled") as session:
        assert_same(*both(session, stop_time=1.0))


# -- native FMUs: every end condition ----------------------------------------------------------

@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("overrides, status", [
    ({}, "ok"),
    ({"plant.fail_at": 0.5}, "error"),     # fmi2DoStep returns fmi2Discard
    ({"plant.log_at": 0.5}, "error"),      # an fmi2Error message, the call returns fmi2OK
    ({"plant.nan_at": 0.5}, "error"),      # a non-finite output: the row dropped
    ({"plant.contact_at": 0.5}, "contact"),
    ({"plant.y_start": 1.5}, "bound"),     # y > y_max
])
def test_native_pair_every_end(native, overrides, status, algorithm):
    scenario = native_scenario(bounds=dataclasses.replace(load_scenario(
        "nonlinear_state_feedback").bounds, y_max=1.0))
    with Session(scenario, fmu_paths=native) as session:
        assert session.engine == "compiled"  # auto: neither FMU runs Python
        a, b = both(session, overrides, algorithm=algorithm)
    assert_same(a, b)
    assert b.status == status
    if status != "ok":
        assert len(b.array) < scenario.n_steps + 1


def test_native_pair_inputs_and_the_start_time(native):
    """[inputs] on the plant (a feed set before its connected input), t0 away from 0."""
    scenario = native_scenario(stop_time=1.5, start_time=0.25,
                               inputs={"plant.f_d": ((0.0, 0.0), (0.5, 0.01), (1.0, -0.02))})
    with Session(scenario, fmu_paths=native) as session:
        for algorithm in ALGORITHMS:
            a, b = both(session, algorithm=algorithm)
            assert_same(a, b)
            assert set(np.unique(b["f_d"])) == {0.0, 0.01, -0.02}


def test_a_mixed_pair_runs_the_python_loop_by_default(native, fmu_dir):
    """auto: compiled only where neither FMU runs Python; asked for, it drives them too."""
    scenario = dataclasses.replace(native_scenario(stop_time=0.5),
                                   controller=FMUSpec("MaglevStateFeedback", {}))
    paths = {**native, "MaglevStateFeedback": Path(fmu_dir) / "MaglevStateFeedback.fmu"}
    with Session(scenario, fmu_paths=paths) as session:
        assert session.engine == "python"
        assert_same(*both(session))


# -- choosing, finding and building the library ------------------------------------------------

def test_a_bad_engine_is_refused_with_the_choices(native, monkeypatch):
    from harness.errors import ScenarioValueError

    with pytest.raises(ScenarioValueError, match=r"engine: expected one of auto, compiled, "
                                                 r"python, got 'fast'"):
        Session(native_scenario(), fmu_paths=native, engine="fast")
    monkeypatch.setenv("MBSS_ENGINE", "python")
    with Session(native_scenario(), fmu_paths=native) as session:
        assert session.engine == "python"
        with pytest.raises(ScenarioValueError, match="engine: expected"):
            session.run(engine="C")


def test_without_a_compiler_the_python_loop_runs_with_one_notice(native, monkeypatch, tmp_path,
                                                                  capsys):
    from harness.cloop import library

    monkeypatch.setattr(library, "_LOADED", {})
    monkeypatch.setattr(library, "_NOTICES", set())
    monkeypatch.setattr(library, "_user_dir", lambda: tmp_path / "cache")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    for _ in range(2):
        with Session(native_scenario(stop_time=0.1), fmu_paths=native,
                     fmu_dir=tmp_path) as session:
            assert session.engine == "python"
            assert session.run().engine == "python"
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["mbss: the compiled loop: no C compiler found ($CC, cc, gcc or clang); "
                     "expected one on PATH; the Python loop is used"]


@needs_cc
def test_the_build_step_writes_the_library_a_stale_one_is_ignored(monkeypatch, tmp_path):
    from harness.cloop import library

    built = library.build_loop(tmp_path, log=lambda line: None)
    assert built == tmp_path / "native" / library.library_name()
    monkeypatch.setattr(library, "_LOADED", {})
    assert library.loop_library(tmp_path).path == built  # the FMU folder's, when it is current
    stale = tmp_path / "stale"
    (stale / "native").mkdir(parents=True)
    monkeypatch.setattr(library, "source_hash", lambda: "0123456789abcdef")
    monkeypatch.setattr(library, "_user_dir", lambda: tmp_path / "cache")
    library.compile_loop(stale / "native" / library.library_name())  # built as "0123..."
    monkeypatch.setattr(library, "source_hash", lambda: "fedcba9876543210")
    found = library.loop_library(stale)  # the stale one is passed over, a current one made
    assert found.path == tmp_path / "cache" / library.library_name("-fedcba9876543210")
    assert found.describe()["source_hash"] == "fedcba9876543210"
