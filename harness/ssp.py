"""SSP 1.0 export of a scenario: one ``.ssp`` package that other co-simulation tools load as is.

The package (a zip) holds

* ``SystemStructure.ssd`` -- the system: both components (``plant`` and ``controller``, named
  after their role as in the harness) with *all* their connectors, kind and type taken from the
  FMUs' model descriptions (``input`` / ``output`` / ``parameter`` / ``calculatedParameter``,
  ``ssc:Real`` with its unit or ``ssc:Boolean``); the connections of the scenario (the harness's
  defaults with the scenario's ``[connections]`` applied, :func:`harness.wiring.plan_connections`);
  the scenario's parameter values as an ``ssv:ParameterSet`` inline in each component's
  ``ssd:ParameterBindings`` (both sets carry the scenario's name, so engines that select parameter
  sets by name, such as Ecos, apply both with one name); the units; and the
  ``ssd:DefaultExperiment`` (start and stop time) with an OSP annotation giving the fixed
  communication step, which libcosim (``cosim run``, ``from_ssp_file`` without a step size) uses.
* ``resources/<Name>.fmu`` -- the FMUs, copied unchanged.

The files follow the SSP 1.0 XSDs (a test validates them) and use the namespace prefixes
``ssd:``, ``ssc:``, ``ssv:``, which libcosim and Ecos look for literally.

What an SSP cannot carry: the harness's master algorithm and bounds. Engines use their own
master (libcosim and Ecos: Jacobi-like, see docs/hosts.md, "What differs between
engines"); ``[bounds]`` and ``[expect]`` are harness checks and are not exported.

Everything here is a pure function (the CLI only maps ``mbss ssp`` onto :func:`write_ssp` and
:func:`write_all_ssp`).
"""

from __future__ import annotations

import shutil
import zipfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from .errors import ScenarioValueError
from .fmu_archive import read_model_description
from .fmus import fmu_path
from .paths import output_dir, output_file
from .result import atomic_output
from .scenario import PAPER_SCENARIOS, Scenario, load_scenario
from .wiring import ROLES, FMUInterface, check_parameters, plan_connections
from .xsd import xs_double

__all__ = [
    "OSP_NS",
    "PAPER_SCENARIOS",
    "SSC_NS",
    "SSD_NAME",
    "SSD_NS",
    "SSV_NS",
    "ssd_text",
    "write_all_ssp",
    "write_ssp",
]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
_PREFIXES = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS}
for _prefix, _uri in _PREFIXES.items():
    ET.register_namespace(_prefix, _uri)

#: File name of the system structure inside the package (the SSP default).
SSD_NAME = "SystemStructure.ssd"
# FMI 2.0 causality -> SSD connector kind (local and independent variables are not connectors)
_KINDS = {
    "input": "input",
    "output": "output",
    "parameter": "parameter",
    "calculatedParameter": "calculatedParameter",
}
_SSC_TYPES = {"Real": "Real", "Boolean": "Boolean", "Integer": "Integer", "String": "String"}
_BASE_UNIT_EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class _Component:
    """One FMU of the system: its role, file, model description and scenario parameters."""

    role: str
    path: Path
    md: object  # fmpy.model_description.ModelDescription
    parameters: Mapping[str, object]

    @property
    def identifier(self) -> str:
        return self.md.coSimulation.modelIdentifier

    @property
    def source(self) -> str:
        return f"resources/{self.path.name}"

    def interface(self) -> FMUInterface:
        return FMUInterface.of(self.md)


def _q(prefix: str, tag: str) -> str:
    return f"{{{_PREFIXES[prefix]}}}{tag}"


def _sub(parent: ET.Element, prefix: str, tag: str, **attrs) -> ET.Element:
    return ET.SubElement(parent, _q(prefix, tag), {k: v for k, v in attrs.items() if v})


def _real_text(value: float) -> str:
    """xs:double lexical form; shortest round-trip decimal for finite values."""
    return xs_double(value)


