"""What the nonlinear and the linearised plant FMUs share: interface, magnet-face contact.

The ball moves freely while ``y > y_min``.  When it reaches the magnet face ``y = y_min`` it
is held there (an inelastic stop: ``v`` becomes 0, ``contact`` becomes true, a warning is
logged) for as long as the magnet pulls harder than gravity; the coil current keeps evolving
with the gap frozen at ``y_min``.  The current obeys a scalar linear ODE ``i' = a i + b``
during contact in both plants, so the contact phase and the release instant are closed forms.

Subclasses implement the free flight (``free_flight``), the contact-phase current ODE
(``contact_current_ode``) and the range of currents for which the net force points away from
the magnet (``release_interval``).
"""

from __future__ import annotations

import math

from mbss_fmi_states import Status
from mbss_fmu_base import INPUT, OUTPUT, PARAMETER, MbssModel, Var

__all__ = ["PlantModel", "FORCE_INPUT", "PHYSICAL_VARIABLES", "PLANT_IO_VARIABLES",
           "START_VARIABLES",
           "contact_phase", "hold_current", "locate_contact"]

PLANT_IO_VARIABLES = (
    Var("e", INPUT, "V", "Coil voltage, held over the communication step", 8.0),
    Var("y", OUTPUT, "m", "Gap between magnet face reference and ball (positive downward)"),
    Var("v", OUTPUT, "m/s", "Ball velocity (positive downward)"),
    Var("i", OUTPUT, "A", "Coil current"),
    Var("contact", OUTPUT, "", "True while the ball is held at the magnet face y = y_min",
        kind="Boolean"),
)
#: The disturbance force, last in both plants' tables (the older variables keep their order).
FORCE_INPUT = Var("f_d", INPUT, "N", "External force on the ball, positive downward (a "
                  "disturbance), held over the communication step", 0.0)
PHYSICAL_VARIABLES = (
    Var("M", PARAMETER, "kg", "Ball mass", 0.2),
    Var("K", PARAMETER, "N.m2/A2", "Magnet force constant: F = K i^2 / y^2", 0.01),
    Var("R", PARAMETER, "Ohm", "Coil resistance", 10.0),
    Var("L", PARAMETER, "H", "Coil inductance constant: inductance L / y (eq. 5)", 0.5),
    Var("g", PARAMETER, "m/s2", "Gravitational acceleration", 9.8),
)
START_VARIABLES = (
    Var("y_start", PARAMETER, "m", "Initial gap", 0.06),
    Var("v_start", PARAMETER, "m/s", "Initial velocity", 0.0),
    Var("i_start", PARAMETER, "A", "Initial coil current", 0.8),
    Var("y_min", PARAMETER, "m", "Magnet-face position: the smallest gap the ball can reach",
        0.005),
)

_INF = math.inf
_MAX_PHASES = 64  # contact/free switches within one communication step before holding contact


def _read_state(plant):
    """``(y, v, i)`` of ``plant``, as its output properties give them."""
    return plant.x if plant.initialised else (plant.y, plant.v, plant.i)


def contact_phase(i0, a, b, lo, hi, tau_max):
    """Advance ``i' = a i + b`` from ``i0`` for at most ``tau_max`` seconds while ``i`` stays
    outside ``[lo, hi]`` (the currents at which the ball leaves the magnet face).

    Returns ``(i, tau)``: the current when it enters ``[lo, hi]`` and the time it took, or the
    current at ``tau_max`` and ``tau_max`` if it does not enter in time.
    """
    if lo <= i0 <= hi:
        return i0, 0.0
    target = hi if i0 > hi else lo
    if not math.isfinite(target):
        return hold_current(i0, a, b, tau_max), tau_max
    if a == 0.0:
        tau = (target - i0) / b if b != 0.0 else math.inf
        if tau < 0:
            tau = math.inf
    else:
        i_inf = -b / a
        ratio = (target - i_inf) / (i0 - i_inf) if i0 != i_inf else -1.0
        if ratio <= 0.0:
            tau = math.inf
        else:
            tau = math.log(ratio) / a
            if tau < 0:
                tau = math.inf
    if tau >= tau_max:
        return hold_current(i0, a, b, tau_max), tau_max
    return target, tau


def locate_contact(state_after, tau_max, y_min):
    """Bisect ``[0, tau_max]`` for the instant the gap falls to ``y_min``.

    ``state_after(tau)`` is the free-flight state ``tau`` seconds into the interval, with
    ``state_after(0)[0] >= y_min > state_after(tau_max)[0]``.  Returns ``(tau, x)``: the last
    instant found with the gap still at or above ``y_min`` (to 1e-15 of ``tau_max``), and the
    state there.
    """
    lo, hi, x_hit = 0.0, tau_max, state_after(0.0)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        x_mid = state_after(mid)
        if x_mid[0] < y_min:
            hi = mid
        else:
            lo, x_hit = mid, x_mid
        if hi - lo <= 1e-15 * tau_max:
            break
    return lo, x_hit


def hold_current(i0, a, b, tau):
    """The exact solution of ``i' = a i + b`` after ``tau`` seconds from ``i0``."""
    if a == 0.0:
        return i0 + b * tau
    i_inf = -b / a
    return i_inf + (i0 - i_inf) * math.exp(a * tau)


