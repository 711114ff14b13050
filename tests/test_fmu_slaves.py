"""The FMU slave classes in-process (no build): physics, accuracy, contact, errors, state."""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from harness.registry import FMU_SOURCES

# the FMI 2.0 editions: each model behind the FMI 2 front end, the class its FMU script defines
MaglevLinearPlant, MaglevLQR, MaglevObserverController, MaglevPlant, MaglevStateFeedback = (
    FMU_SOURCES[name].slave_class(2) for name in ("MaglevLinearPlant", "MaglevLQR",
                                                 "MaglevObserverController", "MaglevPlant",
                                                 "MaglevStateFeedback"))

ALL = (MaglevPlant, MaglevLinearPlant, MaglevStateFeedback, MaglevObserverController, MaglevLQR)
PAPER_K = (4268.074324324331, 242.6013513513518, -281.6666666666671)


def make(cls, **params):
    s = cls(instance_name=f"test-{cls.__name__}")
    s.setup_experiment(0.0, None, None)
    s.enter_initialization_mode()
    for name, value in params.items():
        setattr(s, name, value)
    s.exit_initialization_mode()
    return s


def errors_logged(slave):
    return [m.msg for m in slave.log_queue if m.status.name == "error"]


def nonlinear_rhs(t, x, e):
    y, v, i = x
    return [v, 9.8 - 0.01 * i * i / (0.2 * y * y), (y / 0.5) * (e - 10.0 * i)]


# -- accuracy of the nonlinear plant ---------------------------------------------------------

def closed_loop_states(n=40, h=5e-3):
    """States along the paper's nonlinear state-feedback transient, and the held voltages."""
    x, out = np.array([0.065, 0.0, 0.8]), []
    for _ in range(n):
        e = 8 + PAPER_K[0] * (x[0] - 0.06) + PAPER_K[1] * x[1] + PAPER_K[2] * (x[2] - 0.8)
        out.append((tuple(x), e))
        x = solve_ivp(nonlinear_rhs, (0, h), x, args=(e,), rtol=1e-12, atol=1e-15,
                      method="DOP853").y[:, -1]
    return out


@pytest.mark.parametrize("h", [1e-4, 5e-4, 1e-3, 5e-3, 1e-2, 2e-2])
def test_plant_step_matches_exact_held_input_solution(h):
    plant = make(MaglevPlant)
    scale = np.array([1e-2, 1e-2, 1e-2])  # floor of the relative measure (v passes through 0)
    worst = 0.0
    for x0, e in closed_loop_states():
        plant.x, plant.e = x0, e
        assert plant.do_step(0.0, h)
        exact = solve_ivp(nonlinear_rhs, (0, h), x0, args=(e,), method="DOP853",
                          rtol=1e-12, atol=1e-16).y[:, -1]
        rel = np.abs(np.array(plant.x) - exact) / np.maximum(np.abs(exact), scale)
        worst = max(worst, rel.max())
    assert worst <= 1e-9, f"h={h}: worst relative error {worst:.3g}"


def tableau_step(plant, x, k1, h, e):
    """One Dormand-Prince step from the plant's tableau (_A, _E), stage by stage."""
    script = sys.modules[MaglevPlant.__module__]
    ks = [k1]
    for row in script._A:
        d = [sum(a * k[c] for a, k in zip(row, ks)) for c in range(3)]
        ks.append(plant.f(*(x[c] + h * d[c] for c in range(3)), e))
    err = tuple(h * sum(w * k[c] for w, k in zip(script._E, ks)) for c in range(3))
    return tuple(x[c] + h * d[c] for c in range(3)), ks[-1], err


@pytest.mark.parametrize("f_d", [0.0, 0.37])
def test_plant_step_is_its_tableau_bit_for_bit(f_d):
    plant, rng = make(MaglevPlant), np.random.default_rng(7)
    plant.accel_d = f_d / plant.M  # as step() sets it from the disturbance input
    for _ in range(2000):
        x = (rng.uniform(0.005, 0.2), rng.uniform(-3, 3), rng.uniform(-2, 3))
        e, h = rng.uniform(-50, 80), 10 ** rng.uniform(-9, -1)
        k1 = plant.f(*x, e)
        assert plant.dp45(x, k1, h, e) == tableau_step(plant, x, k1, h, e)


