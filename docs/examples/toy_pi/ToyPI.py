"""ToyPI: a PI controller on the gap with velocity and current damping, gains given as parameters.

    z' = y - y_set,   e = e_op + k_p (y - y_set) + k_v v + k_c (i - i_op) + k_i z

An example of an FMU added from one source file (docs/add-an-fmu.md): no design, the four gains
are parameters (the defaults place the closed-loop poles of the linearised rig near -8, -12,
-20 and -4 /s), and the integral removes the steady offset that a wrong e_op (a model error)
leaves. Over a communication step the inputs are held, so ``z_{k+1} = z_k + h (y_k - y_set)``.
"""

from __future__ import annotations

import math

from mbss_controller_core import STATE_INPUTS
from mbss_fmu_base import OUTPUT, PARAMETER, MbssModel, Var


class ToyPI(MbssModel):
    """PI control of the gap, with damping from v and i."""

    description = "Toy PI controller of the gap (an example of an added FMU)"
    ROLE = "controller"
    STATE_FROM_INPUTS = "its integral z of y - y_set"
    DESIGN = None  # the gains are parameters: a [design] has nothing to set
    VARIABLES = STATE_INPUTS + (
        Var("e", OUTPUT, "V", "Coil voltage command", depends=("y", "v", "i")),
        Var("y_set", PARAMETER, "m", "Gap set point", 0.06),
        Var("i_op", PARAMETER, "A", "Current at the set point (the damping's reference)", 0.8),
        Var("e_op", PARAMETER, "V", "Voltage fed forward", 8.0),
        Var("k_p", PARAMETER, "V/m", "Proportional gain on y - y_set", 6350.0),
        Var("k_v", PARAMETER, "V.s/m", "Gain on the velocity v", 357.0),
        Var("k_c", PARAMETER, "V/A", "Gain on i - i_op", -357.0),
        Var("k_i", PARAMETER, "V/(m.s)", "Integral gain on z, the integral of y - y_set",
            2880.0),
    )
    STATE = ("z",)

    def __init__(self, **kwargs):
        self.z = 0.0
        super().__init__(**kwargs)

    def initialise(self) -> None:
        self.require_finite("y_set", "i_op", "e_op", "k_p", "k_v", "k_c", "k_i")
        self.z = 0.0

    @property
    def e(self):
        e = (self.e_op + self.k_p * (self.y - self.y_set) + self.k_v * self.v
             + self.k_c * (self.i - self.i_op) + self.k_i * self.z)
        return e if -math.inf < e < math.inf else self.finite_output("e", e)

    def step(self, t: float, h: float) -> None:
        self.require_finite("y", "v", "i")
        self.z = self.z + h * (self.y - self.y_set)
