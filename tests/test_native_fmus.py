"""The native (C) editions as archives and as FMI 2.0 / 3.0 co-simulation FMUs.

The archives: validate_fmu finds nothing in all twelve; the FMI XSDs accept their model
descriptions (and FMI 3's buildDescription.xml); their interface is the pythonfmu editions'
(variables, units, model structure, default experiment); the binaries need no libpython and
export the fmi functions only. The glue, through fmpy's ctypes wrappers: the state machine's
refusals name the call and the state, errors reach the FMI 2 logger with logging off, an FMI 3
FMU with logging off never calls logMessage, startTime is FMI 3's ``time``, eventModeUsed is
refused, the FMU state round-trips (also serialised), fmi2Reset starts afresh.
"""

from __future__ import annotations

import ctypes
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from harness.registry import FMU_NAMES
from tests.native_support import native_fmu_dir, native_paths, require_compiler

FMPY_SCHEMA = Path(__import__("fmpy").__file__).parent / "schema"


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return native_fmu_dir(tmp_path_factory)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_native_fmu_validates(folder, name, version):
    path = native_paths(folder, version)[name]
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    binary = "linux64" if version == 2 else "x86_64-linux"
    assert f"binaries/{binary}/{name}.so" in names
    assert {"documentation/index.html", f"sources/{name}.c", f"sources/{name}_vars.h",
            "sources/mbss_model.h", "sources/LICENSE-fmi-headers.txt"} <= names
    assert ("sources/buildDescription.xml" in names) == (version == 3)


@pytest.mark.parametrize("version", [2, 3])
def test_the_xsd_accepts_the_model_descriptions(folder, version):
    xmlschema = pytest.importorskip("xmlschema")
    schema = xmlschema.XMLSchema(str(FMPY_SCHEMA / f"fmi{version}" /
                                     f"fmi{version}ModelDescription.xsd"))
    build = (xmlschema.XMLSchema(str(FMPY_SCHEMA / "fmi3" / "fmi3BuildDescription.xsd"))
             if version == 3 else None)
    for path in native_paths(folder, version).values():
        with zipfile.ZipFile(path) as z:
            schema.validate(z.read("modelDescription.xml").decode())
            if build is not None:
                build.validate(z.read("sources/buildDescription.xml").decode())


def _interface(path: Path) -> tuple:
    """Everything of a model description a user of the FMU sees, but the capability flags,
    token and generation tool (which differ by edition)."""
    root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    keep = ("UnitDefinitions", "ModelVariables", "ModelStructure", "DefaultExperiment",
            "LogCategories")
    parts = [ET.tostring(root.find(tag)) for tag in keep]
    attrs = {k: v for k, v in root.attrib.items()
             if k not in ("guid", "instantiationToken", "generationTool",
                          "generationDateAndTime")}
    return attrs, parts


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_interface_is_the_pythonfmu_editions(folder, name, version):
    python = folder / ("" if version == 2 else "fmi3") / f"{name}.fmu"
    assert _interface(native_paths(folder, version)[name]) == _interface(python)
    cosim = read_model_description(str(native_paths(folder, version)[name])).coSimulation
    assert cosim.needsExecutionTool is False
    assert cosim.canGetAndSetFMUstate and cosim.canSerializeFMUstate


@pytest.mark.parametrize("version", [2, 3])
def test_no_libpython_and_only_fmi_functions_exported(folder, tmp_path, version):
    require_compiler()
    for name, path in native_paths(folder, version).items():
        so = Path(extract(str(path), unzipdir=str(tmp_path / f"{name}{version}")))
        binary = next((so / "binaries").rglob("*.so"))
        dynamic = subprocess.run(["readelf", "-d", str(binary)], capture_output=True,
                                 text=True, check=True).stdout
        needed = [line for line in dynamic.splitlines() if "(NEEDED)" in line]
        assert needed and not any("python" in line for line in needed), needed
        symbols = subprocess.run(["nm", "-D", "--defined-only", str(binary)],
                                 capture_output=True, text=True, check=True).stdout.split()
        exported = [s for s in symbols if s.startswith(("fmi", "mbss", "MBSS"))]
        assert exported and all(s.startswith(f"fmi{version}") for s in exported), exported


# -- the glue through fmpy --------------------------------------------------------------------

