"""The FMI 3.0 editions of the FMUs: valid, the FMI 2 interface, the FMI 2 numbers, bad input.

Each FMI 3 edition is checked with fmpy's validation (schema and model checks) and against its
FMI 2 edition: same model identifier, variables (names, units, defaults, descriptions,
causalities, variabilities; Float64 for Real), output dependencies, initial unknowns and
DefaultExperiment, plus the independent variable ``time``.  Stepped with the same inputs, both
editions give bit-equal outputs: they run the same Python code on the same float64 values, and
both native loaders pass the doubles through unchanged (so equality, not a tolerance, is the
claim).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback
from fmpy.validation import validate_fmu

from harness.build import build_editions
from harness.registry import FMU_NAMES, FMU_SOURCES

DISCARD, ERROR, FATAL = 2, 3, 4
STEPS = 6
H = 1e-3


@pytest.fixture(scope="module")
def editions(built_fmus) -> dict[int, dict[str, Path]]:
    """``{FMI version: {name: path}}``: the session's FMUs (``mbss build`` puts the FMI 3
    editions into ``fmi3/`` of the same folder; with ``$MBSS_FMU_DIR``, that folder's)."""
    return fmi3_editions(built_fmus)


def fmi3_editions(built_fmus) -> dict[int, dict[str, Path]]:
    fmi3 = {n: Path(p).parent / "fmi3" / f"{n}.fmu" for n, p in built_fmus.items()}
    missing = [str(p) for p in fmi3.values() if not p.is_file()]
    if missing:
        pytest.fail(f"no FMI 3 editions beside the FMI 2 ones: {missing}; run mbss build "
                    f"--dest {Path(next(iter(built_fmus.values()))).parent}")
    return {2: dict(built_fmus), 3: fmi3}


