"""Property-based tests of the FMI 3.0 editions (pythonfmu3 and native) through fmpy.

The hypothesis state machine of tests/test_fuzz_fmu.py, on the FMI 3.0 co-simulation calls:
fmi3InstantiateCoSimulation (logging on or off), fmi3EnterInitializationMode(startTime) (FMI 3
has no setupExperiment), fmi3ExitInitializationMode, fmi3Get/SetFloat64 and fmi3Get/SetBoolean
of every variable with any value, fmi3DoStep with any step size, fmi3Terminate, fmi3Reset,
fmi3Get/SetFMUState. The expectations are the standard's (FMI 3.0 sec. 2.2 and 4.2) and the
CONTRACT's state machine, after every call:

* no call returns fmi3Fatal or raises anything but fmpy's FMICallException;
* a call the state machine forbids, or with a bad argument, is refused with fmi3Error and (with
  logging on) a message of status Error naming the call or the variable; with logging off the
  FMU calls no logMessage (sec. 2.3.1);
* every Float64 output reads a finite number; ``time`` reads startTime after
  fmi3EnterInitializationMode and the end of the last step after each fmi3DoStep;
* a successful fmi3DoStep reports no early return, no termination, lastSuccessfulTime = t + h.

An edition that cannot meet a clause yet says so in tests/fmi3_driver.py's ``DEVIATIONS``: the
fuzz accepts that edition's known behaviour there (and only there), and
tests/test_fmi3_standard.py asserts the clause on a short call sequence, ``xfail(strict=True)``
for the editions that deviate. Derandomized: the same sequences in every run; a final test runs
each FMU normally in the same process: it is not poisoned.
"""

from __future__ import annotations

import math
from collections import Counter

import pytest

from harness.registry import FMU_NAMES
from tests.fmi3_driver import (
    COUNTS,
    DEVIATIONS,
    DISCARD,
    EDITIONS,
    ERROR,
    INITIALISATION,
    INSTANTIATED,
    OK,
    STEPPING,
    TERMINATED,
    Driver,
    driver,
    edition_paths,
    started,
)
from tests.test_fuzz_fmu import STEP_SIZES, VALUES

hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies
stateful = pytest.importorskip("hypothesis.stateful")

EXAMPLES = 30  # per FMU and edition
STEPS = 30


@pytest.fixture(scope="module")
def fmi3_paths(built_fmus, tmp_path_factory):
    return edition_paths(built_fmus, tmp_path_factory)


