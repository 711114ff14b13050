"""Equations, linearisations, designs and exact steppers of the MBSS, written independently.

This module deliberately imports nothing from ``fmu_src`` or ``harness``: it re-implements
harness/CONTRACT.md from scratch (python-control for the designs, scipy for the integration),
so that a wrong equation in an FMU cannot agree with itself.

State x = [y, v, i] (gap in m, positive downward; velocity in m/s; coil current in A),
input u = e (coil voltage in V).  Shapes: states are ``(3,)`` float arrays, matrices
``A (3, 3)``, ``B (3, 1)``, ``C (1, 3)``, gains ``K (3,)`` and ``G (3,)``.
"""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.integrate
import scipy.linalg

from .errors import ContactError, DivergenceError, ScenarioError

__all__ = [
    "FMU_PARAMETERS",
    "INTERVAL_ATOL",
    "INTERVAL_RTOL",
    "PAPER_A",
    "PAPER_B",
    "C_OUT",
    "CONTACT_MARGIN",
    "advance_nonlinear",
    "advance_with_contact",
    "contact_current",
    "release_current",
    "clip_voltage",
    "jacobian",
    "lqr_gain",
    "maglev_rhs",
    "observer_gain",
    "observer_zoh",
    "place_gain",
    "plant_matrices",
    "zoh",
]

# Tolerances of the per-hold-interval integration of the nonlinear plant (harness/CONTRACT.md
# asks the FMU for ~1e-10 relative; the reference must be well below that).
INTERVAL_RTOL = 1e-11
INTERVAL_ATOL = 1e-14

# Eq. (20) exactly as printed (harness/CONTRACT.md: paper_matrices = true).
PAPER_A = np.array([[0.0, 1.0, 0.0], [296.29, 0.0, -22.2], [0.0, 0.0, -1.2]])
PAPER_B = np.array([[0.0], [0.0], [0.12]])
C_OUT = np.array([[1.0, 0.0, 0.0]])

_PHYSICAL = {"M": 0.2, "K": 0.01, "R": 10.0, "L": 0.5, "g": 9.8}
_OPERATING = {"y_op": 0.06, "i_op": 0.8, "e_op": 8.0, "paper_matrices": True}
# The voltage limits apply only with limit_voltage = true (the default is no limit).
_LIMITS = {"limit_voltage": False, "e_min": 0.0, "e_max": 24.0}
_POLES = {"p1": -5.0, "p2": -10.0, "p3": -20.0}
_START = {"y_start": 0.06, "v_start": 0.0, "i_start": 0.8, "y_min": 0.005}
# Ball within this distance (m) of the magnet face at the end of a hold interval: the interval is
# integrated again with contact-event location.  A ball can only dip below the face and come back
# inside one interval h if it moves upward slower than g h / 2 there; 0.1 mm covers that by far.
CONTACT_MARGIN = 1e-4

# The documented parameter defaults of each FMU (harness/CONTRACT.md, "The five FMUs").  The
# observer's estimate starts at the operating point y_op / i_op unless
# estimate_from_operating_point = false, which makes it start at y_hat_start / i_hat_start.
FMU_PARAMETERS: dict[str, dict[str, float | bool]] = {
    # rtol: the FMU's own integrator setting; accepted in scenarios, not used by the reference.
    "MaglevPlant": {**_PHYSICAL, **_START, "rtol": 1e-12},
    "MaglevLinearPlant": {**_PHYSICAL, **_START, **_OPERATING},
    "MaglevStateFeedback": {**_POLES, **_OPERATING, **_PHYSICAL, **_LIMITS},
    "MaglevObserverController": {
        **_POLES,
        "q1": -5.0, "q2": -10.0, "q3": -20.0,
        "estimate_from_operating_point": True,
        "y_hat_start": 0.06, "v_hat_start": 0.0, "i_hat_start": 0.8,
        **_OPERATING, **_PHYSICAL, **_LIMITS,
    },
    "MaglevLQR": {"Q1": 9.0, "Q2": 0.0, "Q3": 0.0, "Ru": 1.0, **_OPERATING, **_PHYSICAL, **_LIMITS},
    # y_ref is an input (start 0.06 m), not a parameter; the limits are finite but off by default
    "MaglevServoController": {
        "use_lqr": True, "Q1": 1e7, "Q2": 1e5, "Q3": 1e4, "Qz": 1e8, "Ru": 1.0,
        "p1": -5.0, "p2": -10.0, "p3": -20.0, "p4": -3.0,
        "consistent_operating_point": True, "y_op": 0.06, "i_op": 0.84, "e_op": 8.4,
        **_PHYSICAL, "limit_voltage": False, "e_min": 0.0, "e_max": 24.0,
        "anti_windup": True,
    },
}


