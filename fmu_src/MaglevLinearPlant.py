"""MaglevLinearPlant: the linearised MBSS of eq. (20) around an operating point, as an FMU.

    dx' = A dx + B du + (0, f_d / M, 0),   dx = x - (y_op, 0, i_op),   du = e - e_op

Same interface as MaglevPlant: the input and the outputs are absolute values (operating point +
deviation), so every controller connects to either plant unchanged.  Stepping is exact for a held
input: ``[Ad Bd; 0 1] = expm([[A, B], [0, 0]] h)``, cached per step size.  With
``paper_matrices = true`` (the default) A and B are eq. (20) exactly as printed; with ``false`` they
are the analytic Jacobian of eq. (9) at ``(y_op, 0, i_op, e_op)``.
"""

from __future__ import annotations

import mbss_design
import numpy as np
from mbss_fmu_base import OPERATING_POINT_VARIABLES
from mbss_plant_core import (
    FORCE_INPUT,
    PHYSICAL_VARIABLES,
    PLANT_IO_VARIABLES,
    START_VARIABLES,
    PlantModel,
    locate_contact,
)


class MaglevLinearPlant(PlantModel):
    """Linearised MBSS plant (eq. 20), exact zero-order-hold stepping."""

    description = "Magnetic ball suspension system, linearised model of eq. (20)"
    DESIGN = "operating_point"  # its y_op, i_op, e_op follow a design
    NATIVE_MODEL = "MaglevLinearPlant.c"
    VARIABLES = (PLANT_IO_VARIABLES + PHYSICAL_VARIABLES + START_VARIABLES
                 + OPERATING_POINT_VARIABLES + (FORCE_INPUT,))

    def __init__(self, **kwargs):
        self.A = self.B = None
        self.zoh = self.force_zoh = None
        super().__init__(**kwargs)

    def initialise_model(self) -> None:
        self.require_finite("y_op", "i_op", "e_op")
        p = mbss_design.PhysicalParameters(M=self.M, K=self.K, R=self.R, L=self.L, g=self.g)
        A, B, _ = mbss_design.plant_matrices(paper_matrices=bool(self.paper_matrices),
                                             y_op=self.y_op, i_op=self.i_op, e_op=self.e_op, p=p)
        self.A, self.B = A, B.reshape(3)
        self.zoh = mbss_design.HeldInputZOH(self.A, self.B)
        # the force enters v' as f_d / M: its own hold, used only when f_d != 0 (so traces
        # without a disturbance are the ones of the voltage hold alone, bit for bit)
        self.force_zoh = mbss_design.HeldInputZOH(self.A, (0.0, 1.0 / self.M, 0.0))

    def state_restored(self) -> None:
        if self.stepping:  # before initialisation ends, exitInitializationMode builds them
            self.initialise_model()

    def advance(self, x, e, tau, *, cached=True):
        """The absolute state after ``tau`` seconds from ``x`` with ``e`` held (exact)."""
        zoh = self.zoh
        (a0, a1, a2), ((b0,), (b1,), (b2,)) = ((zoh.lookup(tau) or zoh(tau)) if cached
                                               else zoh.matrices(tau))
        y_op, i_op = self.y_op, self.i_op
        d0, d1, d2, du = x[0] - y_op, x[1], x[2] - i_op, e - self.e_op
        n0 = a0[0] * d0 + a0[1] * d1 + a0[2] * d2 + b0 * du
        n1 = a1[0] * d0 + a1[1] * d1 + a1[2] * d2 + b1 * du
        n2 = a2[0] * d0 + a2[1] * d1 + a2[2] * d2 + b2 * du
        f_d = self.f_d
        if f_d:  # the force's own hold, only with a disturbance (else bit for bit the voltage's)
            _, ((c0,), (c1,), (c2,)) = (self.force_zoh if cached else self.force_zoh.matrices)(tau)
            n0, n1, n2 = n0 + c0 * f_d, n1 + c1 * f_d, n2 + c2 * f_d
        return (y_op + n0, n1, i_op + n2)

    def free_flight(self, x, e, tau_max):
        x_end = self.advance(x, e, tau_max)
        if x_end[0] >= self.y_min:
            return x_end, tau_max, False
        # the bisection tries many step sizes: compute them without flooding the cache
        tau, x_hit = locate_contact(lambda s: self.advance(x, e, s, cached=False) if s else x,
                                    tau_max, self.y_min)
        return x_hit, tau, True

    def contact_current_ode(self, e):
        a = float(self.A[2, 2])
        b = (-a * self.i_op + float(self.A[2, 0]) * (self.y_min - self.y_op)
             + float(self.B[2]) * (e - self.e_op))
        return a, b

    def release_interval(self):
        a21, a23 = float(self.A[1, 0]), float(self.A[1, 2])
        dy = self.y_min - self.y_op
        # acceleration at the face: a21 dy + a23 (i - i_op) + f_d / M >= 0
        free = a21 * dy + self.f_d / self.M
        if a23 == 0.0:
            return (-np.inf, np.inf) if free >= 0 else (np.inf, -np.inf)
        threshold = self.i_op - free / a23
        return (-np.inf, threshold) if a23 < 0 else (threshold, np.inf)
