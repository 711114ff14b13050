"""The design module shipped in the FMUs, against closed forms and python-control."""

from __future__ import annotations

import control
import mbss_design as d
import mbss_lqr
import numpy as np
import pytest

P = d.PhysicalParameters()
PAPER_A, PAPER_B = np.array(d.PAPER_A), np.array(d.PAPER_B).reshape(3, 1)
C = np.array(d.C_OUT).reshape(1, 3)


def numeric_jacobian(y, i, e, p, eps=1e-7):
    x0 = np.array([y, 0.0, i])
    f0 = np.array(d.rhs(x0, e, p))
    A = np.zeros((3, 3))
    for k in range(3):
        dx = np.zeros(3)
        dx[k] = eps * max(1.0, abs(x0[k]))
        A[:, k] = (np.array(d.rhs(x0 + dx, e, p)) - np.array(d.rhs(x0 - dx, e, p))) / (2 * dx[k])
    B = (np.array(d.rhs(x0, e + eps, p)) - np.array(d.rhs(x0, e - eps, p))) / (2 * eps)
    return A, B.reshape(3, 1), f0


@pytest.mark.parametrize("y_op, i_op, e_op", [(0.06, 0.8, 8.0), (0.06, 0.84, 8.4),
                                              (0.8 / 10 * 8 / 8 * np.sqrt(0.01 / 1.96), 0.8, 8.0),
                                              (0.1, 1.2, 11.0)])