class PlantModel(MbssModel):
    """Plant base: start values, contact handling, the communication step."""

    ROLE = "plant"
    STATE = ("x", "in_contact", "time")

    def __init__(self, **kwargs):
        self.x = (0.06, 0.0, 0.8)
        self.in_contact = False
        self.time = 0.0
        self.accel_d = 0.0  # f_d / M [m/s2] of the step being taken
        super().__init__(**kwargs)
        self.x = (self.y_start, self.v_start, self.i_start)

    # Outputs read the state directly: a plant has no direct feedthrough.  Before
    # initialisation ends they report the start values as set (masters such as libcosim and
    # Ecos exchange values in initialisation mode; InitialUnknowns says y depends on y_start).
    # After initialisation the state is finite (a step that would make it not is refused).
    @property
    def y(self):
        return self.x[0] if self.initialised else self.finite_output("y", self.y_start)

    @property
    def v(self):
        return self.x[1] if self.initialised else self.finite_output("v", self.v_start)

    @property
    def i(self):
        return self.x[2] if self.initialised else self.finite_output("i", self.i_start)

    @property
    def contact(self):
        return self.in_contact

    def fast_getter(self, names):
        if names == ("y", "v", "i"):  # what a master reads at every step: the state itself
            return _read_state
        return super().fast_getter(names)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        accepted = super().setup_experiment(start_time, stop_time, tolerance)
        if accepted:
            self.time = self.start_time
        return accepted

    def initialise(self) -> None:
        self.require_finite("M", "K", "R", "L", "g", "y_start", "v_start", "i_start", "y_min",
                            "e", "f_d")
        for name in ("M", "K", "R", "L", "g"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.y_min <= 0:
            raise ValueError(f"y_min must be > 0 (the magnet face), got {self.y_min!r}")
        if self.y_start < self.y_min:
            raise ValueError(f"y_start must be >= y_min = {self.y_min!r}, got {self.y_start!r}")
        self.initialise_model()
        self.x = (float(self.y_start), float(self.v_start), float(self.i_start))
        lo, hi = self.release_interval()
        self.in_contact = self.x[0] == self.y_min and not lo <= self.x[2] <= hi
        if self.in_contact:
            self.x = (self.y_min, 0.0, self.x[2])

    def step(self, t: float, h: float) -> None:
        e = float(self.e)
        if not -_INF < e < _INF:
            raise ValueError(f"e must be a finite voltage, got {e!r}")
        f_d = self.f_d
        if f_d.__class__ is not float or not -_INF < f_d < _INF:  # the usual case: one test
            self.require_finite("f_d")
        self.accel_d = f_d / self.M
        x, left, contact, phases = self.x, h, self.in_contact, _MAX_PHASES
        if not contact:  # the common case first: free flight, most often through the whole step
            x, tau, hit = self.free_flight(x, e, h)
            left, phases = h - tau, _MAX_PHASES - 1
            if hit:
                x, contact = self._reach_face(x, t + h - left), True
        if left > 0.0:
            x, contact = self._phases(x, e, left, contact, t + h, phases)
        # (a finite sum has no NaN or inf term; only then is the element-wise test needed)
        if not -_INF < x[0] + x[1] + x[2] < _INF and not all(math.isfinite(c) for c in x):
            raise ValueError(f"the state became non-finite: {x}")
        self.x, self.in_contact = x, contact
        self.time = t + h

    def _phases(self, x, e, left, contact, t_end, phases):
        """Contact and free-flight phases for the ``left`` seconds before ``t_end``, at most
        ``phases`` of them; returns ``(x, contact)`` at ``t_end``."""
        for _ in range(phases):
            if left <= 0.0:
                break
            if contact:
                a, b = self.contact_current_ode(e)
                lo, hi = self.release_interval()
                i, tau = contact_phase(x[2], a, b, lo, hi, left)
                x, left = (self.y_min, 0.0, i), left - tau
                contact = left <= 0.0
            else:
                x, tau, hit = self.free_flight(x, e, left)
                left -= tau
                if hit:
                    x, contact = self._reach_face(x, t_end - left), True
        else:
            # too many switches: the ball chatters at the face; hold it there for the remainder
            if left > 0.0:
                a, b = self.contact_current_ode(e)
                x, contact = (self.y_min, 0.0, hold_current(x[2], a, b, left)), True
        return x, contact

    def _reach_face(self, x, t_hit):
        """The state held at the magnet face from the free-flight state ``x`` at ``t_hit``."""
        self.log(f"contact: the ball reached the magnet face y_min = {self.y_min} m "
                 f"at t = {t_hit:.9g} s; it is held there while the magnet "
                 "pulls harder than gravity", Status.warning)
        return (self.y_min, 0.0, x[2])

    # -- to implement ---------------------------------------------------------------------------

    def initialise_model(self) -> None:
        """Validate model parameters and build caches (called before the state is set)."""

    def free_flight(self, x, e, tau_max):  # pragma: no cover - abstract
        """Advance ``x`` with ``e`` held for ``tau_max`` s or until ``y`` falls below ``y_min``.

        Returns ``(x, tau, hit)``.
        """
        raise NotImplementedError

    def contact_current_ode(self, e):  # pragma: no cover - abstract
        """``(a, b)`` of the current's ODE ``i' = a i + b`` while the gap is ``y_min``."""
        raise NotImplementedError

    def release_interval(self):  # pragma: no cover - abstract
        """``(lo, hi)``: the currents for which the net force at ``y_min`` is not toward the
        magnet."""
        raise NotImplementedError
