"""The nonlinear closed loops of sec. IV: their equilibria and their continuous-time runs.

Each of the paper's controllers around eq. (9) is a :class:`NonlinearLoop`; :func:`equilibria` finds
where it can rest (by root finding, with stability) and :func:`run_continuous` runs it from off the
operating point, as the project's scenarios start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..errors import PaperRecomputationError
from .model import Design, Plant, plant_rhs

__all__ = ["CHECK_TIMES", "INITIAL_GAP", "Y_MIN", "NonlinearLoop", "equilibria", "observer_loop",
           "run_continuous", "static_loop"]

# Physical setting not printed in the paper: the magnet face (harness/CONTRACT.md, y_min). A
# closed-loop equilibrium closer to the magnet than this is inside the magnet, not physical.
Y_MIN = 0.005  # m

# The nonlinear claims are checked on the continuous-time loop started off the operating point,
# as the project's scenarios do (y_start = 0.065 m), and sampled where the paper's figures span.
INITIAL_GAP = 0.065  # m
CHECK_TIMES = (5.0, 10.0)  # s
_RTOL, _ATOL = 1e-10, 1e-12  # solve_ivp tolerances
_Y_GRID = (1e-6, 400)  # smallest gap [m] and number of points of the equilibrium search grid


@dataclass(frozen=True)
class NonlinearLoop:
    """A controller around eq. (9): full state s = [y, v, i, z...] (z: observer deviation).

    ``voltage(s)`` is the applied e [V]; ``controller(s, e)`` is z' (empty for static feedback);
    ``z_steady(y)`` is the controller state at an equilibrium with gap y.
    """

    plant: Plant
    x_op: np.ndarray
    voltage: Callable[[np.ndarray], float]
    controller: Callable[[np.ndarray, float], np.ndarray]
    z_steady: Callable[[float], np.ndarray]

    def rhs(self, s: np.ndarray) -> np.ndarray:
        e = self.voltage(s)
        return np.concatenate([plant_rhs(s[:3], e, self.plant), self.controller(s, e)])


def static_loop(plant: Plant, x_op: np.ndarray, K: np.ndarray) -> NonlinearLoop:
    """e = E + K (x - x_op): the paper's state feedback and LQR (with K = -K_lqr)."""
    return NonlinearLoop(
        plant,
        x_op,
        voltage=lambda s: plant.E + float(K @ (s[:3] - x_op)),
        controller=lambda s, e: np.empty(0),
        z_steady=lambda y: np.empty(0),
    )


def observer_loop(plant: Plant, x_op: np.ndarray, d: Design, A, B, C) -> NonlinearLoop:
    """e = E + K z, z' = (A + G C) z + B (e - E) - G (y - y_op): eq. (37) in deviations."""
    F = A + np.outer(d.G, C[0])
    closed = F + np.outer(B[:, 0], d.K)

    def controller(s: np.ndarray, e: float) -> np.ndarray:
        return F @ s[3:] + B[:, 0] * (e - plant.E) - d.G * (s[0] - x_op[0])

    return NonlinearLoop(
        plant,
        x_op,
        voltage=lambda s: plant.E + float(d.K @ s[3:]),
        controller=controller,
        z_steady=lambda y: np.linalg.solve(closed, d.G * (y - x_op[0])),
    )


def _numeric_jacobian(f: Callable[[np.ndarray], np.ndarray], s: np.ndarray) -> np.ndarray:
    steps = 1e-7 * np.maximum(1.0, np.abs(s))
    cols = [(f(s + h * u) - f(s - h * u)) / (2 * h) for h, u in zip(steps, np.eye(s.size))]
    return np.column_stack(cols)


def _equilibrium(loop: NonlinearLoop, s: np.ndarray) -> dict[str, Any]:
    """One rest state ``s`` of the loop with its residual and stability."""
    y = float(s[0])
    eig = np.linalg.eigvals(_numeric_jacobian(loop.rhs, s))
    return {
        "y": y,
        "i": s[2],
        "e": loop.voltage(s),
        "residual": float(np.max(np.abs(loop.rhs(s)))),
        "stable": bool(np.max(eig.real) < 0.0),
        "max_real_eig": float(np.max(eig.real)),
        "inside_magnet": bool(y <= Y_MIN),
    }


def equilibria(loop: NonlinearLoop, y_max: float = 100.0) -> list[dict[str, Any]]:
    """Closed-loop equilibria with 0 < y < y_max [m], by root finding, with their stability.

    At an equilibrium v = 0 and K i^2 = M g y^2, so i = +-y sqrt(M g / K); on each branch the
    remaining condition "controller voltage = R i" is a scalar equation in y, solved by brentq
    on every sign change over a log grid. Each root is checked on the full vector field.
    """
    p = loop.plant
    c = math.sqrt(p.M * p.g / p.K)
    found = []
    for branch in (1.0, -1.0):

        def state(y: float, branch: float = branch) -> np.ndarray:
            return np.concatenate([[y, 0.0, branch * c * y], loop.z_steady(y)])

        def mismatch(y: float, branch: float = branch) -> float:
            return loop.voltage(state(y)) - p.R * branch * c * y

        grid = np.geomspace(_Y_GRID[0], y_max, _Y_GRID[1])
        vals = [mismatch(y) for y in grid]
        for lo, hi, f_lo, f_hi in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
            if not f_lo * f_hi > 0.0:  # a sign change (or a zero) in [lo, hi]
                y = brentq(mismatch, lo, hi, xtol=1e-15, rtol=1e-13)
                found.append(_equilibrium(loop, state(y)))
    return found


def run_continuous(loop: NonlinearLoop, y_start: float) -> dict[str, Any]:
    """Continuous-time loop from (y_start, 0, i_op), z = 0, to CHECK_TIMES[-1] [s].

    Stops at the magnet face (y = Y_MIN). Returns y [m] at CHECK_TIMES (None after contact).

    Raises
    ------
    PaperRecomputationError
        If the integrator fails (the loop of the given data cannot be run).
    """
    s0 = np.concatenate([[y_start, 0.0, loop.x_op[2]], loop.z_steady(loop.x_op[0])])

    def contact(t: float, s: np.ndarray) -> float:
        return s[0] - Y_MIN

    contact.terminal = True
    sol = solve_ivp(
        lambda t, s: loop.rhs(s),
        (0.0, CHECK_TIMES[-1]),
        s0,
        method="LSODA",  # the LQR loop turns stiff as the gap grows
        rtol=_RTOL,
        atol=_ATOL,
        dense_output=True,
        events=contact,
    )
    if sol.status < 0:
        raise PaperRecomputationError(f"run_continuous: solve_ivp failed: {sol.message}")
    t_end = float(sol.t[-1])
    return {
        "t": list(CHECK_TIMES),
        "y": [float(sol.sol(t)[0]) if t <= t_end else None for t in CHECK_TIMES],
        "contact_t": t_end if sol.status == 1 else None,
    }
