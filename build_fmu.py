"""Build the five MBSS FMUs with pythonfmu and complete their model descriptions.

    python build_fmu.py [--dest DIR] [--only NAME ...]

pythonfmu 0.7.0 writes no units, no ``InitialUnknowns`` and no output ``dependencies``; this script
adds them (SI ``UnitDefinitions`` and a ``unit`` on every Real, ``InitialUnknowns``, output
``dependencies`` from each FMU's variable table, a ``DefaultExperiment`` of 0..50 s at 1 ms),
writes ``resources/requirements.txt`` and then validates every FMU with
``fmpy.validation.validate_fmu``.  Exit code 0 when all five build and validate clean.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

HERE = Path(__file__).resolve().parent
SRC = HERE / "fmu_src"
DEFAULT_DEST = HERE / "dist"

#: model identifier -> the shared modules its FMU ships in resources/.
FMUS = {
    "MaglevPlant": ("mbss_fmu_base.py", "mbss_plant_core.py"),
    "MaglevLinearPlant": ("mbss_fmu_base.py", "mbss_plant_core.py", "mbss_design.py"),
    "MaglevStateFeedback": ("mbss_fmu_base.py", "mbss_controller_core.py", "mbss_design.py"),
    "MaglevObserverController": ("mbss_fmu_base.py", "mbss_controller_core.py",
                                 "mbss_design.py"),
    "MaglevLQR": ("mbss_fmu_base.py", "mbss_controller_core.py", "mbss_design.py"),
}
#: what the FMUs need at run time, besides pythonfmu (which pythonfmu embeds in resources/).
RUNTIME_REQUIREMENTS = ("numpy>=1.24", "scipy>=1.10")
DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "50.0", "stepSize": "0.001"}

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
}
_SPECIAL_STARTS = {"inf": "INF", "-inf": "-INF", "nan": "NaN"}


class BuildError(RuntimeError):
    """An FMU failed to build or to validate; the message names it."""


def build_all(dest: Path | str = DEFAULT_DEST, only=None, *, validate: bool = True):
    """Build (and validate) the FMUs into ``dest``; returns ``{model identifier: path}``."""
    names = list(FMUS) if not only else list(only)
    unknown = [n for n in names if n not in FMUS]
    if unknown:
        raise BuildError(f"unknown FMU {unknown[0]!r}; expected one of {', '.join(FMUS)}")
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    built = {name: build_one(name, dest) for name in names}
    if validate:
        from fmpy.validation import validate_fmu

        for name, path in built.items():
            problems = validate_fmu(str(path))
            if problems:
                raise BuildError(f"{name}: validate_fmu reports {problems}")
    return built


def build_one(name: str, dest: Path) -> Path:
    """Build one FMU with pythonfmu, then complete its modelDescription.xml in place."""
    from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory(prefix="mbss_build_") as tmp:
        requirements = Path(tmp) / "requirements.txt"
        requirements.write_text("\n".join(RUNTIME_REQUIREMENTS) + "\n")
        files = [SRC / f for f in FMUS[name]] + [requirements]
        path = FmuBuilder.build_FMU(
            SRC / f"{name}.py", dest=dest, project_files=files,
            needsExecutionTool=False, canGetAndSetFMUstate=True, canSerializeFMUstate=True,
        )
    slave = _slave_class(name)(instance_name="build", resources=str(SRC))
    _rewrite_model_description(Path(path), lambda xml: complete_model_description(xml, slave))
    return Path(path)


def _slave_class(name: str):
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    return getattr(importlib.import_module(name), name)


def complete_model_description(xml: bytes, slave) -> bytes:
    """Add units, default experiment, dependencies and initial unknowns to pythonfmu's XML."""
    root = ET.fromstring(xml)
    table = {v.name: v for v in slave.VARIABLES}
    _insert_after(root, ("CoSimulation",), _unit_definitions(table))
    _insert_after(root, ("CoSimulation", "UnitDefinitions", "LogCategories"),
                  ET.Element("DefaultExperiment", DEFAULT_EXPERIMENT))
    index = {}
    for k, sv in enumerate(root.find("ModelVariables"), start=1):
        var = table[sv.get("name")]
        index[var.name] = k
        if not sv.get("description"):
            raise BuildError(f"{slave.modelName}: variable {var.name} has no description")
        real = sv.find("Real")
        if real is not None:
            real.set("unit", var.unit or "1")
        start = real.get("start") if real is not None else None
        if start is not None:
            # the shortest repr that round-trips, and the xs:double spellings of inf and nan
            text = repr(float(start))
            real.set("start", _SPECIAL_STARTS.get(text, text))
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = [v for v in slave.VARIABLES if v.causality == "output"]
    node = ET.SubElement(structure, "Outputs")
    for var in outputs:
        ET.SubElement(node, "Unknown", _dependencies(var, index))
    initial = ET.SubElement(structure, "InitialUnknowns")
    unknowns = [v for v in slave.VARIABLES if v.causality in ("output", "calculatedParameter")]
    for var in sorted(unknowns, key=lambda v: index[v.name]):
        ET.SubElement(initial, "Unknown", {"index": str(index[var.name])})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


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
            raise BuildError(f"unit {unit!r} has no SI definition in build_fmu.UNITS")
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
    """The README's table of every FMU variable (name, causality, unit, default, description)."""
    lines = []
    for name in FMUS:
        cls = _slave_class(name)
        module = sys.modules[cls.__module__]
        intro = "\n\n".join((module.__doc__ or "").strip().split("\n\n")[:2])
        lines += [f"### `{name}`", "", intro, "",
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", default=str(DEFAULT_DEST),
                        help="folder to write the .fmu files to (default: dist/)")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=list(FMUS),
                        help="build only these FMUs")
    parser.add_argument("--markdown", action="store_true",
                        help="print the README's variable tables and exit (builds nothing)")
    args = parser.parse_args(argv)
    if args.markdown:
        print(markdown_tables())
        return 0
    try:
        built = build_all(args.dest, args.only)
    except BuildError as exc:
        print(f"build_fmu: {exc}", file=sys.stderr)
        return 1
    for name, path in built.items():
        print(f"{name}: {path} (validate_fmu: no problems)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
