"""The servo controller (harness/CONTRACT.md, "MaglevServoController"), written a second time.

Integral action on the gap error, z' = y - y_ref, with the equilibrium of the current set point
fed forward:

    i_r = y_ref sqrt(M g / K),   e_r = R i_r
    e = e_r + K1 (y - y_ref) + K2 v + K3 (i - i_r) + Kz z     (clipped when limit_voltage)

The gain K (4,) comes from python-control (``lqr`` or ``place``) on the analytic linearisation
augmented with the integrator, at the consistent equilibrium of the first ``y_ref`` (or at
y_op, i_op, e_op).  Over a hold interval the inputs are held, so ``z+ = z + h (y - y_ref)``,
except while the output is saturated in the direction the error would push it (anti-windup).
Nothing here imports ``fmu_src`` or ``harness``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from . import models
from .errors import ScenarioError

__all__ = ["Y_REF_START", "ServoController", "augmented", "servo_gain"]

#: The start value of the input y_ref (m): the set point when a scenario does not drive it.
Y_REF_START = 0.06


def augmented(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Aa (4, 4), Ba (4, 1)): the plant with the integral of C dx appended to the state."""
    Aa = np.block([[A, np.zeros((3, 1))], [models.C_OUT, np.zeros((1, 1))]])
    return Aa, np.vstack([B, [[0.0]]])


def servo_gain(p: dict, y_ref0: float, *, who: str) -> np.ndarray:
    """K (4,) in the u = K [dx, z] convention, from the scenario's parameters ``p``."""
    if p["consistent_operating_point"]:
        if not y_ref0 > 0:
            raise ScenarioError(f"{who}: y_ref must be > 0 to linearise, got {y_ref0!r}")
        i0 = y_ref0 * math.sqrt(p["M"] * p["g"] / p["K"])
        op = {"y_op": y_ref0, "i_op": i0, "e_op": p["R"] * i0}
    else:
        op = {k: p[k] for k in ("y_op", "i_op", "e_op")}
    Aa, Ba = augmented(*models.jacobian({**p, **op}))
    try:
        if p["use_lqr"]:
            Q = np.diag([p["Q1"], p["Q2"], p["Q3"], p["Qz"]])
            k = control.lqr(Aa, Ba, Q, p["Ru"])[0]
        else:
            k = control.place(Aa, Ba, [p["p1"], p["p2"], p["p3"], p["p4"]])
    except Exception as exc:  # python-control raises ValueError / ControlArgument / LinAlgError
        raise ScenarioError(f"{who}: servo design failed: {exc}") from exc
    return -np.asarray(k, dtype=float).ravel()


@dataclass(frozen=True, eq=False)
class ServoController:
    """The servo controller with the interface of :class:`reference.components.Controller`.

    ``z`` is the integral (1,) [m s]; ``ext`` the held external inputs, a mapping that holds
    ``"controller.y_ref"`` (m) when the scenario drives it.
    """

    fmu: str
    params: dict
    h: float
    inputs: tuple[int, ...]
    y_ref0: float = Y_REF_START
    observer: bool = field(init=False, default=False)
    K: np.ndarray = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "K", servo_gain(self.params, self.y_ref0,
                                                 who=f"controller {self.fmu}"))

    feedthrough = True
    output_names = ("e",)
    n_state = 1

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)

    def _y_ref(self, ext) -> float:
        return (ext or {}).get("controller.y_ref", Y_REF_START)

    def _unclipped(self, z, xin, ext) -> float:
        p, y_ref = self.params, self._y_ref(ext)
        i_r = y_ref * math.sqrt(p["M"] * p["g"] / p["K"])
        dx = np.array([xin[0] - y_ref, xin[1], xin[2] - i_r])
        return p["R"] * i_r + float(self.K[:3] @ dx) + self.K[3] * float(z[0])

    def output(self, z, xin, ext=None) -> tuple[float, tuple]:
        e, p = self._unclipped(z, xin, ext), self.params
        return (models.clip_voltage(e, p["e_min"], p["e_max"]) if p["limit_voltage"] else e), ()

    def _rate(self, z, xin, ext) -> float:
        """z' (m): the gap error, or 0 while integrating would deepen a saturation."""
        p, error = self.params, xin[0] - self._y_ref(ext)
        if p["limit_voltage"] and p["anti_windup"]:
            e, kz = self._unclipped(z, xin, ext), self.K[3]
            if (e > p["e_max"] and kz * error > 0) or (e < p["e_min"] and kz * error < 0):
                return 0.0
        return error

    def step(self, z, e: float, xin, ext=None) -> np.ndarray:
        return z + self.h * self._rate(z, xin, ext)

    def deriv(self, z, e: float, xin, ext=None) -> np.ndarray:
        return np.array([self._rate(z, xin, ext)])
