"""Build the FMUs of the registry with pythonfmu and pythonfmu3 and complete their model
descriptions.

``mbss build [--dest DIR] [--only NAME ...] [--fmi-version 2|3|both]`` (and the repository's
``python build_fmu.py``) run :func:`build_all`: the FMI 2.0 edition of each FMU into
``<dest>/<Name>.fmu`` and the FMI 3.0 edition into ``<dest>/fmi3/<Name>.fmu`` (:data:`EDITIONS`).
An edition is the model ``fmu_src/<Name>.py`` behind the front end of its FMI version
(:mod:`harness.registry`); the build writes its script, ``resources/<Name>_fmi<v>.py``.
pythonfmu 0.7.0 writes the variables, the capability flags and the ``DefaultExperiment`` (a class
attribute of the slaves), but no units, no ``InitialUnknowns`` and no output ``dependencies``;
:func:`complete_model_description` adds them (SI ``UnitDefinitions`` and a ``unit`` on every
Real, ``InitialUnknowns``, output ``dependencies`` from each FMU's variable table); the FMI 3
editions get theirs from :mod:`harness.build_fmi3`. Each FMU ships the helper modules its
edition imports and a ``resources/requirements.txt`` of the packages they import
(:mod:`harness.registry`); every FMU is then checked with ``fmpy.validation.validate_fmu``.

Building reads only ``fmu_src/`` (package data of an installed mbss) and writes only ``dest``.
"""

from __future__ import annotations

import importlib
import os
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from .errors import FMUBuildError
from .registry import FMI_VERSIONS, FMU_SOURCES, FMUSource
from .xsd import xs_double

__all__ = ["EDITIONS", "UNITS", "Edition", "build_all", "build_compiled_loop", "build_editions",
           "build_one", "complete_model_description", "edition_script", "markdown_tables"]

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
    "s": {"s": 1},
}


@dataclass(frozen=True)
class Edition:
    """How the FMUs of one FMI version are built.

    Attributes
    ----------
    version : int
        The FMI major version (2 or 3).
    folder : str
        Where its FMUs go under ``dest`` ("" : ``dest`` itself).
    builder : str
        The module whose ``FmuBuilder.build_FMU`` builds it.
    front : str
        The front-end class the edition's script puts behind the model.
    options : dict
        The capability flags every FMU of it declares (its full state is the slave's
        ``STATE``), as its builder spells them.
    complete : str
        ``module:function`` completing the builder's modelDescription.xml: ``(xml, slave)``.
    """

    version: int
    folder: str
    builder: str
    front: str
    options: dict = field(default_factory=dict)
    complete: str = f"{__name__}:complete_model_description"

    def dest(self, dest: Path) -> Path:
        return dest / self.folder if self.folder else dest

    def completion(self) -> Callable[[bytes, object], bytes]:
        module, _, name = self.complete.partition(":")
        return getattr(importlib.import_module(module), name)


#: FMI version -> how its editions are built.
EDITIONS = {
    2: Edition(2, "", "pythonfmu.builder", "Fmi2Slave",
               {"needsExecutionTool": False, "canGetAndSetFMUstate": True,
                "canSerializeFMUstate": True}),
    3: Edition(3, "fmi3", "pythonfmu3.builder", "Fmi3Slave",
               {"needsExecutionTool": False, "canGetAndSetFMUState": True,
                "canSerializeFMUState": True, "canHandleVariableCommunicationStepSize": True},
               f"{__package__}.build_fmi3:complete_model_description"),
}
_SCRIPT = '''"""{name} as an FMI {version}.0 co-simulation FMU: the model of {name}.py behind
the FMI {version} front end of {front_module} (this script is written by the build).
"""

import mbss_host_exit

mbss_host_exit.use_process_venv()  # before the model's imports (numpy): see mbss_host_exit

import {name} as model  # noqa: E402
from {front_module} import {front}  # noqa: E402


class {name}(model.{name}, {front}):
    __doc__ = model.{name}.__doc__

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
'''
# Why the script's class defines a function: pythonfmu 0.7.0's loader runs the script's text
# again at every fmi2Instantiate, in the module's globals, keeps the classes it made alive (a
# list of their MRO it never frees), then releases one reference to those globals that it does
# not own.  Each function made by that run keeps one reference to them (the model scripts hold
# many); without one the module's namespace is freed at the first fmi2Instantiate and the
# second crashes the process.  pythonfmu3 0.3.4 imports the module and does not run it again.


