"""The plant and the state-feedback controllers, as the reference steps them.

:class:`Plant` (eq. 9, or eq. 20 with ``linear``) and :class:`Controller` (pole placement or
LQR, with or without a full-order observer); :mod:`reference.servo` and the models of
:mod:`reference.implemented` give the others with the same interface. Which FMU is which is
said once, in :data:`reference.implemented.MODELS`. Nothing here imports ``fmu_src`` or
``harness``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import models
from .errors import DivergenceError

__all__ = ["Controller", "Plant"]


@dataclass(frozen=True, eq=False)
class Plant:
    """One plant FMU, stepped exactly over a hold interval h (s).

    Internal state ``s`` (3,): the absolute state of eq. 9, or with ``linear`` the deviation
    dx of eq. 20; :meth:`output` always returns the absolute (y, v, i).
    """

    fmu: str
    params: dict
    h: float
    linear: bool = False  # the linearised model (eq. 20) in deviations, else eq. 9
    A: np.ndarray | None = field(init=False, default=None)
    B: np.ndarray | None = field(init=False, default=None)
    Ad: np.ndarray | None = field(init=False, default=None)
    Bd: np.ndarray | None = field(init=False, default=None)
    Fd: np.ndarray | None = field(init=False, default=None)  # ZOH of the force f_d (N)
    x_op: np.ndarray = field(init=False)

    def __post_init__(self):
        p = self.params
        set_ = object.__setattr__  # frozen dataclass: derived fields are set once, here
        set_(self, "_f", models.maglev_rhs(p))
        if self.linear:
            A, B = models.plant_matrices(p)
            Ad, Bd = models.zoh(A, B, self.h)
            _, Fd = models.zoh(A, np.array([[0.0], [1.0 / p["M"]], [0.0]]), self.h)
            for name, value in (("A", A), ("B", B[:, 0]), ("Ad", Ad), ("Bd", Bd[:, 0]),
                                ("Fd", Fd[:, 0])):
                set_(self, name, value)
            set_(self, "x_op", np.array([p["y_op"], 0.0, p["i_op"]]))
        else:
            set_(self, "x_op", np.zeros(3))

    @property
    def y_min(self) -> float:
        return self.params["y_min"]

    def initial_state(self) -> np.ndarray:
        p = self.params
        return np.array([p["y_start"], p["v_start"], p["i_start"]]) - self.x_op

    def output(self, s: np.ndarray) -> np.ndarray:
        return self.x_op + s if self.linear else s

    def step(self, s: np.ndarray, e: float, f_d: float = 0.0) -> tuple[np.ndarray, bool]:
        """Advance one hold interval with e (V) and the force f_d (N) held; returns (state,
        contact at the end)."""
        if self.linear:
            s_new = self.Ad @ s + self.Bd * (e - self.params["e_op"])
            return (s_new + self.Fd * f_d if f_d else s_new), False
        f = models.maglev_rhs(self.params, f_d) if f_d else self._f
        try:
            x = models.advance_nonlinear(f, s, e, self.h)
            if x[0] > self.y_min + models.CONTACT_MARGIN:
                return x, False
        except DivergenceError:
            pass  # e.g. the free flight ran through the face towards the y = 0 singularity
        return models.advance_with_contact(f, s, e, self.h, self.params, f_d=f_d)

    def deriv(self, s: np.ndarray, e: float, f_d: float = 0.0) -> np.ndarray:
        if self.linear:
            return (self.A @ s + self.B * (e - self.params["e_op"])
                    + np.array([0.0, f_d / self.params["M"], 0.0]))
        return (models.maglev_rhs(self.params, f_d) if f_d else self._f)(0.0, s, e)

    def held_current_deriv(self, i: float, e: float) -> float:
        """i' (A/s) while the ball is held at the face (nonlinear plant only)."""
        p = self.params
        return (p["y_min"] / p["L"]) * (e - p["R"] * i)


@dataclass(frozen=True, eq=False)
class Controller:
    """One controller FMU: gains designed on its own (A, B); ``inputs`` index plant outputs.

    Uniform interface for both kinds (and :class:`reference.servo.ServoController`):
    ``output(z, xin, ext) -> (e, extra)`` where ``extra`` is () or (y_hat, v_hat, i_hat);
    ``step(z, e, xin, ext) -> z``; ``deriv(z, e, xin, ext) -> z'``; ``ext``, the held
    [inputs] values, is not used by these three.  ``z`` is
    the observer's deviation estimate (3,), None for the static controllers.
    """

    fmu: str
    params: dict
    h: float
    inputs: tuple[int, ...]
    gain: str = "place"  # the design of K: pole placement (p1..p3) or "lqr" (Q1..Q3, Ru)
    observer: bool = False  # a full-order observer (q1..q3) estimates the state from y
    K: np.ndarray = field(init=False)
    G: np.ndarray | None = field(init=False, default=None)

    def __post_init__(self):
        p, who = self.params, f"controller {self.fmu}"
        set_ = object.__setattr__
        A, B = models.plant_matrices(p)
        set_(self, "_A", A)
        set_(self, "_B", B[:, 0])
        set_(self, "x_op", np.array([p["y_op"], 0.0, p["i_op"]]))
        if self.gain == "lqr":
            Q = np.diag([p["Q1"], p["Q2"], p["Q3"]])
            set_(self, "K", models.lqr_gain(A, B, Q, p["Ru"], who=who))
        else:
            set_(self, "K", models.place_gain(A, B, [p["p1"], p["p2"], p["p3"]], who=who))
        if self.observer:
            G = models.observer_gain(A, models.C_OUT, [p["q1"], p["q2"], p["q3"]], who=who)
            Phi, Gam = models.observer_zoh(A, B, models.C_OUT, G, self.h)
            set_(self, "G", G)
            set_(self, "_Ao", A + np.outer(G, models.C_OUT.ravel()))
            set_(self, "_Phi", Phi)
            set_(self, "_Gam", Gam)

    @property
    def feedthrough(self) -> bool:
        return not self.observer

    @property
    def n_state(self) -> int:
        """Length of the controller state z (0: none)."""
        return 3 if self.observer else 0

    @property
    def output_names(self) -> tuple[str, ...]:
        return ("e", "y_hat", "v_hat", "i_hat") if self.observer else ("e",)

    def initial_state(self) -> np.ndarray | None:
        if not self.observer:
            return None
        p = self.params
        if p["estimate_from_operating_point"]:
            return np.array([0.0, p["v_hat_start"], 0.0])
        return np.array([p["y_hat_start"], p["v_hat_start"], p["i_hat_start"]]) - self.x_op

    def _voltage(self, dx: np.ndarray) -> float:
        p = self.params
        return models.clip_voltage(p["e_op"] + float(self.K @ dx), p["e_min"], p["e_max"],
                                   limit=p["limit_voltage"])

    def output(self, z, xin, ext=None) -> tuple[float, tuple]:
        if self.observer:
            return self._voltage(z), tuple(self.x_op + z)
        return self._voltage(xin - self.x_op), ()

    def step(self, z, e: float, xin, ext=None):
        if not self.observer:
            return None
        p = self.params
        return self._Phi @ z + self._Gam @ np.array([e - p["e_op"], xin[0] - p["y_op"]])

    def deriv(self, z, e: float, xin, ext=None):
        if not self.observer:
            return None
        p = self.params
        return self._Ao @ z + self._B * (e - p["e_op"]) - self.G * (xin[0] - p["y_op"])
