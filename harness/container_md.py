"""The model description of an FMU container, with what the toolbox leaves out written back.

fmu-manipulation-toolbox 2.0 writes its container's variables without ``unit`` and without
``UnitDefinitions``, and takes the ``DefaultExperiment`` of its first FMU. Each variable of the
container is one variable of an embedded FMU, so :func:`restore_model_description` gives it
that variable's unit and copies the embedded FMUs' definitions of the units used (one
definition per name; the same names are the same units in all six FMUs). Nothing else is
changed: value references, causalities and the model structure stay the toolbox's. A unit
attribute on a ``Real`` and a ``UnitDefinitions`` element after ``CoSimulation`` are where the
FMI 2.0 schema has them (fmpy's validation and ``fmutool -check`` pass: tests/test_container.py).
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from xml.etree import ElementTree as ET

__all__ = ["restore_model_description"]


def restore_model_description(built: Path, target: Path, *, units: Mapping[str, str],
                              embedded: Iterable[Path],
                              experiment: tuple[float, float, float]) -> Path:
    """Copy the FMU ``built`` to ``target`` with units and the default experiment written.

    Parameters
    ----------
    built, target : path
        The toolbox's container and the file to write (every other member copied unchanged).
    units : mapping
        ``{variable name: unit}`` of the container's Real variables.
    embedded : iterable of path
        The embedded FMUs, whose ``UnitDefinitions`` are copied.
    experiment : (float, float, float)
        ``(startTime, stopTime, stepSize)`` [s].
    """
    with zipfile.ZipFile(built) as src:
        root = ET.fromstring(src.read("modelDescription.xml"))
        used = _write_units(root, units)
        definitions = _unit_definitions(embedded, used)
        if definitions is not None:
            root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        _write_experiment(root, experiment)
        text = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
            for info in src.infolist():
                data = text if info.filename == "modelDescription.xml" else src.read(info)
                dst.writestr(info, data)
    return target


def _write_units(root: ET.Element, units: Mapping[str, str]) -> set[str]:
    """Set ``unit`` on every Real variable that ``units`` names; return the units used."""
    used = set()
    for sv in root.iter("ScalarVariable"):
        real, unit = sv.find("Real"), units.get(sv.get("name"))
        if real is not None and unit:
            real.set("unit", unit)
            used.add(unit)
    return used


def _unit_definitions(embedded: Iterable[Path], used: set[str]) -> ET.Element | None:
    """``<UnitDefinitions>`` with the embedded FMUs' definition of every unit in ``used``."""
    found: dict[str, ET.Element] = {}
    for path in embedded:
        with zipfile.ZipFile(path) as fmu:
            md = ET.fromstring(fmu.read("modelDescription.xml"))
        for unit in md.iter("Unit"):
            if unit.get("name") in used:
                found.setdefault(unit.get("name"), unit)
    if not found:
        return None
    definitions = ET.Element("UnitDefinitions")
    definitions.extend(found[name] for name in sorted(found))
    return definitions


def _write_experiment(root: ET.Element, experiment: tuple[float, float, float]) -> None:
    node = root.find("DefaultExperiment")
    if node is None:
        node = ET.Element("DefaultExperiment")
        root.insert(list(root).index(root.find("ModelVariables")), node)
    start, stop, step = experiment
    node.attrib.update(startTime=repr(start), stopTime=repr(stop), stepSize=repr(step))
