"""Property-based tests of the built FMUs through fmpy: any FMI 2 call sequence, any values.

A hypothesis state machine per FMU drives one instance through the FMI 2 co-simulation calls in
any order (setupExperiment, enter/exitInitializationMode, set/get of every variable with any
value, doStep with any step size, terminate, reset, get/setFMUstate), and checks after every call:

* nothing crashes: no call returns fmi2Fatal (an exception escaping the FMU's Python) or raises
  anything but fmpy's FMICallException with fmi2Discard from doStep;
* every Real output reads a finite number (a get always returns fmi2OK with pythonfmu 0.7.0);
* a call the FMI 2 state machine forbids in the current state, or with a bad argument, is
  refused with a message of status fmi2Error naming the call (or the variable, for a set), and a
  doStep that is discarded always says why;
* a get after fmi2Terminate is answered without an error (FMI 2 allows it: the final values).

The examples are derandomized (a fixed seed), so CI runs the same sequences every time; a final
test runs each FMU once more, normally, in the same process: it is not poisoned.

The native (C) editions run the same machine, with the differences the standard lets them have
and pythonfmu did not: a refused or failed call returns fmi2Error (not fmi2Discard), and every
call that returns fmi2Error puts the instance in the error state (a refused set too); their
messages name the fmi2 call (``fmi2ExitInitializationMode: ...``); a get of an output that is
not finite returns fmi2Error (the value still reads 0.0).

The FMI 3.0 editions (pythonfmu3 and native) have their machine in tests/test_fuzz_fmi3.py.
"""

from __future__ import annotations

import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from harness.registry import FMU_NAMES
from tests.native_support import native_fmu_dir, native_paths

pytestmark = pytest.mark.slow  # hypothesis call sequences against every FMU: .ci/run runs them

hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies
stateful = pytest.importorskip("hypothesis.stateful")

EXAMPLES = 100  # per FMU (all of them take about 20 s)
STEPS = 30  # calls per example
DISCARD, ERROR, FATAL = 2, 3, 4
INSTANTIATED, INITIALISATION, STEPPING, TERMINATED = "instantiated", "init", "stepping", "ended"

SPECIAL = [0.0, -0.0, -1.0, 1.0, math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-308, 5e-324,
           1e-12, 0.005, 0.06, 0.8, 8.0, -5.0, -20.0, 12.0]
VALUES = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True))
STEP_SIZES = st.one_of(st.sampled_from([1e-3, 1e-3, 1e-3, 5e-3, 0.0, -1e-3, math.nan, math.inf,
                                        1e-9, 0.5]), st.floats(min_value=-1.0, max_value=1.0))
COUNTS = {"examples": 0, "calls": 0, "refused": 0, "stepped": 0, "discarded": 0}


class Driver:
    """One FMU loaded once; its calls' messages are collected per call."""

    def __init__(self, path, native=False):
        self.native = native
        self.refused_step = ERROR if native else DISCARD  # what a refused doStep returns
        self.init_prefix = "fmi2ExitInitializationMode: " if native else "exitInitializationMode: "
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName="fuzz")
        self.messages: list[tuple[int, str]] = []
        self._logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self.messages.append((status, msg.decode())))
        self.callbacks = fmi2CallbackFunctions(logger=self._logger)

    def names(self, *, kind=None, causality=None):
        return sorted(n for n, v in self.vars.items() if (kind is None or v.type == kind)
                      and (causality is None or v.causality in causality))

    def call(self, fn, *args):
        """``(status, error messages)`` of one call; fmi2Fatal or another exception fails."""
        return self.call_for(fn, *args)[:2]

    def call_for(self, fn, *args):
        """``(status, error messages, result)`` of one call."""
        self.messages.clear()
        COUNTS["calls"] += 1
        result = None
        try:
            result = fn(*args)
            status = 0
        except FMICallException as exc:
            status = exc.status
        assert status != FATAL, f"{fn.__name__}{args}: fmi2Fatal; {self.messages}"
        return status, [m for s, m in self.messages if s >= ERROR], result


_DRIVERS: dict[str, Driver] = {}


def driver(built_fmus, name, native=False) -> Driver:
    key = f"{name}/native" if native else name
    if key not in _DRIVERS:
        _DRIVERS[key] = Driver(built_fmus[name], native)
    return _DRIVERS[key]


@pytest.fixture(scope="module", params=["python", "native"])
def edition_fmus(request, tmp_path_factory):
    """(``{name: FMI 2 path}``, native?) of the pythonfmu editions, then the native ones."""
    if request.param == "python":
        return request.getfixturevalue("built_fmus"), False
    return native_paths(native_fmu_dir(tmp_path_factory), 2), True


