"""Time-varying inputs of a scenario ([inputs]): the schema and both readers, the values on the
grid, the loop hook, the recorded columns, the SSP writer's refusal and the sweep engine."""

from __future__ import annotations

import dataclasses
from types import MappingProxyType, SimpleNamespace

import numpy as np
import pytest

import harness.scenario as hs
import reference.scenario as rs
from harness.errors import (
    ScenarioTypeError,
    ScenarioValueError,
    UnknownKeyError,
    UnknownVariableError,
)
from harness.inputs import step_values
from harness.loop import _exchange
from harness.session import Session
from harness.ssp import ssd_text
from reference.errors import ScenarioError

BASE = (hs.SCENARIO_DIR / "servo_force_step.toml").read_text()
FORCE = '"plant.f_d" = { steps = [[0.0, 0.0], [2.0, 0.5]] }'


def with_inputs(text: str) -> str:
    assert FORCE in BASE
    return BASE.replace(FORCE, text)


BAD = {
    "empty_steps": ('"plant.f_d" = { steps = [] }', ScenarioValueError,
                    r"^inputs\.plant\.f_d\.steps: expected one or more \[time, value\] pairs"),
    "times_not_increasing": ('"plant.f_d" = { steps = [[1.0, 0.0], [1.0, 0.5]] }',
                             ScenarioValueError, r"times strictly increasing in .*got \[\[1\.0"),
    "not_a_pair": ('"plant.f_d" = { steps = [[1.0, 0.0, 2.0]] }', ScenarioValueError,
                   r"^inputs\.plant\.f_d\.steps: expected one or more"),
    "nan_value": ('"plant.f_d" = { steps = [[0.0, nan]] }', ScenarioValueError,
                  r"^inputs\.plant\.f_d\.steps: expected"),
    "steps_not_an_array": ('"plant.f_d" = { steps = 0.5 }', ScenarioTypeError,
                           r"^inputs\.plant\.f_d\.steps: expected an array of \[time, value\]"),
    "missing_steps": ('"plant.f_d" = { values = [[0.0, 0.5]] }', UnknownKeyError,
                      r"^inputs\.plant\.f_d\.values: unknown key .*; "
                      r"inputs\.plant\.f_d\.steps: missing required key"),
    "signal_not_a_table": ('"plant.f_d" = 0.5', ScenarioTypeError,
                           r"^inputs\.plant\.f_d: expected a table"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_both_readers_reject_a_bad_inputs_table_with_the_same_message(tmp_path, case):
    text, exc, pattern = BAD[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(with_inputs(text))
    with pytest.raises(exc, match=pattern) as harness_error:
        hs.load_scenario(path)
    with pytest.raises(ScenarioError) as reference_error:
        rs.load_scenario(path)
    assert str(reference_error.value) == f"scenario {case!r}: {harness_error.value}"


def test_unknown_key_inside_a_signal_is_rejected(tmp_path):
    path = tmp_path / "extra.toml"
    path.write_text(with_inputs('"plant.f_d" = { steps = [[0.0, 0.5]], ramp = true }'))
    with pytest.raises(UnknownKeyError, match=r"^inputs\.plant\.f_d\.ramp: unknown key"):
        hs.load_scenario(path)


@pytest.mark.parametrize("name", [n for n in hs.scenario_names()
                                  if hs.load_scenario(n).inputs])
def test_both_readers_read_the_same_signals(name):
    h, r = hs.load_scenario(name), rs.load_scenario(hs.SCENARIO_DIR / f"{name}.toml")
    assert dict(h.inputs) == r.inputs
    assert set(h.inputs) <= {"plant.f_d", "controller.y_ref"}


def test_value_on_the_grid_is_the_last_step_at_or_before_t_k():
    steps = ((0.5, 1.0), (2.0, 2.0), (2.9, 3.0))
    h = 0.1
    times = np.arange(31) * h  # 2.0 and 2.9 are met by k h despite rounding (2.9000000000000004)
    got = step_values(steps, times, h)
    expected = [1.0 if t < 2.0 - 1e-12 else 2.0 if t < 2.9 - 1e-12 else 3.0 for t in times]
    np.testing.assert_array_equal(got, expected)  # before 0.5: the first value
    sc = rs.parse_scenario(
        {"description": "x", "stop_time": 3.0, "step": h, "plant": {"fmu": "MaglevPlant"},
         "controller": {"fmu": "MaglevServoController"},
         "inputs": {"plant.f_d": {"steps": [list(s) for s in steps]}},
         "expect": {"outcome": "settles", "value": 0.06, "atol": 1.0}}, name="grid")
    assert [sc.inputs_at(t)["plant.f_d"] for t in times] == expected


def test_reference_reader_refuses_a_connected_or_unknown_input(tmp_path):
    path = tmp_path / "connected.toml"
    path.write_text(with_inputs('"controller.y" = { steps = [[0.0, 0.06]] }'))
    with pytest.raises(ScenarioError, match=r"\[inputs\] 'controller\.y' is not an unconnected"):
        rs.load_scenario(path)


@pytest.mark.parametrize("key, pattern", [
    ("controller.y", r"^inputs\.controller\.y: the input is connected \(controller\.y <- "),
    ("plant.f", r"^inputs\.plant\.f: MaglevPlant \(plant\) has no Real input 'f'"),
    ("observer.y_ref", r"^inputs\.observer\.y_ref: expected 'plant\.<input>' or"),
])
def test_harness_refuses_a_connected_or_unknown_input(fmu_dir, key, pattern):
    base = hs.load_scenario("servo_force_step")
    sc = dataclasses.replace(base, inputs=MappingProxyType({key: ((0.0, 0.06),)}))
    with pytest.raises(UnknownVariableError, match=pattern):
        Session(sc, fmu_dir=fmu_dir)


@pytest.mark.parametrize("jacobi", [False, True])
def test_a_loop_without_inputs_makes_the_same_calls(jacobi):
    sides = {r: SimpleNamespace(read=(f"{r}.read",), write=(f"{r}.write",))
             for r in ("plant", "controller")}
    lp = SimpleNamespace(**sides)
    plain = _exchange(lp, jacobi=jacobi)
    p, c = sides["plant"], sides["controller"]
    assert plain == ((p.read + c.read + c.write + p.write) if jacobi
                     else (p.read + c.write + c.read + p.write))
    fed = _exchange(lp, jacobi=jacobi, feeds={"plant": ("plant.feed",)})
    assert fed == tuple(x for call in plain
                        for x in ((("plant.feed",) if call == "plant.write" else ()) + (call,)))


def test_constant_zero_force_signal_gives_the_same_trace_bit_for_bit(fmu_dir):
    base = hs.load_scenario("nonlinear_state_feedback_keep_gap").with_overrides(stop_time=2.0)
    driven = dataclasses.replace(base, inputs=MappingProxyType({"plant.f_d": ((0.0, 0.0),)}))
    with Session(base, fmu_dir=fmu_dir) as session:
        plain = session.run().array
    with Session(driven, fmu_dir=fmu_dir) as session:
        fed = session.run().array
    assert fed.dtype.names == plain.dtype.names + ("f_d",)
    for name in plain.dtype.names:
        np.testing.assert_array_equal(fed[name], plain[name], err_msg=name)


def test_first_value_is_set_before_the_design(fmu_dir):
    base = hs.load_scenario("servo_keep_gap").with_overrides(stop_time=0.01)
    with Session(base, fmu_dir=fmu_dir) as session:
        k_006 = session.run().parameters["controller"]["K1"]
    moved = dataclasses.replace(base, inputs=MappingProxyType(
        {"controller.y_ref": ((0.0, 0.07),)}))
    with Session(moved, fmu_dir=fmu_dir) as session:
        result = session.run()
    assert result.parameters["controller"]["K1"] != k_006  # linearised at 0.07 m
    assert np.all(result.array["y_ref"] == 0.07)


def test_ssp_writer_refuses_a_scenario_with_inputs(fmu_dir):
    with pytest.raises(ScenarioValueError, match=r"^inputs: scenario 'servo_force_step' drives "
                       r"plant\.f_d over time, which an SSP 1\.0 package cannot express"):
        ssd_text("servo_force_step", fmu_dir=fmu_dir)
    assert "<ssd:SystemStructureDescription" in ssd_text("servo_keep_gap", fmu_dir=fmu_dir)
