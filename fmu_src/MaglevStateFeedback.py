"""MaglevStateFeedback: pole-placement state feedback of sec. III.a, as an FMI 2.0 CS FMU.

    e = clip(e_op + K1 (y - y_op) + K2 v + K3 (i - i_op), e_min, e_max),  eig(A + B K) = p1..p3

The output has direct feedthrough from ``y``, ``v``, ``i``: it is computed from the inputs as
they are when it is read.  With the defaults (paper matrices, poles -5, -10, -20) the gains are the
paper's eq. (30) recomputed: K = [4268.07, 242.60, -281.67].
"""

from __future__ import annotations

import mbss_design
from mbss_controller_core import (
    COMMON_VARIABLES,
    STATE_INPUTS,
    Fmi2Slave,
    gain_variables,
    pole_variables,
)
from mbss_fmu_base import OUTPUT, Var


class MaglevStateFeedback(Fmi2Slave):
    """Pole-placement state feedback, u = K x (paper sec. III.a)."""

    description = "MBSS pole-placement state feedback (sec. III.a), e = e_op + K (x - x_op)"
    VARIABLES = STATE_INPUTS + (
        Var("e", OUTPUT, "V", "Coil voltage command", depends=("y", "v", "i")),
    ) + pole_variables("p", "closed-loop") + COMMON_VARIABLES + gain_variables("pole placement")

    @property
    def e(self):
        return self.control(self.y - self.y_op, self.v, self.i - self.i_op)

    def design(self) -> None:
        A, B, _ = self.plant_matrices()
        try:
            k = mbss_design.place_gain(A, B, (self.p1, self.p2, self.p3))
        except mbss_design.DesignError as exc:
            raise ValueError(str(exc)) from None
        self.gain = tuple(float(g) for g in k)

    def step(self, t: float, h: float) -> None:
        self.require_finite("y", "v", "i")
