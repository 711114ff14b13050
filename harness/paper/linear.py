"""Row builders of the linear artefacts: the equilibrium, eq. (19)-(20) and the designs.

Each builder is ``build(artefact, context) -> PaperRow``; :mod:`harness.paper.table` maps
artefact names to them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .model import plant_rhs
from .printed import printed_floats, printed_values
from .rows import Context, PaperRow, make_row
from .verdict import EXACT_RTOL

__all__ = ["Builder", "design_row", "eq20_row", "rank_row", "row_G", "row_lqr_u_gain",
           "row_x0", "row_x0_is_equilibrium", "symbolic_row"]

Builder = Callable[[Mapping[str, Any], Context], PaperRow]


def design_row(field: str) -> Builder:
    """A row comparing the printed artefact with Design.<field>, from the printed matrices."""

    def build(art: Mapping[str, Any], cx: Context) -> PaperRow:
        value = getattr(cx.d_paper, field)
        return make_row(art, "from_printed", value, getattr(cx.d_exact, field),
                        printed=printed_values(art))

    return build


def rank_row(field: str) -> Builder:
    """A row comparing a printed rank with the rank of Design.<field>."""

    def build(art: Mapping[str, Any], cx: Context) -> PaperRow:
        ranks = [int(np.linalg.matrix_rank(getattr(d, field))) for d in (cx.d_paper, cx.d_exact)]
        return make_row(art, "from_printed", ranks[0], ranks[1], printed=printed_values(art))

    return build


def row_x0(art: Mapping[str, Any], cx: Context) -> PaperRow:
    """Eq. (14)-(16): the printed equilibrium against its formula and a root of eq. (9)."""
    p = cx.plant
    i0 = p.E / p.R
    formula = [i0 * math.sqrt(p.K / (p.M * p.g)), 0.0, i0]  # eq. (14)-(15)
    # Independently: the gap where eq. (9) is at rest with e = E (so i = E/R), by root finding.
    y_rest = brentq(
        lambda y: plant_rhs(np.array([y, 0.0, i0]), p.E, p)[1], 1e-4, 10.0, xtol=1e-15, rtol=1e-13
    )
    return make_row(art, "exact", formula, [y_rest, 0.0, i0], printed=printed_values(art))


def row_x0_is_equilibrium(art: Mapping[str, Any], cx: Context) -> PaperRow:
    """The claim x' = f(x0, E) = 0 at the printed point."""
    residual = plant_rhs(cx.x_op, cx.plant.E, cx.plant)
    atol = EXACT_RTOL * cx.plant.g
    at_rest = bool(np.all(np.abs(residual) <= atol))
    note = (
        f"at the printed point, e = E: x' = f(x0, E) = [{residual[0]:.6g}, {residual[1]:.6g},"
        f" {residual[2]:.6g}]; v' = g - K i^2/(M y^2) != 0"
    )
    return make_row(
        art,
        "exact",
        None,
        residual,
        printed=printed_values(art),
        verdict="match" if at_rest else "not an equilibrium",
        note="" if at_rest else note,
    )


def symbolic_row(which: int) -> Builder:
    """Eq. (19) evaluated at the printed point vs the analytic Jacobian there."""

    def build(art: Mapping[str, Any], cx: Context) -> PaperRow:
        printed = printed_values(art, cx.names)
        exact = cx.exact[which]
        if which == 1:
            exact = exact.ravel()
        return make_row(art, "symbolic", printed_floats(printed), exact, printed=printed)

    return build


def eq20_row(which: int) -> Builder:
    """Eq. (20)/(10) as printed vs the exact linearisation (the printed matrix is the input)."""

    def build(art: Mapping[str, Any], cx: Context) -> PaperRow:
        exact = cx.exact[which]
        return make_row(art, "exact", None, exact.ravel() if which else exact,
                        printed=printed_values(art))

    return build


def row_G(art: Mapping[str, Any], cx: Context) -> PaperRow:
    """The observer gain: not printed, recomputed all the same."""
    return make_row(
        art,
        "from_printed",
        cx.d_paper.G,
        cx.d_exact.G,
        verdict="not printed",
        note="no G printed; recomputed with the observer poles = the state-feedback poles",
    )


def row_lqr_u_gain(art: Mapping[str, Any], cx: Context) -> PaperRow:
    """The printed feedback u* = [..] x, i.e. -K_lqr."""
    return make_row(art, "from_printed", -cx.d_paper.K_lqr, -cx.d_exact.K_lqr,
                    printed=printed_values(art))
