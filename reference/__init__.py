"""Independent references for the mbss scenarios (see :mod:`reference.generate`).

``reference.read_opt`` parses the ``<scenario>_ref.opt`` sidecars (format: :mod:`reference.opt`).
:mod:`reference.schema` (the scenario schema, data in ``scenario_schema.toml``) and
:mod:`reference.atomic` (atomic file output) are shared with the harness: this is the lowest
layer, and it imports nothing from ``harness`` or ``fmu_src``.
"""

from .opt import read_opt

__all__ = ["read_opt"]
