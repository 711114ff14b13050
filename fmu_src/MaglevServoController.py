"""MaglevServoController: state feedback with integral action that holds the ball at a set point.

    z' = y - y_ref,   x_r = (y_ref, 0, i_r),   i_r = y_ref sqrt(M g / K),   e_r = R i_r
    e  = e_r + K1 (y - y_ref) + K2 v + K3 (i - i_r) + Kz z,   clipped to [e_min, e_max]

Beyond the paper: the gains come from LQR (default; Q = diag(Q1, Q2, Q3, Qz), Ru) or pole
placement (p1..p4) on the plant augmented with the integrator, linearised at the consistent
equilibrium of the start value of ``y_ref`` (or at y_op, i_op, e_op when
``consistent_operating_point = false``).  The equilibrium voltage of the current ``y_ref`` is fed
forward, and the integral removes the steady offset that any error in M, K, R, L or a constant
disturbance force leaves with the paper's regulators.  With ``limit_voltage = true`` the output
is clipped to [e_min, e_max] and the integrator stops while the output is saturated in the
direction the gap error would drive it further (anti-windup by conditional integration;
``anti_windup = false`` turns it off, for comparison).

Over a communication step the inputs are held (zero-order hold), so the integral is advanced
exactly: ``z_{k+1} = z_k + h (y_k - y_ref_k)``.  Defaults: LQR with
Q = diag(1e7, 1e5, 1e4, 1e8), Ru = 1, giving K = [12299.8, 699.8, -521.3, 10000.0] and
closed-loop poles -25.5 +- 17.4j, -9.6, -3.0 at y_ref = 0.06 m: of the weights tried (decades of
each), the ones that keep every closed-loop pole left of -1.9 /s when M is off by +-20 % and K
by -+20 % together, with the smallest overshoot of a set-point step (about 20 %); the velocity
weight damps it.  Pole placement (use_lqr = false): p = -5, -10, -20 (the paper's) and -3 for
the integrator, K = [5165.5, 279.2, -306.7, 1071.4], less robust (unstable for M +20 % with
K -20 %).
"""

from __future__ import annotations

import math

import mbss_design
import mbss_lqr
from mbss_controller_core import STATE_INPUTS, ControllerModel
from mbss_fmu_base import CALCULATED, INPUT, OUTPUT, PARAMETER, Var

_POLES = (-5.0, -10.0, -20.0, -3.0)


def _flag(name, description, start=True):
    return Var(name, PARAMETER, "", description, start, kind="Boolean")


