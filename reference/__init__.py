"""Independent references for the mbss scenarios (see :mod:`reference.generate`).

``reference.read_opt`` parses the ``<scenario>_ref.opt`` sidecars (format: :mod:`reference.opt`).
"""

from reference.opt import read_opt

__all__ = ["read_opt"]