def test_plant_parameters_take_effect():
    light, heavy = make(MaglevPlant, y_start=0.065), make(MaglevPlant, y_start=0.065, M=0.3)
    for s in (light, heavy):
        s.e = 8.0
        s.do_step(0.0, 0.01)
    assert heavy.y > light.y  # the heavier ball falls faster against the same magnet force


# -- the linear plant is an exact ZOH ----------------------------------------------------------

@pytest.mark.parametrize("paper", [True, False])
def test_linear_plant_is_exact_zoh(paper):
    plant = make(MaglevLinearPlant, y_start=0.065, paper_matrices=paper)
    A = plant.A
    aug = np.zeros((4, 4))
    aug[:3, :3], aug[:3, 3] = A, plant.B
    h = 1e-3
    phi = scipy.linalg.expm(aug * h)
    dx = np.array([0.005, 0.0, 0.0])
    for k in range(200):
        du = 0.3 * math.sin(0.1 * k)
        plant.e = 8.0 + du
        assert plant.do_step(k * h, h)
        dx = phi[:3, :3] @ dx + phi[:3, 3] * du
        np.testing.assert_allclose([plant.y - 0.06, plant.v, plant.i - 0.8], dx,
                                   rtol=1e-12, atol=1e-15)
    if paper:
        np.testing.assert_array_equal(A, [[0, 1, 0], [296.29, 0, -22.2], [0, 0, -1.2]])
    else:
        assert A[1, 0] == pytest.approx(296.2962962962963, rel=1e-12)


# -- contact at the magnet face ----------------------------------------------------------------

@pytest.mark.parametrize("cls", [MaglevPlant, MaglevLinearPlant])
def test_contact_holds_the_ball_and_releases(cls):
    plant = make(cls, y_start=0.02, i_start=1.5, y_min=0.01)
    plant.e = 15.0 if cls is MaglevPlant else 20.0
    t, h = 0.0, 1e-3
    for k in range(2000):
        assert plant.do_step(k * h, h), errors_logged(plant)
        assert all(math.isfinite(c) for c in plant.x)
        assert plant.y >= plant.y_min
        if plant.contact:
            t = k * h
            break
    assert plant.contact and plant.y == plant.y_min and plant.v == 0.0
    assert any("contact" in m.msg and m.status.name == "warning" for m in plant.log_queue)
    for k in range(20):  # still pulled: held at the face
        plant.do_step(t + k * h, h)
        assert plant.contact and plant.y == plant.y_min
    plant.e = 0.0  # the current decays (L / (R y_min) = 5 s), gravity wins: the ball leaves
    for k in range(20000):
        plant.do_step(t + (20 + k) * h, h)
        if not plant.contact:
            break
    assert not plant.contact
    for k in range(50):
        plant.do_step(t + k * h, h)
    assert plant.y > plant.y_min and plant.v > 0


@pytest.mark.parametrize("cls", [MaglevPlant, MaglevLinearPlant])
def test_start_below_magnet_face_is_an_error(cls):
    plant = make(cls, y_start=0.001, y_min=0.005)
    assert plant.failure.startswith("exitInitializationMode: y_start must be >= y_min")
    assert errors_logged(plant)
    assert plant.do_step(0.0, 1e-3) is False  # fmi2Discard, the reason logged again


@pytest.mark.parametrize("name, value, match", [("y_min", 0.0, "y_min must be > 0"),
                                                ("M", -1.0, "M must be > 0"),
                                                ("i_start", math.nan,
                                                 "i_start must be a finite number"),
                                                ("rtol", 1.0, "rtol must be within")])
def test_plant_bad_parameters_are_named(name, value, match):
    plant = make(MaglevPlant, **{name: value})
    assert match in plant.failure
    assert not plant.do_step(0.0, 1e-3)


@pytest.mark.parametrize("cls", [MaglevPlant, MaglevLinearPlant])
def test_non_finite_input_is_discarded_not_crashed(cls):
    plant = make(cls)
    plant.e = math.nan
    assert plant.do_step(0.0, 1e-3) is False
    assert "e must be a finite voltage" in plant.failure
    assert plant.do_step(1e-3, 1e-3) is False


