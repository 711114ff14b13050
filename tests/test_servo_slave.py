"""MaglevServoController in-process (no build): design, output law, integral, anti-windup,
errors; and the disturbance input f_d of both plants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_fmu_slaves import MaglevLinearPlant, MaglevPlant, errors_logged, make

from harness.registry import FMU_SOURCES
from reference import models
from reference.servo import servo_gain as reference_servo_gain

SERVO_DEFAULTS = models.FMU_PARAMETERS["MaglevServoController"]
MaglevServoController = FMU_SOURCES["MaglevServoController"].slave_class(2)  # FMI 2 edition


def gains(s):
    return np.array([s.K1, s.K2, s.K3, s.Kz])


@pytest.mark.parametrize("changes", [{}, {"use_lqr": False}, {"y_ref": 0.07},
                                     {"consistent_operating_point": False, "y_op": 0.06,
                                      "i_op": 0.8, "e_op": 8.0},
                                     {"Q1": 9.0, "Q2": 0.0, "Q3": 0.0, "Qz": 100.0}])
def test_gains_agree_with_the_independent_design(changes):
    s = make(MaglevServoController, **changes)
    y_ref = changes.get("y_ref", 0.06)
    params = {**SERVO_DEFAULTS, **{k: v for k, v in changes.items() if k != "y_ref"}}
    np.testing.assert_allclose(gains(s), reference_servo_gain(params, y_ref, who="test"),
                               rtol=1e-9)


@pytest.mark.parametrize("y_ref", [0.07, 0.045])
def test_gains_read_in_initialisation_mode_follow_y_ref_as_set(y_ref):
    """A master that reads in initialisation mode (libcosim, Ecos) gets the design that
    initialisation will end with: the linearisation point is y_ref's equilibrium."""
    s = MaglevServoController(instance_name="test-init-reads")
    s.setup_experiment(0.0, None, None)
    s.enter_initialization_mode()
    before = gains(s)
    s.y_ref = y_ref
    during = gains(s)
    s.exit_initialization_mode()
    np.testing.assert_array_equal(during, gains(s))
    assert not np.allclose(before, during)  # y_ref moved the design (the test can fail)


def test_default_design_is_stable_also_with_20_percent_errors_in_m_and_k():
    s = make(MaglevServoController)
    k = gains(s)
    for M, K in ((0.2, 0.01), (0.24, 0.008), (0.16, 0.012), (0.24, 0.01), (0.2, 0.008)):
        i0 = 0.06 * math.sqrt(M * 9.8 / K)
        A, B = models.jacobian({"M": M, "K": K, "R": 10.0, "L": 0.5, "y_op": 0.06, "i_op": i0,
                                "e_op": 10.0 * i0})
        Aa = np.block([[A, np.zeros((3, 1))], [models.C_OUT, np.zeros((1, 1))]])
        Ba = np.vstack([B, [[0.0]]])
        assert np.max(np.linalg.eigvals(Aa + Ba @ k[None, :]).real) < -1.0, (M, K)


def test_output_law_with_feedforward_of_the_set_point_equilibrium():
    s = make(MaglevServoController)
    s.y, s.v, s.i, s.y_ref, s.z = 0.071, 0.02, 0.95, 0.07, 1e-4
    i_r = 0.07 * math.sqrt(0.2 * 9.8 / 0.01)
    expected = (10.0 * i_r + s.K1 * 0.001 + s.K2 * 0.02 + s.K3 * (0.95 - i_r) + s.Kz * 1e-4)
    assert s.e == pytest.approx(expected, rel=1e-14)
    s.y, s.v, s.i, s.z = 0.07, 0.0, i_r, 0.0
    assert s.e == pytest.approx(10.0 * i_r, rel=1e-14)  # at the new equilibrium: e_r only


def test_integral_is_exact_for_held_inputs():
    s = make(MaglevServoController)
    s.y, s.v, s.i, s.y_ref = 0.0605, 0.0, 0.84, 0.06
    z = 0.0
    for k in range(5):
        h = 0.001 * (k + 1)
        assert s.do_step(0.0, h)
        z += h * (0.0605 - 0.06)
    assert s.z == z


@pytest.mark.parametrize("y, anti_windup, integrates", [
    (0.0605, True, False),  # e far above e_max and the error pushes it up: held
    (0.0605, False, True),  # windup: integrates anyway
    (0.0595, True, True),   # the error pulls the output back out of saturation: integrates
])
def test_anti_windup_holds_the_integral_only_in_the_winding_direction(y, anti_windup, integrates):
    s = make(MaglevServoController, limit_voltage=True, e_min=0.0, e_max=9.0,
             anti_windup=anti_windup)
    s.y, s.v, s.i, s.y_ref = y, 0.0, 0.5, 0.06  # i far below i_r: e wants to be large
    assert s.unclipped() > 9.0 and s.e == 9.0
    assert s.do_step(0.0, 0.001)
    assert (s.z != 0.0) == integrates


def test_without_limit_the_output_is_not_clipped():
    s = make(MaglevServoController)
    s.y, s.v, s.i, s.y_ref = 0.07, 0.0, 0.5, 0.06
    assert s.e == s.unclipped() > s.e_max


@pytest.mark.parametrize("params, name", [
    ({"Ru": 0.0}, "Ru"), ({"Qz": -1.0}, "Qz"), ({"use_lqr": False, "p4": -5.0}, "p1"),
    ({"use_lqr": False, "p1": math.nan}, "p1"), ({"M": -0.2}, "M"),
    ({"limit_voltage": True, "e_min": 5.0, "e_max": 5.0}, "e_min"),
    ({"limit_voltage": True, "e_max": math.inf}, "e_max"), ({"y_ref": -0.01}, "y_ref"),
])
def test_design_errors_are_logged_then_every_step_discarded(params, name):
    s = make(MaglevServoController, **params)
    logged = errors_logged(s)
    assert logged and name in logged[0]
    assert s.do_step(0.0, 0.001) is False
    assert name in errors_logged(s)[-1]


def test_declares_feedthrough_from_all_four_inputs():
    e = next(v for v in MaglevServoController.VARIABLES if v.name == "e")
    assert set(e.depends) == {"y", "v", "i", "y_ref"}


@pytest.mark.parametrize("cls", [MaglevPlant, MaglevLinearPlant])
def test_plant_f_d_zero_is_bit_identical_and_a_force_accelerates(cls):
    params = {"paper_matrices": False, "i_op": 0.84, "e_op": 8.4} if cls is MaglevLinearPlant \
        else {}
    runs = {}
    for f_d in (None, 0.0, 0.3):
        s = make(cls, i_start=0.84, **params)
        if f_d is not None:
            s.f_d = f_d
        s.e = 8.4
        for k in range(20):
            assert s.do_step(k * 0.001, 0.001)
        runs[f_d] = s.x
    assert runs[None] == runs[0.0]
    # from the equilibrium, with e = R i the current stays and the linearised gap obeys
    # dy'' = w^2 dy + f_d / M, w^2 = 2 g / y: v = (f_d / M) sinh(w t) / w (the nonlinear plant
    # to second order in dy / y ~ 5e-3)
    w, t = math.sqrt(2 * 9.8 / 0.06), 0.02
    rel = 1e-9 if cls is MaglevLinearPlant else 1e-2
    assert runs[0.3][1] == pytest.approx(0.3 / 0.2 * math.sinh(w * t) / w, rel=rel)