def test_linearisation_is_the_jacobian(y_op, i_op, e_op):
    A, B = d.linearise(y_op, i_op, e_op, P)
    An, Bn, _ = numeric_jacobian(y_op, i_op, e_op, P)
    np.testing.assert_allclose(A, An, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(B, Bn, rtol=1e-6, atol=1e-9)


def test_linearisation_at_paper_point_rounds_to_eq_20():
    A, B = d.linearise(0.06, 0.8, 8.0, P)
    np.testing.assert_allclose(A, PAPER_A, atol=0.03)  # eq. (20) truncates (-22.22 -> -22.2)
    np.testing.assert_allclose(B, PAPER_B, atol=1e-12)
    assert A[1, 0] == pytest.approx(8 / 0.027, rel=1e-12)  # 2 K i^2 / (M y^3) = 296.296...


@pytest.mark.parametrize("poles", [(-5, -10, -20), (-3, -4, -30), (-2 + 3j, -2 - 3j, -15),
                                   (-50, -60, -70)])
@pytest.mark.parametrize("paper", [True, False])
def test_place_gain_matches_python_control(poles, paper):
    A, B, _ = d.plant_matrices(paper_matrices=paper, y_op=0.06, i_op=0.8, e_op=8.0, p=P)
    K = d.place_gain(A, B, poles)
    np.testing.assert_allclose(K, -np.asarray(control.place(A, B, poles)).ravel(), rtol=1e-9)
    eig = np.sort_complex(np.linalg.eigvals(A + B @ K.reshape(1, 3)))
    np.testing.assert_allclose(eig, np.sort_complex(np.array(poles, complex)), atol=1e-8)


def test_default_gains_are_the_paper_recomputed():
    K = d.place_gain(PAPER_A, PAPER_B, (-5, -10, -20))
    np.testing.assert_allclose(K, [4268.07, 242.60, -281.67], atol=0.01)
    G = d.observer_gain(PAPER_A, C, (-5, -10, -20))
    np.testing.assert_allclose(G, [-33.8, -605.73, 28.32], atol=0.01)
    K_lqr, S = mbss_lqr.lqr_gain(PAPER_A, PAPER_B, (9, 0, 0), 1.0)
    np.testing.assert_allclose(K_lqr, [4095.9, 238.0, -286.9], atol=0.1)
    np.testing.assert_allclose(S[0, 0], 4.8731e5, rtol=1e-4)  # the paper's 4.8731, times 1e5


@pytest.mark.parametrize("poles", [(-5, -10, -20), (-1, -2, -3), (-8, -9, -40)])
@pytest.mark.parametrize("op", [(0.06, 0.8, 8.0), (0.06, 0.84, 8.4)])
def test_observer_gain_matches_python_control(poles, op):
    A, _, Cm = d.plant_matrices(paper_matrices=False, y_op=op[0], i_op=op[1], e_op=op[2], p=P)
    G = d.observer_gain(A, Cm, poles)
    expected = -np.asarray(control.place(A.T, Cm.T, poles)).ravel()
    np.testing.assert_allclose(G, expected, rtol=1e-9)
    eig = np.sort(np.linalg.eigvals(A + G.reshape(3, 1) @ Cm).real)
    np.testing.assert_allclose(eig, np.sort(poles), atol=1e-8)


@pytest.mark.parametrize("Q, Ru", [((9, 0, 0), 1.0), ((100, 1, 0.1), 0.5), ((1, 0, 0), 10.0)])
@pytest.mark.parametrize("paper", [True, False])
def test_lqr_gain_matches_python_control(Q, Ru, paper):
    A, B, _ = d.plant_matrices(paper_matrices=paper, y_op=0.06, i_op=0.84, e_op=8.4, p=P)
    K, S = mbss_lqr.lqr_gain(A, B, Q, Ru)
    K_pc, S_pc, E_pc = control.lqr(A, B, np.diag(Q), Ru)
    np.testing.assert_allclose(K, -np.asarray(K_pc).ravel(), rtol=1e-8)
    np.testing.assert_allclose(S, S_pc, rtol=1e-8)
    eig = np.sort_complex(np.linalg.eigvals(A + B @ K.reshape(1, 3)))
    np.testing.assert_allclose(eig, np.sort_complex(E_pc), atol=1e-8)


def test_ctrb_obsv_match_python_control():
    np.testing.assert_allclose(d.ctrb(PAPER_A, PAPER_B), control.ctrb(PAPER_A, PAPER_B))
    np.testing.assert_allclose(d.obsv(PAPER_A, C), control.obsv(PAPER_A, C))


# -- impossible designs ---------------------------------------------------------------------

def test_uncontrollable_pair_is_named():
    A, B = d.linearise(0.06, 0.0, 0.0, P)  # no current: the magnet has no authority
    with pytest.raises(d.DesignError, match=r"p1, p2, p3: \(A, B\) is not controllable"):
        d.place_gain(A, B, (-5, -10, -20))
    with pytest.raises(d.DesignError, match="not controllable"):
        mbss_lqr.lqr_gain(A, B, (9, 0, 0), 1.0)


def test_unobservable_pair_is_named():
    A = PAPER_A.copy()
    with pytest.raises(d.DesignError, match=r"q1, q2, q3: \(A, C\) is not observable"):
        d.observer_gain(A, np.array([[0.0, 0.0, 1.0]]), (-5, -10, -20))


def test_repeated_pole_beyond_rank_is_named():
    with pytest.raises(d.DesignError, match=r"p1: pole -5.0 is repeated 2 times but rank\(B\) = 1"):
        d.place_gain(PAPER_A, PAPER_B, (-5, -5, -20))


@pytest.mark.parametrize("poles, match", [((float("nan"), -1, -2), "p1 must be finite"),
                                          ((-1, float("inf"), -2), "p2 must be finite"),
                                          ((-1, -2, 1 + 2j), "p3: complex pole"),
                                          ((-1, -2, "x"), "p3 must be a real number")])
def test_bad_poles_are_named(poles, match):
    with pytest.raises(d.DesignError, match=match):
        d.place_gain(PAPER_A, PAPER_B, poles)


@pytest.mark.parametrize("Q, Ru, match", [((9, 0, 0), 0.0, "Ru must be > 0"),
                                          ((9, 0, 0), -1.0, "Ru must be > 0"),
                                          ((9, -1, 0), 1.0, "Q2: Q must be positive semi-def"),
                                          ((9, 0, 1j), 1.0, "Q3 must be a real number"),
                                          ((9, 0, 0), 1j, "Ru must be a real number"),
                                          ((9, 0, float("nan")), 1.0, "Q3 must be finite")])
def test_bad_lqr_weights_are_named(Q, Ru, match):
    with pytest.raises(d.DesignError, match=match):
        mbss_lqr.lqr_gain(PAPER_A, PAPER_B, Q, Ru)


def test_lqr_with_zero_state_weight_is_the_minimum_energy_stabiliser():
    # Q = 0 is positive semi-definite and still has a stabilising CARE solution (the unstable
    # pole is mirrored), so it is a valid design, not an error
    K, _ = mbss_lqr.lqr_gain(PAPER_A, PAPER_B, (0, 0, 0), 1.0)
    eig = np.linalg.eigvals(PAPER_A + PAPER_B @ K.reshape(1, 3))
    open_loop = np.linalg.eigvals(PAPER_A)
    np.testing.assert_allclose(np.sort(eig.real), np.sort(-np.abs(open_loop.real)), atol=1e-8)


@pytest.mark.parametrize("field, value", [("M", 0.0), ("L", -1.0), ("g", float("nan"))])
def test_bad_physical_parameters_are_named(field, value):
    p = d.PhysicalParameters(**{field: value})
    with pytest.raises(d.DesignError, match=f"{field} must be a finite positive number"):
        d.linearise(0.06, 0.8, 8.0, p)


# -- the numerics that replace scipy in the FMUs -----------------------------------------------

@pytest.mark.parametrize("h", [1e-9, 1e-6, 1e-4, 1e-3, 5e-3, 2e-2, 0.1, 1.0])
@pytest.mark.parametrize("paper", [True, False])
def test_expm_matches_scipy_on_the_held_input_matrices(h, paper):
    import scipy.linalg

    A, B, Cm = d.plant_matrices(paper_matrices=paper, y_op=0.06, i_op=0.8, e_op=8.0, p=P)
    G = d.observer_gain(A, Cm, (-5, -10, -20))
    plant, observer = np.zeros((4, 4)), np.zeros((5, 5))
    plant[:3, :3], plant[:3, 3] = A, B.ravel()
    observer[:3, :3], observer[:3, 3], observer[:3, 4] = A + np.outer(G, Cm), B.ravel(), -G
    for aug in (plant, observer):
        exact = scipy.linalg.expm(aug * h)
        np.testing.assert_allclose(d.expm(aug * h), exact, rtol=1e-13,
                                   atol=1e-13 * np.abs(exact).max())


def test_expm_of_a_rotation_and_of_a_large_norm():
    theta = 2.5
    rotation = d.expm(np.array([[0.0, -theta], [theta, 0.0]]))
    np.testing.assert_allclose(rotation, [[np.cos(theta), -np.sin(theta)],
                                          [np.sin(theta), np.cos(theta)]], atol=1e-14)
    np.testing.assert_allclose(d.expm(np.diag([-40.0, 3.0])), np.diag(np.exp([-40.0, 3.0])),
                               rtol=1e-13)


def test_place_gain_needs_a_single_input():
    with pytest.raises(d.DesignError, match=r"B: expected a single input \(one column\), got 2"):
        d.place_gain(PAPER_A, np.hstack([PAPER_B, PAPER_B]), (-5, -10, -20))