@pytest.mark.parametrize("h", [0.0, -1e-3, math.inf])
def test_bad_step_size_is_discarded(h):
    plant = make(MaglevPlant)
    assert plant.do_step(0.0, h) is False
    assert "step_size must be positive" in plant.failure


# -- controllers --------------------------------------------------------------------------------

def test_state_feedback_defaults_and_feedthrough():
    c = make(MaglevStateFeedback)
    assert pytest.approx(PAPER_K, rel=1e-12) == (c.K1, c.K2, c.K3)
    c.y, c.v, c.i = 0.065, 0.01, 0.7
    expected = 8 + PAPER_K[0] * 0.005 + PAPER_K[1] * 0.01 + PAPER_K[2] * -0.1
    assert c.get_real([c.value_reference("e")])[0] == pytest.approx(expected, rel=1e-14)


def test_voltage_limits_clip_the_output():
    c = make(MaglevLQR, limit_voltage=True, e_min=0.0, e_max=12.0)
    c.y = 0.07
    assert c.e == 12.0
    c.y = 0.05
    assert c.e == 0.0


@pytest.mark.parametrize("cls, params, gains", [
    (MaglevStateFeedback, {"p1": -6.0}, "K1"),
    (MaglevLQR, {"Q1": 100.0}, "K1"),
    (MaglevObserverController, {"q1": -30.0}, "G1"),
    (MaglevStateFeedback, {"paper_matrices": False, "i_op": 0.84, "e_op": 8.4}, "K1"),
])
def test_controller_parameters_take_effect(cls, params, gains):
    default, changed = make(cls), make(cls, **params)
    assert getattr(changed, gains) != pytest.approx(getattr(default, gains), rel=1e-6)


def test_lqr_defaults_are_the_paper_times_minus_1e3():
    c = make(MaglevLQR)
    assert pytest.approx((4095.9, 238.0, -286.9), abs=0.1) == (c.K1, c.K2, c.K3)


def test_observer_estimate_is_exact_discretisation():
    c = make(MaglevObserverController)
    assert (c.y_hat, c.v_hat, c.i_hat) == (0.06, 0.0, 0.8)  # the estimate starts at the op. point
    A = np.array([[0, 1, 0], [296.29, 0, -22.2], [0, 0, -1.2]])
    B, Cm = np.array([0, 0, 0.12]), np.array([1.0, 0, 0])
    G, K = np.array([c.G1, c.G2, c.G3]), np.array([c.K1, c.K2, c.K3])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A + np.outer(G, Cm)).real),
                               [-20, -10, -5], atol=1e-8)
    h, z = 1e-3, np.zeros(3)
    aug = np.zeros((5, 5))
    aug[:3, :3], aug[:3, 3], aug[:3, 4] = A + np.outer(G, Cm), B, -G
    phi = scipy.linalg.expm(aug * h)
    for k in range(100):
        y = 0.065 - 0.00005 * k
        du = K @ z
        assert c.e == pytest.approx(8 + du, rel=1e-13)
        c.y = y
        c.do_step(k * h, h)
        z = phi[:3, :3] @ z + phi[:3, 3] * du + phi[:3, 4] * (y - 0.06)
        np.testing.assert_allclose([c.y_hat - 0.06, c.v_hat, c.i_hat - 0.8], z,
                                   rtol=1e-11, atol=1e-14)


def test_observer_uses_the_saturated_voltage():
    free = make(MaglevObserverController)
    limited = make(MaglevObserverController, limit_voltage=True, e_min=-math.inf, e_max=9.0)
    for c in (free, limited):
        c.y = 0.07
        for k in range(50):
            c.do_step(k * 1e-3, 1e-3)
    assert limited.e <= 9.0
    assert limited.i_hat < free.i_hat  # its model saw the voltage actually applied


