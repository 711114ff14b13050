"""The paper's printed numbers, recomputed live (``mbss paper``), and the reproduction report.

Every artefact the paper prints is transcribed, as printed, in ``paper_printed.toml`` (package
data of this package).  Each is recomputed twice:

* **from the printed matrices** -- eq. (20) exactly as printed (A21 = 296.29, ...), which is what
  the paper's own later numbers were computed from;
* **from the exact linearisation** -- the analytic Jacobian of eq. (9) at the printed operating
  point (y, v, i) = (0.06, 0, 0.8), e = E = 8, from the physical parameters alone;

and a verdict is decided by a computed comparison (:func:`classify`, rule documented there).
The only numeric literals in the package are physical/solver settings; every printed value comes
from the TOML file, every other number is computed.  The rows of ``mbss paper`` are the
project's errata table of the paper.

One job per module, each importing only the ones before it:

* :mod:`~harness.paper.printed` -- the transcription: loading, checking, parsing printed digits;
* :mod:`~harness.paper.verdict` -- the comparison rule (:func:`classify`);
* :mod:`~harness.paper.model` -- eq. (9), its Jacobian and the designs (from
  :mod:`reference.models`, see there why);
* :mod:`~harness.paper.nonlinear_loops` -- the nonlinear closed loops of sec. IV, equilibria, runs;
* :mod:`~harness.paper.rows`, :mod:`~harness.paper.linear`, :mod:`~harness.paper.settling_claims`,
  :mod:`~harness.paper.table` -- one row per artefact (:func:`paper_table`);
* :mod:`~harness.paper.render` -- markdown and JSON;
* :mod:`~harness.paper.response_figures`, :mod:`~harness.paper.sections` -- the report's
  Figs. 8-19 and its sections;
* :mod:`~harness.paper.report` -- the HTML report (:func:`~harness.paper.report.write_report`).
"""

import importlib

from .printed import Printed, load_printed, parse_printed
from .render import FORMATS, format_cell, render
from .verdict import VERDICTS, classify

#: name -> the module of this package that defines it, imported when first asked for (PEP 562):
#: the report's processes import this package for its sections and figures, which need neither
#: python-control nor scipy (about 1.5 s to import; the paper table needs them).
_LAZY = {"Y_MIN": "nonlinear_loops", "PaperRow": "rows", "paper_table": "table"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "FORMATS",
    "VERDICTS",
    "Y_MIN",
    "PaperRow",
    "Printed",
    "classify",
    "format_cell",
    "load_printed",
    "paper_table",
    "parse_printed",
    "render",
]
