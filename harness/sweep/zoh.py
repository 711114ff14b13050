"""The sampled-data loops of the linear plant, computed exactly (numpy/scipy, no FMU).

For the linear plant ``dx' = A dx + B du`` held over each step h (zero-order hold,
``[Ad Bd; 0 1] = expm([[A, B], [0, 0]] h)``) and the three designs of harness/CONTRACT.md:

* state feedback / LQR, Gauss-Seidel: ``u_k = K x_k``, so ``x_{k+1} = (Ad + Bd K) x_k``;
* the same, Jacobi: the feedthrough controller's output lags one step, ``u_k = K x_{k-1}``:
  the loop state is ``(x_k, x_{k-1})`` with matrix ``[[Ad, Bd K], [I, 0]]``;
* observer (no feedthrough; both algorithms coincide): the estimate ``z`` is advanced exactly
  with the held ``y_k`` and ``u_k = K z_k``: ``z_{k+1} = Fd z_k + Fu u_k + Fy C x_k`` with
  ``[Fd Fu Fy] `` from ``expm`` of ``(A + G C | B, -G)``; the loop state is ``(x_k, z_k)``.

The loop is asymptotically stable for every initial condition iff the spectral radius of
its matrix is below 1 (a linear loop has no region of attraction: it is all or nothing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_continuous_are
from scipy.signal import place_poles

__all__ = ["LinearDesign", "continuous_response", "design", "jacobian_plant", "largest_stable_step",
           "last_good", "loop_matrix", "paper_plant", "spectral_radius"]  # fmt: skip

C = np.array([[1.0, 0.0, 0.0]])
#: Physical parameters of harness/CONTRACT.md.
PHYSICS = {"M": 0.2, "K": 0.01, "R": 10.0, "L": 0.5, "g": 9.8}


def paper_plant() -> tuple[np.ndarray, np.ndarray]:
    """A, B of eq. (20) as printed (paper_matrices = true)."""
    A = np.array([[0.0, 1.0, 0.0], [296.29, 0.0, -22.2], [0.0, 0.0, -1.2]])
    return A, np.array([[0.0], [0.0], [0.12]])


def jacobian_plant(y_op: float, i_op: float, e_op: float) -> tuple[np.ndarray, np.ndarray]:
    """A, B of the analytic Jacobian at (y_op, 0, i_op, e_op) (paper_matrices = false)."""
    M, K, R, L = (PHYSICS[k] for k in ("M", "K", "R", "L"))
    A = np.zeros((3, 3))
    A[0, 1] = 1.0
    A[1, 0] = 2 * K * i_op**2 / (M * y_op**3)
    A[1, 2] = -2 * K * i_op / (M * y_op**2)
    A[2, 0] = (e_op - R * i_op) / L
    A[2, 2] = -R * y_op / L
    return A, np.array([[0.0], [0.0], [y_op / L]])


@dataclass(frozen=True)
class LinearDesign:
    """A design on a linear plant: ``u = K x`` (shape (1, 3)), observer gain ``G`` (3, 1)."""

    name: str
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    G: np.ndarray | None = None


def design(kind: str, A: np.ndarray, B: np.ndarray, *, poles=(-5.0, -10.0, -20.0),
           observer_poles=(-5.0, -10.0, -20.0), Q=(9.0, 0.0, 0.0), Ru=1.0) -> LinearDesign:
    """``kind`` = state_feedback, observer or lqr, with the contract's sign conventions."""
    if kind == "lqr":
        P = solve_continuous_are(A, B, np.diag(Q), np.array([[Ru]]))
        K = -(B.T @ P) / Ru
    else:
        K = -place_poles(A, B, poles).gain_matrix
    G = None
    if kind == "observer":
        G = -place_poles(A.T, C.T, observer_poles).gain_matrix.T
    return LinearDesign(kind, A, B, K, G)


def _zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = A.shape[0], B.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, B
    E = expm(aug * h)
    return E[:n, :n], E[:n, n:]


def loop_matrix(d: LinearDesign, h: float, algorithm: str = "gauss-seidel") -> np.ndarray:
    """The matrix of the exact sampled-data loop at step ``h`` [s] (module docstring)."""
    Ad, Bd = _zoh(d.A, d.B, h)
    if d.G is not None:
        Fd, F = _zoh(d.A + d.G @ C, np.hstack([d.B, -d.G]), h)
        Fu, Fy = F[:, :1], F[:, 1:]
        return np.block([[Ad, Bd @ d.K], [Fy @ C, Fd + Fu @ d.K]])
    if algorithm == "jacobi":
        n = Ad.shape[0]
        return np.block([[Ad, Bd @ d.K], [np.eye(n), np.zeros((n, n))]])
    return Ad + Bd @ d.K


def spectral_radius(d: LinearDesign, h: float, algorithm: str = "gauss-seidel") -> float:
    """max |eigenvalue| of :func:`loop_matrix`: below 1 iff the loop is stable."""
    return float(np.max(np.abs(np.linalg.eigvals(loop_matrix(d, h, algorithm)))))


def continuous_response(d: LinearDesign, dx0, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deviations dy(t) and du(t) of the continuous-time closed loop from ``dx0``.

    Returns two arrays of shape ``(len(t),)``: ``C x(t)`` and ``K x(t)`` of
    ``x' = (A + B K) x``; with the observer (estimate starting at 0) ``K z(t)`` of
    ``(x, z)' = [[A, B K], [-G C, A + G C + B K]] (x, z)``. ``t`` must be uniform.
    """
    dx0 = np.asarray(dx0, dtype=float)
    if d.G is None:
        Acl, s0 = d.A + d.B @ d.K, dx0
    else:
        Acl = np.block([[d.A, d.B @ d.K], [-d.G @ C, d.A + d.G @ C + d.B @ d.K]])
        s0 = np.concatenate([dx0, np.zeros(3)])
    dt = float(t[1] - t[0])
    step = expm(Acl * dt)
    states = np.empty((len(t), len(s0)))
    s = s0.copy()
    for k in range(len(t)):  # powers of one exact step matrix
        states[k] = s
        s = step @ s
    u_state = states[:, :3] if d.G is None else states[:, 3:]
    return states[:, 0], u_state @ d.K[0]


def last_good(values, good) -> float:
    """The last of ``values`` (increasing) before the first False of ``good`` (nan: none)."""
    bad = np.flatnonzero(~np.asarray(good, dtype=bool))
    end = int(bad[0]) if bad.size else len(values)
    return float(values[end - 1]) if end else math.nan


def largest_stable_step(d: LinearDesign, algorithm: str, steps) -> float:
    """The largest h of ``steps`` (increasing) up to which every h gives a stable loop."""
    rho = np.array([spectral_radius(d, float(h), algorithm) for h in steps])
    return last_good(np.asarray(steps, dtype=float), rho < 1.0)