class Calls(stateful.RuleBasedStateMachine):
    """The FMI 3.0 co-simulation state machine over one FMU (``d``: set by :func:`machine`)."""

    d: Driver

    def __init__(self):
        super().__init__()
        COUNTS["examples"] += 1
        self.s, self.live = self.d.slave, False
        self.phase, self.error, self.t, self.saved = INSTANTIATED, False, 0.0, None

    @stateful.initialize(logging_on=st.sampled_from([True, True, True, False]),
                         start=st.booleans())
    def instantiate(self, logging_on, start):
        """Instantiate; in half of the sequences also initialise, so that they get far."""
        assert self.d.instantiate(logging_on), self.d.messages
        self.live = True
        if start:
            self.start_normally(0.0)

    @property
    def logging_on(self) -> bool:
        return self.d.logging_on

    @stateful.rule(on=st.booleans())
    def set_debug_logging(self, on):
        """fmi3SetDebugLogging, every category: allowed in every state."""
        status, errors, _ = self.d.call(self.s.setDebugLogging, on, [])
        self.accepted(status, errors)
        self.d.logging_on = on

    # -- what a refusal looks like ---------------------------------------------------------

    def refused(self, status, errors, call, *, step=False, error_state=True):
        """A forbidden call: fmi3Error, a message naming it (logging on); the error state."""
        if step:
            self.d.expect(status, ERROR, "refused step is discard", DISCARD)
        else:
            self.d.expect(status, ERROR, "ok after an error", OK)
        self.named(errors, call)
        COUNTS["refused"] += 1
        self.error = self.error or error_state

    def named(self, errors, what: str) -> None:
        if self.logging_on:
            assert any(what in m for m in errors), (what, errors)

    def accepted(self, status, errors) -> None:
        assert status == OK and errors == [], (status, errors)

    # -- the state machine -----------------------------------------------------------------

    @stateful.rule(t0=st.sampled_from([0.0, 0.5, -2.5, math.nan]))
    def enter_initialization_mode(self, t0):
        status, errors, _ = self.d.call(self.s.enterInitializationMode, None, t0)
        if self.error or self.phase != INSTANTIATED:
            self.refused(status, errors, "fmi3EnterInitializationMode")
        elif not math.isfinite(t0):
            if not (status == OK and "start time unchecked" in self.d.deviations):
                self.refused(status, errors, "fmi3EnterInitializationMode")
            else:  # accepted as 0 (the DefaultExperiment's), initialisation mode entered
                self.d.tolerated["start time unchecked"] += 1
                self.phase, self.t = INITIALISATION, 0.0
        else:
            self.accepted(status, errors)
            self.phase, self.t = INITIALISATION, t0

    @stateful.rule()
    def exit_initialization_mode(self):
        status, errors, _ = self.d.call(self.s.exitInitializationMode)
        if self.error or self.phase != INITIALISATION:
            self.refused(status, errors, "fmi3ExitInitializationMode")
            return
        self.phase = STEPPING
        if status != OK or errors:  # an impossible design or start value: Error, named
            self.d.expect(status, ERROR, "ok after an error", OK)
            assert not self.logging_on or (errors and all(
                "exitInitializationMode: " in m for m in errors)), errors
            self.error = True

    @stateful.rule(h=STEP_SIZES)
    def do_step(self, h):
        status, errors, result = self.d.call(self.s.doStep, self.t, h, True)
        if self.error or self.phase != STEPPING or not 0.0 < h < math.inf:
            self.refused(status, errors, "fmi3DoStep", step=True)
        elif status != OK:  # a failure of this step (e.g. divergence): said why
            assert status in (DISCARD, ERROR), status
            self.named(errors, "fmi3DoStep")
            COUNTS["discarded"] += 1
            self.error = True
        else:
            assert errors == [], errors
            event, terminate, early, last = result
            assert (event, terminate, early, last) == (False, False, False, self.t + h), result
            COUNTS["stepped"] += 1
            self.t += h

    @stateful.precondition(lambda self: self.phase == INSTANTIATED and not self.error)
    @stateful.rule(t0=st.sampled_from([0.0, 0.5]))
    def start_normally(self, t0):
        self.enter_initialization_mode(t0)
        self.exit_initialization_mode()

    @stateful.rule(n=st.integers(0, 5))
    def reset_and_start(self, n):
        """fmi3Reset, initialisation and ``n`` valid steps: the way back from any state."""
        self.reset()
        self.start_normally(0.0)
        if self.phase == STEPPING and not self.error:
            self.steps(n, 1e-3)

    @stateful.precondition(lambda self: self.phase == STEPPING and not self.error)
    @stateful.rule(n=st.integers(1, 20), h=st.sampled_from([1e-3, 5e-4, 2e-3]))
    def steps(self, n, h):
        for _ in range(n):
            self.do_step(h)

    @stateful.rule()
    def terminate(self):
        status, errors, _ = self.d.call(self.s.terminate)
        if self.phase != STEPPING:
            self.refused(status, errors, "fmi3Terminate")
        else:
            self.accepted(status, errors)
            self.phase = TERMINATED

    @stateful.rule()
    def reset(self):
        status, errors, _ = self.d.call(self.s.reset)
        self.accepted(status, errors)
        self.forget_state()
        self.phase, self.error, self.t = INSTANTIATED, False, 0.0

    @stateful.rule()
    def get_state(self):
        status, errors, state = self.d.call(self.s.getFMUState)
        self.accepted(status, errors)
        self.forget_state()
        self.saved = (state, self.phase, self.error, self.t)

    def forget_state(self):
        if self.saved is not None:
            self.s.freeFMUState(self.saved[0])
        self.saved = None

    @stateful.precondition(lambda self: self.saved is not None)
    @stateful.rule()
    def set_state(self):
        before = self.time()
        status, errors, _ = self.d.call(self.s.setFMUState, self.saved[0])
        self.accepted(status, errors)
        _, self.phase, self.error, self.t = self.saved
        if self.phase in (INITIALISATION, STEPPING) and self.time() != self.t:
            self.d.expect(self.time(), self.t, "time not in the FMU state", before)
            self.t = before  # where the FMU goes on from

    def time(self) -> float:
        return self.d.call(self.s.getFloat64, self.d.vr("time"))[2][0]

    # -- values ------------------------------------------------------------------------------

    def set_refused(self, status, errors, name):
        """A refused set: Error, the variable named, the value ignored; the native editions
        enter the error state (every fmi3Error does), the pythonfmu3 ones do not (CONTRACT)."""
        self.d.expect(status, ERROR, "ok after an error", OK)
        self.named(errors, name)
        COUNTS["refused"] += 1
        self.error = self.error or self.d.edition == "native"

    @stateful.rule(data=st.data(), value=VALUES)
    def set_float64(self, data, value):
        name = data.draw(st.sampled_from(self.d.names(kind="Float64")), label="variable")
        status, errors, _ = self.d.call(self.s.setFloat64, self.d.vr(name), [value])
        causality = self.d.vars[name].causality
        forbidden = (self.phase == TERMINATED or causality not in ("parameter", "input")
                     or (causality == "parameter" and self.phase == STEPPING)
                     or (causality == "input" and not math.isfinite(value)))
        if forbidden:
            self.set_refused(status, errors, name)
        else:
            self.accepted(status, errors)

    @stateful.rule(data=st.data(), value=st.booleans())
    def set_boolean(self, data, value):
        name = data.draw(st.sampled_from(self.d.names(kind="Boolean")), label="variable")
        status, errors, _ = self.d.call(self.s.setBoolean, self.d.vr(name), [value])
        if self.d.vars[name].causality != "parameter" or self.phase in (STEPPING, TERMINATED):
            self.set_refused(status, errors, name)
        else:
            self.accepted(status, errors)

    @stateful.rule(data=st.data())
    def set_float64_on_a_boolean(self, data):
        name = data.draw(st.sampled_from(self.d.names(kind="Boolean")), label="variable")
        status, errors, _ = self.d.call(self.s.setFloat64, self.d.vr(name), [1.0])
        self.set_refused(status, errors, name)

    @stateful.rule(vr=st.sampled_from([999, 2**31 - 1, 10_000]))
    def bad_value_reference(self, vr):
        status, errors, _ = self.d.call(self.s.getFloat64, [vr])
        self.set_refused(status, errors, str(vr))

    # -- after every call --------------------------------------------------------------------

    @stateful.invariant()
    def outputs_are_finite(self):
        if not self.live:
            return
        outputs = self.d.names(kind="Float64", causality=("output",))
        status, errors, values = self.d.call(self.s.getFloat64, self.d.vr(*outputs))
        if status != OK or errors:  # a non-finite output: Error, the reason; it reads 0.0
            self.d.expect(status, ERROR, "ok after an error", OK)
            values = _raw_get_float64(self.s, self.d.vr(*outputs))
        assert all(math.isfinite(v) for v in values), dict(zip(outputs, values))
        assert all("not a finite number" in m for m in errors), errors

    @stateful.invariant()
    def time_is_the_fmus(self):
        if not self.live or self.phase not in (INITIALISATION, STEPPING):
            return
        self.d.expect(self.time(), self.t, "time before the first step", 0.0)

    def teardown(self):
        self.forget_state()
        self.d.free()


