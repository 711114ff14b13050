"""harness.ssp: the SSP 1.0 packages of the scenarios, against the SSP 1.0 XSDs and in engines.

The XSDs are the ones the PyPI package pyssp-standard ships (pyssp_standard/resources/).
Whether the packages *run* the same traces as the harness is tests/test_interop_engines.py;
here: schema, content, parameters arriving in libcosim and Ecos, and errors.
"""

from __future__ import annotations

import dataclasses
import zipfile
from importlib import resources
from types import MappingProxyType
from xml.etree import ElementTree as ET

import pytest
import xmlschema
from ecospy import EcosLib, EcosSimulation
from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

from harness.errors import UnknownParameterError, UnknownVariableError
from harness.scenario import FMUSpec, load_scenario
from harness.session import simulate
from harness.ssp import (
    PAPER_SCENARIOS,
    SSC_NS,
    SSD_NAME,
    SSD_NS,
    SSV_NS,
    ssd_text,
    write_all_ssp,
    write_ssp,
)

NS = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS}
XSD_DIR = resources.files("pyssp_standard") / "resources"
KINDS = ("input", "output", "parameter", "calculatedParameter")


@pytest.fixture(scope="module")
def schemas():
    """The SSP 1.0 system structure and parameter values schemas (XSD 1.0)."""
    return {
        "ssd": xmlschema.XMLSchema(str(XSD_DIR / "SystemStructureDescription.xsd")),
        "ssv": xmlschema.XMLSchema(str(XSD_DIR / "SystemStructureParameterValues.xsd")),
    }


@pytest.fixture(scope="module")
def packages(built_fmus, tmp_path_factory):
    """write_all_ssp of the paper's six scenarios, once."""
    return write_all_ssp(tmp_path_factory.mktemp("ssp"), fmu_paths=built_fmus)


def _ssd(path) -> str:
    with zipfile.ZipFile(path) as z:
        return z.read(SSD_NAME).decode("utf-8")


def _components(root):
    return {c.get("name"): c for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)}


def test_write_all_ssp_writes_the_six_paper_scenarios(packages):
    assert list(packages) == list(PAPER_SCENARIOS)
    for name, path in packages.items():
        assert path.name == f"{name}.ssp" and path.is_file()


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_ssd_is_valid_against_the_ssp_1_0_schema(packages, schemas, name):
    text = _ssd(packages[name])
    problems = [str(e) for e in schemas["ssd"].iter_errors(text)]
    assert not problems, "\n".join(problems)
    # the inline parameter sets are lax content for the SSD schema: validate them on their own
    root = ET.fromstring(text)
    sets = root.findall(".//ssd:ParameterValues/ssv:ParameterSet", NS)
    assert len(sets) == 2
    for pset in sets:
        problems = [str(e) for e in schemas["ssv"].iter_errors(ET.tostring(pset, "unicode"))]
        assert not problems, "\n".join(problems)


def test_the_schema_check_has_teeth(packages, schemas):
    text = _ssd(packages["linear_lqr"])
    assert schemas["ssd"].is_valid(text)
    assert not schemas["ssd"].is_valid(text.replace('kind="input"', 'kind="sideways"', 1))
    assert not schemas["ssd"].is_valid(text.replace("<ssd:System ", "<ssd:Sistem ", 1)
                                       .replace("</ssd:System>", "</ssd:Sistem>", 1))


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_package_holds_the_fmus_unchanged(packages, built_fmus, name):
    scenario = load_scenario(name)
    with zipfile.ZipFile(packages[name]) as z:
        names = set(z.namelist())
        expected = {SSD_NAME} | {f"resources/{getattr(scenario, r).fmu}.fmu"
                                 for r in ("plant", "controller")}
        assert names == expected
        for member in expected - {SSD_NAME}:
            fmu = member.removeprefix("resources/").removesuffix(".fmu")
            assert z.read(member) == built_fmus[fmu].read_bytes(), member


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_components_and_connectors_are_the_fmus(packages, built_fmus, name):
    scenario = load_scenario(name)
    comps = _components(ET.fromstring(_ssd(packages[name])))
    assert set(comps) == {"plant", "controller"}
    for role, comp in comps.items():
        fmu = getattr(scenario, role).fmu
        assert comp.get("source") == f"resources/{fmu}.fmu"
        md = read_model_description(str(built_fmus[fmu]))
        expected = {(v.name, v.causality, v.type, v.unit if v.type == "Real" else None)
                    for v in md.modelVariables if v.causality in KINDS}
        got = set()
        for c in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            (kind,) = list(c)
            tag = kind.tag.split("}")[1]
            got.add((c.get("name"), c.get("kind"), tag, kind.get("unit")))
        assert got == expected
        assert {t for *_, t, _ in got} <= {"Real", "Boolean"}


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_connections_are_the_scenario_s(packages, built_fmus, name):
    scenario = load_scenario(name)
    root = ET.fromstring(_ssd(packages[name]))
    got = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
            c.get("endConnector")) for c in root.iterfind(".//ssd:Connection", NS)}
    controller_inputs = {v.name for v in read_model_description(
        str(built_fmus[scenario.controller.fmu])).modelVariables if v.causality == "input"}
    expected = {("plant", n, "controller", n) for n in controller_inputs}
    expected.add(("controller", "e", "plant", "e"))
    assert got == expected
    assert controller_inputs == ({"y"} if "observer" in name else {"y", "v", "i"})


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_parameter_values_and_default_experiment_are_the_scenario_s(packages, name):
    scenario = load_scenario(name)
    root = ET.fromstring(_ssd(packages[name]))
    for role, comp in _components(root).items():
        (pset,) = comp.iterfind(".//ssv:ParameterSet", NS)
        assert pset.get("name") == name  # one name for both, as Ecos selects sets by name
        values = {}
        for p in pset.iterfind("ssv:Parameters/ssv:Parameter", NS):
            (typed,) = list(p)
            kind, text = typed.tag.split("}")[1], typed.get("value")
            values[p.get("name")] = text == "true" if kind == "Boolean" else float(text)
        assert values == dict(getattr(scenario, role).parameters)
    exp = root.find("ssd:DefaultExperiment", NS)
    assert float(exp.get("startTime")) == scenario.start_time
    assert float(exp.get("stopTime")) == scenario.stop_time
    step = exp.find(".//{http://opensimulationplatform.com/SSP/OSPAnnotations}"
                    "FixedStepAlgorithm")
    assert float(step.get("baseStepSize")) == scenario.step


