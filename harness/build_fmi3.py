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

from .build import completed

__all__ = ["complete_model_description"]


def complete_model_description(xml: bytes, slave) -> bytes:
    """pythonfmu3's modelDescription.xml ``xml`` completed as the module's text says, for an
    instance ``slave`` of the FMU's FMI 3 slave class (its ``table`` is the authority)."""
    return completed(xml, slave, slave.table,
                     real=lambda mv: mv if mv.tag == "Float64" else None,
                     key=lambda k, mv: int(mv.get("valueReference")),
                     structure=_model_structure)


def _model_structure(structure: ET.Element, variables, refs: Mapping[str, int]) -> None:
    """Outputs with their dependencies, then the InitialUnknowns (in value-reference order)."""
    for child in list(structure):
        structure.remove(child)
    for var in variables:
        if var.causality == "output":
            attrib = {"valueReference": str(refs[var.name]),
                      "dependencies": " ".join(str(refs[d]) for d in var.depends)}
            if var.depends:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in var.depends)
            ET.SubElement(structure, "Output", attrib)
    unknowns = [v for v in variables if v.causality in ("output", "calculatedParameter")]
    for var in sorted(unknowns, key=lambda v: refs[v.name]):
        ET.SubElement(structure, "InitialUnknown", {"valueReference": str(refs[var.name])})
