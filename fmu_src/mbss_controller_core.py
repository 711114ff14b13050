"""What the three controller FMUs share: operating point, physical parameters, voltage limits,
the plant matrices their design uses, and the output law

    e = clip(e_op + K1 (y - y_op) + K2 v + K3 (i - i_op), e_min, e_max)

(the paper's convention ``u = K x``).  Gains are computed when initialisation ends, from the
parameters then in force, so a user who changes poles or weights in any tool gets the matching
design.
"""

from __future__ import annotations

import math

import mbss_design
import numpy as np
from mbss_fmi_states import Status
from mbss_fmu_base import (
    CALCULATED,
    INPUT,
    OPERATING_POINT_VARIABLES,
    OUTPUT,
    PARAMETER,
    MbssModel,
    Var,
)

__all__ = ["ControllerModel", "StateFeedbackModel", "COMMON_VARIABLES", "STATE_INPUTS",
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
    Var("limit_voltage", PARAMETER, "",
        "True: the voltage command is clipped to [e_min, e_max]; false (the default): no limit",
        False, kind="Boolean"),
    Var("e_min", PARAMETER, "V", "Lower voltage limit (used when limit_voltage = true)", 0.0),
    Var("e_max", PARAMETER, "V", "Upper voltage limit (used when limit_voltage = true)", 24.0),
)
_GAIN_UNITS = ("V/m", "V.s/m", "V/A")
_INF = math.inf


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


class ControllerModel(MbssModel):
    """Controller base: the design is done by ``design()`` at the end of initialisation."""

    ROLE = "controller"
    DESIGN = "operating_point"
    STATE = ("gain",)
    GAIN_SIZE = 3  # entries of ``gain`` (K1..K3; a servo adds Kz)
    DESIGN_INPUTS: tuple[str, ...] = ()  # inputs whose value when initialisation ends designs

    def __init__(self, **kwargs):
        self.gain = (0.0,) * self.GAIN_SIZE
        self.parameter_names = (*(v.name for v in self.VARIABLES if v.causality == PARAMETER),
                                *self.DESIGN_INPUTS)
        self.designed_for = None  # the parameters of the last design before initialisation
        super().__init__(**kwargs)
        self.current_gain()  # the defaults' design: what the outputs read until parameters change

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
        (a master may read outputs and calculated parameters in initialisation mode).  NaN when
        the parameters admit no design (it is reported at exitInitializationMode)."""
        if not self.initialised:
            # pythonfmu reads every variable while registering it and masters read outputs in
            # initialisation mode: design again only when a parameter (or a DESIGN_INPUTS
            # input) changed
            given = tuple(getattr(self, n) for n in self.parameter_names)
            if given != self.designed_for:
                self.designed_for = given
                try:
                    self.designed()
                except Exception:  # noqa: BLE001 - reported at exitInitializationMode
                    self.no_design()
        return self.gain

    def designed(self) -> None:
        """``design()``, refusing gains that are not finite (parameters far out of range);
        numpy's floating-point warnings stay inside (the host's warning filters are its own)."""
        with np.errstate(all="ignore"):
            self.design()
        gains = (*self.gain, *getattr(self, "observer_gain", ()))
        if not all(math.isfinite(g) for g in gains):
            raise ValueError(f"the design gives gains that are not finite ({gains}): the "
                             "parameters are out of range")

    def state_restored(self) -> None:
        self.designed_for = None  # the restored parameters: design again when read

    def no_design(self) -> None:
        """The calculated parameters of a failed design: NaN (a subclass adds its own)."""
        self.gain = (math.nan,) * self.GAIN_SIZE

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
        self.designed()
        self.warn_unused("limit_voltage", True, ("e_min", "e_max"))

    def initialisation_failed(self) -> str:
        self.no_design()
        names = [v.name for v in self.VARIABLES if v.causality == CALCULATED]
        return f"; without a design the calculated parameters {', '.join(names)} are not a number"

    def warn_unused(self, switch: str, used_when: bool, names: tuple[str, ...]) -> None:
        """Warn about parameters set away from their defaults that ``switch`` leaves unused."""
        if bool(getattr(self, switch)) == used_when:
            return
        defaults = {v.name: v.start for v in self.VARIABLES}
        unused = [n for n in names if getattr(self, n) != defaults[n]]
        if unused:
            self.log(f"{', '.join(unused)}: set but not used, because {switch} = "
                     f"{str(not used_when).lower()}", Status.warning)

    def control(self, dy, dv, di):
        """The output law for state deviations ``(dy, dv, di)`` (the output ``e``)."""
        e = self.voltage(dy, dv, di)
        return e if -math.inf < e < math.inf else self.finite_output("e", e)

    def voltage(self, dy, dv, di):
        """``e`` for state deviations ``(dy, dv, di)``, as computed (it may not be finite)."""
        k1, k2, k3 = self.gain if self.initialised else self.current_gain()
        e = self.e_op + k1 * dy + k2 * dv + k3 * di
        return self.clip(e) if self.limit_voltage else e

    def clip(self, e):
        """``e`` within ``[e_min, e_max]``; the comparison first, as it is read every step."""
        if self.e_min <= e <= self.e_max:
            return e
        return min(max(e, self.e_min), self.e_max)  # (also a NaN e, which passes through)

    def design(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class StateFeedbackModel(ControllerModel):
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
        e = self.e_op + k1 * (self.y - self.y_op) + k2 * self.v + k3 * (self.i - self.i_op)
        if self.limit_voltage:
            e = self.clip(e)
        return e if -_INF < e < _INF else self.finite_output("e", e)

    def step(self, t: float, h: float) -> None:
        # The inputs arrive as floats (set_real converts); a finite sum means each is finite.
        if not -_INF < self.y + self.v + self.i < _INF:
            self.require_finite("y", "v", "i")
