"""The built FMUs through fmpy: metadata, validation, independence, state, reset, errors."""

from __future__ import annotations

import math
import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Discard
from fmpy.validation import validate_fmu

from harness.registry import FMU_NAMES as NAMES
from harness.registry import FMU_SOURCES

_EXTRACTED = {}


class Instance:
    """One FMU instance through fmpy with its log captured."""

    def __init__(self, path, name="inst"):
        if path not in _EXTRACTED:
            _EXTRACTED[path] = extract(str(path))
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.type = {v.name: v.type for v in self.md.modelVariables}
        self.messages = []
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=_EXTRACTED[path],
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        self._logger = fmi2CallbackLoggerTYPE(self._log)  # kept alive as long as the instance
        self.slave.instantiate(callbacks=_callbacks_with(self._logger), loggingOn=True)

    def _log(self, env, instance, status, category, message):
        self.messages.append((status, message.decode()))

    def init(self, **params):
        s = self.slave
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for name, value in params.items():
            if self.type[name] == "Boolean":
                s.setBoolean([self.vr[name]], [value])
            else:
                s.setReal([self.vr[name]], [value])
        s.exitInitializationMode()
        return self

    def get(self, *names):
        return self.slave.getReal([self.vr[n] for n in names])

    def set(self, **values):
        self.slave.setReal([self.vr[n] for n in values], list(values.values()))

    def errors(self):
        return [m for status, m in self.messages if status == 3]

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def _callbacks_with(logger):
    from fmpy.fmi2 import defaultCallbacks

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    return callbacks