class Log:
    """The messages an FMU logs: (status, text)."""

    def __init__(self):
        self.messages: list[tuple[int, str]] = []

    def fmi2(self) -> fmi2CallbackFunctions:
        def log(_env, _name, status, _category, message):
            self.messages.append((status, message.decode()))

        self._keep = fmi2CallbackLoggerTYPE(log)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._keep
        return callbacks

    def fmi3(self, _env, status, _category, message) -> None:
        self.messages.append((status, message.decode()))

    def errors(self) -> list[str]:
        return [text for status, text in self.messages if status >= 3]


def fmi2_slave(folder, name, tmp_path, log: Log, *, logging_on=False) -> tuple:
    path = native_paths(folder, 2)[name]
    md = read_model_description(str(path))
    unzipped = extract(str(path), unzipdir=str(tmp_path / "fmi2"))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=name,
                      instanceName="t")
    slave.instantiate(callbacks=log.fmi2(), loggingOn=logging_on)
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def fmi3_slave(folder, name, tmp_path, log: Log, *, logging_on=False) -> tuple:
    path = native_paths(folder, 3)[name]
    md = read_model_description(str(path))
    unzipped = extract(str(path), unzipdir=str(tmp_path / "fmi3"))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=name,
                      instanceName="t")
    slave.instantiate(loggingOn=logging_on, logMessage=log.fmi3)
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def status_of(call, *args) -> int:
    """The status a call returned (fmpy raises for Error and Fatal: its status then)."""
    from fmpy.fmi1 import FMICallException

    try:
        call(*args)
    except FMICallException as exc:
        return exc.status
    return 0


def test_fmi2_refuses_a_step_before_initialisation_naming_call_and_state(folder, tmp_path):
    log = Log()
    slave, _ = fmi2_slave(folder, "MaglevLinearPlant", tmp_path, log)
    assert status_of(slave.doStep, 0.0, 1e-3) == 3
    assert log.errors() == ["fmi2DoStep at t = 0.0 s with step_size = 0.001 s refused: not "
                            "allowed in the state 'instantiated' (allowed in: initialized)"]
    # the error state: every later step names its own time and the first cause
    assert status_of(lambda: slave.setupExperiment(startTime=0.0)) == 3  # the error state
    assert status_of(slave.doStep, 0.5, 1e-3) == 3
    assert "fmi2DoStep at t = 0.5 s" in log.errors()[-1]
    assert "in the error state since fmi2DoStep at t = 0.0 s" in log.errors()[-1]
    slave.reset()  # leaves it
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    assert status_of(slave.doStep, 0.0, 1e-3) == 0
    slave.terminate()
    slave.freeInstance()


def test_fmi2_impossible_design_is_an_error_logged_with_logging_off(folder, tmp_path):
    log = Log()
    slave, vr = fmi2_slave(folder, "MaglevStateFeedback", tmp_path, log, logging_on=False)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([vr["p1"], vr["p2"], vr["p3"]], [-2.0, -2.0, -2.0])
    assert status_of(slave.exitInitializationMode) == 3
    assert len(log.errors()) == 1 and "p1" in log.errors()[0]
    assert log.errors()[0].startswith("fmi2ExitInitializationMode: ")
    assert status_of(slave.doStep, 0.0, 1e-3) == 3  # the error state
    assert [m for s, m in log.messages if s == 0] == []  # no debug message with logging off
    slave.freeInstance()


def test_fmi2_bad_value_reference_and_refused_sets_are_named(folder, tmp_path):
    log = Log()
    slave, vr = fmi2_slave(folder, "MaglevPlant", tmp_path, log)
    assert status_of(slave.getReal, [999]) == 3
    assert log.errors()[-1] == "fmi2GetReal: value reference 999: no such variable; " \
                               f"expected 0..{len(vr) - 1}"
    slave.reset()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    assert status_of(slave.setReal, [vr["M"]], [0.3]) == 3
    assert "fmi2SetReal refused: M: parameter is fixed after initialisation; value 0.3 " \
           "ignored" in log.errors()[-1]
    slave.reset()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    assert status_of(slave.setReal, [vr["e"]], [float("nan")]) == 3
    assert "e: an input must be a finite number; value nan ignored" in log.errors()[-1]
    assert slave.getReal([vr["y"]]) == [0.06]  # the value ignored, the outputs finite
    slave.freeInstance()


