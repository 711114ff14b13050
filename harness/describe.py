"""What a built FMU says about itself: ``mbss fmu NAME``.

:func:`describe_fmu` reads a ``.fmu`` file (never the sources in fmu_src/): its model description
(GUID, model identifier, description, every variable with causality, type, unit, start value and
description) and the docstring of the model's own script in ``resources/<Name>.py`` (which
states the model's equations). Nothing is loaded or instantiated. :func:`format_description`
renders it as text; :func:`describe_roles` describes a scenario's two FMUs. The run records
(:mod:`harness.record`), the ``--set`` typing (:mod:`harness.overrides`) and the summaries use
the same description.
"""

from __future__ import annotations

import ast
import functools
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .fmus import fmu_path
from .wiring import ROLES, kind

__all__ = ["FMUDescription", "Variable", "describe_fmu", "describe_roles", "format_description"]


@dataclass(frozen=True)
class Variable:
    """One model variable as the model description declares it (``start`` as written there,
    ``""`` if none; ``unit`` ``""`` for Booleans and unitless Reals)."""

    name: str
    causality: str
    variability: str
    type: str
    unit: str
    start: str
    description: str


@dataclass(frozen=True)
class FMUDescription:
    """A built FMU: ``name`` (model identifier), ``guid``, ``description`` (the model
    description's one line), ``equations`` (its script's docstring), ``version`` (the FMU's),
    ``variables`` in model-description order, and the file it was read from."""

    name: str
    guid: str
    description: str
    equations: str
    version: str
    variables: tuple[Variable, ...]
    path: Path

    def by_causality(self, *causalities: str) -> tuple[Variable, ...]:
        """The variables of the given causalities, in model-description order."""
        return tuple(v for v in self.variables if v.causality in causalities)

    def variable(self, name: str) -> Variable | None:
        """The variable ``name``, or None."""
        return next((v for v in self.variables if v.name == name), None)


def describe_fmu(name: str | Path, *, fmu_dir: str | Path | None = None,
                 fmu_paths: Mapping[str, Path] | None = None,
                 fmi_version: int = 2, edition: str = "python") -> FMUDescription:
    """The description of the FMU ``name`` (a model identifier, or a path to a ``.fmu``) in
    its FMI 2.0 edition or (``fmi_version = 3``) its FMI 3.0 one, types named as FMI 2.0 does;
    ``edition`` "native": its native (C) edition.

    Raises
    ------
    FMUNotFoundError
        No such FMU file (see :func:`harness.fmus.fmu_path`).
    """
    path = fmu_path(str(name), fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                    fmi_version=fmi_version, edition=edition).resolve()
    return _describe(path, path.stat().st_mtime_ns)


def describe_roles(scenario, *, fmu_dir: str | Path | None = None,
                   fmu_paths: Mapping[str, Path] | None = None) -> dict[str, FMUDescription]:
    """``{"plant": ..., "controller": ...}``: the descriptions of a scenario's two FMUs (of its
    FMI version and edition)."""
    return {role: describe_fmu(getattr(scenario, role).fmu, fmu_dir=fmu_dir,
                               fmu_paths=fmu_paths, fmi_version=scenario.fmi_version,
                               edition=scenario.edition)
            for role in ROLES}


@functools.lru_cache(maxsize=32)
def _describe(path: Path, mtime_ns: int) -> FMUDescription:
    """Read once per file version (``mtime_ns`` is part of the cache key)."""
    from .fmu_archive import read_model_description

    del mtime_ns
    md = read_model_description(str(path))
    variables = tuple(
        Variable(name=v.name, causality=v.causality or "local", variability=v.variability or "",
                 type=kind(v.type), unit=_unit(v), start="" if v.start is None else str(v.start),
                 description=v.description or "")
        for v in md.modelVariables
    )
    identifier = md.coSimulation.modelIdentifier
    return FMUDescription(name=identifier, guid=md.guid, description=md.description or "",
                          equations=_docstring(path, identifier), version=md.version or "",
                          variables=variables, path=path)


def _unit(variable) -> str:
    unit = variable.unit or (variable.declaredType.unit if variable.declaredType else None)
    return unit or ""


def _docstring(path: Path, identifier: str) -> str:
    """The docstring of ``resources/<identifier>.py`` inside the FMU ("" if it has none)."""
    try:
        with zipfile.ZipFile(path) as z:
            source = z.read(f"resources/{identifier}.py").decode("utf-8")
        return ast.get_docstring(ast.parse(source)) or ""
    except (KeyError, SyntaxError, UnicodeDecodeError, zipfile.BadZipFile):
        return ""  # not a Python FMU, or not one of ours: the model description still reads


#: Columns of the variable table: heading and how to get the cell.
_COLUMNS = (
    ("variable", lambda v: v.name),
    ("causality", lambda v: v.causality),
    ("type", lambda v: v.type),
    ("unit", lambda v: v.unit or "-"),
    ("default", lambda v: v.start),
    ("description", lambda v: v.description),
)


def format_description(fmu: FMUDescription) -> str:
    """Text of ``mbss fmu NAME``: identity, equations, then one row per variable."""
    head = [f"{fmu.name} (FMU version {fmu.version or '-'}, GUID {fmu.guid})",
            f"file: {fmu.path}"]
    if fmu.description:
        head.append(f"description: {fmu.description}")
    body = ["", fmu.equations, ""] if fmu.equations else [""]
    rows = [[get(v) for _, get in _COLUMNS] for v in fmu.variables]
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, (h, _) in enumerate(_COLUMNS)]

    def line(cells) -> str:
        return "  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()

    table = [line([h for h, _ in _COLUMNS]), line(["-" * w for w in widths])]
    return "\n".join(head + body + table + [line(r) for r in rows])

