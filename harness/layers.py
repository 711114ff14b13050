"""The packages below the harness, as the harness imports them: the one module that names them.

The reference (the independent implementation, and the layer the harness shares) and the FMU
sources are the top-level packages ``reference`` and ``fmu_src`` in a clone, and
``mbss.reference`` and ``mbss.fmu_src`` when mbss is installed (harness/CONTRACT.md, "Layout
and imports"). Every other module of the harness imports the reference from here: the light
modules it always uses (the scenario schema, the ``.opt`` sidecars, atomic output, the
tolerance of stored files, its errors) are attributes; the heavy ones (its models, loops and
generator) are imported on first use with :func:`load`. The FMU sources are files the build
reads (:data:`FMU_SRC`); the harness never imports them as a package.
"""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

if __package__ == "harness":  # a clone: reference/ and fmu_src/ beside harness/
    from reference import atomic, errors, opt, schema, tolerance
else:  # installed: mbss.reference, mbss.fmu_src
    from .reference import atomic, errors, opt, schema, tolerance

__all__ = ["FMU_SRC", "FMU_SRC_DIR", "OUTCOME_STATUS", "REFERENCE", "REFERENCE_DIR",
           "ReferenceGeneratorError", "SidecarError", "atomic", "errors", "format_overrides",
           "load", "opt", "read_opt", "schema", "tolerance"]

#: The reference's import name (``reference`` or ``mbss.reference``), also for ``python -m``.
REFERENCE = opt.__name__.rpartition(".")[0]
#: The folder of the reference package, where the stored references are
#: (``<name>_ref.csv``, ``_ct.csv``, ``_ref.opt``).
REFERENCE_DIR = Path(opt.__file__).resolve().parent
#: The FMU sources' import name (``fmu_src`` or ``mbss.fmu_src``) and their folder.
FMU_SRC = "fmu_src" if __package__ == "harness" else f"{__package__}.fmu_src"
FMU_SRC_DIR = Path(importlib.util.find_spec(FMU_SRC).origin).resolve().parent

# what the harness uses of the reference by name
format_overrides, read_opt = opt.format_overrides, opt.read_opt
ReferenceGeneratorError, SidecarError = errors.ReferenceGeneratorError, errors.SidecarError
OUTCOME_STATUS = schema.OUTCOME_STATUS


def load(name: str):
    """The reference's module ``name`` (``"models"``, ``"loops"``, ``"generate"``, ...)."""
    return importlib.import_module(f"{REFERENCE}.{name}")