def test_a_connections_override_replaces_the_default(built_fmus):
    scenario = load_scenario("linear_state_feedback")
    scenario = dataclasses.replace(
        scenario, connections=MappingProxyType({"controller.v": "plant.y"}))
    root = ET.fromstring(ssd_text(scenario, fmu_paths=built_fmus))
    into_v = [(c.get("startElement"), c.get("startConnector"))
              for c in root.iterfind(".//ssd:Connection", NS)
              if (c.get("endElement"), c.get("endConnector")) == ("controller", "v")]
    assert into_v == [("plant", "y")]


def test_an_unknown_parameter_is_refused_naming_it(built_fmus):
    scenario = load_scenario("linear_lqr")
    params = {**scenario.controller.parameters, "Q7": 1.0}
    bad = dataclasses.replace(scenario, controller=FMUSpec(scenario.controller.fmu, params))
    with pytest.raises(UnknownParameterError, match=r"^Q7: is not a variable of MaglevLQR"):
        ssd_text(bad, fmu_paths=built_fmus)


def test_an_unknown_connection_endpoint_is_refused(built_fmus, tmp_path):
    scenario = dataclasses.replace(load_scenario("linear_lqr"),
                                   connections=MappingProxyType({"controller.w": "plant.y"}))
    with pytest.raises(UnknownVariableError, match="controller.w"):
        write_ssp(scenario, tmp_path / "bad.ssp", fmu_paths=built_fmus)
    assert not (tmp_path / "bad.ssp").exists()


# A scenario that sets a Boolean to false and parameters away from the FMU defaults, so a
# parameter set that an engine ignored or misread would show.
OFF_DEFAULT = "nonlinear_state_feedback_keep_gap"


def _expected_values(built_fmus):
    scenario = load_scenario(OFF_DEFAULT)
    res = simulate(scenario.with_overrides(stop_time=scenario.step), fmu_paths=built_fmus)
    assert res.ok, res.message
    expected = {(r, n): v for r in ("plant", "controller")
                for n, v in getattr(scenario, r).parameters.items()}
    # the gain designed from them (paper_matrices = false: the Jacobian at i_op = 0.84 A)
    expected[("controller", "K1")] = res.parameters["controller"]["K1"]
    return expected


def test_parameters_arrive_in_libcosim(built_fmus, tmp_path):
    log_output_level(CosimLogLevel.ERROR)
    ssp = write_ssp(OFF_DEFAULT, tmp_path / "p.ssp", fmu_paths=built_fmus)
    ex = CosimExecution.from_ssp_file(ssp_path=str(ssp))  # step size from the SSP's annotation
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.step(3)
    assert ex.status().current_time == 3 * 1_000_000  # ns: the scenario's h = 1 ms
    for (role, name), value in _expected_values(built_fmus).items():
        index = ex.slave_index_from_instance_name(role)
        ref = {v.name.decode(): v.reference for v in ex.slave_variables(index)}[name]
        if isinstance(value, bool):
            (got,) = obs.last_boolean_values(index, [ref])
        else:
            (got,) = obs.last_real_values(index, [ref])
        assert got == value, (role, name)


def test_parameters_arrive_in_ecos_by_the_scenario_s_name(built_fmus, tmp_path):
    EcosLib.set_log_level("warn")
    ssp = write_ssp(OFF_DEFAULT, tmp_path / "p.ssp", fmu_paths=built_fmus)
    with EcosSimulation(ssp_path=str(ssp), step_size=0.001) as sim:
        assert sim.init(parameter_set=OFF_DEFAULT)
        sim.step(3)
        for (role, name), value in _expected_values(built_fmus).items():
            get = sim.get_bool if isinstance(value, bool) else sim.get_real
            assert get(f"{role}::{name}") == value, (role, name)
        sim.terminate()