class Slave:
    """One instance of either edition through fmpy, its log messages collected."""

    def __init__(self, path: Path, version: int, name: str = "inst"):
        self.md = read_model_description(str(path))
        self.version = version
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.type = {v.name: v.type for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        kwargs = {"guid": self.md.guid, "unzipDirectory": extract(str(path)),
                  "modelIdentifier": self.md.coSimulation.modelIdentifier,
                  "instanceName": name}
        if version == 3:
            self.slave = FMU3Slave(**kwargs)
            self._log = fmi3LogMessageCallback(self._message)
            self.slave.instantiate(loggingOn=True, logMessage=self._log)
        else:
            self.slave = FMU2Slave(**kwargs)
            self.slave.instantiate(loggingOn=True)

    def _message(self, env, status, category, message):
        self.messages.append((status, message.decode()))

    def init(self):
        if self.version == 3:
            self.slave.enterInitializationMode(startTime=0.0)
        else:
            self.slave.setupExperiment(startTime=0.0)
            self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        return self

    def set(self, **values):
        for name, value in values.items():
            if self.type[name] == "Boolean":
                self.slave.setBoolean([self.vr[name]], [value])
            elif self.version == 3:
                self.slave.setFloat64([self.vr[name]], [value])
            else:
                self.slave.setReal([self.vr[name]], [value])

    def get(self, *names):
        out = []
        for name in names:
            if self.type[name] == "Boolean":
                out += self.slave.getBoolean([self.vr[name]])
            elif self.version == 3:
                out += self.slave.getFloat64([self.vr[name]])
            else:
                out += self.slave.getReal([self.vr[name]])
        return out

    def step(self, t: float, h: float = H):
        self.slave.doStep(t, h)

    def errors(self):
        return [m for s, m in self.messages if s >= ERROR]

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


_EXPERIMENT = ("startTime", "stopTime", "stepSize", "tolerance")
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")


def _variables(md):
    return {v.name: v for v in md.modelVariables}


def _attributes(obj, names):
    return {name: getattr(obj, name) for name in names}


# -- the model description ---------------------------------------------------------------------

@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_edition_passes_fmpy_validation(editions, name):
    path = str(editions[3][name])
    assert validate_fmu(path) == []
    md = read_model_description(path, validate=True)
    assert md.fmiVersion == "3.0"
    assert md.coSimulation.modelIdentifier == name
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_edition_declares_the_fmi2_interface(editions, name):
    md2 = read_model_description(str(editions[2][name]))
    md3 = read_model_description(str(editions[3][name]))
    v2, v3 = _variables(md2), _variables(md3)
    assert list(v3) == [*v2, "time"]  # same order: every value reference but time's is FMI 2's
    for vname, a in v2.items():
        b = v3[vname]
        assert b.type == {"Real": "Float64"}.get(a.type, a.type), vname
        assert (b.causality, b.variability, b.initial, b.description) == (
            a.causality, a.variability, a.initial, a.description), vname
        assert b.unit == a.unit and (a.type != "Real" or b.unit), vname
        assert b.valueReference == a.valueReference, vname
        if a.start is None:
            assert b.start is None, vname
        elif a.type == "Boolean":
            assert str(b.start).lower() == str(a.start).lower(), vname
        else:
            assert float(b.start) == float(a.start), vname
    time = v3["time"]
    assert (time.causality, time.type, time.unit, time.start) == ("independent", "Float64", "s",
                                                                  None)
    assert _attributes(md3.defaultExperiment, _EXPERIMENT) == _attributes(md2.defaultExperiment,
                                                                         _EXPERIMENT)
    assert md3.description == md2.description and md3.modelName == md2.modelName


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_units_and_dependencies_are_the_fmi2_ones(editions, name):
    md2 = read_model_description(str(editions[2][name]))
    md3 = read_model_description(str(editions[3][name]))
    units2 = {u.name: _attributes(u.baseUnit, _BASE_UNITS) for u in md2.unitDefinitions}
    units3 = {u.name: _attributes(u.baseUnit, _BASE_UNITS) for u in md3.unitDefinitions}
    assert units3 == {**units2, "s": units3["s"]} and units3["s"]["s"] == 1

    def structure(md, kind):
        return {u.variable.name: sorted(d.name for d in u.dependencies or ())
                for u in getattr(md, kind)}

    assert structure(md3, "outputs") == structure(md2, "outputs")
    assert set(structure(md3, "initialUnknowns")) == set(structure(md2, "initialUnknowns"))
    # the table's feedthrough is what is declared (a controller's e depends on its inputs)
    table = {v.name: v for v in FMU_SOURCES[name].model_class().VARIABLES}
    for output, deps in structure(md3, "outputs").items():
        assert deps == sorted(table[output].depends), output


# -- the numbers --------------------------------------------------------------------------------

def _inputs(md, k):
    """Input values for step ``k``: each input's start, moved a little each step."""
    return {v.name: float(v.start) * (1 + 0.01 * k) + 1e-4 * k for v in md.modelVariables
            if v.causality == "input" and v.type in ("Real", "Float64")}


def _outputs(md):
    return [v.name for v in md.modelVariables if v.causality == "output"]


def run_edition(path, version, steps=STEPS):
    """The outputs of each step of one instance fed :func:`_inputs`."""
    inst = Slave(path, version).init()
    trace = []
    for k in range(steps):
        inst.set(**_inputs(inst.md, k))
        inst.step(k * H)
        trace.append(inst.get(*_outputs(inst.md)))
    assert inst.errors() == []
    inst.close()
    return trace


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_steps_bit_equal_to_fmi2(editions, name):
    fmi2 = run_edition(editions[2][name], 2)
    fmi3 = run_edition(editions[3][name], 3)
    assert fmi3 == fmi2
    assert any(a != b for a, b in zip(fmi2[0], fmi2[-1]))  # the inputs did move the outputs


def test_fmi3_time_is_the_end_of_the_last_step(editions):
    inst = Slave(editions[3]["MaglevPlant"], 3).init()
    for k in range(3):
        inst.step(k * H)
    assert inst.get("time") == [3 * H]
    inst.close()


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_state_round_trip_and_serialisation_continue_bit_identically(editions, name):
    inst = Slave(editions[3][name], 3).init()
    outputs = _outputs(inst.md)
    for k in range(3):
        inst.set(**_inputs(inst.md, k))
        inst.step(k * H)
    saved = inst.slave.getFMUState()
    blob = inst.slave.serializeFMUState(saved)

    def continue_from(k0):
        trace = []
        for k in range(k0, k0 + 3):
            inst.set(**_inputs(inst.md, k))
            inst.step(k * H)
            trace.append(inst.get(*outputs))
        return trace

    first = continue_from(3)
    inst.slave.setFMUState(saved)
    assert continue_from(3) == first
    restored = inst.slave.deserializeFMUState(blob)
    inst.slave.setFMUState(restored)
    assert continue_from(3) == first
    inst.slave.freeFMUState(saved)
    inst.slave.freeFMUState(restored)
    assert inst.errors() == []
    inst.close()


# -- bad input: refused, logged, never fatal ------------------------------------------------------

def _fmi3_status(call, *args):
    """The status of an fmpy FMI 3 call (0 when it returned OK or a warning)."""
    try:
        call(*args)
    except FMICallException as exc:
        return exc.status
    return 0


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_bad_input_is_refused_and_logged_never_fatal(editions, name):
    inst = Slave(editions[3][name], 3)
    first_input = next(v.name for v in inst.md.modelVariables if v.causality == "input")
    # a step before initialisation is refused: discarded, logged with the call's FMI 3 name
    assert _fmi3_status(inst.slave.doStep, 0.0, H) == DISCARD
    assert any("fmi3DoStep" in m and "refused" in m for m in inst.errors())
    inst.slave.reset()  # a fresh slave: the error state is left
    inst.messages.clear()
    inst.init()
    inst.set(**{first_input: math.nan})  # a non-finite input is ignored, with the reason
    assert any(first_input in m and "finite" in m for m in inst.errors())
    assert _fmi3_status(inst.slave.setFloat64, [10_000], [1.0]) == 0  # a bad value reference
    assert any("no such variable" in m for m in inst.errors())
    assert _fmi3_status(inst.slave.doStep, 0.0, H) == 0  # still stepping normally
    assert _fmi3_status(inst.slave.doStep, H, -1.0) == DISCARD  # a bad step size
    assert _fmi3_status(inst.slave.doStep, H, H) == DISCARD  # and the error state holds
    assert any("step_size must be positive" in m for m in inst.errors())
    assert all(s < FATAL for s, _ in inst.messages)
    assert all(math.isfinite(x) for x in inst.get(*[n for n in _outputs(inst.md)
                                                   if inst.type[n] != "Boolean"]))
    inst.close()


def test_fmi3_a_bad_parameter_fails_initialisation_by_name(editions):
    inst = Slave(editions[3]["MaglevPlant"], 3)
    inst.slave.enterInitializationMode(startTime=0.0)
    inst.set(M=-1.0)
    inst.slave.exitInitializationMode()
    assert any("M must be > 0" in m for m in inst.errors())
    assert _fmi3_status(inst.slave.doStep, 0.0, H) == DISCARD
    inst.close()


def test_an_unknown_fmi_version_is_named(tmp_path):
    from harness.errors import FMUBuildError

    with pytest.raises(FMUBuildError, match=r"^fmi_versions: \[4\]; expected some of 2, 3"):
        build_editions(tmp_path, ["MaglevPlant"], fmi_versions=(4,))
    assert list(tmp_path.iterdir()) == []


def test_a_discarded_step_asks_fmi3_to_terminate_and_fmi2_to_discard():
    from pythonfmu3 import Fmi3Status

    plants = {v: FMU_SOURCES["MaglevPlant"].slave_class(v)(instance_name="t") for v in (2, 3)}
    fmi3 = plants[3].do_step(0.0, H)  # before initialisation: refused
    assert (fmi3.status, fmi3.terminateSimulation) == (Fmi3Status.discard, True)
    assert plants[2].do_step(0.0, H) is False
    assert [m.msg for m in plants[3].log_queue][0].startswith("fmi3DoStep at t = 0.0 s")
    assert [m.msg for m in plants[2].log_queue][0].startswith("fmi2DoStep at t = 0.0 s")


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_per_step_calls_are_the_fmu_classes_own(name, fmi_version):
    """pythonfmu looks each call up by a fresh name (no method cache): every edition's class
    holds its per-step calls itself, the same objects its MRO gives."""
    cls = FMU_SOURCES[name].slave_class(fmi_version)
    assert len(cls.PER_STEP_CALLS) == 4
    for call in cls.PER_STEP_CALLS:
        inherited = next(vars(k)[call] for k in cls.__mro__[1:] if call in vars(k))
        assert vars(cls)[call] is inherited, call
