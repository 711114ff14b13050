"""The co-simulation state machine of an MBSS slave, which neither pythonfmu 0.7.0 (FMI 2.0) nor
pythonfmu3 0.3.4 (FMI 3.0) keeps: one machine for both FMI front ends.

The FMI 2 and FMI 3 co-simulation states the slave passes through are the same (instantiated,
initialization mode, stepping, terminated; fmi3 adds event and reconfiguration modes, which the
MBSS FMUs do not use), so the calls are named with the front end's prefix ``FMI`` ("fmi2" or
"fmi3"); the text below names the FMI 2 calls.  Nothing here imports either package: the log
status is :class:`Status`, whose values are those of ``fmi2Status`` and ``fmi3Status`` alike.

No exception ever escapes a callback.  pythonfmu 0.7.0 returns fmi2Fatal for an escaping Python
exception (the instance is then unusable), fmi2Discard for a falsy ``do_step`` and fmi2OK for
everything else; it forwards the log messages only while debug logging is on (``loggingOn`` /
``fmi2SetDebugLogging``), whatever their status (pythonfmu3 forwards all of them; the FMI 3 front
end sends them as debug messages so that it does so only with logging on).  An error the host's
logger does not receive is written to standard error, once (:mod:`mbss_host_log`).  pythonfmu
cannot return fmi2Error (pythonfmu3 likewise fmi3Error, outside fmi3DoStep): a Python exception
escaping a callback makes both release the slave's Python objects and return fmi2Fatal /
fmi3Fatal, after which the instance is unusable and freeing it releases them again.  They track
no FMI state: the slave does (``phase``), and

* a call the FMI 2 state machine forbids now, or one with a bad argument, is *refused*: it
  changes nothing and logs, with status ``fmi2Error``, the call with its own arguments and the
  reason ("fmi2DoStep at t = 0.0 s with step_size = 0.0 s refused: step_size must be ...");
* a refused call (setupExperiment, enter/exitInitializationMode, doStep, terminate) and a failure
  (``exitInitializationMode`` finds an impossible design or a bad start value, ``doStep`` a
  non-finite input or a diverging integration) put the instance in the *error state*
  (``failure``, FMI 2's "error"): every later fmi2DoStep returns fmi2Discard (pythonfmu also
  reports fmi2Terminated = true) and logs its own arguments and the first cause.  fmi2Reset
  (pythonfmu builds a fresh slave) or fmi2SetFMUstate with a state saved before leave it;
* an output that cannot be computed as a finite number reads 0.0 and logs why, so no output is
  ever non-finite with status fmi2OK.
"""

from __future__ import annotations

import math
from enum import IntEnum

__all__ = ["INITIALISATION", "INSTANTIATED", "STEPPING", "TERMINATED", "FmiStateMachine", "Status",
           "reason", "step_call"]


class Status(IntEnum):
    """The status of a log message: the values of ``fmi2Status`` and of ``fmi3Status``."""

    ok = 0
    warning = 1
    discard = 2
    error = 3
    fatal = 4


_INF = math.inf

# The FMI 2 co-simulation states (``FmiStateMachine.phase``); the error state is ``failure`` being
# set, in any of them.
INSTANTIATED = "instantiated"
INITIALISATION = "initialization mode"
STEPPING = "initialized"  # stepComplete: doStep allowed
TERMINATED = "terminated"


