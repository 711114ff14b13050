"""The LQR designs (MaglevLQR's, the servo's): the continuous algebraic Riccati equation, by scipy.

Apart from :mod:`mbss_design` because it is the one design that needs scipy (its Riccati
solver); the FMUs without an LQR design ship and import numpy only, and load faster for it.
The servo controller's gain (:func:`servo_gain`, LQR or pole placement on the plant augmented
with the integrator) is here too, for its LQR path.

The gain is returned in the output convention of the other designs, ``u = K x``
(``K = -lqr(A, B, Q, R)``), which is minus the paper's printed LQR gain (the paper writes
``u* = -K x`` for LQR).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from mbss_design import (
    DesignError,
    augment_integrator,
    ctrb,
    place_gain,
    require_rank,
    require_real,
)

__all__ = ["lqr_gain", "servo_gain"]


def lqr_gain(A, B, Q, Ru, *, q_names=("Q1", "Q2", "Q3"), r_name="Ru"):
    """LQR gain in the ``u = K x`` convention, from the continuous algebraic Riccati equation.

    ``Q`` is the 3x3 (or the diagonal as a length-3 sequence) state weight, ``Ru`` the scalar
    input weight. Returns ``(K, S)`` with ``K = -Ru^-1 B^T S`` (length n) and ``S`` (n x n).
    """
    A, B = np.asarray(A, float), np.asarray(B, float).reshape(len(A), -1)
    Qm = np.asarray(Q)
    if Qm.ndim == 1:
        for name, value in zip(q_names, Q):
            require_real(name, value)
        Qm = np.diag(Qm.astype(float))
    elif np.iscomplexobj(Qm) or not np.all(np.isfinite(Qm)):
        raise DesignError("Q must be a finite real matrix")
    require_real(r_name, Ru)
    if not Ru > 0:
        raise DesignError(f"{r_name} must be > 0 (input weight), got {Ru!r}")
    if not np.allclose(Qm, Qm.T):
        raise DesignError("Q must be symmetric")
    eig_q = np.linalg.eigvalsh(Qm)
    if eig_q.min() < -1e-12 * max(1.0, abs(eig_q).max()):
        diag_neg = [q_names[j] for j in range(len(Qm)) if Qm[j, j] < 0]
        who = ", ".join(diag_neg) if diag_neg else "Q"
        raise DesignError(f"{who}: Q must be positive semi-definite, eigenvalues {eig_q.tolist()}")
    require_rank(ctrb(A, B), len(A), "(A, B) is not controllable", ("A", "B"))
    try:
        S = scipy.linalg.solve_continuous_are(A, B, Qm, np.array([[float(Ru)]]))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"{', '.join(q_names)}: the Riccati equation has no stabilising solution "
            f"((Q, A) must be detectable): {exc}"
        ) from None
    K = -(B.T @ S) / float(Ru)
    closed = np.linalg.eigvals(A + B @ K)
    if not np.all(closed.real < 0):
        raise DesignError(
            f"{', '.join(q_names)}: the LQR closed loop is not stable (eigenvalues {closed}); "
            "expected (Q, A) detectable"
        )
    return K.reshape(-1), S


def servo_gain(A, B, *, use_lqr: bool, weights=(), Ru=1.0, poles=()):
    """Gain ``[K1, K2, K3, Kz]`` (``u = K [dx, z]``) of the servo controller.

    LQR on the augmented plant with ``Q = diag(weights)`` (Q1, Q2, Q3, Qz) and input weight
    ``Ru``, or pole placement of ``eig(Aa + Ba K)`` at ``poles`` (p1..p4).  Raises
    :class:`DesignError` naming the parameter (an integrator is controllable only if the plant
    has no zero at s = 0: never for eq. (9), whose (A, B, C) has no finite zero).  Here rather
    than in :mod:`mbss_design` because its LQR path needs scipy.
    """
    Aa, Ba = augment_integrator(A, B)
    if use_lqr:
        k, _ = lqr_gain(Aa, Ba, weights, Ru, q_names=("Q1", "Q2", "Q3", "Qz"))
        return k
    return place_gain(Aa, Ba, poles, names=("p1", "p2", "p3", "p4"))
