"""The FMI 3.0 half of the build: complete pythonfmu3's modelDescription.xml.

pythonfmu3 0.3.4 writes the variables (``Float64`` with their ``unit``, ``Boolean``), the
capability flags, the ``LogCategories`` and the ``DefaultExperiment``, and a ``ModelStructure``
of ``Output`` and ``InitialUnknown`` elements without dependencies.
:func:`complete_model_description` adds what the FMI 2 build adds (:mod:`harness.build`): the
SI ``UnitDefinitions`` of the units used, start values written as ``xs:double`` (``INF``, not
Python's ``inf``), and each output's ``dependencies`` from the variable table (FMI 3 names value
references, not indices).
"""

from __future__ import annotations

from collections.abc import Mapping
from xml.etree import ElementTree as ET

from harness.build import insert_after, unit_definitions
from harness.errors import FMUBuildError
from harness.xsd import xs_double

__all__ = ["complete_model_description"]


def complete_model_description(xml: bytes, slave) -> bytes:
    """Add units, dependencies and initial unknowns to pythonfmu3's XML; return the new XML.

    Parameters
    ----------
    xml : bytes
        The modelDescription.xml pythonfmu3 wrote.
    slave : mbss_fmi3.Fmi3Slave
        An instance of the FMU's FMI 3 slave class (its ``table`` is the authority).
    """
    root = ET.fromstring(xml)
    table = {v.name: v for v in slave.table}
    insert_after(root, ("CoSimulation",), unit_definitions(table))
    refs = {}
    for mv in root.find("ModelVariables"):
        var = table[mv.get("name")]
        refs[var.name] = mv.get("valueReference")
        if not mv.get("description"):
            raise FMUBuildError(f"{slave.modelName}: variable {var.name} has no description")
        if mv.tag == "Float64":
            mv.set("unit", var.unit or "1")
            if mv.get("start") is not None:
                mv.set("start", xs_double(mv.get("start")))
    _model_structure(root.find("ModelStructure"), slave.VARIABLES, refs)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _model_structure(structure: ET.Element, variables, refs: Mapping[str, str]) -> None:
    """Outputs with their dependencies, then the InitialUnknowns (in value-reference order)."""
    for child in list(structure):
        structure.remove(child)
    for var in variables:
        if var.causality == "output":
            attrib = {"valueReference": refs[var.name],
                      "dependencies": " ".join(refs[d] for d in var.depends)}
            if var.depends:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in var.depends)
            ET.SubElement(structure, "Output", attrib)
    unknowns = [v for v in variables if v.causality in ("output", "calculatedParameter")]
    for var in sorted(unknowns, key=lambda v: int(refs[v.name])):
        ET.SubElement(structure, "InitialUnknown", {"valueReference": refs[var.name]})
