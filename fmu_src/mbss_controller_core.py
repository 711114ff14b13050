"""What the three controller FMUs share: operating point, physical parameters, voltage limits,
the plant matrices their design uses, and the output law

    e = clip(e_op + K1 (y - y_op) + K2 v + K3 (i - i_op), e_min, e_max)

(the paper's convention ``u = K x``).  Gains are computed when initialisation ends, from the
parameters then in force, so a user who changes poles or weights in any tool gets the matching
design.
"""

from __future__ import annotations

import contextlib
import math

import mbss_design
from mbss_fmu_base import (
    CALCULATED,
    INPUT,
    OPERATING_POINT_VARIABLES,
    OUTPUT,
    PARAMETER,
    MbssSlave,
    Var,
)

__all__ = ["ControllerSlave", "StateFeedbackSlave", "COMMON_VARIABLES", "STATE_INPUTS",
           "gain_variables", "pole_variables"]

STATE_INPUTS = (
    Var("y", INPUT, "m", "Measured gap", 0.06),
    Var("v", INPUT, "m/s", "Measured ball velocity", 0.0),
    Var("i", INPUT, "A", "Measured coil current", 0.8),
)

COMMON_VARIABLES = OPERATING_POINT_VARIABLES + (
    Var("M", PARAMETER, "kg", "Ball mass (used when paper_matrices = false)", 0.2),
    Var("K", PARAMETER, "N.m2/A2", "Magnet force constant (used when paper_matrices = false)",
        0.01),
    Var("R", PARAMETER, "Ohm", "Coil resistance (used when paper_matrices = false)", 10.0),
    Var("L", PARAMETER, "H", "Coil inductance constant (used when paper_matrices = false)", 0.5),
    Var("g", PARAMETER, "m/s2", "Gravitational acceleration (used when paper_matrices = false)",
        9.8),
    Var("e_min", PARAMETER, "V", "Lower voltage limit (-INF: no limit)", -math.inf),
    Var("e_max", PARAMETER, "V", "Upper voltage limit (+INF: no limit)", math.inf),
)
_GAIN_UNITS = ("V/m", "V.s/m", "V/A")


def gain_variables(how: str):
    """The calculated parameters K1..K3 with their units."""
    return tuple(
        Var(f"K{j + 1}", CALCULATED, unit,
            f"State-feedback gain on {state} ({how}; u = K x convention)")
        for j, (unit, state) in enumerate(zip(_GAIN_UNITS, ("y - y_op", "v", "i - i_op")))
    )


def pole_variables(prefix: str, what: str):
    return tuple(Var(f"{prefix}{j + 1}", PARAMETER, "1/s", f"Desired {what} pole {j + 1} (real)",
                     pole) for j, pole in enumerate((-5.0, -10.0, -20.0)))


class ControllerSlave(MbssSlave):
    """Controller base: the design is done by ``design()`` at the end of initialisation."""

    ROLE = "controller"
    STATE = ("gain",)

    def __init__(self, **kwargs):
        self.gain = (0.0, 0.0, 0.0)
        super().__init__(**kwargs)
        try:
            self.design()
        except Exception:  # noqa: BLE001 - defaults always design; keep instantiation total
            self.gain = (0.0, 0.0, 0.0)

    @property
    def K1(self):
        return self.current_gain()[0]

    @property
    def K2(self):
        return self.current_gain()[1]

    @property
    def K3(self):
        return self.current_gain()[2]

    def current_gain(self):
        """The gains; before initialisation ends, redesigned from the parameters as set now
        (a master may read outputs and calculated parameters in initialisation mode)."""
        if not self.initialised:
            # a bad design is reported at exitInitializationMode; until then keep the last gains
            with contextlib.suppress(Exception):
                self.design()
        return self.gain

    def plant_matrices(self):
        self.require_finite("y_op", "i_op", "e_op", "M", "K", "R", "L", "g")
        p = mbss_design.PhysicalParameters(M=self.M, K=self.K, R=self.R, L=self.L, g=self.g)
        return mbss_design.plant_matrices(paper_matrices=bool(self.paper_matrices),
                                          y_op=self.y_op, i_op=self.i_op, e_op=self.e_op, p=p)

    def check_limits(self):
        for name in ("e_min", "e_max"):
            if math.isnan(getattr(self, name)):
                raise ValueError(f"{name} must be a number or +-INF, got nan")
        if not self.e_min <= self.e_max:
            raise ValueError(f"e_min must be <= e_max, got e_min = {self.e_min!r}, "
                             f"e_max = {self.e_max!r}")

    def initialise(self) -> None:
        self.check_limits()
        self.design()

    def control(self, dy, dv, di):
        """The output law for state deviations ``(dy, dv, di)``."""
        k1, k2, k3 = self.gain if self.initialised else self.current_gain()
        return self.clip(self.e_op + k1 * dy + k2 * dv + k3 * di)

    def clip(self, e):
        """``e`` within ``[e_min, e_max]``; the comparison first, as it is read every step."""
        if self.e_min <= e <= self.e_max:
            return e
        return min(max(e, self.e_min), self.e_max)  # (also a NaN e, which passes through)

    def design(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class StateFeedbackSlave(ControllerSlave):
    """A controller that measures the full state: inputs y, v, i and a feedthrough output e.

    The base of MaglevStateFeedback and MaglevLQR; they differ in ``design()`` only.
    """

    IO_VARIABLES = STATE_INPUTS + (
        Var("e", OUTPUT, "V", "Coil voltage command", depends=("y", "v", "i")),
    )

    @property
    def e(self):
        # control(y - y_op, v, i - i_op) written out: it is read at every communication point
        k1, k2, k3 = self.gain if self.initialised else self.current_gain()
        return self.clip(self.e_op + k1 * (self.y - self.y_op) + k2 * self.v
                         + k3 * (self.i - self.i_op))

    def step(self, t: float, h: float) -> None:
        # The inputs arrive as floats (set_real converts); a finite sum means each is finite.
        if not math.isfinite(self.y + self.v + self.i):
            self.require_finite("y", "v", "i")