def maglev_rhs(p: dict, f_d: float = 0.0):
    """Right-hand side of eq. (9) as a function ``f(t, x, e) -> x'`` with the parameters bound.

    Parameters
    ----------
    p : dict
        Physical parameters M (kg), K (N m^2/A^2), R (ohm), L (H), g (m/s^2).
    f_d : float
        External downward force on the ball (N), held: v' gains f_d / M.

    Returns
    -------
    callable
        ``f(t, x, e)`` with x (3,) = [y (m), v (m/s), i (A)], e the coil voltage (V); returns
        the (3,) derivative.  The parameters are bound as locals because the nonlinear reference
        calls this ~10^6 times.
    """
    g, K, M, L, R = p["g"], p["K"], p["M"], p["L"], p["R"]
    a_d = f_d / M

    def f(t, x, e):
        y, v, i = x
        return np.array([v, g - K * i * i / (M * y * y) + a_d, (y / L) * (e - R * i)])

    return f


def jacobian(p: dict) -> tuple[np.ndarray, np.ndarray]:
    """Analytic Jacobian (A (3, 3), B (3, 1)) of eq. (9) at (y_op, 0, i_op, e_op)."""
    y0, i0, e0 = p["y_op"], p["i_op"], p["e_op"]
    A = np.zeros((3, 3))
    A[0, 1] = 1.0
    A[1, 0] = 2.0 * p["K"] * i0**2 / (p["M"] * y0**3)
    A[1, 2] = -2.0 * p["K"] * i0 / (p["M"] * y0**2)
    A[2, 0] = (e0 - p["R"] * i0) / p["L"]
    A[2, 2] = -p["R"] * y0 / p["L"]
    B = np.array([[0.0], [0.0], [y0 / p["L"]]])
    return A, B


def plant_matrices(p: dict) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the linearisation selected by ``p["paper_matrices"]`` (eq. (20) or Jacobian)."""
    if p["paper_matrices"]:
        return PAPER_A.copy(), PAPER_B.copy()
    return jacobian(p)


def place_gain(A: np.ndarray, B: np.ndarray, poles, *, who: str) -> np.ndarray:
    """Paper-sign state-feedback gain K (3,) with eig(A + B K) = poles: ``K = -place(A, B, p)``."""
    try:
        return -np.asarray(control.place(A, B, list(poles)), dtype=float).ravel()
    except Exception as exc:  # python-control raises ValueError / ControlArgument / LinAlgError
        raise ScenarioError(f"{who}: pole placement at {list(poles)} failed: {exc}") from exc


def observer_gain(A: np.ndarray, C: np.ndarray, poles, *, who: str) -> np.ndarray:
    """Observer gain G (3,) with eig(A + G C) = poles: ``G = -place(A^T, C^T, q)^T``."""
    try:
        return -np.asarray(control.place(A.T, C.T, list(poles)), dtype=float).ravel()
    except Exception as exc:
        raise ScenarioError(f"{who}: observer pole placement at {list(poles)} failed: "
                            f"{exc}") from exc


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, Ru: float, *, who: str) -> np.ndarray:
    """Paper-sign LQR gain K (3,): ``K = -lqr(A, B, Q, Ru)[0]`` (closed loop A + B K)."""
    if not Ru > 0:
        raise ScenarioError(f"{who}: Ru must be > 0, got {Ru}")
    if np.min(np.linalg.eigvalsh(Q)) < 0:
        raise ScenarioError(f"{who}: Q = diag(Q1, Q2, Q3) must be positive semi-definite, got {Q}")
    try:
        return -np.asarray(control.lqr(A, B, Q, Ru)[0], dtype=float).ravel()
    except Exception as exc:
        raise ScenarioError(f"{who}: lqr failed: {exc}") from exc


def zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: ``[Ad Bd; 0 I] = expm([[A, B], [0, 0]] h)``.

    A is (n, n), B is (n, m); returns Ad (n, n), Bd (n, m).
    """
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A
    aug[:n, n:] = B
    phi = scipy.linalg.expm(aug * h)
    return phi[:n, :n], phi[:n, n:]