class FmiStateMachine:
    """Mixin of :class:`mbss_fmu_base.MbssModel`: the calls that change the FMI state.

    (The name is the FMI 2 one it had first; the FMI 3 front end runs the same machine.)
    The front end sets ``FMI``, the prefix of the calls in the messages, ``SETUP_CALL``, the
    call that ``setup_experiment`` answers, and ``DISCARDED``, what a discarded ``do_step``
    returns to its package (FMI 2: False; FMI 3: fmi3Discard with terminateSimulation).
    The slave sets ``failure = ""``, ``initialised = False``, ``phase = INSTANTIATED``, ``time``
    and ``bad_outputs = set()`` when it is made, and implements ``initialise()`` and ``step()``.
    """

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment; returns True when accepted (a subclass then does its part)."""
        call = f"{self.SETUP_CALL}(startTime={start_time!r})"
        if self.refused(call, (INSTANTIATED,)) or self.refused_if(
                not math.isfinite(start_time), call, "startTime must be finite"):
            return False
        self.start_time = float(start_time)
        return True

    def enter_initialization_mode(self):
        if not self.refused(f"{self.FMI}EnterInitializationMode", (INSTANTIATED,)):
            self.phase = INITIALISATION

    def exit_initialization_mode(self):
        if self.refused(f"{self.FMI}ExitInitializationMode", (INITIALISATION,)):
            return
        try:
            self.initialise()
        except Exception as exc:  # noqa: BLE001 - nothing may escape into pythonfmu
            note = self.initialisation_failed()
            self.fail(f"exitInitializationMode: {reason(exc)}{note}")
        self.initialised = True
        self.phase = STEPPING

    def terminate(self):
        if not self.refused(f"{self.FMI}Terminate", (STEPPING,), error_state_ok=True):
            self.phase = TERMINATED

    def do_step(self, current_time, step_size):
        # the usual case is checked first, without formatting anything
        if (self.failure or self.phase != STEPPING or not 0.0 < step_size < _INF
                or not -_INF < current_time < _INF):
            return self._refuse_step(current_time, step_size)
        try:
            self.step(float(current_time), float(step_size))
            self.time = current_time + step_size  # the end of the step (FMI 3's ``time``)
            return True
        except Exception as exc:  # noqa: BLE001
            self.fail(f"{step_call(current_time, step_size, self.FMI)}: {reason(exc)}")
            return self.DISCARDED

    def _refuse_step(self, t, h):
        call = step_call(t, h, self.FMI)
        if not self.refused(call, (STEPPING,)):
            why = ("step_size must be positive and finite" if not 0.0 < h < math.inf
                   else "currentCommunicationPoint must be finite")
            self.refused_if(True, call, why)
        return self.DISCARDED

    def refused(self, call: str, phases: tuple[str, ...], *, error_state_ok=False) -> bool:
        """Refuse ``call`` (log, enter the error state) unless the FMU is in one of ``phases``
        and, unless ``error_state_ok``, not in the error state; returns True when refused."""
        if self.failure and not error_state_ok:
            why = (f"the instance is in the error state since {self.failure}; {self.FMI}Reset "
                   f"(or {self.FMI}SetFMUstate with a state saved before) continues")
        elif self.phase not in phases:
            why = f"not allowed in the state {self.phase!r} (allowed in: {', '.join(phases)})"
        else:
            return False
        message = f"{call} refused: {why}"
        # (a refusal for the error state repeats its first cause: one key, one stderr line)
        self.log(message, Status.error, key=("failure", self.failure or message))
        if not self.failure:
            self.failure = message
        return True

    def refused_if(self, condition: bool, call: str, why: str) -> bool:
        """Refuse ``call`` for a bad argument (``why``) when ``condition`` holds."""
        if condition:
            self.fail(f"{call} refused: {why}")
        return condition

    def fail(self, message: str) -> None:
        """Enter the error state: log with status error; every later doStep is discarded."""
        if not self.failure:
            self.failure = message
        self.log(message, Status.error, key=("failure", message))

    def finite_output(self, name: str, value: float) -> float:
        """``value`` if finite; else 0.0, the reason logged (once per output)."""
        if math.isfinite(value):
            return value
        if name not in self.bad_outputs:
            self.bad_outputs.add(name)
            cause = f" (the error state since {self.failure})" if self.failure else ""
            self.log(f"{name}: the output is not a finite number ({value!r}) with the parameters "
                     f"and inputs as set{cause}; it reads 0.0", Status.error,
                     key=("failure", self.failure) if self.failure else None)
        return 0.0

    @property
    def stepping(self) -> bool:
        """Initialised and not in the error state: the state a doStep may advance."""
        return self.initialised and not self.failure

    def initialisation_failed(self) -> str:
        """Hook: ``initialise()`` raised; returns a note for the message (default: nothing)."""
        return ""

    # -- to implement --------------------------------------------------------------------------

    def initialise(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def step(self, t: float, h: float) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


def step_call(t, h, fmi="fmi2") -> str:
    return f"{fmi}DoStep at t = {t!r} s with step_size = {h!r} s"


def reason(exc: BaseException) -> str:
    text = str(exc)
    return text if isinstance(exc, ValueError) and text else f"{type(exc).__name__}: {text}"
