"""The paper table: every transcribed artefact, recomputed, one row each (:func:`paper_table`).

:data:`BUILDERS` is the one list of what can be recomputed: artefact name -> row builder.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import PaperDataError, PaperRecomputationError
from .linear import (
    Builder,
    design_row,
    eq20_row,
    rank_row,
    row_G,
    row_lqr_u_gain,
    row_x0,
    row_x0_is_equilibrium,
    symbolic_row,
)
from .printed import load_printed
from .rows import PaperRow, context
from .settling_claims import claim_row

__all__ = ["BUILDERS", "paper_table"]

BUILDERS: dict[str, Builder] = {
    "x0": row_x0,
    "x0_is_equilibrium": row_x0_is_equilibrium,
    "A_eq19": symbolic_row(0),
    "B_eq19": symbolic_row(1),
    "A": eq20_row(0),
    "B": eq20_row(1),
    "C": eq20_row(2),
    "ctrb": design_row("ctrb"),
    "ctrb_rank": rank_row("ctrb"),
    "obsv": design_row("obsv"),
    "obsv_rank": rank_row("obsv"),
    "charpoly": design_row("charpoly"),
    "Ac": design_row("Ac"),
    "desired_poly": design_row("desired"),
    "Tc": design_row("Tc"),
    "Kc": design_row("Kc"),
    "K": design_row("K"),
    "G": row_G,
    "lqr_S": design_row("S"),
    "lqr_K": design_row("K_lqr"),
    "lqr_u_gain": row_lqr_u_gain,
    "nl_state_feedback": claim_row("state_feedback"),
    "nl_observer": claim_row("observer"),
    "nl_lqr": claim_row("lqr"),
}


def _build(art: Mapping[str, Any], cx) -> PaperRow:
    """One row; a failure names the artefact it happened on."""
    name = art["name"]
    if name not in BUILDERS:
        raise PaperDataError(
            f"artefact {name!r}: no recomputation is defined for it; expected one of "
            f"{', '.join(BUILDERS)}"
        )
    try:
        return BUILDERS[name](art, cx)
    except (PaperDataError, PaperRecomputationError) as exc:
        if str(exc).startswith(f"artefact {name!r}"):
            raise
        raise type(exc)(f"artefact {name!r}: {exc}") from exc


def paper_table(printed: Mapping[str, Any] | None = None) -> list[PaperRow]:
    """Every printed artefact, recomputed; one row each, in paper order.

    Parameters
    ----------
    printed : mapping, optional
        The transcription (as :func:`load_printed` returns it); default: the shipped TOML.
        Pass a modified copy to see a verdict change.

    Raises
    ------
    PaperDataError
        If the transcription is malformed (the message names the table, key or artefact).
    PaperRecomputationError
        If a design or a simulation fails on the transcribed numbers.
    """
    printed = load_printed() if printed is None else printed
    cx = context(printed)
    return [_build(art, cx) for art in printed["artefact"]]