def observer_zoh(A, B, C, G, h: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH of the observer ``z' = (A + G C) z + B du - G dy`` with (du, dy) held.

    Returns Phi (3, 3) and Gamma (3, 2) with ``z+ = Phi z + Gamma @ [du, dy]``.
    """
    Ao = A + np.outer(G, C.ravel())
    Bo = np.column_stack([B.ravel(), -G])
    return zoh(Ao, Bo, h)


def clip_voltage(e: float, e_min: float, e_max: float, *, limit: bool = True) -> float:
    """The voltage limit of the controllers: ``min(max(e, e_min), e_max)`` when ``limit``."""
    return min(max(e, e_min), e_max) if limit else e


def advance_nonlinear(f, x: np.ndarray, e: float, h: float, *, method: str = "DOP853",
                      rtol: float = INTERVAL_RTOL, atol: float = INTERVAL_ATOL) -> np.ndarray:
    """Integrate eq. (9) over one hold interval of length h (s) with the voltage e (V) held.

    Parameters
    ----------
    f : callable
        ``f(t, x, e)`` from :func:`maglev_rhs`.
    x : (3,) array
        Absolute state [y, v, i] at the start of the interval.
    method : {"DOP853", "Radau"}
        solve_ivp method; the tests check one against the other.

    Returns
    -------
    (3,) array, the state at the end of the interval.
    """

    def rhs(t, s):
        return f(t, s, e)

    # One DOP853 step of h = 1 ms is normally accepted at rtol 1e-11 (h * |lambda| ~ 0.02), so
    # starting with first_step = h skips the initial step-size search (2 rhs calls per interval).
    sol = scipy.integrate.solve_ivp(rhs, (0.0, h), x, method=method, rtol=rtol, atol=atol,
                                    first_step=h if method == "DOP853" else None)
    if not sol.success:
        raise DivergenceError(f"solve_ivp ({method}) failed on a hold interval: {sol.message}")
    return sol.y[:, -1]


def release_current(p: dict, f_d: float = 0.0) -> float:
    """Current (A) below which the magnet no longer holds the ball at the face y_min.

    At y = y_min the net downward acceleration is g + f_d / M - K i^2 / (M y_min^2); the ball
    stays held while it is negative, i.e. while |i| > y_min sqrt((M g + f_d) / K) (0 when the
    force pushes the ball onto the face without any current).
    """
    return p["y_min"] * math.sqrt(max(p["M"] * p["g"] + f_d, 0.0) / p["K"])


def contact_current(i0: float, e: float, tau: float, p: dict) -> float:
    """Coil current after ``tau`` s held at the face: exact solution of i' = (y_min/L)(e - R i)."""
    a = -p["R"] * p["y_min"] / p["L"]
    i_inf = e / p["R"]
    return i_inf + (i0 - i_inf) * math.exp(a * tau)


def advance_with_contact(f, x: np.ndarray, e: float, h: float, p: dict, *,
                         f_d: float = 0.0, rtol: float = INTERVAL_RTOL,
                         atol: float = INTERVAL_ATOL) -> tuple[np.ndarray, bool]:
    """One hold interval of eq. (9) with the magnet-face stop (harness/CONTRACT.md, MaglevPlant).

    The free flight is integrated (DOP853) with a terminal event at y = y_min (located by
    solve_ivp on the dense output); from there the ball is held (y = y_min, v = 0) and the
    current follows :func:`contact_current` for the rest of the interval.

    Returns
    -------
    (x_end (3,), contact)
        ``contact`` is True when the interval ends with the ball held at the face.

    Raises
    ------
    ContactError
        If the ball would be released again (|i| <= release current) within the interval:
        release is not modelled by the reference generator.
    """
    y_min = p["y_min"]

    def rhs(t, s):
        return f(t, s, e)

    def face(t, s):
        return s[0] - y_min

    face.terminal, face.direction = True, -1
    sol = scipy.integrate.solve_ivp(rhs, (0.0, h), x, method="DOP853", rtol=rtol, atol=atol,
                                    first_step=h, events=face)
    if not sol.success:
        raise DivergenceError(f"solve_ivp (DOP853) failed on a hold interval: {sol.message}")
    if sol.status != 1:
        return sol.y[:, -1], False
    tau, i_hit = float(sol.t_events[0][0]), float(sol.y_events[0][0][2])
    i_end = contact_current(i_hit, e, h - tau, p)
    i_rel = release_current(p, f_d)
    crossed = math.copysign(1.0, i_hit) != math.copysign(1.0, i_end)
    if abs(i_hit) <= i_rel or abs(i_end) <= i_rel or crossed:
        raise ContactError(f"y_min: the ball reaches the face with i = {i_hit!r} A and would be "
                           f"released (|i| <= {i_rel!r} A) within the interval; release is not "
                           "modelled by the reference generator")
    return np.array([y_min, 0.0, i_end]), True
