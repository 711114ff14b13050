"""MaglevObserverController: full-order observer + state feedback of sec. III.b, as an FMU.

    z' = (A + G C) z + B du - G dy,   z = x_hat - x_op,  dy = y - y_op,  du = e - e_op   (eq. 32)
    e  = clip(e_op + K z, e_min, e_max)

Only the gap ``y`` is measured.  The output depends on the estimate only (no direct
feedthrough).  Over a communication step the measured ``y`` and the voltage actually applied (the
output after the limits) are held, and the estimate is advanced exactly:
``[Fd Hd; 0 I] = expm([[A + G C, [B, -G]], [0, 0]] h)``, cached per step size.  Defaults: the
controller poles p and the observer poles q are both -5, -10, -20 (the paper's "apply steps
i-iii"), giving G = [-33.8, -605.73, 28.32] with the paper matrices.
"""

from __future__ import annotations

import math

import mbss_design
import numpy as np
from mbss_controller_core import COMMON_VARIABLES, ControllerModel, gain_variables, pole_variables
from mbss_fmu_base import CALCULATED, INPUT, OUTPUT, PARAMETER, Var


class MaglevObserverController(ControllerModel):
    """Luenberger observer on y with state feedback on the estimate (paper sec. III.b)."""

    description = "MBSS full-order observer + state feedback (sec. III.b), measures y only"
    NATIVE_MODEL = "MaglevObserverController.c"
    VARIABLES = (
        Var("y", INPUT, "m", "Measured gap", 0.06),
        Var("e", OUTPUT, "V", "Coil voltage command (from the estimate)"),
        Var("y_hat", OUTPUT, "m", "Estimated gap"),
        Var("v_hat", OUTPUT, "m/s", "Estimated velocity"),
        Var("i_hat", OUTPUT, "A", "Estimated coil current"),
    ) + pole_variables("p", "closed-loop") + pole_variables("q", "observer") + (
        Var("estimate_from_operating_point", PARAMETER, "",
            "True (the default): the gap and current estimates start at the operating point "
            "y_op, i_op; false: at y_hat_start, i_hat_start", True, kind="Boolean"),
        Var("y_hat_start", PARAMETER, "m",
            "Initial gap estimate (used when estimate_from_operating_point = false)", 0.06),
        Var("v_hat_start", PARAMETER, "m/s", "Initial velocity estimate", 0.0),
        Var("i_hat_start", PARAMETER, "A",
            "Initial current estimate (used when estimate_from_operating_point = false)", 0.8),
    ) + COMMON_VARIABLES + gain_variables("pole placement") + tuple(
        Var(f"G{j + 1}", CALCULATED, unit, f"Observer gain on the output error, row {j + 1} "
            "(eq. 32 convention: x_hat' = (A + G C) x_hat + B u - G y)")
        for j, unit in enumerate(("1/s", "1/s2", "A/(m.s)"))
    )
    STATE = ControllerModel.STATE + ("z", "observer_gain")

    def __init__(self, **kwargs):
        self.z = (0.0, 0.0, 0.0)
        self.observer_gain = (0.0, 0.0, 0.0)
        self.zoh = None
        super().__init__(**kwargs)

    @property
    def G1(self):
        return self.current_observer_gain()[0]

    @property
    def G2(self):
        return self.current_observer_gain()[1]

    @property
    def G3(self):
        return self.current_observer_gain()[2]

    def current_observer_gain(self):
        self.current_gain()  # before initialisation ends: redesign from the parameters now
        return self.observer_gain

    @property
    def estimate(self):
        """The deviation estimate z; before initialisation ends, from the start parameters."""
        return self.z if self.initialised else self.start_estimate()

    @property
    def y_hat(self):
        return self.finite_output("y_hat", self.y_op + self.estimate[0])

    @property
    def v_hat(self):
        return self.finite_output("v_hat", self.estimate[1])

    @property
    def i_hat(self):
        return self.finite_output("i_hat", self.i_op + self.estimate[2])

    @property
    def e(self):
        return self.control(*self.estimate)

    def start_estimate(self):
        """z at the start: the operating point, or the start parameters (the switch)."""
        if self.estimate_from_operating_point:
            return (0.0, float(self.v_hat_start), 0.0)
        return (self.y_hat_start - self.y_op, float(self.v_hat_start), self.i_hat_start - self.i_op)

    def design(self) -> None:
        A, B, C = self.plant_matrices()
        k = mbss_design.place_gain(A, B, (self.p1, self.p2, self.p3))
        g = mbss_design.observer_gain(A, C, (self.q1, self.q2, self.q3))
        self.gain = tuple(float(x) for x in k)
        self.observer_gain = tuple(float(x) for x in g)
        G = np.array(self.observer_gain)
        # z' = (A + G C) z + [B, -G] [du, dy]
        self.zoh = mbss_design.HeldInputZOH(A + np.outer(G, C.reshape(3)),
                                            np.column_stack([B.reshape(3), -G]))

    def no_design(self) -> None:
        super().no_design()
        self.observer_gain = (math.nan, math.nan, math.nan)

    def initialise(self) -> None:
        super().initialise()
        self.require_finite("y_hat_start", "v_hat_start", "i_hat_start", "y")
        self.warn_unused("estimate_from_operating_point", False, ("y_hat_start", "i_hat_start"))
        self.z = self.start_estimate()

    def state_restored(self) -> None:
        super().state_restored()
        if self.stepping:  # before initialisation ends, exitInitializationMode designs
            self.design()

    def step(self, t: float, h: float) -> None:
        y = float(self.y)
        if not math.isfinite(y):
            raise ValueError(f"y must be a finite measurement, got {y!r}")
        e = self.voltage(*self.z)  # the voltage applied over the step
        if not math.isfinite(e):
            raise ValueError(f"e is not a finite voltage ({e!r}) with the estimate {self.z}")
        du, dy = e - self.e_op, y - self.y_op
        (f0, f1, f2), (h0, h1, h2) = self.zoh(h)
        z = self.z
        z = (f0[0] * z[0] + f0[1] * z[1] + f0[2] * z[2] + h0[0] * du + h0[1] * dy,
             f1[0] * z[0] + f1[1] * z[1] + f1[2] * z[2] + h1[0] * du + h1[1] * dy,
             f2[0] * z[0] + f2[1] * z[1] + f2[2] * z[2] + h2[0] * du + h2[1] * dy)
        if not math.isfinite(z[0] + z[1] + z[2]):  # one check: NaN and inf propagate to the sum
            raise ValueError(f"the estimate became non-finite: {z}")
        self.z = z