def _components(
    scenario: Scenario, fmu_dir: str | Path | None, fmu_paths: Mapping[str, Path] | None
) -> list[_Component]:
    comps = []
    for role in ROLES:
        spec = getattr(scenario, role)
        path = fmu_path(spec.fmu, fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                        edition=scenario.edition)  # SSP 1.0: the FMI 2.0 editions
        comps.append(_Component(role, path, read_model_description(str(path)), spec.parameters))
    return comps


def _connectors(elem: ET.Element, comp: _Component) -> None:
    conns = _sub(elem, "ssd", "Connectors")
    for v in comp.md.modelVariables:
        kind = _KINDS.get(v.causality)
        if kind is None or v.type not in _SSC_TYPES:
            continue
        c = _sub(conns, "ssd", "Connector", name=v.name, kind=kind, description=v.description)
        _sub(c, "ssc", _SSC_TYPES[v.type], unit=v.unit if v.type == "Real" else None)


def _parameter_bindings(elem: ET.Element, comp: _Component, set_name: str) -> None:
    if not comp.parameters:
        return
    variables = {v.name: v for v in comp.md.modelVariables}
    binding = _sub(_sub(elem, "ssd", "ParameterBindings"), "ssd", "ParameterBinding")
    pset = _sub(_sub(binding, "ssd", "ParameterValues"), "ssv", "ParameterSet",
                version="1.0", name=set_name)
    params = _sub(pset, "ssv", "Parameters")
    for name, value in comp.parameters.items():
        var = variables[name]
        p = _sub(params, "ssv", "Parameter", name=name)
        if var.type == "Real":
            _sub(p, "ssv", "Real", value=_real_text(value), unit=var.unit)
        elif var.type == "Boolean":
            _sub(p, "ssv", "Boolean", value="true" if value else "false")
        elif var.type == "Integer":
            _sub(p, "ssv", "Integer", value=str(int(value)))
        else:
            _sub(p, "ssv", "String", value=str(value))


def _units(root: ET.Element, comps: Iterable[_Component]) -> None:
    units = {}
    for comp in comps:
        for u in comp.md.unitDefinitions:
            units.setdefault(u.name, u)
    if not units:
        return
    container = _sub(root, "ssd", "Units")
    for name in sorted(units):
        b = units[name].baseUnit
        unit = _sub(container, "ssc", "Unit", name=name)
        attrs = {}
        if b is not None:
            attrs = {e: str(getattr(b, e)) for e in _BASE_UNIT_EXPONENTS if getattr(b, e)}
            if b.factor != 1.0:
                attrs["factor"] = _real_text(b.factor)
            if b.offset != 0.0:
                attrs["offset"] = _real_text(b.offset)
        _sub(unit, "ssc", "BaseUnit", **attrs)


def _default_experiment(root: ET.Element, scenario: Scenario) -> None:
    exp = _sub(root, "ssd", "DefaultExperiment",
               startTime=_real_text(scenario.start_time), stopTime=_real_text(scenario.stop_time))
    ann = _sub(_sub(exp, "ssd", "Annotations"), "ssc", "Annotation",
               type="com.opensimulationplatform")
    _sub(_sub(ann, "osp", "Algorithm"), "osp", "FixedStepAlgorithm",
         baseStepSize=_real_text(scenario.step))


def _build(scenario: Scenario, comps: list[_Component]) -> ET.Element:
    for comp in comps:
        check_parameters({v.name: v for v in comp.md.modelVariables}, comp.parameters,
                         f"{comp.identifier} ({comp.role})")
    plant, controller = (c.interface() for c in comps)
    connections = plan_connections(plant, controller, scenario.connections)

    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.name,
                       "generationTool": "mbss harness.ssp"})
    system = _sub(root, "ssd", "System", name=scenario.name, description=scenario.title)
    elements = _sub(system, "ssd", "Elements")
    for comp in comps:
        elem = _sub(elements, "ssd", "Component", name=comp.role, source=comp.source,
                    type="application/x-fmu-sharedlibrary", implementation="CoSimulation")
        _connectors(elem, comp)
        _parameter_bindings(elem, comp, scenario.name)
    conns = _sub(system, "ssd", "Connections")
    for c in connections:
        _sub(conns, "ssd", "Connection", startElement=c.src_role, startConnector=c.src,
             endElement=c.dst_role, endConnector=c.dst)
    _units(root, comps)
    _default_experiment(root, scenario)
    return root