def _raw_get_float64(slave, vrs) -> list[float]:
    """fmi3GetFloat64 through ctypes, whatever its status (fmpy raises for fmi3Error)."""
    import ctypes

    refs, out = (ctypes.c_uint32 * len(vrs))(*vrs), (ctypes.c_double * len(vrs))()
    slave.dll.fmi3GetFloat64(ctypes.c_void_p(slave.component), refs, ctypes.c_size_t(len(vrs)),
                             out, ctypes.c_size_t(len(vrs)))
    return list(out)


def machine(d: Driver) -> type:
    return type(f"Calls_{d.md.coSimulation.modelIdentifier}_{d.edition}", (Calls,), {"d": d})


@pytest.mark.slow  # hypothesis call sequences against every FMU: .ci/run runs them
@pytest.mark.parametrize("name", FMU_NAMES)
@pytest.mark.parametrize("edition", EDITIONS)
def test_any_fmi3_call_sequence_is_safe(fmi3_paths, edition, name, capsys):
    d = driver(fmi3_paths, edition, name)
    before, tolerated = Counter(COUNTS), Counter(d.tolerated)
    settings = hypothesis.settings(max_examples=EXAMPLES, stateful_step_count=STEPS,
                                   derandomize=True, database=None, deadline=None,
                                   suppress_health_check=list(hypothesis.HealthCheck))
    stateful.run_state_machine_as_test(machine(d), settings=settings)
    got = COUNTS - before
    seen = d.tolerated - tolerated
    with capsys.disabled():
        print(f"\n[reliability] fuzz FMI 3.0: {name} ({edition}): {got['examples']} generated "
              f"call sequences, {got['calls']} FMI calls, {got['refused']} refused with a "
              f"named reason, {got['stepped']} steps taken, {got['discarded']} discarded by "
              f"the model; known deviations met: {dict(seen) or 'none'}")
    assert got["refused"] > 0 and got["stepped"] > 0  # forbidden calls and steps both reached
    assert set(seen) <= set(DEVIATIONS[edition])


@pytest.mark.parametrize("name", FMU_NAMES)
@pytest.mark.parametrize("edition", EDITIONS)
def test_the_process_is_not_poisoned(fmi3_paths, edition, name):
    """After everything above in this process, each FMU still runs normally."""
    d = driver(fmi3_paths, edition, name)
    started(d)
    try:
        for k in range(5):
            status, errors, _ = d.call(d.slave.doStep, k * 1e-3, 1e-3, True)
            assert status == OK and errors == [], errors
        assert d.call(d.slave.terminate)[:2] == (OK, [])
    finally:
        d.free()