def machine(d: Driver):
    """A RuleBasedStateMachine over the FMU of ``d`` (the model: FMI 2's own state machine)."""
    params = d.names(causality=("parameter",))
    reals = d.names(kind="Real")
    booleans = d.names(kind="Boolean")
    outputs = d.names(kind="Real", causality=("output",))
    fixed_booleans = [n for n in booleans if n in params]

    class FMUCalls(stateful.RuleBasedStateMachine):
        def __init__(self):
            super().__init__()
            COUNTS["examples"] += 1
            self.s = d.slave
            d.call(self.s.instantiate, False, d.callbacks, True)
            self.phase, self.error, self.t, self.saved = INSTANTIATED, False, 0.0, None

        def refused(self, status, errors, call):
            """A forbidden call: refused with a message naming it; the error state follows."""
            assert any(call in m for m in errors), (call, errors)
            COUNTS["refused"] += 1
            self.error = True
            return status

        @stateful.rule(t0=st.sampled_from([0.0, 1.0, -2.5, math.nan]))
        def setup_experiment(self, t0):
            status, errors = d.call(self.s.setupExperiment, None, t0)
            if self.error or self.phase != INSTANTIATED or not math.isfinite(t0):
                self.refused(status, errors, "fmi2SetupExperiment")
            else:
                assert errors == []
                self.t = t0

        @stateful.rule()
        def enter_initialization_mode(self):
            status, errors = d.call(self.s.enterInitializationMode)
            if self.error or self.phase != INSTANTIATED:
                self.refused(status, errors, "fmi2EnterInitializationMode")
            else:
                assert errors == []
                self.phase = INITIALISATION

        @stateful.rule()
        def exit_initialization_mode(self):
            status, errors = d.call(self.s.exitInitializationMode)
            if self.error or self.phase != INITIALISATION:
                self.refused(status, errors, "fmi2ExitInitializationMode")
            else:
                self.phase = STEPPING
                self.error = bool(errors)  # an impossible design or start value: named, logged
                assert all(m.startswith(d.init_prefix) for m in errors), errors

        @stateful.rule(h=STEP_SIZES)
        def do_step(self, h):
            status, errors = d.call(self.s.doStep, self.t, h)
            forbidden = self.error or self.phase != STEPPING or not 0.0 < h < math.inf
            if forbidden:
                assert status == d.refused_step
                self.refused(status, errors, "fmi2DoStep")
            elif status == d.refused_step:  # a failure of this step (e.g. divergence): said why
                assert errors and all("fmi2DoStep" in m for m in errors), errors
                COUNTS["discarded"] += 1
                self.error = True
            else:
                assert status == 0 and errors == [], errors
                COUNTS["stepped"] += 1
                self.t += h

        # two valid paths, so that the sequences also get far: initialisation, then steps
        @stateful.precondition(lambda self: self.phase == INSTANTIATED and not self.error)
        @stateful.rule()
        def start_normally(self):
            self.setup_experiment(0.0)
            self.enter_initialization_mode()
            self.exit_initialization_mode()

        @stateful.rule()
        def reset_and_start(self):
            self.reset()
            self.start_normally()

        @stateful.precondition(lambda self: self.phase == STEPPING and not self.error)
        @stateful.rule(n=st.integers(1, 20), h=st.sampled_from([1e-3, 5e-4, 2e-3]))
        def steps(self, n, h):
            for _ in range(n):
                self.do_step(h)

        @stateful.rule(name=st.sampled_from(reals), value=VALUES)
        def set_real(self, name, value):
            _, errors = d.call(self.s.setReal, [d.vars[name].valueReference], [value])
            causality = d.vars[name].causality
            forbidden = (self.phase == TERMINATED or causality not in ("parameter", "input")
                         or (causality == "parameter" and self.phase in (STEPPING, TERMINATED))
                         or (causality == "input" and not math.isfinite(value)))
            if forbidden:
                assert any(name in m for m in errors), (name, errors)
                COUNTS["refused"] += 1
                self.error = self.error or d.native
            else:
                assert errors == []

        @stateful.rule(name=st.sampled_from(booleans), value=st.booleans())
        def set_boolean(self, name, value):
            _, errors = d.call(self.s.setBoolean, [d.vars[name].valueReference], [value])
            forbidden = (name not in fixed_booleans or self.phase in (STEPPING, TERMINATED))
            if forbidden:
                assert any(name in m for m in errors), (name, errors)
                COUNTS["refused"] += 1
                self.error = self.error or d.native
            else:
                assert errors == []

        @stateful.rule(name=st.sampled_from(booleans))
        def set_real_on_a_boolean(self, name):
            _, errors = d.call(self.s.setReal, [d.vars[name].valueReference], [1.0])
            assert any(name in m for m in errors), errors
            self.error = self.error or d.native

        @stateful.rule(vr=st.sampled_from([999, 2**31 - 1, 10_000]))
        def bad_value_reference(self, vr):
            _, errors = d.call(self.s.getReal, [vr])
            assert any(str(vr) in m for m in errors), errors
            self.error = self.error or d.native

        @stateful.rule()
        def terminate(self):
            status, errors = d.call(self.s.terminate)
            if self.phase != STEPPING:
                self.refused(status, errors, "fmi2Terminate")
            else:
                assert errors == []
                self.phase = TERMINATED

        @stateful.rule()
        def reset(self):
            status, errors = d.call(self.s.reset)
            assert status == 0 and errors == []
            self.forget_state()
            self.phase, self.error, self.t = INSTANTIATED, False, 0.0

        @stateful.rule()
        def get_state(self):
            status, errors, state = d.call_for(self.s.getFMUstate)
            assert status == 0 and errors == []
            self.forget_state()
            self.saved = (state, self.phase, self.error, self.t)

        def forget_state(self):
            if self.saved is not None:
                self.s.freeFMUstate(self.saved[0])
            self.saved = None

        @stateful.precondition(lambda self: self.saved is not None)
        @stateful.rule()
        def set_state(self):
            status, errors = d.call(self.s.setFMUstate, self.saved[0])
            assert status == 0 and errors == []
            _, self.phase, self.error, self.t = self.saved

        @stateful.invariant()
        def outputs_are_finite(self):
            if not outputs:
                return
            status, errors = d.call(self.s.getReal, [d.vars[n].valueReference for n in outputs])
            try:
                values = self.s.getReal([d.vars[n].valueReference for n in outputs])
            except FMICallException:  # the native editions: fmi2Error, the values still 0.0
                values = _raw_get_real(self.s, [d.vars[n].valueReference for n in outputs])
            assert status == 0 or (d.native and status == ERROR and all(
                "not a finite number" in m for m in errors)), (status, errors)
            assert all(math.isfinite(v) for v in values), dict(zip(outputs, values))
            if self.phase == TERMINATED:  # the final values may be read after terminate
                assert all("not a finite number" in m for m in errors), errors

        def teardown(self):
            self.forget_state()
            d.call(self.s.fmi2FreeInstance, self.s.component)
            self.s.component = None

    return FMUCalls