def build_all(dest: str | Path, only: Iterable[str] | None = None, **options) -> dict[str, Path]:
    """Build (and validate) FMUs of the registry into ``dest``: :func:`build_editions` (the
    same arguments), returning ``{model identifier: path of the .fmu}`` of the lowest FMI
    version built (the FMI 2 edition unless only FMI 3 was asked)."""
    built = build_editions(dest, only, **options)
    return built[min(built)]


def build_editions(
    dest: str | Path,
    only: Iterable[str] | None = None,
    *,
    fmi_versions: Iterable[int] = FMI_VERSIONS,
    validate: bool = True,
    log: Callable[[str], None] | None = None,
) -> dict[int, dict[str, Path]]:
    """Build (and validate) FMUs of the registry into ``dest``, in each FMI version asked.

    Parameters
    ----------
    dest : path
        Folder for ``<Name>.fmu`` (FMI 2) and ``fmi3/<Name>.fmu`` (FMI 3), created if missing.
    only : iterable of str, optional
        Model identifiers to build (default: every FMU of :data:`harness.registry.FMU_NAMES`).
    fmi_versions : iterable of int
        The FMI versions to build (default: 2 and 3; see :data:`EDITIONS`).
    validate : bool
        Check each FMU with ``fmpy.validation.validate_fmu``.
    log : callable, optional
        ``log(line)`` told about each FMU built.

    Returns
    -------
    dict
        ``{FMI version: {model identifier: path of the .fmu}}``.

    Raises
    ------
    FMUBuildError
        An unknown name or FMI version, or an FMU that failed to build or to validate (the
        message names it).
    """
    names, versions = _checked(only, fmi_versions)
    built: dict[int, dict[str, Path]] = {}
    for version in versions:
        edition = EDITIONS[version]
        folder = edition.dest(Path(dest))
        folder.mkdir(parents=True, exist_ok=True)
        built[version] = {}
        for name in names:
            path = built[version][name] = build_one(FMU_SOURCES[name], folder, edition=edition)
            if validate:
                _validate(name, path)
            if log is not None:
                log(f"{name}: {path}" + (" (validate_fmu: no problems)" if validate else ""))
    return built


def build_compiled_loop(dest: Path, log: Callable[[str], None] | None = None) -> None:
    """The compiled stepping loop (:mod:`harness.cloop`) into ``dest/native/``, beside the
    FMUs; where no C compiler is found, one line says so and the harness runs its Python loop."""
    from .cloop import build_loop

    build_loop(dest, log=log or (lambda line: None))


def _checked(only, fmi_versions) -> tuple[list[str], list[int]]:
    """The names and FMI versions to build, in order; FMUBuildError for an unknown one."""
    names = list(FMU_SOURCES) if only is None else list(only)
    unknown = [n for n in names if n not in FMU_SOURCES]
    if unknown:
        raise FMUBuildError(f"{unknown[0]}: no such FMU; expected one of {', '.join(FMU_SOURCES)}")
    versions = sorted(set(fmi_versions))
    bad = [v for v in versions if v not in EDITIONS]
    if bad or not versions:
        raise FMUBuildError(f"fmi_versions: {bad or 'none'}; expected some of "
                            f"{', '.join(map(str, EDITIONS))}")
    return names, versions


def _validate(name: str, path: Path) -> None:
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(path))
    if problems:
        raise FMUBuildError(f"{name}: validate_fmu reports {problems}")


def build_one(source: FMUSource, dest: Path, *, edition: Edition = EDITIONS[2]) -> Path:
    """Build one FMU edition with its builder, then complete its modelDescription.xml in place.

    The edition's script (:func:`edition_script`) is written into a private folder; the model
    script and the edition's helper modules are its project files.
    """
    builder = importlib.import_module(edition.builder).FmuBuilder
    # (importing it puts fmu_src/ on sys.path: the script imports the model by its name)
    slave_class = source.slave_class(edition.version)
    with tempfile.TemporaryDirectory(prefix="mbss_build_") as tmp:
        requirements = Path(tmp) / "requirements.txt"
        requirements.write_text(_requirements_text(source, edition.builder.partition(".")[0]))
        script = Path(tmp) / f"{source.name}_fmi{edition.version}.py"
        script.write_text(edition_script(source, edition))
        files = [source.script, *source.edition_modules(edition.version), requirements]
        try:
            path = Path(builder.build_FMU(script, dest=dest, project_files=files,
                                          **edition.options))
        except Exception as exc:  # the builders raise what they like; name the FMU
            raise FMUBuildError(f"{source.name}: {edition.builder} failed to build it: "
                                f"{exc}") from exc
        finally:  # pythonfmu 0.7.0 leaves the script's folder on sys.path
            sys.path[:] = [p for p in sys.path if p != tmp]
            sys.modules.pop(script.stem, None)
    slave = slave_class(instance_name="build", resources=str(source.script.parent))
    complete = edition.completion()
    _rewrite_model_description(path, lambda xml: complete(xml, slave))
    return path


