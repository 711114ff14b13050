"""The paper's model (eq. 9), its linearisation and the linear designs of sec. II.b-III.

Where the model comes from
--------------------------
The analytic Jacobian of eq. (9), the output matrix (eq. 10) and the pole-placement gains of
the state feedback and the observer are the very computations of :mod:`reference.models`
(bit for bit), so they are taken from there and not written a second time. :mod:`reference` is
the project's independent implementation (it imports nothing from the harness or the FMU
sources), which is what the paper check needs: the recomputed numbers must not share code with
the FMUs (``fmu_src``) whose designs they confirm. The harness may import :mod:`reference`; the
reverse never happens.

What stays here is what only the paper asks for: the physical parameters *as printed* (with the
nominal voltage E; from the transcription, not from the FMUs' defaults), eq. (9) in the
paper's grouping (:func:`plant_rhs` says why it is not the reference's), the paper's own route
to the gain through the controllable canonical form (A_c, T_c, K_c), the Riccati solution S of
the LQR (the reference returns only the gain) and, in :mod:`harness.paper.nonlinear_loops`, the
continuous closed loops whose equilibria sec. IV claims.

Sign conventions are the paper's: state feedback ``u = K x`` (so ``K = -place(A, B, p)``),
closed loop ``A + B K``; LQR ``u* = -K x`` (``K`` as returned by :func:`control.lqr`); observer
``x_hat' = (A + G C) x_hat + B u - G y`` with ``G = -place(A^T, C^T, q)^T`` and, since the paper
prints no observer poles ("apply steps i-iii"), ``q`` = the state-feedback poles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import control as ct
import numpy as np

from ..errors import PaperDataError, PaperRecomputationError
from ..layers import ReferenceGeneratorError, load

models = load("models")  # the reference's models (control, scipy): imported with the paper

__all__ = ["Design", "Plant", "design", "jacobian", "output_matrix", "plant_rhs"]


@dataclass(frozen=True)
class Plant:
    """Physical parameters (sec. II.d): E [V], R [ohm], K [N m^2/A^2], M [kg], L [H], g [m/s^2]."""

    E: float
    R: float
    K: float
    M: float
    L: float
    g: float

    @classmethod
    def from_printed(cls, parameters: Mapping[str, Any]) -> Plant:
        """The plant of the transcription's ``[parameters]`` table (numbers, as the paper sets)."""
        values = {}
        for f in fields(cls):
            if f.name not in parameters:
                raise PaperDataError(f"[parameters]: missing key {f.name!r}")
            value = parameters[f.name]
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise PaperDataError(f"[parameters] {f.name}: expected a number, got {value!r}")
            values[f.name] = float(value)
        return cls(**values)


def plant_rhs(x: np.ndarray, e: float, p: Plant) -> np.ndarray:
    """Eq. (9): x = [y, v, i] (m, m/s, A), e in V -> x' (shape (3,)).

    Written as the paper prints it, ``K i^2 / (M y^2)``; :func:`reference.models.maglev_rhs`
    groups the same terms as ``(K i) i / ((M y) y)``, which rounds differently in the last bit.
    That bit would move the root-found equilibria and the LSODA runs of sec. IV, and the
    finite-difference eigenvalues of their stability by up to 3e-8 relative: the table's
    numbers are kept as they were, the verdicts would not change.
    """
    y, v, i = x
    return np.array([v, p.g - p.K * i**2 / (p.M * y**2), (y / p.L) * (e - p.R * i)])


def jacobian(y: float, i: float, e: float, p: Plant) -> tuple[np.ndarray, np.ndarray]:
    """Analytic Jacobian of eq. (9) at (y, 0, i), input e: A (3, 3), B (3, 1)."""
    return models.jacobian({**asdict(p), "y_op": y, "i_op": i, "e_op": e})


def output_matrix() -> np.ndarray:
    """C (1, 3): the measured output is the gap y = x1 (eq. 10)."""
    return models.C_OUT.copy()


@dataclass(frozen=True)
class Design:
    """Everything sec. II.b-III computes from one (A, B, C); gains in the paper's conventions."""

    ctrb: np.ndarray
    obsv: np.ndarray
    charpoly: np.ndarray  # det(sI - A), s^3 .. s^0
    Ac: np.ndarray
    desired: np.ndarray  # prod (s - p), s^3 .. s^0
    Tc: np.ndarray
    Kc: np.ndarray  # [a0 - abar0, a1 - abar1, a2 - abar2]
    K: np.ndarray  # u = K x: -place(A, B, p), shape (3,)
    G: np.ndarray  # -place(A^T, C^T, q)^T, shape (3,)
    S: np.ndarray
    K_lqr: np.ndarray  # u* = -K_lqr x, shape (3,)


def _lqr(A: np.ndarray, B: np.ndarray, Q: Any, R: Any) -> tuple[np.ndarray, np.ndarray]:
    """(K_lqr (3,), S (3, 3)) of :func:`control.lqr`, failures as a typed error."""
    try:
        K_lqr, S, _ = ct.lqr(A, B, np.asarray(Q, dtype=float), R)
    except Exception as exc:  # python-control raises ValueError / ControlArgument / LinAlgError
        raise PaperRecomputationError(f"[design] Q, R: lqr failed: {exc}") from exc
    return np.asarray(K_lqr).ravel(), S


def design(A: np.ndarray, B: np.ndarray, C: np.ndarray, settings: Mapping[str, Any]) -> Design:
    """All of sec. II.b-III for (A, B, C) and the printed design choices ``settings``.

    Raises
    ------
    PaperRecomputationError
        If a pole placement or the LQR fails on the given matrices and choices.
    """
    poles = np.asarray(settings["state_feedback_poles"], dtype=float)
    n = A.shape[0]
    a = np.poly(A)
    abar = np.real(np.poly(poles))
    Ac = np.vstack([np.eye(n)[1:], -a[:0:-1]])  # companion form, last row -a0 .. -a_{n-1}
    Bc = np.eye(n)[:, -1:]
    Tc = ct.ctrb(A, B) @ np.linalg.inv(ct.ctrb(Ac, Bc))
    who = "[design] state_feedback_poles"
    try:
        K = models.place_gain(A, B, poles.tolist(), who=who)
        G = models.observer_gain(A, C, poles.tolist(), who=who)
    except ReferenceGeneratorError as exc:
        raise PaperRecomputationError(str(exc)) from exc
    K_lqr, S = _lqr(A, B, settings["Q"], settings["R"])
    return Design(
        ctrb=ct.ctrb(A, B),
        obsv=ct.obsv(A, C),
        charpoly=a,
        Ac=Ac,
        desired=abar,
        Tc=Tc,
        Kc=(a[1:] - abar[1:])[::-1],
        K=K,
        G=G,
        S=S,
        K_lqr=K_lqr,
    )
