"""The verdict rule: a printed artefact against its recomputation (:func:`classify`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import PaperDataError
from .printed import Printed, parse_printed

__all__ = ["EXACT_RTOL", "VERDICTS", "classify"]

VERDICTS = (
    "match",
    "rounding",
    "typo",
    "dropped scale factor",
    "not an equilibrium",
    "not printed",
)

EXACT_RTOL = 1e-9  # relative to the largest entry of the artefact: "equal" in floating point
MIN_SIGNIFICANT = 3  # fewer printed significant digits than this cannot claim a "match"
MAX_SCALE_EXPONENT = 12  # search printed * 10^k for k in [-12, 12] \ {0}


def _grade(p: Printed, value: float, exponent: int, atol: float) -> str | None:
    """'match', 'rounding' or None for one entry compared as ``p * 10^exponent``."""
    target = p.value * 10.0**exponent
    err = abs(target - value)
    if err <= atol:
        return "match"
    if p.decimals is None or p.value == 0.0 or (value != 0.0 and target * value < 0.0):
        return None  # symbolic entries and printed zeros are exact; a sign is never rounding
    unit = 10.0 ** (exponent - p.decimals)  # one unit of the last printed digit
    slack = 1.0 + 1e-9
    if err <= 0.5 * unit * slack and p.significant >= MIN_SIGNIFICANT:
        return "match"
    if err < unit * slack:
        return "rounding"
    return None


def _index(k: int, shape: tuple[int, ...]) -> str:
    return "(" + ",".join(str(i + 1) for i in np.unravel_index(k, shape)) + ")" if shape else ""


def _exponents() -> list[int]:
    """Powers of ten to try, nearest to 10^0 first."""
    return sorted(range(-MAX_SCALE_EXPONENT, MAX_SCALE_EXPONENT + 1), key=abs)


def _explain(p: Printed, value: float, atol: float) -> str:
    """Why one entry fails: a sign, a power of ten, both, or neither."""
    flipped = Printed(-p.value, p.decimals, p.significant)
    for k in _exponents():
        for cand, what in ((p, ""), (flipped, "sign flipped")):
            if _grade(cand, value, k, atol):
                scale = f"printed x 10^{k} matches" if k else ""
                return ", ".join(s for s in (what, scale) if s)
    return "no sign or power of ten reconciles it"


def _flatten(printed: Any, value: Any) -> tuple[list[Printed], np.ndarray]:
    p_flat = [
        parse_printed(p) if isinstance(p, str) else p
        for p in np.ravel(np.array(printed, dtype=object))
    ]
    v_arr = np.asarray(value, dtype=float)
    if len(p_flat) != v_arr.size:
        raise PaperDataError(
            f"printed has {len(p_flat)} entries, computed has {v_arr.size}; expected the same"
            " shape"
        )
    return p_flat, v_arr


def classify(printed: Any, value: Any) -> tuple[str, str]:
    """Verdict and note for a printed artefact against a computed one (same shape).

    ``printed`` holds :class:`Printed` entries or printed strings (``"-2.6640"``).

    Rule, entry by entry (``unit`` = one unit of the last printed digit):

    * equal within ``EXACT_RTOL`` x the artefact's largest entry -> match;
    * printed zeros and symbolic entries must be equal; a sign difference is never rounding;
    * ``|printed - value| <= unit / 2`` with at least ``MIN_SIGNIFICANT`` printed significant
      digits -> match (the printed digits are the value rounded for display);
    * ``|printed - value| < unit`` -> rounding (truncated, or too few digits to be a match,
      e.g. x10 = 0.06 for 0.0571);

    then for the whole artefact: every entry match -> "match"; every entry match or rounding ->
    "rounding"; else, if ONE common ``10^k`` (integer k != 0) makes every entry match or round
    -> "dropped scale factor" (MATLAB's "1.0e+05 *" header left out); else "typo", the note
    naming the entries that disagree (e.g. one entry off by 10^1 is a shifted decimal point, a
    typo, because the other entries need no factor).

    Raises
    ------
    PaperDataError
        If the printed and computed artefacts have different numbers of entries.
    """
    p_flat, v_arr = _flatten(printed, value)
    v_flat = list(v_arr.ravel())
    atol = EXACT_RTOL * max(1.0, max(abs(v) for v in v_flat))
    grades = [_grade(p, v, 0, atol) for p, v in zip(p_flat, v_flat, strict=True)]
    if all(grades):
        rounded = [k for k, g in enumerate(grades) if g == "rounding"]
        if not rounded:
            return "match", ""
        worst = max(rounded, key=lambda k: abs(p_flat[k].value - v_flat[k]))
        return "rounding", (
            f"{len(rounded)} of {len(grades)} entries within one unit of the last printed digit"
            f" (largest: entry {_index(worst, v_arr.shape)} printed"
            f" {p_flat[worst].value:.10g}, computed {v_flat[worst]:.10g})"
        )
    if any(p.value != 0.0 for p in p_flat):
        for k in _exponents():
            if k and all(_grade(p, v, k, atol) for p, v in zip(p_flat, v_flat, strict=True)):
                return "dropped scale factor", f"printed x 10^{k} matches the computed value"
    bad = [
        f"entry {_index(k, v_arr.shape)} printed {p_flat[k].value:.10g}, computed "
        f"{v_flat[k]:.10g}: {_explain(p_flat[k], v_flat[k], atol)}"
        for k, g in enumerate(grades)
        if g is None
    ]
    return "typo", "; ".join(bad)
