"""Build the FMUs of the registry with pythonfmu and complete their model descriptions.

``mbss build [--dest DIR] [--only NAME ...]`` (and the repository's ``python build_fmu.py``) run
:func:`build_all`. pythonfmu 0.7.0 writes the variables, the capability flags and the
``DefaultExperiment`` (a class attribute of the slaves), but no units, no ``InitialUnknowns`` and
no output ``dependencies``; :func:`complete_model_description` adds them (SI ``UnitDefinitions``
and a ``unit`` on every Real, ``InitialUnknowns``, output ``dependencies`` from each FMU's
variable table). Each FMU ships the helper modules its script imports and a
``resources/requirements.txt`` of the packages they import (:mod:`harness.registry`); every FMU is
then checked with ``fmpy.validation.validate_fmu``.

Building reads only ``fmu_src/`` (package data of an installed mbss) and writes only ``dest``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from xml.etree import ElementTree as ET

from harness.errors import FMUBuildError
from harness.registry import FMU_SOURCES, FMUSource
from harness.xsd import xs_double

__all__ = ["UNITS", "build_all", "build_one", "complete_model_description", "markdown_tables"]

#: SI base-unit exponents of every unit used by the variable tables.
UNITS = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "A": {"A": 1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "kg": {"kg": 1},
    "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "H": {"kg": 1, "m": 2, "s": -2, "A": -2},
    "N.m2/A2": {"kg": 1, "m": 3, "s": -2, "A": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "A/(m.s)": {"A": 1, "m": -1, "s": -1},
    "V/m": {"kg": 1, "m": 1, "s": -3, "A": -1},
    "V.s/m": {"kg": 1, "m": 1, "s": -2, "A": -1},
    "V/A": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "V2/m2": {"kg": 2, "m": 2, "s": -6, "A": -2},
    "V2.s2/m2": {"kg": 2, "m": 2, "s": -4, "A": -2},
    "V2/A2": {"kg": 2, "m": 4, "s": -6, "A": -4},
    "N": {"kg": 1, "m": 1, "s": -2},
    "V/(m.s)": {"kg": 1, "m": 1, "s": -4, "A": -1},
    "V2/(m2.s2)": {"kg": 2, "m": 2, "s": -8, "A": -2},
}
#: The capability flags every FMU declares (its full state is the slave's ``STATE``).
_OPTIONS = {"needsExecutionTool": False, "canGetAndSetFMUstate": True,
            "canSerializeFMUstate": True}


def build_all(
    dest: str | Path,
    only: Iterable[str] | None = None,
    *,
    validate: bool = True,
    log: Callable[[str], None] | None = None,
) -> dict[str, Path]:
    """Build (and validate) FMUs of the registry into ``dest``.

    Parameters
    ----------
    dest : path
        Folder for ``<Name>.fmu`` (created if missing).
    only : iterable of str, optional
        Model identifiers to build (default: every FMU of :data:`harness.registry.FMU_NAMES`).
    validate : bool
        Check each FMU with ``fmpy.validation.validate_fmu``.
    log : callable, optional
        ``log(line)`` told about each FMU built.

    Returns
    -------
    dict
        ``{model identifier: path of the .fmu}``.

    Raises
    ------
    FMUBuildError
        An unknown name, or an FMU that failed to build or to validate (the message names it).
    """
    names = list(FMU_SOURCES) if only is None else list(only)
    unknown = [n for n in names if n not in FMU_SOURCES]
    if unknown:
        raise FMUBuildError(f"{unknown[0]}: no such FMU; expected one of {', '.join(FMU_SOURCES)}")
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    built = {}
    for name in names:
        built[name] = build_one(FMU_SOURCES[name], dest)
        if validate:
            _validate(name, built[name])
        if log is not None:
            log(f"{name}: {built[name]}" + (" (validate_fmu: no problems)" if validate else ""))
    return built


def _validate(name: str, path: Path) -> None:
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(path))
    if problems:
        raise FMUBuildError(f"{name}: validate_fmu reports {problems}")


def build_one(source: FMUSource, dest: Path) -> Path:
    """Build one FMU with pythonfmu, then complete its modelDescription.xml in place."""
    from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory(prefix="mbss_build_") as tmp:
        requirements = Path(tmp) / "requirements.txt"
        requirements.write_text(_requirements_text(source))
        try:
            path = Path(FmuBuilder.build_FMU(
                source.script, dest=dest, project_files=[*source.modules, requirements],
                **_OPTIONS,
            ))
        except Exception as exc:  # pythonfmu raises what it likes; name the FMU
            raise FMUBuildError(f"{source.name}: pythonfmu failed to build it: {exc}") from exc
    slave = source.slave_class()(instance_name="build", resources=str(source.script.parent))
    _rewrite_model_description(path, lambda xml: complete_model_description(xml, slave))
    return path


def _requirements_text(source: FMUSource) -> str:
    header = (f"# what {source.name} imports at run time beyond the standard library "
              "(pythonfmu is embedded in resources/)")
    return "\n".join([header, *source.requirements()]) + "\n"


def complete_model_description(xml: bytes, slave) -> bytes:
    """Add units, dependencies and initial unknowns to pythonfmu's XML; return the new XML.

    Parameters
    ----------
    xml : bytes
        The modelDescription.xml pythonfmu wrote.
    slave : mbss_fmu_base.MbssSlave
        An instance of the FMU's slave class (its ``VARIABLES`` table is the authority).
    """
    root = ET.fromstring(xml)
    table = {v.name: v for v in slave.VARIABLES}
    _insert_after(root, ("CoSimulation",), _unit_definitions(table))
    index = {}
    for k, sv in enumerate(root.find("ModelVariables"), start=1):
        var = table[sv.get("name")]
        index[var.name] = k
        if not sv.get("description"):
            raise FMUBuildError(f"{slave.modelName}: variable {var.name} has no description")
        real = sv.find("Real")
        if real is not None:
            real.set("unit", var.unit or "1")
            if real.get("start") is not None:
                real.set("start", xs_double(real.get("start")))
    _model_structure(root.find("ModelStructure"), slave.VARIABLES, index)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _model_structure(structure: ET.Element, variables, index: Mapping[str, int]) -> None:
    """Outputs with their dependencies, then the InitialUnknowns (in index order)."""
    for child in list(structure):
        structure.remove(child)
    node = ET.SubElement(structure, "Outputs")
    for var in variables:
        if var.causality == "output":
            ET.SubElement(node, "Unknown", _dependencies(var, index))
    initial = ET.SubElement(structure, "InitialUnknowns")
    unknowns = [v for v in variables if v.causality in ("output", "calculatedParameter")]
    for var in sorted(unknowns, key=lambda v: index[v.name]):
        ET.SubElement(initial, "Unknown", {"index": str(index[var.name])})


def _dependencies(var, index):
    deps = " ".join(str(index[d]) for d in var.depends)
    attrib = {"index": str(index[var.name]), "dependencies": deps}
    if var.depends:
        attrib["dependenciesKind"] = " ".join("dependent" for _ in var.depends)
    return attrib


def _unit_definitions(table) -> ET.Element:
    node = ET.Element("UnitDefinitions")
    used = sorted({v.unit or "1" for v in table.values() if v.kind == "Real"})
    for unit in used:
        if unit not in UNITS:
            raise FMUBuildError(f"{unit}: unit has no SI definition in harness.build.UNITS")
        u = ET.SubElement(node, "Unit", {"name": unit})
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[unit].items()})
    return node


def _insert_after(root, after_tags, element) -> None:
    position = 0
    for k, child in enumerate(root):
        if child.tag in after_tags:
            position = k + 1
    root.insert(position, element)


def _rewrite_model_description(path: Path, transform) -> None:
    """Rewrite modelDescription.xml inside the zip (atomically: new zip, then replace)."""
    tmp = path.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = transform(data)
            out.writestr(item, data)
    os.replace(tmp, path)


def markdown_tables() -> str:
    """The README's tables of every FMU variable (name, causality, unit, default, description).

    Plants first, then controllers, each in name order.
    """
    lines = []
    for source in sorted(FMU_SOURCES.values(), key=lambda s: (s.role != "plant", s.name)):
        cls = source.slave_class()
        doc = sys.modules[cls.__module__].__doc__ or ""
        lines += [f"### `{source.name}`", "", "\n\n".join(doc.strip().split("\n\n")[:2]), "",
                  "| variable | causality | unit | default | description |",
                  "|---|---|---|---|---|"]
        for var in cls.VARIABLES:
            default = "" if var.start is None else repr(var.start).replace("inf", "INF")
            if var.depends:
                default = f"(feedthrough from {', '.join(var.depends)})"
            lines.append(f"| `{var.name}` | {var.causality} | {var.unit or '-'} | {default} "
                         f"| {var.description} |")
        lines.append("")
    return "\n".join(lines)