def model_description(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("name", NAMES)
def test_validate_fmu_reports_no_problems(built_fmus, name):
    assert validate_fmu(str(built_fmus[name])) == []


@pytest.mark.parametrize("name", NAMES)
def test_model_description_is_complete(built_fmus, name):
    root = model_description(built_fmus[name])
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    assert root.find("DefaultExperiment").attrib == {"startTime": "0.0", "stopTime": "50.0",
                                                      "stepSize": "0.001"}
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUstate") == "true" and cs.get("canSerializeFMUstate") == "true"
    assert cs.get("needsExecutionTool") == "false"
    variables = list(root.find("ModelVariables"))
    for sv in variables:
        assert sv.get("description"), sv.get("name")
        real = sv.find("Real")
        if real is not None:
            assert real.get("unit") in units, sv.get("name")
    outputs = [k + 1 for k, sv in enumerate(variables) if sv.get("causality") == "output"]
    structure = root.find("ModelStructure")
    assert [int(u.get("index")) for u in structure.find("Outputs")] == outputs
    assert all(u.get("dependencies") is not None for u in structure.find("Outputs"))
    initial = {int(u.get("index")) for u in structure.find("InitialUnknowns")}
    assert set(outputs) <= initial
    with zipfile.ZipFile(built_fmus[name]) as z:
        text = z.read("resources/requirements.txt").decode()
    # what the FMU really imports: tests/test_fmu_requirements.py
    assert [line for line in text.splitlines() if not line.startswith("#")] == \
        FMU_SOURCES[name].requirements()


@pytest.mark.parametrize("name, feedthrough", [("MaglevStateFeedback", {"y", "v", "i"}),
                                               ("MaglevLQR", {"y", "v", "i"}),
                                               ("MaglevObserverController", set()),
                                               ("MaglevPlant", set())])
def test_output_dependencies_declare_the_feedthrough(built_fmus, name, feedthrough):
    root = model_description(built_fmus[name])
    variables = list(root.find("ModelVariables"))
    for unknown in root.find("ModelStructure").find("Outputs"):
        deps = {variables[int(k) - 1].get("name") for k in unknown.get("dependencies").split()}
        assert deps == (feedthrough if variables[int(unknown.get("index")) - 1].get("name")
                        == "e" else set())


@pytest.mark.parametrize("name", NAMES)
def test_default_experiment_runs(built_fmus, name):
    result = simulate_fmu(str(built_fmus[name]), stop_time=50.0, output_interval=1e-3)
    assert result["time"][-1] == pytest.approx(50.0)
    assert len(result) == 50001
    for column in result.dtype.names:
        assert all(math.isfinite(float(x)) for x in result[column][::1000])


def test_parameters_take_effect_through_fmi(built_fmus):
    default = Instance(built_fmus["MaglevStateFeedback"], "a").init()
    faster = Instance(built_fmus["MaglevStateFeedback"], "b").init(p1=-8.0, p2=-12.0, p3=-25.0)
    assert default.get("K1", "K2", "K3") == pytest.approx([4268.07, 242.60, -281.67], abs=0.01)
    assert faster.get("K1")[0] != pytest.approx(default.get("K1")[0], rel=1e-3)
    for inst in (default, faster):
        inst.close()


def run_plant(inst, n=200):
    out = []
    for k in range(n):
        inst.set(e=8.0 + 0.2 * math.sin(0.05 * k))
        inst.slave.doStep(k * 1e-3, 1e-3)
        out.append(tuple(inst.get("y", "v", "i")))
    return out


def test_instances_are_independent(built_fmus):
    alone = Instance(built_fmus["MaglevPlant"], "alone").init(y_start=0.065)
    reference = run_plant(alone)
    alone.close()
    everyone = {name: Instance(built_fmus[name], f"all-{name}").init() for name in NAMES}
    a = Instance(built_fmus["MaglevPlant"], "a").init(y_start=0.065)
    b = Instance(built_fmus["MaglevPlant"], "b").init(y_start=0.07, M=0.25)
    trace_a, trace_b = [], []
    for k in range(200):
        for inst, trace in ((a, trace_a), (b, trace_b)):
            inst.set(e=8.0 + 0.2 * math.sin(0.05 * k))
            inst.slave.doStep(k * 1e-3, 1e-3)
            trace.append(tuple(inst.get("y", "v", "i")))
        for inst in everyone.values():
            inst.slave.doStep(k * 1e-3, 1e-3)
    assert trace_a == reference
    assert trace_b != reference
    for inst in (a, b, *everyone.values()):
        inst.close()


@pytest.mark.parametrize("name", NAMES)
def test_state_get_set_and_serialise_continue_bit_identically(built_fmus, name):
    inst = Instance(built_fmus[name], "state")
    inst.init(**({"y_start": 0.065} if "Plant" in name else {}))
    outputs = [v.name for v in inst.md.modelVariables if v.causality == "output"
               and v.type == "Real"]

    def advance(k0, k1):
        trace = []
        for k in range(k0, k1):
            if "Plant" in name:
                inst.set(e=8.0 + 0.3 * math.sin(k))
            else:
                inst.set(y=0.065 + 0.001 * math.sin(k))
            inst.slave.doStep(k * 1e-3, 1e-3)
            trace.append(tuple(inst.get(*outputs)))
        return trace

    advance(0, 50)
    state = inst.slave.getFMUstate()
    blob = inst.slave.serializeFMUstate(state)
    first = advance(50, 100)
    inst.slave.setFMUstate(state)
    assert advance(50, 100) == first
    restored = inst.slave.deSerializeFMUstate(blob)
    inst.slave.setFMUstate(restored)
    assert advance(50, 100) == first
    inst.slave.freeFMUstate(state)
    inst.close()


@pytest.mark.parametrize("name", ["MaglevPlant", "MaglevObserverController"])
def test_reset_restores_the_start(built_fmus, name):
    inst = Instance(built_fmus[name], "reset")
    params = {"y_start": 0.065} if name == "MaglevPlant" else {"y_hat_start": 0.065}
    inst.init(**params)
    watch = "y" if name == "MaglevPlant" else "y_hat"
    start = inst.get(watch)
    for k in range(100):
        inst.slave.doStep(k * 1e-3, 1e-3)
    assert inst.get(watch) != start
    inst.slave.reset()
    inst.init(**params)
    assert inst.get(watch) == start
    inst.close()


@pytest.mark.parametrize("name, params, match", [
    ("MaglevStateFeedback", {"p1": -5.0, "p2": -5.0}, "p1: pole -5.0 is repeated"),
    ("MaglevLQR", {"Ru": -1.0}, "Ru must be > 0"),
    ("MaglevObserverController", {"q3": math.nan}, "q3 must be finite"),
    ("MaglevPlant", {"y_min": -1.0}, "y_min must be > 0"),
    ("MaglevLinearPlant", {"paper_matrices": False, "i_op": 0.0, "y_start": 0.06}, None),
])
def test_bad_input_is_an_error_log_and_a_discard_never_a_crash(built_fmus, name, params, match):
    inst = Instance(built_fmus[name], "bad").init(**params)
    if match is None:  # a linear plant with no current is a valid (uncontrollable) model
        inst.slave.doStep(0.0, 1e-3)
        assert inst.errors() == []
    else:
        assert any(match in m for m in inst.errors()), inst.messages
        with pytest.raises(FMICallException) as info:
            inst.slave.doStep(0.0, 1e-3)
        assert info.value.status == fmi2Discard
    inst.close()
    healthy = Instance(built_fmus["MaglevPlant"], "after").init()  # the process is not poisoned
    healthy.slave.doStep(0.0, 1e-3)
    assert healthy.errors() == []
    healthy.close()
