"""What the studies' results say: outcomes, recoverable ranges, fractions, largest steps.

Everything here takes the DataFrame of one results.csv (:func:`harness.sweep.store.read_results`)
and returns plain numbers or small DataFrames; the figures (:mod:`harness.sweep.figures`) and
the verdicts (:mod:`harness.sweep.claims`) are drawn from these.

Outcomes of a point (:func:`outcome`), for runs that reached their stop time:

* ``recovered``: the ball is back at its set point, ``|final_y - y_op| <= RECOVERED_FRACTION
  * y_op`` (the 2 % band of the settling time, taken around the set point) and
  ``|final_v| <= RECOVERED_SPEED``;
* ``converging``: not yet, but closer to y_op than it started and moving toward it (a slow
  design, e.g. LQR with Q = diag(9, 0, 0), within a short run; needs the varied
  ``plant.y_start``);
* ``elsewhere``: at rest (``|final_v| <= RESTING_SPEED``) away from the set point: another
  equilibrium (the paper's operating point is not one);
* ``moving``: anything else;

and otherwise the harness's status: ``contact``, ``bound``, ``error``. A start is
*recoverable* when its outcome is recovered or converging.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from harness.sweep.zoh import last_good

__all__ = ["OUTCOMES", "RECOVERABLE", "RECOVERED_FRACTION", "RECOVERED_SPEED", "RESTING_SPEED",
           "design_label", "largest_stable", "outcome", "recoverable_range", "recoverable_ranges",
           "suspended", "suspended_stats"]  # fmt: skip

RECOVERED_FRACTION = 0.02
RECOVERED_SPEED = 0.01  # m/s
RESTING_SPEED = 1e-4  # m/s
#: Outcome categories in the order figures draw them.
OUTCOMES = ("recovered", "converging", "elsewhere", "moving", "contact", "bound", "error")
RECOVERABLE = ("recovered", "converging")

_DESIGNS = {"state_feedback": "state feedback", "lqr": "LQR", "observer": "observer",
            "servo": "servo"}
_POINTS = {"keep_gap": "keep gap", "keep_voltage": "keep voltage", "keep_gap_2mm": "keep gap"}


def outcome(frame: pd.DataFrame) -> pd.Series:
    """One of :data:`OUTCOMES` per row."""
    y_op = frame["final_y"] - frame["offset"]
    ok = frame["status"] == "ok"
    out = frame["status"].where(~ok, "moving").astype(object)
    out[ok & (frame["final_v"].abs() <= RESTING_SPEED)] = "elsewhere"
    if "plant.y_start" in frame:
        closer = frame["offset"].abs() < (frame["plant.y_start"] - y_op).abs()
        toward = frame["final_v"] * frame["offset"] < 0
        out[ok & closer & toward] = "converging"
    home = frame["offset"].abs() <= RECOVERED_FRACTION * y_op
    out[ok & home & (frame["final_v"].abs() <= RECOVERED_SPEED)] = "recovered"
    return out


def design_label(scenario: str, e_max: float | None = None) -> str:
    """``"state feedback, keep gap"``, ``"LQR, paper point, supply 0..16 V"``, ..."""
    prefixed = scenario.startswith(("linear_", "nonlinear_"))
    name = scenario.partition("_")[2] if prefixed else scenario
    design, rest = name, ""
    for key, label in _DESIGNS.items():
        if name.startswith(key):
            design, rest = label, name[len(key):].strip("_")
            break
    point = _POINTS.get(rest, rest.replace("_", " ") or "paper point")
    if scenario.startswith("linear_"):
        point = "linear plant"
    label = f"{design}, {point}"
    if e_max is not None and math.isfinite(e_max):
        label += f", supply 0..{e_max:g} V"
    return label


def recoverable_range(frame: pd.DataFrame, *, along: str = "plant.y_start",
                      y_op: float | None = None) -> tuple[float, float]:
    """The contiguous range of ``along`` around the set point in which every start is recoverable.

    ``frame`` holds one line of the grid (other parameters fixed). The range is the run of
    recoverable points that contains the grid value nearest ``y_op`` (default: each row's
    ``final_y - offset``), as ``(low, high)`` in the units of ``along``; ``(nan, nan)`` if
    that point does not recover. Resolution: the grid spacing.
    """
    rows = frame.sort_values(along)
    values = rows[along].to_numpy(dtype=float)
    good = outcome(rows).isin(RECOVERABLE).to_numpy()
    if y_op is None:
        y_op = float(np.nanmedian((rows["final_y"] - rows["offset"]).to_numpy()))
    k = int(np.argmin(np.abs(values - y_op)))
    if not good[k]:
        return math.nan, math.nan
    lo = hi = k
    while lo > 0 and good[lo - 1]:
        lo -= 1
    while hi < len(values) - 1 and good[hi + 1]:
        hi += 1
    return float(values[lo]), float(values[hi])


def recoverable_ranges(frame: pd.DataFrame, by: list[str], *, along: str = "plant.y_start",
                       y_op: str | None = None) -> pd.DataFrame:
    """:func:`recoverable_range` per group of ``by``; columns low, high, y_op, below, above.

    ``below``/``above`` are how far [m] below the set point (larger gap, away from the magnet)
    and above it (toward the magnet) the ball may start; ``open_below``/``open_above`` say the
    range reaches the end of the grid (the true range is larger). ``y_op`` names a column
    holding the set point, else it is read from the results.
    """
    rows = []
    for key, group in frame.groupby(by, sort=False, dropna=False):
        op = float(group[y_op].iloc[0]) if y_op else float(
            np.nanmedian((group["final_y"] - group["offset"]).to_numpy()))
        lo, hi = recoverable_range(group, along=along, y_op=op)
        key = key if isinstance(key, tuple) else (key,)
        grid = group[along]
        rows.append({**dict(zip(by, key)), "y_op": op, "low": lo, "high": hi,
                     "below": hi - op, "above": op - lo,
                     "open_below": hi == grid.max(), "open_above": lo == grid.min()})
    return pd.DataFrame(rows)


def suspended_stats(frame: pd.DataFrame) -> dict[str, float]:
    """Monte Carlo numbers: fractions recovered / suspended, offset spread, effort, peak |e|.

    *Suspended* (:func:`suspended`) means the run reached its stop time without contact or
    bound and the ball is at rest; *recovered* that it is also back within the 2 % band of its
    set point. Offsets, effort and peak |e| are medians over the suspended runs.
    """
    kind = outcome(frame)
    up = suspended(frame)
    rest = frame.loc[up]
    offsets = rest["offset"].abs()
    return {
        "n": float(len(frame)),
        "recovered": float((kind == "recovered").mean()) if len(frame) else math.nan,
        "suspended": float(up.mean()) if len(frame) else math.nan,
        "offset_median": float(offsets.median()) if len(rest) else math.nan,
        "offset_p95": float(offsets.quantile(0.95)) if len(rest) else math.nan,
        "offset_max": float(offsets.max()) if len(rest) else math.nan,
        "effort_median": float(rest["effort"].median()) if len(rest) else math.nan,
        "peak_e_median": float(rest["peak_e"].median()) if len(rest) else math.nan,
    }


def suspended(frame: pd.DataFrame) -> pd.Series:
    """Whether each run ended with the ball held (status ok: no contact, no bound, no error)
    and nearly at rest, ``|final_v| <= RECOVERED_SPEED``, wherever it is."""
    return (frame["status"] == "ok") & (frame["final_v"].abs() <= RECOVERED_SPEED)


def largest_stable(frame: pd.DataFrame, *, along: str = "step") -> float:
    """The largest value of ``along`` up to which every point recovers (nan: not even the first)."""
    rows = frame.sort_values(along)
    return last_good(rows[along].to_numpy(dtype=float), outcome(rows) == "recovered")
