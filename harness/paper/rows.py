"""One row of the paper table (:class:`PaperRow`) and what every row is computed from.

:func:`context` reads the transcription once: the printed parameters and operating point, eq.
(20)/(10) as printed, the exact linearisation at the printed point, and the designs of both.
:func:`make_row` turns one artefact and its two recomputations into a row with its verdict.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..errors import PaperDataError
from .model import Design, Plant, design, jacobian, output_matrix
from .printed import check_printed, printed_floats, printed_values
from .verdict import classify

__all__ = ["Context", "PaperRow", "context", "make_row"]


@dataclass(frozen=True)
class PaperRow:
    """One printed artefact and its live recomputation.

    ``printed`` is the parsed printed value (None if not printed or symbolic), ``printed_text``
    the transcription; ``from_printed`` is recomputed from eq. (20) as printed, ``exact`` from
    the exact linearisation at the printed operating point; ``verdict`` (one of VERDICTS)
    compares ``printed`` with the column named by ``basis`` ("from_printed" or "exact").
    """

    name: str
    where: str
    what: str
    printed: Any
    printed_text: Any
    from_printed: Any
    exact: Any
    verdict: str
    basis: str
    note: str


@dataclass(frozen=True)
class Context:
    """What the rows are recomputed from (built once per table by :func:`context`)."""

    printed: Mapping[str, Any]
    plant: Plant
    x_op: np.ndarray  # (3,) the printed operating point [m, m/s, A]
    names: Mapping[str, float]  # the symbols of eq. (19): x10, x20, x30 and the parameters
    paper: tuple[np.ndarray, np.ndarray, np.ndarray]  # A, B, C of eq. (20)/(10) as printed
    exact: tuple[np.ndarray, np.ndarray, np.ndarray]  # the Jacobian at the printed point
    d_paper: Design
    d_exact: Design


def _matrix(art: Mapping[str, Any], shape: tuple[int, ...]) -> np.ndarray:
    """A printed matrix of eq. (20)/(10), checked against the shape the model needs."""
    value = np.array(printed_floats(printed_values(art)), dtype=float)
    if value.size != np.prod(shape):
        raise PaperDataError(
            f"artefact {art['name']!r}: {value.size} entries printed; expected shape {shape}"
        )
    return value.reshape(shape)


def context(printed: Mapping[str, Any]) -> Context:
    """The :class:`Context` of a transcription (as :func:`load_printed` returns it)."""
    check_printed(printed)
    plant = Plant.from_printed(printed["parameters"])
    arts = {a["name"]: a for a in printed["artefact"]}
    x_op = _matrix(arts["x0"], (3,))
    names = {"x10": x_op[0], "x20": x_op[1], "x30": x_op[2], **asdict(plant)}
    paper = (_matrix(arts["A"], (3, 3)), _matrix(arts["B"], (3, 1)), _matrix(arts["C"], (1, 3)))
    A_e, B_e = jacobian(x_op[0], x_op[2], plant.E, plant)
    exact = (A_e, B_e, output_matrix())
    settings = printed["design"]
    return Context(
        printed,
        plant,
        x_op,
        names,
        paper,
        exact,
        design(*paper, settings),
        design(*exact, settings),
    )


def plain(value: Any) -> Any:
    """numpy -> JSON-ready Python (lists, floats, ints, bools, None, dicts)."""
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def make_row(
    art: Mapping[str, Any],
    basis: str,
    from_printed: Any,
    exact: Any,
    *,
    printed: Any = None,
    verdict: str | None = None,
    note: str = "",
) -> PaperRow:
    """The row of ``art``; without ``verdict``, :func:`classify` decides it.

    ``basis`` names the column the printed value is compared with: "from_printed", "exact",
    or "symbolic" (an eq. (19) entry: compared with the exact column, printed value not shown).
    """
    if verdict is None:
        verdict, note = classify(printed, from_printed if basis == "from_printed" else exact)
    shown = printed is not None and basis != "symbolic"
    return PaperRow(
        name=art["name"],
        where=art["where"],
        what=art.get("what", ""),
        printed=plain(printed_floats(printed)) if shown else None,
        printed_text=art.get("printed"),
        from_printed=plain(from_printed),
        exact=plain(exact),
        verdict=verdict,
        basis="exact" if basis == "symbolic" else basis,
        note=note,
    )