def _scenario(scenario: Scenario | str | Path) -> Scenario:
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if sc.inputs:
        # SSP 1.0 binds parameter values (SSV), not signals over time: refuse, do not drop them
        raise ScenarioValueError(
            f"inputs: scenario {sc.name!r} drives {', '.join(sc.inputs)} over time, which an "
            "SSP 1.0 package cannot express (it binds parameter values only); expected a "
            f"scenario without [inputs] (run this one with `mbss run {sc.name}`)")
    return sc


def ssd_text(
    scenario: Scenario | str | Path,
    *,
    fmu_dir: str | Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
) -> str:
    """The ``SystemStructure.ssd`` of a scenario, as XML text.

    Parameters
    ----------
    scenario : Scenario, or str or path
        A loaded scenario, or a scenario name / TOML path for :func:`load_scenario`.
    fmu_dir, fmu_paths
        Where the FMUs are, as for :func:`harness.session.simulate`; their model descriptions
        give the connectors (only read, nothing is instantiated).

    Raises
    ------
    ConfigurationError
        (subclasses of) for an unknown scenario, a missing FMU, an unknown parameter or
        connection endpoint, or a value of the wrong type.
    """
    sc = _scenario(scenario)
    root = _build(sc, _components(sc, fmu_dir, fmu_paths))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def write_ssp(
    scenario: Scenario | str | Path,
    out_path: str | Path,
    *,
    fmu_dir: str | Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
) -> Path:
    """Write the SSP 1.0 package of a scenario to ``out_path`` (a ``.ssp`` zip file).

    The file is written atomically (complete or not at all). It loads in libcosim
    (``CosimExecution.from_ssp_file(ssp_path=..., step_size=ns)``, ``cosim run``) and Ecos
    (``EcosSimulation(ssp_path=..., step_size=s)``, then ``init(parameter_set=<scenario name>)``)
    without edits.

    Parameters
    ----------
    scenario : Scenario, or str or path
        A loaded scenario, or a scenario name / TOML path.
    out_path : str or path
        The package to write; its folder is created if needed.
    fmu_dir, fmu_paths
        Where the FMUs are, as for :func:`harness.session.simulate`.

    Returns
    -------
    Path
        ``out_path``.
    """
    output_file(out_path, "-o")  # a folder of that name: refused before anything is read
    sc = _scenario(scenario)
    comps = _components(sc, fmu_dir, fmu_paths)
    root = _build(sc, comps)
    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
    out_path = Path(out_path)
    with atomic_output(out_path) as tmp, zipfile.ZipFile(tmp, "w") as z:
        z.writestr(SSD_NAME, text.encode("utf-8"), compress_type=zipfile.ZIP_DEFLATED)
        for source, path in {c.source: c.path for c in comps}.items():
            # an FMU is already a zip: stored, not compressed again
            with path.open("rb") as src, z.open(source, "w") as dst:
                shutil.copyfileobj(src, dst)
    return out_path


def write_all_ssp(
    out_dir: str | Path,
    *,
    fmu_dir: str | Path | None = None,
    fmu_paths: Mapping[str, Path] | None = None,
    names: Iterable[str] = PAPER_SCENARIOS,
) -> dict[str, Path]:
    """Write ``<out_dir>/<name>.ssp`` for each scenario name (default: the paper's six).

    Returns
    -------
    dict
        ``{scenario name: path of its package}``, in the order of ``names``.
    """
    out_dir = output_dir(out_dir, "-o")  # a file there: refused before the first package
    return {
        name: write_ssp(name, out_dir / f"{name}.ssp", fmu_dir=fmu_dir, fmu_paths=fmu_paths)
        for name in names
    }
