"""Design module shared by the MBSS FMUs: linearisation, pole placement, observer gain, ZOH.

Shipped inside every FMU that needs it (``resources/mbss_design.py``) and importable in-process
for tests. Depends on numpy only, so that loading an FMU stays cheap (the LQR design, which needs
scipy's Riccati solver, is :mod:`mbss_lqr`; python-control is not needed at run time).

Conventions are the paper's (see the README): the state is ``x = [y, v, i]`` (gap in m, positive
away from the magnet; velocity in m/s; coil current in A), the input is the coil voltage ``e``
in V, and

* state feedback is ``u = K x`` with closed loop ``A + B K`` (so ``K = -place(A, B, p)``);
* the observer is ``x_hat' = (A + G C) x_hat + B u - G y`` (so ``G = -place(A^T, C^T, q)^T``);
* LQR gains (:mod:`mbss_lqr`) are returned in the same output convention ``u = K x``.

:class:`HeldInputZOH` steps a linear system exactly over a held input (the linear plant and the
observer use it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "DesignError",
    "expm",
    "HeldInputZOH",
    "PhysicalParameters",
    "PAPER_A",
    "PAPER_B",
    "C_OUT",
    "rhs",
    "linearise",
    "plant_matrices",
    "ctrb",
    "obsv",
    "place_gain",
    "observer_gain",
    "require_rank",
    "require_real",
]

#: Eq. (20) of the paper, exactly as printed (truncated values).
PAPER_A = ((0.0, 1.0, 0.0), (296.29, 0.0, -22.2), (0.0, 0.0, -1.2))
PAPER_B = (0.0, 0.0, 0.12)
#: Measured output: the gap y (eq. 21).
C_OUT = (1.0, 0.0, 0.0)


class DesignError(ValueError):
    """An impossible or ill-posed design; the message leads with the offending parameter."""


#: Pade approximants of exp by degree m: (theta_m, coefficients b_0..b_m) (Higham 2005, table
#: 2.3): for ||A||_1 <= theta_m the degree-m approximant is exact to double precision.
_PADE = (
    (1.495585217958292e-2, (120.0, 60.0, 12.0, 1.0)),
    (2.539398330063230e-1, (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0)),
    (9.504178996162932e-1, (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0,
                            1.0)),
    (2.097847961257068e0, (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
                           2162160.0, 110880.0, 3960.0, 90.0, 1.0)),
    (5.371920351148152e0, (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                           1187353796428800.0, 129060195264000.0, 10559470521600.0,
                           670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0,
                           16380.0, 182.0, 1.0)),
)


def expm(a):
    """The matrix exponential of ``a`` (n x n, real) by scaling and squaring (Higham 2005).

    The algorithm of ``scipy.linalg.expm`` before its rewrite in C (they agree to a few units in
    the last place); here so that an FMU needs no scipy to step a linear system exactly.
    """
    a = np.asarray(a, dtype=float)
    norm = np.linalg.norm(a, 1)
    theta, b = next((pade for pade in _PADE if norm <= pade[0]), _PADE[-1])
    squarings = 0
    if norm > theta:  # the degree-13 approximant of a / 2^s, squared s times
        squarings = math.ceil(math.log2(norm / theta))
        a = a / 2.0**squarings
    eye, a2 = np.eye(len(a)), a @ a
    powers = [eye, a2]  # the even powers a^0, a^2, a^4, ...
    while len(powers) < len(b) // 2:
        powers.append(powers[-1] @ a2)
    u = a @ sum(b[2 * j + 1] * p for j, p in enumerate(powers))
    v = sum(b[2 * j] * p for j, p in enumerate(powers))
    r = np.linalg.solve(v - u, v + u)
    for _ in range(squarings):
        r = r @ r
    return r


class HeldInputZOH:
    """Exact zero-order-hold stepping of ``x' = a x + b u`` with ``u`` held over a step ``h``.

    ``zoh(h)`` returns ``(ad, bd)``, nested tuples of floats of shapes (n, n) and (n, m), with
    ``[ad bd; 0 I] = expm([[a, b], [0, 0]] h)``; the matrices of the last :attr:`CACHE_SIZE`
    step sizes are kept (a fixed-step master uses one or two).  :meth:`matrices` computes them
    without touching the cache (for the many step sizes of a contact search).

    Parameters
    ----------
    a : array_like, shape (n, n)
        System matrix [1/s].
    b : array_like, shape (n,) or (n, m)
        Input matrix.
    """

    CACHE_SIZE = 8

    def __init__(self, a, b):
        self.a = np.asarray(a, dtype=float)
        self.b = np.asarray(b, dtype=float).reshape(len(self.a), -1)
        self._cache: dict[float, tuple] = {}
        #: ``lookup(h)``: the cached ``(ad, bd)`` of ``h``, or None (a dict's ``get``: the
        #: cheapest call for the step size a fixed-step master uses at every step)
        self.lookup = self._cache.get

    def __call__(self, h: float):
        hit = self._cache.get(h)
        if hit is None:
            hit = self.matrices(h)
            if len(self._cache) >= self.CACHE_SIZE:
                self._cache.pop(next(iter(self._cache)))
            self._cache[h] = hit
        return hit

    def matrices(self, h: float):
        """``(ad, bd)`` for a held step of ``h`` seconds, computed afresh."""
        n, m = self.b.shape
        aug = np.zeros((n + m, n + m))
        aug[:n, :n], aug[:n, n:] = self.a, self.b
        phi = expm(aug * h)
        return (tuple(tuple(float(x) for x in row) for row in phi[:n, :n]),
                tuple(tuple(float(x) for x in row) for row in phi[:n, n:]))


@dataclass(frozen=True)
class PhysicalParameters:
    """Physical parameters of eq. (9) (defaults: the paper's).

    M : ball mass [kg]; K : magnet constant [N m^2 / A^2]; R : coil resistance [ohm];
    L : coil inductance constant [H]; g : gravitational acceleration [m/s^2].
    """

    M: float = 0.2
    K: float = 0.01
    R: float = 10.0
    L: float = 0.5
    g: float = 9.8

    def validate(self) -> None:
        for name in ("M", "K", "R", "L", "g"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise DesignError(f"{name} must be a finite positive number, got {value!r}")


def rhs(x, e, p: PhysicalParameters):
    """Right-hand side of eq. (9): ``(y', v', i')`` for state ``x = (y, v, i)`` and voltage ``e``.

    Pure Python floats (no numpy) so that it is cheap inside ``do_step``.
    """
    y, v, i = x
    return (v, p.g - p.K * i * i / (p.M * y * y), (y / p.L) * (e - p.R * i))


def linearise(y_op: float, i_op: float, e_op: float, p: PhysicalParameters):
    """Analytic Jacobian of eq. (9) at ``(y_op, 0, i_op, e_op)``.

    Returns ``(A, B)`` as numpy arrays of shapes (3, 3) and (3, 1).
    """
    _require_finite(y_op=y_op, i_op=i_op, e_op=e_op)
    if y_op <= 0:
        raise DesignError(f"y_op must be positive (the gap to the magnet), got {y_op!r}")
    p.validate()
    A = np.array(
        [
            [0.0, 1.0, 0.0],
            [2 * p.K * i_op**2 / (p.M * y_op**3), 0.0, -2 * p.K * i_op / (p.M * y_op**2)],
            [(e_op - p.R * i_op) / p.L, 0.0, -p.R * y_op / p.L],
        ]
    )
    B = np.array([[0.0], [0.0], [y_op / p.L]])
    return A, B


def plant_matrices(*, paper_matrices: bool, y_op: float, i_op: float, e_op: float,
                   p: PhysicalParameters):
    """``(A, B, C)`` used by an FMU: eq. (20) as printed, or the analytic linearisation."""
    if paper_matrices:
        A, B = np.array(PAPER_A), np.array(PAPER_B).reshape(3, 1)
    else:
        A, B = linearise(y_op, i_op, e_op, p)
    return A, B, np.array(C_OUT).reshape(1, 3)


def ctrb(A, B):
    """Controllability matrix ``[B, A B, A^2 B]``."""
    A, B = np.asarray(A, float), np.asarray(B, float).reshape(len(A), -1)
    blocks = [B]
    for _ in range(len(A) - 1):
        blocks.append(A @ blocks[-1])
    return np.hstack(blocks)


def obsv(A, C):
    """Observability matrix ``[C; C A; C A^2]``."""
    return ctrb(np.asarray(A, float).T, np.asarray(C, float).reshape(-1, len(A)).T).T


def place_gain(A, B, poles, *, names=("p1", "p2", "p3")):
    """State-feedback gain ``K`` (row, length n) with ``eig(A + B K) = poles``.

    ``B`` has one column (the coil voltage is the one input of every design here). Raises
    :class:`DesignError` naming the pole parameter for non-finite or complex poles without
    their conjugate, a pole repeated more often than ``rank(B)``, or an uncontrollable pair.
    """
    A, B = np.asarray(A, float), np.asarray(B, float).reshape(len(A), -1)
    if B.shape[1] != 1:
        raise DesignError(f"B: expected a single input (one column), got {B.shape[1]} columns")
    poles = _check_poles(poles, names)
    require_rank(ctrb(A, B), len(A), "(A, B) is not controllable", names)
    rank_b = np.linalg.matrix_rank(B)
    for j, pole in enumerate(poles):
        count = sum(1 for q in poles if q == pole)
        if count > rank_b:
            raise DesignError(
                f"{names[j]}: pole {pole} is repeated {count} times but rank(B) = {rank_b}; "
                f"expected each pole at most {rank_b} time(s)"
            )
    return -_ackermann(A, B, poles)


def _ackermann(A, B, poles):
    """``K_pc`` (length n) with ``eig(A - B K_pc) = poles`` for one input (Ackermann's formula).

    ``K_pc = e_n^T ctrb(A, B)^-1 phi(A)``, ``phi`` the monic polynomial with roots ``poles``
    (evaluated by Horner's scheme). For the three states here it agrees with
    ``scipy.signal.place_poles`` to about 1e-14 relative (1e-12 for poles far out, -50..-70).
    """
    n = len(A)
    phi = np.zeros((n, n))
    for coefficient in np.poly(poles).real:
        phi = phi @ A + coefficient * np.eye(n)
    row = np.linalg.solve(ctrb(A, B).T, np.eye(n)[-1])
    return row @ phi


def observer_gain(A, C, poles, *, names=("q1", "q2", "q3")):
    """Observer gain ``G`` (column, length n) with ``eig(A + G C) = poles`` (eq. 32)."""
    A, C = np.asarray(A, float), np.asarray(C, float).reshape(-1, len(A))
    try:
        k = place_gain(A.T, C.T, poles, names=names)
    except DesignError as exc:
        raise DesignError(str(exc).replace("(A, B) is not controllable",
                                           "(A, C) is not observable")) from None
    return k.reshape(-1)


def _check_poles(poles, names):
    out = []
    for name, pole in zip(names, poles):
        if isinstance(pole, complex) or np.iscomplexobj(pole):
            c = complex(pole)
            if c.imag != 0 and not any(complex(q) == c.conjugate() for q in poles):
                raise DesignError(f"{name}: complex pole {c} needs its conjugate among the poles")
            if not (math.isfinite(c.real) and math.isfinite(c.imag)):
                raise DesignError(f"{name} must be finite, got {pole!r}")
            out.append(c if c.imag != 0 else c.real)
            continue
        require_real(name, pole)
        out.append(float(pole))
    if len(out) != len(names):
        raise DesignError(f"{', '.join(names)}: expected {len(names)} poles, got {len(poles)}")
    return out


def require_rank(matrix, n, what, names):
    rank = np.linalg.matrix_rank(matrix)
    if rank < n:
        raise DesignError(f"{', '.join(names)}: {what} (rank {rank} < {n}); "
                          "check the operating point and physical parameters")


def require_real(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise DesignError(f"{name} must be a real number, got {value!r}")
    if not math.isfinite(value):
        raise DesignError(f"{name} must be finite, got {value!r}")


def _require_finite(**values):
    for name, value in values.items():
        require_real(name, value)


# -- the servo controller: state feedback with integral action on the gap error -------------------

__all__ += ["augment_integrator", "consistent_operating_point"]


def consistent_operating_point(y: float, p: PhysicalParameters):
    """The equilibrium of eq. (9) at the gap ``y`` [m]: ``(y, i, e)`` with ``i = y sqrt(M g / K)``
    [A] (magnet force = weight) and ``e = R i`` [V] (no current change)."""
    _require_finite(y_ref=y)
    if y <= 0:
        raise DesignError(f"y_ref must be positive (the gap to the magnet), got {y!r}")
    p.validate()
    i = y * math.sqrt(p.M * p.g / p.K)
    return y, i, p.R * i


def augment_integrator(A, B, C=C_OUT):
    """``(Aa, Ba)`` of the plant augmented with ``z' = C dx`` (the integral of the gap error).

    Shapes (n + 1, n + 1) and (n + 1, 1); the augmented state is ``[dx, z]``.
    """
    A, B = np.asarray(A, float), np.asarray(B, float).reshape(len(A), -1)
    n = len(A)
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n], Aa[n, :n] = A, np.asarray(C, float).reshape(n)
    return Aa, np.vstack([B, np.zeros((1, B.shape[1]))])