class MaglevServoController(ControllerModel):
    """Servo controller: augmented state feedback with feedforward and anti-windup."""

    description = ("MBSS servo controller: state feedback + integral of the gap error, "
                   "set-point input y_ref")
    STATE_FROM_INPUTS = "its integral z of y - y_ref"
    DESIGN = "set_point"  # consistent_operating_point: at the equilibrium of y_ref
    NATIVE_MODEL = "MaglevServoController.c"
    DESIGN_INPUTS = ("y_ref",)  # the linearisation point follows y_ref's value (consistent_...)
    VARIABLES = STATE_INPUTS + (
        Var("y_ref", INPUT, "m", "Gap set point", 0.06),
        Var("e", OUTPUT, "V", "Coil voltage command", depends=("y", "v", "i", "y_ref")),
        _flag("use_lqr", "True: LQR with Q1..Qz, Ru; false: pole placement at p1..p4"),
        Var("Q1", PARAMETER, "V2/m2", "LQR weight on (y - y_ref)^2", 1e7),
        Var("Q2", PARAMETER, "V2.s2/m2", "LQR weight on v^2", 1e5),
        Var("Q3", PARAMETER, "V2/A2", "LQR weight on (i - i_r)^2", 1e4),
        Var("Qz", PARAMETER, "V2/(m2.s2)", "LQR weight on z^2 (z: integral of y - y_ref)",
            1e8),
        Var("Ru", PARAMETER, "1", "LQR input weight on (e - e_r)^2 (must be > 0)", 1.0),
    ) + tuple(
        Var(f"p{j + 1}", PARAMETER, "1/s", f"Desired closed-loop pole {j + 1} (real; when "
            "use_lqr = false)", pole) for j, pole in enumerate(_POLES)
    ) + (
        _flag("consistent_operating_point", "True: linearise at the equilibrium of the start "
              "value of y_ref; false: at y_op, i_op, e_op"),
        Var("y_op", PARAMETER, "m", "Linearisation gap (consistent_operating_point = false)",
            0.06),
        Var("i_op", PARAMETER, "A", "Linearisation current (consistent_operating_point = false)",
            0.84),
        Var("e_op", PARAMETER, "V", "Linearisation voltage (consistent_operating_point = false)",
            8.4),
        Var("M", PARAMETER, "kg", "Ball mass (model of the design and feedforward)", 0.2),
        Var("K", PARAMETER, "N.m2/A2", "Magnet force constant (model)", 0.01),
        Var("R", PARAMETER, "Ohm", "Coil resistance (model)", 10.0),
        Var("L", PARAMETER, "H", "Coil inductance constant (model)", 0.5),
        Var("g", PARAMETER, "m/s2", "Gravitational acceleration (model)", 9.8),
        _flag("limit_voltage", "True: clip e to [e_min, e_max] with anti-windup", False),
        Var("e_min", PARAMETER, "V", "Lower voltage limit (when limit_voltage = true)", 0.0),
        Var("e_max", PARAMETER, "V", "Upper voltage limit (when limit_voltage = true)", 24.0),
        _flag("anti_windup", "True: the integral stops while e is clipped and the gap error "
              "would push it further into the limit; false: it always integrates (windup)"),
    ) + tuple(
        Var(name, CALCULATED, unit, f"Servo gain on {what} (u = K x convention)")
        for name, unit, what in (("K1", "V/m", "y - y_ref"), ("K2", "V.s/m", "v"),
                                 ("K3", "V/A", "i - i_r"),
                                 ("Kz", "V/(m.s)", "the integral z of y - y_ref"))
    )
    STATE = ControllerModel.STATE + ("z",)
    GAIN_SIZE = 4  # K1, K2, K3, Kz

    def __init__(self, **kwargs):
        self.z = 0.0
        super().__init__(**kwargs)

    @property
    def Kz(self):
        return self.current_gain()[3]

    def physical(self):
        self.require_finite("M", "K", "R", "L", "g")
        p = mbss_design.PhysicalParameters(M=self.M, K=self.K, R=self.R, L=self.L, g=self.g)
        p.validate()
        return p

    def design(self) -> None:
        p = self.physical()
        if self.consistent_operating_point:
            op = mbss_design.consistent_operating_point(float(self.y_ref), p)
        else:
            self.require_finite("y_op", "i_op", "e_op")
            op = (self.y_op, self.i_op, self.e_op)
        A, B = mbss_design.linearise(*op, p)
        k = mbss_lqr.servo_gain(A, B, use_lqr=bool(self.use_lqr),
                                weights=(self.Q1, self.Q2, self.Q3, self.Qz), Ru=self.Ru,
                                poles=(self.p1, self.p2, self.p3, self.p4))
        self.gain = tuple(float(g) for g in k)

    def check_limits(self):
        if not self.limit_voltage:
            return
        self.require_finite("e_min", "e_max")
        if not self.e_min < self.e_max:
            raise ValueError(f"e_min must be < e_max, got e_min = {self.e_min!r}, "
                             f"e_max = {self.e_max!r}")

    def initialise(self) -> None:
        super().initialise()
        self.z = 0.0

    def unclipped(self):
        """The voltage before the limits [V], from the inputs as set now and the integral."""
        k1, k2, k3, kz = self.current_gain()
        # parameters out of range (K = 0, M g / K < 0) give no equilibrium: NaN, which the
        # output reports through finite_output like the other controllers
        ratio = self.M * self.g / self.K if self.K else math.nan
        sq = math.sqrt(ratio) if ratio >= 0 else math.nan
        y_ref = self.y_ref
        i_r = y_ref * sq
        return (self.R * i_r + k1 * (self.y - y_ref) + k2 * self.v + k3 * (self.i - i_r)
                + kz * self.z)

    @property
    def e(self):
        e = self.unclipped()
        if self.limit_voltage:
            e = min(max(e, self.e_min), self.e_max)
        return e if -math.inf < e < math.inf else self.finite_output("e", e)

    def step(self, t: float, h: float) -> None:
        self.require_finite("y", "v", "i", "y_ref")
        error = self.y - self.y_ref
        if self.limit_voltage and self.anti_windup:
            # integrating would push a saturated output further into its limit: hold z
            e, kz = self.unclipped(), self.gain[3]
            if (e > self.e_max and kz * error > 0) or (e < self.e_min and kz * error < 0):
                return
        self.z = self.z + h * error
