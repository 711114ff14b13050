"""MaglevLQR: optimal state feedback (LQR) of sec. III.c, as an FMU.

Minimises the integral of ``dx^T diag(Q1, Q2, Q3) dx + Ru du^2`` on the linearised plant; the gain
comes from the continuous algebraic Riccati equation and is returned in the state-feedback output
convention ``e = clip(e_op + K (x - x_op), e_min, e_max)``.  With the defaults (Q = diag(9, 0, 0),
Ru = 1, paper matrices) K = [4095.9, 238.0, -286.9]: the paper's printed LQR gain times -1e3 (the
paper drops MATLAB's scale factor and writes u* = -K x).
"""

from __future__ import annotations

import mbss_lqr
from mbss_controller_core import COMMON_VARIABLES, StateFeedbackModel, gain_variables
from mbss_fmu_base import PARAMETER, Var


class MaglevLQR(StateFeedbackModel):
    """LQR state feedback (paper sec. III.c)."""

    description = "MBSS LQR state feedback (sec. III.c), e = e_op + K (x - x_op)"
    NATIVE_MODEL = "MaglevLQR.c"
    VARIABLES = StateFeedbackModel.IO_VARIABLES + (
        Var("Q1", PARAMETER, "V2/m2", "State weight on (y - y_op)^2", 9.0),
        Var("Q2", PARAMETER, "V2.s2/m2", "State weight on v^2", 0.0),
        Var("Q3", PARAMETER, "V2/A2", "State weight on (i - i_op)^2", 0.0),
        Var("Ru", PARAMETER, "1", "Input weight on (e - e_op)^2 (must be > 0)", 1.0),
    ) + COMMON_VARIABLES + gain_variables("LQR")

    def design(self) -> None:
        A, B, _ = self.plant_matrices()
        k, _ = mbss_lqr.lqr_gain(A, B, (self.Q1, self.Q2, self.Q3), self.Ru)
        self.gain = tuple(float(g) for g in k)