def test_fmi3_with_logging_off_never_calls_log_message(folder, tmp_path):
    log = Log()
    slave, vr = fmi3_slave(folder, "MaglevStateFeedback", tmp_path, log, logging_on=False)
    slave.enterInitializationMode(startTime=0.0)
    slave.setFloat64([vr["p1"], vr["p2"], vr["p3"]], [-2.0, -2.0, -2.0])
    assert status_of(slave.exitInitializationMode) == 3  # reported by the status alone
    assert status_of(slave.doStep, 0.0, 1e-3) == 3
    assert log.messages == []
    slave.freeInstance()
    log = Log()
    slave, vr = fmi3_slave(folder, "MaglevStateFeedback", tmp_path, log, logging_on=True)
    slave.enterInitializationMode(startTime=0.0)
    slave.setFloat64([vr["p1"], vr["p2"], vr["p3"]], [-2.0, -2.0, -2.0])
    assert status_of(slave.exitInitializationMode) == 3
    assert log.errors()[0].startswith("fmi3ExitInitializationMode: ")
    slave.freeInstance()


def test_fmi3_time_starts_at_start_time_and_event_mode_is_refused(folder, tmp_path):
    log = Log()
    slave, vr = fmi3_slave(folder, "MaglevPlant", tmp_path, log)
    slave.enterInitializationMode(startTime=0.5)
    slave.exitInitializationMode()
    assert slave.getFloat64([vr["time"]]) == [0.5]
    slave.doStep(0.5, 1e-3)
    assert slave.getFloat64([vr["time"]]) == [0.501]
    slave.freeInstance()
    path = native_paths(folder, 3)["MaglevPlant"]
    md = read_model_description(str(path))
    lib = ctypes.CDLL(str(next(Path(extract(str(path), unzipdir=str(tmp_path / "ev")))
                               .joinpath("binaries").rglob("*.so"))))
    lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    messages = []
    callback = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p,
                                ctypes.c_char_p)(lambda e, s, c, m: messages.append(m.decode()))
    instance = lib.fmi3InstantiateCoSimulation(
        b"t", md.guid.encode(), None, False, False, True, False, None, ctypes.c_size_t(0),
        None, callback, None)
    assert instance is None
    assert messages and "eventModeUsed" in messages[0] and "hasEventMode" in messages[0]


@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_state_round_trips_serialised(folder, tmp_path, version):
    log = Log()
    make = fmi2_slave if version == 2 else fmi3_slave
    slave, vr = make(folder, "MaglevPlant", tmp_path, log)
    get = slave.getReal if version == 2 else slave.getFloat64
    set_ = slave.setReal if version == 2 else slave.setFloat64
    if version == 2:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    else:
        slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    set_([vr["e"]], [9.0])
    for k in range(10):
        slave.doStep(k * 1e-3, 1e-3)
    state = slave.getFMUState() if version == 3 else slave.getFMUstate()
    blob = (slave.serializeFMUState(state) if version == 3 else slave.serializeFMUstate(state))
    ahead = []
    for k in range(10, 20):
        slave.doStep(k * 1e-3, 1e-3)
        ahead.append(get([vr["y"], vr["v"], vr["i"]]))
    restored = (slave.deserializeFMUState(blob) if version == 3
                else slave.deSerializeFMUstate(blob))
    (slave.setFMUState if version == 3 else slave.setFMUstate)(restored)
    again = []
    for k in range(10, 20):
        slave.doStep(k * 1e-3, 1e-3)
        again.append(get([vr["y"], vr["v"], vr["i"]]))
    assert again == ahead and ahead[0] != ahead[-1]  # the same trace, bit for bit; it moves
    assert log.errors() == []
    slave.freeInstance()


def test_a_native_run_records_its_edition(folder, tmp_path):
    import json

    from harness.runs import run_scenario

    out = run_scenario("linear_observer", output_dir=tmp_path, stop_time=0.05, fmu_dir=folder,
                       build=False, edition="native")
    record = json.loads(out.json.read_text())
    assert record["edition"] == "native" and out.result.ok
    scenario_toml = tmp_path / "mine.toml"  # the scenario key does the same
    from harness.scenario import SCENARIO_DIR

    scenario_toml.write_text('edition = "native"\n'
                             + (SCENARIO_DIR / "linear_observer.toml").read_text())
    out = run_scenario(scenario_toml, output_dir=tmp_path, stop_time=0.05, fmu_dir=folder,
                       build=False)
    assert json.loads(out.json.read_text())["edition"] == "native"
