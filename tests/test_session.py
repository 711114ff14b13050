"""harness.session.Session: FMUs instantiated once, many runs with reset between them.

Every run of a session must be bit for bit the run :func:`harness.session.simulate` makes from
fresh instances (the trace, the status and message, the log, the parameters read back); a
failed run must not leak into the next; overrides are checked before any FMU call.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Error, fmi2Fatal

import harness.loop
import harness.session
from harness.errors import (
    ScenarioTypeError,
    ScenarioValueError,
    SessionClosedError,
    UnknownParameterError,
)
from harness.instance import Instance
from harness.scenario import load_scenario
from harness.session import Session, simulate

# Short runs (2 s at 1 ms) keep the suite fast; the grid and the loop are those of 50 s runs.
STOP = 2.0
BAD_DESIGN = {"controller.p1": -5.0, "controller.p2": -5.0, "controller.p3": -5.0}
PARAMETER_SETS = (
    {},
    {"controller.p1": -4.0, "controller.p2": -9.0, "plant.y_start": 0.062},
    {"plant.y_start": 0.07, "plant.v_start": -0.01, "controller.p3": -25},
    {},  # the scenario as it is again: nothing of the runs before may carry over
)


def base(name: str):
    return load_scenario(name).with_overrides(stop_time=STOP)


def merged(scenario, overrides, **settings):
    """The scenario with the overrides written into its parameter tables (for simulate)."""
    params = {role: dict(getattr(scenario, role).parameters) for role in ("plant", "controller")}
    for key, value in overrides.items():
        role, _, name = key.partition(".")
        params[role][name] = value
    specs = {
        role: dataclasses.replace(getattr(scenario, role), parameters=MappingProxyType(p))
        for role, p in params.items()
    }
    return dataclasses.replace(scenario, **specs).with_overrides(**settings)


def assert_same_run(a, b):
    """Bit for bit: the trace (dtype and bytes), status, message, log, parameters, settings."""
    assert a.array.dtype == b.array.dtype
    assert a.array.tobytes() == b.array.tobytes()
    assert (a.status, a.message) == (b.status, b.message)
    assert a.log == b.log
    assert {r: dict(p) for r, p in a.parameters.items()} == {
        r: dict(p) for r, p in b.parameters.items()
    }
    assert (a.scenario, a.algorithm, a.step, a.start_time, a.stop_time) == (
        b.scenario, b.algorithm, b.step, b.start_time, b.stop_time,
    )  # fmt: skip


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize(
    "name",
    ["linear_state_feedback", "nonlinear_state_feedback_keep_gap", "nonlinear_observer_keep_gap"],
)
def test_runs_equal_simulate_bit_for_bit(fmu_dir, name, algorithm):
    scenario = base(name)
    with Session(scenario, fmu_dir=fmu_dir) as session:
        results = [session.run(o, algorithm=algorithm) for o in PARAMETER_SETS]
    for overrides, result in zip(PARAMETER_SETS, results):
        expected = simulate(merged(scenario, overrides, algorithm=algorithm), fmu_dir=fmu_dir)
        assert_same_run(result, expected)
        assert len(result.array) == scenario.n_steps + 1 or result.status == "contact"
    # Teeth: the parameter sets give different traces, and the start values are applied.
    assert results[1].array.tobytes() != results[0].array.tobytes()
    assert results[2]["y"][0] == 0.07 and results[2]["v"][0] == -0.01
    assert results[3].array.tobytes() == results[0].array.tobytes()


def test_settings_override_the_scenario(fmu_dir):
    scenario = base("nonlinear_state_feedback_keep_gap")
    with Session(scenario, fmu_dir=fmu_dir) as session:
        result = session.run(start_time=1.0, stop_time=1.5, step=0.002)
        longer = session.run()
    assert_same_run(result, simulate(
        dataclasses.replace(scenario, start_time=1.0).with_overrides(stop_time=1.5, step=0.002),
        fmu_dir=fmu_dir))  # fmt: skip
    assert result["time"][0] == 1.0 and len(result.array) == 251
    assert_same_run(longer, simulate(scenario, fmu_dir=fmu_dir))


def test_failed_design_does_not_poison_the_next_run(fmu_dir):
    scenario = base("linear_state_feedback")
    with Session(scenario, fmu_dir=fmu_dir) as session:
        good = session.run()
        bad = session.run(BAD_DESIGN)
        again = session.run()
        bad_again = session.run(BAD_DESIGN)
    assert bad.status == "error" and "repeated" in bad.message and len(bad.array) == 0
    assert_same_run(bad, simulate(merged(scenario, BAD_DESIGN), fmu_dir=fmu_dir))
    assert_same_run(bad_again, bad)
    assert any("repeated" in line for line in bad.log)
    assert_same_run(again, good)
    assert good.status == "ok" and not any("[ERROR]" in line for line in again.log)


def test_discarded_step_does_not_poison_the_next_run(fmu_dir, monkeypatch):
    # Without the check of logged errors the design error shows as fmi2Discard of the first
    # doStep (harness/CONTRACT.md): the controller is then in the stepFailed state.
    scenario = base("linear_state_feedback")
    with Session(scenario, fmu_dir=fmu_dir) as session:
        good = session.run()
        monkeypatch.setattr(harness.loop, "check_logged_errors", lambda errors, t: None)
        bad = session.run(BAD_DESIGN)
        monkeypatch.undo()
        again = session.run()
    assert bad.status == "error" and "fmi2DoStep" in bad.message and "discard" in bad.message
    assert len(bad.array) == 1
    assert_same_run(again, good)


def test_an_instance_that_cannot_be_reset_is_instantiated_again(fmu_dir, monkeypatch):
    scenario = base("linear_state_feedback")
    with Session(scenario, fmu_dir=fmu_dir) as session:
        good = session.run()
        count = counting(monkeypatch, FMU2Slave, "instantiate")

        def refuse(self):
            raise FMICallException("fmi2Reset", fmi2Error)

        monkeypatch.setattr(FMU2Slave, "reset", refuse)
        again = session.run()
    assert count == [1, 1]  # both freed and instantiated once more
    assert_same_run(again, good)


def test_a_fatal_instance_is_instantiated_again_not_reset(fmu_dir, monkeypatch):
    scenario = base("linear_state_feedback")

    def fatal(self):
        raise FMICallException("fmi2ExitInitializationMode", fmi2Fatal)

    with Session(scenario, fmu_dir=fmu_dir) as session:
        good = session.run()
        monkeypatch.setattr(FMU2Slave, "exitInitializationMode", fatal)
        failed = session.run()
        monkeypatch.undo()
        instantiations = counting(monkeypatch, FMU2Slave, "instantiate")
        resets = counting(monkeypatch, FMU2Slave, "reset")
        again = session.run()
    assert failed.status == "error" and failed.message.startswith(
        "MaglevLinearPlant (plant) failed at t = 0 s: fmi2ExitInitializationMode failed with "
        "status 4 (fatal)"
    )
    assert (len(instantiations), len(resets)) == (1, 1)  # the plant afresh, the controller reset
    assert_same_run(again, good)


def counting(monkeypatch, cls, method: str) -> list:
    """Count the calls of ``cls.method`` (per call a 1 in the returned list)."""
    calls, original = [], getattr(cls, method)

    def wrapper(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(cls, method, wrapper)
    return calls


def test_many_runs_reuse_the_two_instances(fmu_dir, monkeypatch):
    scenario = base("linear_state_feedback").with_overrides(stop_time=0.01)
    instantiations = counting(monkeypatch, FMU2Slave, "instantiate")
    resets = counting(monkeypatch, FMU2Slave, "reset")
    frees = counting(monkeypatch, Instance, "close")
    with Session(scenario, fmu_dir=fmu_dir) as session:
        results = [session.run({"plant.y_start": 0.06 + 1e-5 * (k % 7)}) for k in range(200)]
    assert (len(instantiations), len(resets), len(frees)) == (2, 2 * 199, 2)
    assert all(r.status == "ok" and len(r.array) == 11 for r in results)
    assert_same_run(results[-1], simulate(merged(scenario, {"plant.y_start": 0.06 + 1e-5 * 3}),
                                          fmu_dir=fmu_dir))


BAD_OVERRIDES = {
    "unknown_role": ({"plantt.y_start": 0.07}, UnknownParameterError,
                     r"^plantt\.y_start: expected 'plant\.<parameter>' or 'controller\.<parameter>'"
                     r"; did you mean 'plant\.y_start'\?"),
    "no_role": ({"y_start": 0.07}, UnknownParameterError, r"^y_start: expected 'plant\."),
    "unknown_name": ({"plant.y_strat": 0.07}, UnknownParameterError,
                     r"^plant\.y_strat: is not a variable of MaglevLinearPlant \(plant\); "
                     r"did you mean 'y_start'\?"),
    "an_output": ({"plant.y": 0.07}, UnknownParameterError,
                  r"^plant\.y: is an output variable of MaglevLinearPlant"),
    "wrong_type": ({"controller.p1": "fast"}, ScenarioTypeError,
                   r"^controller\.p1: expected a Real value for MaglevStateFeedback "
                   r"\(controller\), got str 'fast'"),
    "bool_for_real": ({"controller.p1": True}, ScenarioTypeError, r"^controller\.p1: expected"),
    "number_for_bool": ({"controller.paper_matrices": 1}, ScenarioTypeError,
                        r"^controller\.paper_matrices: expected a Boolean value"),
}  # fmt: skip
BAD_OVERRIDES["not_a_mapping"] = ([("plant.y_start", 0.07)], ScenarioTypeError,
                                  r"^overrides: expected a mapping")
BAD_SETTINGS = {
    "stop_text": ({"stop_time": "5"}, ScenarioTypeError, r"^stop_time: expected a number"),
    "step_grid": ({"step": 0.0007}, ScenarioValueError,
                  r"^step: expected \(stop_time - start_time\) to be a whole number"),
    "negative_step": ({"step": -0.001}, ScenarioValueError, r"^step: expected a positive"),
    "start_after_stop": ({"start_time": 3.0}, ScenarioValueError, r"^stop_time: expected a time"),
    "algorithm": ({"algorithm": "jakobi"}, ScenarioValueError,
                  r"^algorithm: expected one of .*did you mean 'jacobi'\?"),
}  # fmt: skip


@pytest.fixture
def session_spied(fmu_dir, monkeypatch):
    """A session after one good run, with every later reset and initialisation recorded."""
    with Session(base("linear_state_feedback"), fmu_dir=fmu_dir) as session:
        good = session.run()
        resets = counting(monkeypatch, Instance, "reset")
        initialisations = counting(monkeypatch, harness.session, "initialise")
        yield session, good, (resets, initialisations)


@pytest.mark.parametrize("case", list(BAD_OVERRIDES) + list(BAD_SETTINGS))
def test_bad_overrides_raise_before_any_fmu_call(session_spied, case):
    session, good, calls = session_spied
    overrides, settings, (exc, pattern) = {}, {}, (None, None)
    if case in BAD_OVERRIDES:
        overrides, exc, pattern = BAD_OVERRIDES[case]
    else:
        settings, exc, pattern = BAD_SETTINGS[case]
    with pytest.raises(exc, match=pattern):
        session.run(overrides, **settings)
    assert calls == ([], [])  # nothing was reset or initialised
    assert_same_run(session.run(), good)  # and the session is as it was


def test_numpy_scalars_count_as_python_numbers(fmu_dir):
    scenario = base("linear_state_feedback")
    with Session(scenario, fmu_dir=fmu_dir) as session:
        result = session.run({"plant.y_start": np.float32(0.0625), "controller.p1": np.int64(-4)})
    expected = simulate(merged(scenario, {"plant.y_start": 0.0625, "controller.p1": -4}),
                        fmu_dir=fmu_dir)
    assert_same_run(result, expected)


def test_close_is_idempotent_and_final(fmu_dir, monkeypatch):
    frees = counting(monkeypatch, Instance, "close")
    session = Session(base("linear_state_feedback"), fmu_dir=fmu_dir)
    assert not session.closed
    session.close()
    session.close()
    assert session.closed and len(frees) == 2
    with pytest.raises(SessionClosedError, match=r"^linear_state_feedback: the session is closed"):
        session.run()


def test_context_manager_closes_on_exception(fmu_dir, monkeypatch):
    frees = counting(monkeypatch, Instance, "close")
    with pytest.raises(RuntimeError, match="interrupted"), Session(
        base("linear_state_feedback"), fmu_dir=fmu_dir
    ) as session:
        session.run()
        raise RuntimeError("interrupted")
    assert session.closed and len(frees) == 2


def test_bad_scenario_raises_before_anything_is_loaded(fmu_dir, monkeypatch):
    loads = counting(monkeypatch, Instance, "load")
    scenario = base("linear_state_feedback")
    spec = dataclasses.replace(scenario.controller, parameters=MappingProxyType({"p9": 1.0}))
    with pytest.raises(UnknownParameterError, match=r"^p9: is not a variable of MaglevState"):
        Session(dataclasses.replace(scenario, controller=spec), fmu_dir=fmu_dir)
    assert loads == []


def test_benchmark_runs_on_the_public_session(fmu_dir):
    from harness import bench

    loops = bench.measure(steps=50, repeat=1, fmu_dir=fmu_dir)  # raises if traces differ
    assert loops["steps"] == 50 and loops["lean_us"] > 0 and loops["steps_only_us"] > 0
    point = bench.measure_session(stop_time=0.05, repeat=1, fmu_dir=fmu_dir)
    assert point["steps"] == 50 and point["loop_ms"] > 0 and point["simulate_ms"] > 0
