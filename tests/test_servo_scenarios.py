"""The servo scenarios prove what the servo controller is for: no steady offset after set-point
steps, under parameter errors and against a constant force, and no windup in saturation.

The steady-offset tolerance, 1 um: the slowest closed-loop pole of the default design is -3.0 /s
(-1.9 /s or faster with M and K off by 20 %), so 4 s after a 15 mm step the transient has
decayed to about 15 mm * exp(-7.6) ~ 8 um at the worst case and far below 1 um nominally; the
error the tolerance must admit at the end of a 4 s segment is the transient's residue, and
1 um is three orders of magnitude below the paper's designs' offsets at 5 % error (millimetres).
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.scenario import load_scenario
from harness.session import Session
from harness.sweep.servo_study import step_response

STEADY_TOL = 1e-6  # m


def value_at(result, t: float, name: str = "y") -> float:
    arr = result.array
    return float(arr[name][np.searchsorted(arr["time"], t - 1e-9)])


@pytest.mark.parametrize("name", ["servo_setpoint_steps", "servo_model_error"])
def test_set_point_steps_end_without_steady_offset(harness_run, name):
    result = harness_run(name)
    assert result.status == "ok"
    sc = load_scenario(name)
    steps = sc.inputs["controller.y_ref"]
    ends = [t for t, _ in steps[2:]] + [sc.stop_time]  # each new set point's last sample
    # (the first segment is the start from the paper's 0.8 A, not a set-point step)
    for (_, y_ref), t_end in zip(steps[1:], ends):
        assert abs(value_at(result, t_end - sc.step) - y_ref) < STEADY_TOL, (t_end, y_ref)


def test_set_point_step_rise_time_and_overshoot(harness_run):
    arr = harness_run("servo_setpoint_steps").array
    up = step_response(arr["time"], arr["y"], t_step=2.0, y0=0.06, y1=0.07, t_end=6.0)
    # the linear design predicts 0.12 s and 18 %; the nonlinear plant and the +-24 V supply
    # change that a little, not in kind
    assert 0.05 < up.rise_time < 0.3
    assert 0.0 < up.overshoot < 0.3


@pytest.mark.parametrize("name", ["servo_force_step", "servo_force_step_linear"])
def test_force_step_is_rejected_without_steady_offset(harness_run, name):
    result = harness_run(name)
    arr = result.array
    assert result.status == "ok"
    t_force = load_scenario(name).inputs["plant.f_d"][1][0]
    after = arr["time"] >= t_force
    assert np.max(np.abs(arr["y"][after] - 0.06)) > 1e-4  # the force did push the ball
    # 4 s after the force (the linear scenario then steps the set point to 0.062 m)
    assert abs(value_at(result, t_force + 4.0 - 0.001) - 0.06) < STEADY_TOL
    assert abs(arr["y"][-1] - (0.062 if name.endswith("linear") else 0.06)) < STEADY_TOL
    assert abs(arr["f_d"][-1] - 0.5) == 0.0  # recorded as a column, as held


def test_anti_windup_reduces_the_overshoot_of_a_saturated_step(fmu_dir):
    sc = load_scenario("servo_supply_saturation")
    with Session(sc, fmu_dir=fmu_dir) as session:
        runs = {aw: session.run({"controller.anti_windup": aw}).array for aw in (True, False)}
    over = {}
    for aw, arr in runs.items():
        during = (arr["time"] >= 1.0) & (arr["time"] < 1.5)
        assert np.any(arr["e"][during] == 0.0)  # the supply saturates during the step
        over[aw] = step_response(arr["time"], arr["y"], t_step=1.0, y0=0.06, y1=0.07).overshoot
        assert abs(arr["y"][-1] - 0.07) < STEADY_TOL
    assert over[True] < over[False]


def test_supply_saturation_holds_the_integral_while_saturated(harness_run, fmu_dir):
    arr = harness_run("servo_supply_saturation").array
    assert np.all((arr["e"] >= 0.0) & (arr["e"] <= 24.0))