def _raw_get_real(slave, vrs) -> list[float]:
    """fmi2GetReal through ctypes, whatever its status (fmpy raises for fmi2Error)."""
    import ctypes

    refs, out = (ctypes.c_uint * len(vrs))(*vrs), (ctypes.c_double * len(vrs))()
    slave.dll.fmi2GetReal(ctypes.c_void_p(slave.component), refs, ctypes.c_size_t(len(vrs)), out)
    return list(out)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_any_call_sequence_is_safe(edition_fmus, name, capsys):
    built_fmus, native = edition_fmus
    d = driver(built_fmus, name, native)
    before = dict(COUNTS)
    settings = hypothesis.settings(max_examples=EXAMPLES, stateful_step_count=STEPS,
                                   derandomize=True, database=None, deadline=None,
                                   suppress_health_check=list(hypothesis.HealthCheck))
    stateful.run_state_machine_as_test(machine(d), settings=settings)
    got = {k: COUNTS[k] - before[k] for k in COUNTS}
    with capsys.disabled():
        print(f"\n[reliability] fuzz: {name}{' (native)' if native else ''}: "
              f"{got['examples']} generated call sequences, "
              f"{got['calls']} FMI calls, {got['refused']} refused with a named reason, "
              f"{got['stepped']} steps taken, {got['discarded']} discarded by the model; no "
              "crash, no non-finite output")
    assert got["refused"] > 0 and got["stepped"] > 0  # forbidden calls and steps both reached


@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_process_is_not_poisoned(edition_fmus, name):
    built_fmus, native = edition_fmus
    d = driver(built_fmus, name, native)
    s = d.slave
    d.call(s.instantiate, False, d.callbacks, True)
    for fn, *args in ((s.setupExperiment, None, 0.0), (s.enterInitializationMode,),
                      (s.exitInitializationMode,), *[(s.doStep, k * 1e-3, 1e-3) for k in range(5)],
                      (s.terminate,)):
        status, errors = d.call(fn, *args)
        assert status == 0 and errors == [], (fn.__name__, errors)
    d.call(s.fmi2FreeInstance, s.component)
    s.component = None