@pytest.mark.parametrize("cls, params, match", [
    (MaglevStateFeedback, {"p1": -5.0, "p2": -5.0}, "p1: pole -5.0 is repeated 2 times"),
    (MaglevStateFeedback, {"paper_matrices": False, "i_op": 0.0}, "(A, B) is not controllable"),
    (MaglevStateFeedback, {"p3": math.nan}, "p3 must be finite"),
    (MaglevObserverController, {"q2": -20.0}, "q2: pole -20.0 is repeated"),
    (MaglevObserverController, {"y_hat_start": math.inf}, "y_hat_start must be a finite"),
    (MaglevLQR, {"Ru": 0.0}, "Ru must be > 0"),
    (MaglevLQR, {"Q2": -1.0}, "Q2: Q must be positive semi-definite"),
    (MaglevLQR, {"e_min": 5.0, "e_max": 1.0}, "e_min must be <= e_max"),
    (MaglevStateFeedback, {"paper_matrices": False, "y_op": -0.06}, "y_op must be positive"),
])
def test_impossible_designs_fail_with_a_named_reason(cls, params, match):
    c = make(cls, **params)
    assert match in c.failure
    assert any(match in m for m in errors_logged(c))
    assert c.do_step(0.0, 1e-3) is False


def test_fixed_parameter_after_initialisation_is_ignored_with_a_warning():
    c = make(MaglevStateFeedback)
    vr = c.value_reference("p1")
    c.set_real([vr], [-1.0])
    assert c.p1 == -5.0
    assert any("p1: parameter is fixed" in m.msg for m in c.log_queue)


def test_bad_value_reference_is_logged_not_raised():
    c = make(MaglevStateFeedback)
    assert math.isnan(c.get_real([999])[0])
    c.set_real([999], [1.0])
    assert len(errors_logged(c)) == 2


# -- FMU state ----------------------------------------------------------------------------------

@pytest.mark.parametrize("cls", ALL)
def test_state_round_trip_continues_bit_identically(cls):
    s = make(cls, **({"y_start": 0.065} if "Plant" in cls.__name__ else {}))
    drive(s, 0, 30)
    saved = cls._fmu_state_from_bytes(cls._fmu_state_to_bytes(s._get_fmu_state()))
    first = drive(s, 30, 60)
    s._set_fmu_state(saved)
    assert drive(s, 30, 60) == first
    fresh = make(cls)
    fresh._set_fmu_state(json.loads(json.dumps(saved)))
    assert drive(fresh, 30, 60) == first


def drive(s, k0, k1, h=1e-3):
    trace = []
    for k in range(k0, k1):
        if isinstance(s, (MaglevPlant, MaglevLinearPlant)):
            s.e = 8.0 + 0.5 * math.sin(k)
        else:
            s.y = 0.065 + 0.001 * math.sin(k)
            if hasattr(s, "i") and not isinstance(s, MaglevObserverController):
                s.v, s.i = 0.01, 0.8
        assert s.do_step(k * h, h)
        trace.append(tuple(s.get_real(list(range(len(s.vars))))[:8]))
    return trace


def test_corrupt_state_is_reported_not_raised():
    s = make(MaglevPlant)
    s._set_fmu_state({"x": [0.06, 0, 0.8]})
    assert "setFMUstate: state is missing" in s.failure


# -- initialisation mode: outputs and calculated parameters follow what was set -------------

@pytest.mark.parametrize("cls", [MaglevPlant, MaglevLinearPlant])
def test_plant_outputs_report_start_values_in_initialisation_mode(cls):
    s = cls(instance_name="init")
    s.setup_experiment(0.0, None, None)
    s.enter_initialization_mode()
    s.set_real([s.value_reference("y_start"), s.value_reference("v_start")], [0.065, 0.01])
    assert s.get_real([s.value_reference(n) for n in ("y", "v", "i")]) == [0.065, 0.01, 0.8]


def test_controller_outputs_follow_parameters_in_initialisation_mode():
    s = MaglevObserverController(instance_name="init")
    s.setup_experiment(0.0, None, None)
    s.enter_initialization_mode()
    before = s.K1
    s.set_boolean([s.value_reference("estimate_from_operating_point")], [False])
    s.set_real([s.value_reference("p1"), s.value_reference("y_hat_start")], [-8.0, 0.065])
    assert abs(s.K1 - before) > 1e-6 * abs(before)
    assert s.y_hat == 0.065
    assert s.e == pytest.approx(8.0 + s.K1 * 0.005, rel=1e-12)
    s.exit_initialization_mode()
    assert (s.y_hat, s.K1) == (0.065, pytest.approx(s.gain[0]))