def edition_script(source: FMUSource, edition: Edition) -> str:
    """The text of the script of ``source``'s edition ``edition`` (what its loader imports)."""
    from .registry import FRONT_ENDS

    return _SCRIPT.format(name=source.name, version=edition.version, front=edition.front,
                          front_module=FRONT_ENDS[edition.version])


def _requirements_text(source: FMUSource, embedded: str = "pythonfmu") -> str:
    header = (f"# what {source.name} imports at run time beyond the standard library "
              f"({embedded} is embedded in resources/)")
    return "\n".join([header, *source.requirements()]) + "\n"


def complete_model_description(xml: bytes, slave) -> bytes:
    """Add units, dependencies and initial unknowns to pythonfmu's XML; return the new XML.

    Parameters
    ----------
    xml : bytes
        The modelDescription.xml pythonfmu wrote.
    slave : mbss_fmu_base.MbssModel
        An instance of the FMU's slave class (its ``VARIABLES`` table is the authority).
    """
    return completed(xml, slave, slave.VARIABLES, real=lambda sv: sv.find("Real"),
                     key=lambda k, sv: k, structure=_model_structure)


def completed(xml: bytes, slave, variables, *, real, key, structure) -> bytes:
    """``xml`` with the ``UnitDefinitions`` of ``variables``, their units and starts
    (:func:`complete_variables` with ``real`` and ``key``) and its ModelStructure rewritten by
    ``structure(element, slave.VARIABLES, keys)``."""
    root = ET.fromstring(xml)
    table = {v.name: v for v in variables}
    insert_after(root, ("CoSimulation",), unit_definitions(table))
    keys = complete_variables(root, slave, table, real=real, key=key)
    structure(root.find("ModelStructure"), slave.VARIABLES, keys)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def complete_variables(root: ET.Element, slave, table, *, real, key) -> dict[str, int]:
    """Check every variable's description, give each Real its ``unit`` and an ``xs:double``
    start; returns ``{name: key(k, element)}`` (``k`` counts the variables from 1).

    ``real(element)`` is the element of a variable that carries its unit and start (None for a
    variable that is not a Real) and ``key`` the number the model structure refers to it by.
    """
    keys = {}
    for k, node in enumerate(root.find("ModelVariables"), start=1):
        var = table[node.get("name")]
        keys[var.name] = key(k, node)
        if not node.get("description"):
            raise FMUBuildError(f"{slave.modelName}: variable {var.name} has no description")
        element = real(node)
        if element is not None:
            element.set("unit", var.unit or "1")
            if element.get("start") is not None:
                element.set("start", xs_double(element.get("start")))
    return keys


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


def unit_definitions(table) -> ET.Element:
    """The ``UnitDefinitions`` of the units of the Real variables of ``table`` (by name)."""
    node = ET.Element("UnitDefinitions")
    used = sorted({v.unit or "1" for v in table.values() if v.kind == "Real"})
    for unit in used:
        if unit not in UNITS:
            raise FMUBuildError(f"{unit}: unit has no SI definition in harness.build.UNITS")
        u = ET.SubElement(node, "Unit", {"name": unit})
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[unit].items()})
    return node


def insert_after(root, after_tags, element) -> None:
    """Insert ``element`` into ``root`` after its last child tagged one of ``after_tags``."""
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
    """The Markdown tables of every FMU variable (name, causality, unit, default, description),
    as docs/fmus.md shows them (generated when the site is built).

    Plants first, then controllers, each in name order.
    """
    lines = []
    for source in sorted(FMU_SOURCES.values(), key=lambda s: (s.role != "plant", s.name)):
        cls = source.model_class()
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
