"""MaglevStateFeedback: pole-placement state feedback of sec. III.a, as an FMU.

    e = clip(e_op + K1 (y - y_op) + K2 v + K3 (i - i_op), e_min, e_max),  eig(A + B K) = p1..p3

The output has direct feedthrough from ``y``, ``v``, ``i``: it is computed from the inputs as
they are when it is read.  With the defaults (paper matrices, poles -5, -10, -20) the gains are the
paper's eq. (30) recomputed: K = [4268.07, 242.60, -281.67].
"""

from __future__ import annotations

import mbss_design
from mbss_controller_core import (
    COMMON_VARIABLES,
    StateFeedbackModel,
    gain_variables,
    pole_variables,
)


class MaglevStateFeedback(StateFeedbackModel):
    """Pole-placement state feedback, u = K x (paper sec. III.a)."""

    description = "MBSS pole-placement state feedback (sec. III.a), e = e_op + K (x - x_op)"
    NATIVE_MODEL = "MaglevStateFeedback.c"
    VARIABLES = (StateFeedbackModel.IO_VARIABLES + pole_variables("p", "closed-loop")
                 + COMMON_VARIABLES + gain_variables("pole placement"))

    def design(self) -> None:
        A, B, _ = self.plant_matrices()
        k = mbss_design.place_gain(A, B, (self.p1, self.p2, self.p3))
        self.gain = tuple(float(g) for g in k)