def test_a_mixed_set_is_applied_and_logged_item_by_item():
    c = make(MaglevStateFeedback)
    refs = [c.value_reference(n) for n in ("p1", "y")]
    c.set_real([refs[0], 999, refs[1], c.value_reference("e")], [-1.0, 2.0, 0.07, 3.0])
    assert [(m.status.name, m.msg.split(":")[0]) for m in c.log_queue] == [
        ("error", "fmi2SetReal refused"), ("error", "setReal"), ("error", "setReal")]
    assert (c.p1, c.y) == (-5.0, 0.07)  # the fixed parameter kept, the input set once
    assert c.get_real([refs[1], 999])[0] == 0.07 and math.isnan(c.get_real([999, refs[1]])[0])
    assert c.get_real([999, refs[1]])[1] == 0.07


def test_wrong_type_and_output_sets_are_logged_with_the_variable_name():
    c = make(MaglevPlant)
    c.set_real([c.value_reference("y")], [1.0])
    assert math.isnan(c.get_real([c.value_reference("contact")])[0])
    c.set_boolean([c.value_reference("e")], [True])
    assert errors_logged(c) == [
        "setReal: value reference 1: y (output) cannot be set; only inputs and parameters can",
        "getReal: value reference 4: contact is a Boolean variable, not a Real",
        "setBoolean: value reference 0: e is a Real variable, not a Boolean",
    ]
    assert c.y == 0.06 and c.e == 8.0


def test_remembered_value_references_give_the_same_values_and_refusals():
    c = make(MaglevStateFeedback)
    ins, out = [c.value_reference(n) for n in ("y", "v", "i")], [c.value_reference("e")]
    c.set_real(ins, [0.061, 0.01, 0.79])  # first call: the table path, which remembers it
    first = c.get_real(out)
    c.set_real(ins, [0.061, 0.01, 0.79])  # the remembered lists: the fast paths
    assert c.get_real(out) == first == [c._get(out, "Real", float, math.nan)[0]]
    assert tuple(ins) in c._fast_writes and tuple(out) in c._fast_reads["Real"]
    c.set_real(ins, [0.062, 2, 0.8])  # converted like the table path: a float is stored
    assert (c.y, c.v, c.i) == (0.062, 2.0, 0.8) and isinstance(c.v, float)
    c.set_real(ins, [0.05, math.nan, 0.7])  # a non-finite value: refused item by item
    assert (c.y, c.v, c.i) == (0.05, 2.0, 0.7)
    assert errors_logged(c) == ["fmi2SetReal refused: v: an input must be a finite number, got "
                                "nan; value nan ignored"]
    c.terminate()
    c.set_real(ins, [0.06, 0.0, 0.8])
    assert (c.y, c.v, c.i) == (0.05, 2.0, 0.7) and len(errors_logged(c)) == 4


def test_remembered_plant_state_read_is_the_output_properties():
    p = make(MaglevLinearPlant)
    refs = [p.value_reference(n) for n in ("y", "v", "i")]
    p.get_real(refs)
    assert p.get_real(refs) == [p.y, p.v, p.i] == list(p.x)
    p.e = 9.0  # off the operating point: the state moves
    assert p.do_step(0.0, 1e-3) is True and p.get_real(refs) == [p.y, p.v, p.i] != [0.06, 0, 0.8]
    fresh = MaglevLinearPlant(instance_name="fresh")  # before initialisation: the start values
    fresh.y_start = 0.07
    fresh.get_real(refs)
    assert fresh.get_real(refs) == [0.07, 0.0, 0.8]


def test_an_empty_get_or_set_is_remembered_and_does_nothing():
    c = make(MaglevStateFeedback)
    for _ in range(2):  # the table path, then the remembered (fast) one
        assert c.get_real([]) == [] and c.get_boolean([]) == []
        c.set_real([], [])
    assert () in c._fast_reads["Real"] and () in c._fast_writes
    assert errors_logged(c) == [] and (c.y, c.v, c.i) == (0.06, 0.0, 0.8)
