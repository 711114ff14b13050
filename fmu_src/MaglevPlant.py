"""MaglevPlant: the nonlinear magnetic ball suspension system of eq. (9), as an FMU.

    y' = v,   v' = g - K i^2 / (M y^2) + f_d / M,   i' = (y / L) (e - R i)

The voltage ``e`` and the disturbance force ``f_d`` are held over each communication step.
``do_step`` integrates the held-input ODE with an embedded Dormand-Prince 5(4) pair under error
control (relative 1e-12 per substep), in plain Python floats: for a three-element state numpy
would cost more than it saves.
The accepted substep size is part of the FMU state, so a restored state continues bit-identically.
"""

from __future__ import annotations

import math

from mbss_fmu_base import PARAMETER, Var
from mbss_plant_core import (
    FORCE_INPUT,
    PHYSICAL_VARIABLES,
    PLANT_IO_VARIABLES,
    START_VARIABLES,
    PlantModel,
    locate_contact,
)

# Dormand-Prince 5(4): nodes C, stage matrix A (row j gives stage j + 2), error weights E.
_C = (1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0)
_A = (
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_E = (-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40)
_ORDER = 5

RTOL = 1e-12
ATOL = (1e-15, 1e-15, 1e-15)
_MAX_SUBSTEPS = 200_000


class MaglevPlant(PlantModel):
    """Nonlinear MBSS plant (eq. 9) with a magnet-face stop at ``y_min``."""

    description = "Magnetic ball suspension system, nonlinear model of eq. (9)"
    STEP_COST = 2.0  # an adaptive Dormand-Prince integration per step
    NATIVE_MODEL = "MaglevPlant.c"
    VARIABLES = PLANT_IO_VARIABLES + PHYSICAL_VARIABLES + START_VARIABLES + (
        Var("rtol", PARAMETER, "1", "Relative error tolerance of the internal integrator", RTOL),
        FORCE_INPUT,
    )
    STATE = PlantModel.STATE + ("h_sub",)

    def __init__(self, **kwargs):
        self.h_sub = 0.0
        super().__init__(**kwargs)

    def initialise_model(self) -> None:
        self.require_finite("rtol")
        if not 1e-15 <= self.rtol <= 1e-3:
            raise ValueError(f"rtol must be within [1e-15, 1e-3], got {self.rtol!r}")
        self.h_sub = 0.0

    # -- the equations ----------------------------------------------------------------------------

    def f(self, y, v, i, e):
        """Eq. (9) with the voltage and the force held; returns ``(y', v', i')``."""
        # + f_d / M: adding 0.0 leaves every value bit-identical when there is no disturbance
        return (v, self.g - self.K * i * i / (self.M * y * y) + self.accel_d,
                (y / self.L) * (e - self.R * i))

    def contact_current_ode(self, e):
        a = -self.R * self.y_min / self.L
        return a, self.y_min * e / self.L

    def release_interval(self):
        weight = self.M * self.g + self.f_d  # net downward force at zero current [N]
        if weight <= 0.0:  # pushed onto the face even without current: never released
            return math.inf, -math.inf
        i_release = self.y_min * math.sqrt(weight / self.K)
        return -i_release, i_release

    # -- the integrator ---------------------------------------------------------------------------

    def dp45(self, x, k1, h, e):
        """One Dormand-Prince step of size ``h`` from ``x`` with first stage ``k1``.

        Returns ``(x_new, k7, err)``: the 5th-order solution, its derivative (FSAL), and the
        error estimate per component.  This is the plant's hot path, so the stages of the
        tableau (_A, _E) and eq. (9) are written out over the three components in plain floats,
        term by term in the tableau's order (tests check it against the tableau bit for bit).
        """
        g, K, M, L, R, ad = self.g, self.K, self.M, self.L, self.R, self.accel_d
        (y0, v0, i0), (k1y, k1v, k1i) = x, k1
        y, v, i = y0 + h * (1 / 5 * k1y), v0 + h * (1 / 5 * k1v), i0 + h * (1 / 5 * k1i)
        k2y, k2v, k2i = v, g - K * i * i / (M * y * y) + ad, (y / L) * (e - R * i)
        y = y0 + h * (3 / 40 * k1y + 9 / 40 * k2y)
        v = v0 + h * (3 / 40 * k1v + 9 / 40 * k2v)
        i = i0 + h * (3 / 40 * k1i + 9 / 40 * k2i)
        k3y, k3v, k3i = v, g - K * i * i / (M * y * y) + ad, (y / L) * (e - R * i)
        y = y0 + h * (44 / 45 * k1y - 56 / 15 * k2y + 32 / 9 * k3y)
        v = v0 + h * (44 / 45 * k1v - 56 / 15 * k2v + 32 / 9 * k3v)
        i = i0 + h * (44 / 45 * k1i - 56 / 15 * k2i + 32 / 9 * k3i)
        k4y, k4v, k4i = v, g - K * i * i / (M * y * y) + ad, (y / L) * (e - R * i)
        y = y0 + h * (19372 / 6561 * k1y - 25360 / 2187 * k2y + 64448 / 6561 * k3y
                      - 212 / 729 * k4y)
        v = v0 + h * (19372 / 6561 * k1v - 25360 / 2187 * k2v + 64448 / 6561 * k3v
                      - 212 / 729 * k4v)
        i = i0 + h * (19372 / 6561 * k1i - 25360 / 2187 * k2i + 64448 / 6561 * k3i
                      - 212 / 729 * k4i)
        k5y, k5v, k5i = v, g - K * i * i / (M * y * y) + ad, (y / L) * (e - R * i)
        y = y0 + h * (9017 / 3168 * k1y - 355 / 33 * k2y + 46732 / 5247 * k3y + 49 / 176 * k4y
                      - 5103 / 18656 * k5y)
        v = v0 + h * (9017 / 3168 * k1v - 355 / 33 * k2v + 46732 / 5247 * k3v + 49 / 176 * k4v
                      - 5103 / 18656 * k5v)
        i = i0 + h * (9017 / 3168 * k1i - 355 / 33 * k2i + 46732 / 5247 * k3i + 49 / 176 * k4i
                      - 5103 / 18656 * k5i)
        k6y, k6v, k6i = v, g - K * i * i / (M * y * y) + ad, (y / L) * (e - R * i)
        # the last row of _A is the 5th-order weights (its k2 weight is 0): the new state
        y = y0 + h * (35 / 384 * k1y + 500 / 1113 * k3y + 125 / 192 * k4y - 2187 / 6784 * k5y
                      + 11 / 84 * k6y)
        v = v0 + h * (35 / 384 * k1v + 500 / 1113 * k3v + 125 / 192 * k4v - 2187 / 6784 * k5v
                      + 11 / 84 * k6v)
        i = i0 + h * (35 / 384 * k1i + 500 / 1113 * k3i + 125 / 192 * k4i - 2187 / 6784 * k5i
                      + 11 / 84 * k6i)
        k7y, k7v, k7i = v, g - K * i * i / (M * y * y) + ad, (y / L) * (e - R * i)
        return (y, v, i), (k7y, k7v, k7i), (
            h * (-71 / 57600 * k1y + 71 / 16695 * k3y - 71 / 1920 * k4y + 17253 / 339200 * k5y
                 - 22 / 525 * k6y + 1 / 40 * k7y),
            h * (-71 / 57600 * k1v + 71 / 16695 * k3v - 71 / 1920 * k4v + 17253 / 339200 * k5v
                 - 22 / 525 * k6v + 1 / 40 * k7v),
            h * (-71 / 57600 * k1i + 71 / 16695 * k3i - 71 / 1920 * k4i + 17253 / 339200 * k5i
                 - 22 / 525 * k6i + 1 / 40 * k7i))

    def free_flight(self, x, e, tau_max):
        """Integrate with error control over ``tau_max`` or until ``y`` falls below ``y_min``."""
        t, rtol, (atol_y, atol_v, atol_i), y_min = 0.0, self.rtol, ATOL, self.y_min
        h = self.h_sub if self.h_sub > 0.0 else min(tau_max, 1e-3)
        k1 = self.f(x[0], x[1], x[2], e)
        for _ in range(_MAX_SUBSTEPS):
            left = tau_max - t
            if left <= 0.0:
                return x, tau_max, False
            last = h >= left
            hs = left if last else h
            x_new, k7, (err_y, err_v, err_i) = self.dp45(x, k1, hs, e)
            norm = max(abs(err_y) / (atol_y + rtol * max(abs(x[0]), abs(x_new[0]))),
                       abs(err_v) / (atol_v + rtol * max(abs(x[1]), abs(x_new[1]))),
                       abs(err_i) / (atol_i + rtol * max(abs(x[2]), abs(x_new[2]))))
            if not math.isfinite(norm):
                norm = math.inf
            factor = 5.0 if norm == 0.0 else min(5.0, max(0.2, 0.9 * norm ** (-1 / _ORDER)))
            if norm > 1.0:
                h = hs * min(factor, 0.5)
                if h < 1e-14 * max(1.0, abs(tau_max)):
                    raise ValueError(f"integration failed: step size underflow at state {x}")
                continue
            if x_new[0] < y_min:
                def state_after(s, x=x, k1=k1):
                    return self.dp45(x, k1, s, e)[0] if s else x

                tau, x_hit = locate_contact(state_after, hs, y_min)
                self.h_sub = h
                return x_hit, t + tau, True
            x, k1, t = x_new, k7, (tau_max if last else t + hs)
            if not last or hs >= h:
                h = hs * factor
            self.h_sub = h
        raise ValueError(f"integration failed: more than {_MAX_SUBSTEPS} substeps in one step")
