"""The reference package as the harness imports it: the one module that names it.

The reference (the independent implementation, and the layer below the harness) is the
top-level package ``reference`` in a clone and ``mbss.reference`` when mbss is installed
(harness/CONTRACT.md, "Where things live"); every other module of the harness imports it from
here. The light modules the harness always uses are attributes (the scenario schema, the
``.opt`` sidecars, atomic output, its errors); the heavy ones (its models, loops, generator)
are imported on first use with :func:`load`.
"""

from __future__ import annotations

import importlib
from pathlib import Path

if __package__ == "harness":  # a clone: reference/ beside harness/
    import reference as package
    from reference import atomic, errors, opt, schema, tolerance
else:  # installed: mbss.reference
    from . import reference as package
    from .reference import atomic, errors, opt, schema, tolerance

__all__ = ["MODULE", "REFERENCE_DIR", "atomic", "errors", "load", "opt", "package", "schema",
           "tolerance"]

#: The reference's import name (``reference`` or ``mbss.reference``), for ``python -m`` hints.
MODULE = package.__name__
#: The folder of the stored references (``<name>_ref.csv``, ``_ct.csv``, ``_ref.opt``).
REFERENCE_DIR = Path(package.__file__).resolve().parent


def load(name: str):
    """The reference's module ``name`` (``"models"``, ``"loops"``, ``"generate"``, ...)."""
    return importlib.import_module(f"{MODULE}.{name}")
