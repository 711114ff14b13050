"""The paper table as text: markdown for people, JSON for programs (:func:`render`).

:func:`format_cell` is also the cell format of the HTML report.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import UsageError

if TYPE_CHECKING:  # (rows imports python-control: not needed to render)
    from .rows import PaperRow

__all__ = ["FORMATS", "format_cell", "render"]

FORMATS = ("markdown", "json")


def _fmt_number(v: Any, tiny: float = 0.0) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return v
    return f"{(0.0 if abs(v) <= tiny else v) + 0.0:.6g}"


def _fmt_array(value: list) -> str:
    """[a b c] or [a b c; d e f], float noise below 1e-12 x the largest entry shown as 0."""
    flat = [x for x in np.ravel(np.array(value, dtype=object)) if isinstance(x, int | float)]
    tiny = 1e-12 * max((abs(x) for x in flat), default=0.0)
    if value and isinstance(value[0], list):
        return "[" + "; ".join(" ".join(_fmt_number(x, tiny) for x in r) for r in value) + "]"
    return "[" + " ".join(_fmt_number(x, tiny) for x in value) + "]"


def _fmt_outcome(value: Mapping[str, Any]) -> str:
    eqs = [
        f"y={q['y']:.5g} i={q['i']:.4g} "
        + ("inside magnet" if q["inside_magnet"] else "stable" if q["stable"] else "unstable")
        for q in value["equilibria"]
    ]
    sim = value["simulation"]
    runs = [f"y({t:g} s)={_fmt_number(y)}" for t, y in zip(sim["t"], sim["y"], strict=True)]
    if sim["contact_t"] is not None:
        runs.append(f"contact at {sim['contact_t']:.4f} s")
    return "equilibria: " + (", ".join(eqs) or "none") + "; " + ", ".join(runs)


def format_cell(value: Any) -> str:
    """One table cell as plain text: a number, an array ``[a b; c d]`` or a claim's outcome."""
    if isinstance(value, dict):
        return _fmt_outcome(value)
    if isinstance(value, list):
        return _fmt_array(value)
    return _fmt_number(value)


def _fmt_cell(value: Any) -> str:
    return format_cell(value).replace("|", "\\|")


def _markdown(rows: Sequence[PaperRow]) -> str:
    head = (
        "| # | artefact | where | printed | from printed eq. (20) | exact at (0.06, 0, 0.8), e=8 "
        "| verdict | note |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for k, r in enumerate(rows, 1):
        cells = [
            str(k),
            r.name,
            r.where,
            _fmt_cell(r.printed_text),
            _fmt_cell(r.from_printed),
            _fmt_cell(r.exact),
            r.verdict,
            r.note.replace("|", "\\|"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def render(rows: Sequence[PaperRow], fmt: str) -> str:
    """The table as ``"markdown"`` (for people) or ``"json"`` (a list of row objects).

    Raises
    ------
    UsageError
        If ``fmt`` is not one of :data:`FORMATS`.
    """
    if fmt == "markdown":
        return _markdown(rows)
    if fmt == "json":
        return json.dumps([asdict(r) for r in rows], indent=2, allow_nan=False) + "\n"
    raise UsageError(f"fmt must be one of {', '.join(repr(f) for f in FORMATS)}; got {fmt!r}")
