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

from .zoh import last_good

__all__ = ["OUTCOMES", "RECOVERABLE", "RECOVERED_FRACTION", "RECOVERED_SPEED", "RESTING_SPEED",
           "Y_MIN", "design_label", "extent_text", "fraction_text", "largest_stable", "outcome",
           "recoverable_range", "recoverable_ranges", "side_extent", "span_text", "suspended",
           "suspended_stats", "wilson"]  # fmt: skip

RECOVERED_FRACTION = 0.02
RECOVERED_SPEED = 0.01  # m/s
RESTING_SPEED = 1e-4  # m/s
#: Outcome categories in the order figures draw them.
OUTCOMES = ("recovered", "converging", "elsewhere", "moving", "contact", "bound", "error")
RECOVERABLE = ("recovered", "converging")
#: The magnet face [m] (MaglevPlant's y_min): no start toward the magnet can be closer.
Y_MIN = 0.005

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


def side_extent(offsets: np.ndarray, good: np.ndarray, *, bound: float) -> dict:
    """How far from the set point, along one side, every start of the grid recovers.

    ``offsets`` are the grid's distances [m] from the set point on that side (>= 0, increasing),
    ``good`` whether each start is recoverable, ``bound`` the physical limit of that side [m]
    (toward the magnet: y_op - y_min, the face; away from it: y_max - y_op, or inf).

    Returns ``{"at_least", "at_most", "edge", "seen"}``: every grid start up to ``at_least``
    recovers (0 when the nearest one does not, or there is none); the first one that does not is
    at ``at_most`` (the physical bound when none fails on the grid); ``edge``: the recovering
    run reaches the grid's end (the true extent may be larger, up to ``at_most``); ``seen``:
    the grid has a start on this side at all. Both numbers are clipped to ``[0, bound]``.
    """
    bad = np.flatnonzero(~good)
    first_bad = int(bad[0]) if bad.size else len(offsets)
    at_least = float(offsets[first_bad - 1]) if first_bad else 0.0
    at_most = float(offsets[first_bad]) if first_bad < len(offsets) else bound
    return {"at_least": min(max(at_least, 0.0), bound), "at_most": min(at_most, bound),
            "edge": bool(len(offsets)) and first_bad == len(offsets), "seen": bool(len(offsets))}


def recoverable_ranges(frame: pd.DataFrame, by: list[str], *, along: str = "plant.y_start",
                       y_op: str | None = None, y_min: float = Y_MIN,
                       y_max: float = math.inf) -> pd.DataFrame:
    """How far below and above the set point the ball may start and recover, per group of ``by``.

    Each side is walked outward from the set point (:func:`side_extent`): ``below``/``above``
    [m] are what the grid shows for certain (every grid start that far away, below: a larger
    gap, away from the magnet; above: toward it, recovers), ``below_max``/``above_max`` the
    first grid start that does not (else the physical limit: the magnet face ``y_min`` above,
    ``y_max`` below), ``open_below``/``open_above`` that the recovering run reaches the grid's
    end, ``below_seen``/``above_seen`` that the grid has starts on that side at all. A start at
    the set point itself counts for both sides. Never negative, never past the magnet face.
    ``y_op`` names a column holding the set point, else it is read from the results
    (``final_y - offset``). Also ``low``/``high``: the recovering starts' extent in y.
    """
    rows = []
    for key, group in frame.groupby(by, sort=False, dropna=False):
        op = float(group[y_op].iloc[0]) if y_op else float(
            np.nanmedian((group["final_y"] - group["offset"]).to_numpy()))
        g = group.sort_values(along)
        values = g[along].to_numpy(dtype=float)
        good = outcome(g).isin(RECOVERABLE).to_numpy()
        tol = 1e-9 * max(abs(op), 1.0)
        up, down, at = values < op - tol, values > op + tol, np.abs(values - op) <= tol
        # a start at the set point itself says nothing of the extent, only whether it recovers
        above = side_extent((op - values[up])[::-1], good[up][::-1], bound=max(op - y_min, 0.0))
        below = side_extent(values[down] - op, good[down], bound=max(y_max - op, 0.0))
        if at.any() and not good[at].all():
            above = below = {"at_least": 0.0, "at_most": 0.0, "edge": False, "seen": True}
        key = key if isinstance(key, tuple) else (key,)
        rows.append({**dict(zip(by, key)), "y_op": op,
                     "low": op - above["at_least"], "high": op + below["at_least"],
                     **{f"{name}{suffix}": side[field] for name, side in
                        (("below", below), ("above", above)) for suffix, field in
                        (("", "at_least"), ("_max", "at_most"), ("_seen", "seen"))},
                     "open_below": below["edge"], "open_above": above["edge"]})
    return pd.DataFrame(rows)


def extent_text(at_least: float, at_most: float, *, edge: bool, seen: bool,
                limit: str = "") -> str:
    """One side of a recoverable range in words [mm], never a negative or undefined number:
    ``"3 to 5 mm"``, ``"less than 2 mm"``, ``"at least 63 mm (the grid's end)"``, or
    ``"not resolved (no grid start on this side)"``, ``"none: the start at y_op itself does not
    recover"`` (``at_most`` 0); ``limit`` names the physical bound that
    ``at_most`` is when no grid start fails (e.g. ``"the magnet face"``)."""
    if not seen:
        return "not resolved (no grid start on this side)"
    mm = lambda v: f"{v * 1e3:.3g}"  # noqa: E731
    if at_most <= 0.0:
        return "none: the start at y_op itself does not recover"
    if edge:
        bound = (f"; at most {mm(at_most)} mm, {limit}" if limit and math.isfinite(at_most)
                 else "")
        return f"at least {mm(at_least)} mm (the grid's end{bound})"
    if at_least <= 0.0:
        return f"less than {mm(at_most)} mm"
    return f"{mm(at_least)} to {mm(at_most)} mm"


def span_text(r) -> str:
    """Both sides of a :func:`recoverable_ranges` row in words."""
    if r["above_max"] <= 0.0 and r["below_max"] <= 0.0:
        return "none: the start at y_op itself does not recover"
    above = extent_text(r["above"], r["above_max"], edge=r["open_above"],
                        seen=r["above_seen"], limit="the magnet face")
    below = extent_text(r["below"], r["below_max"], edge=r["open_below"],
                        seen=r["below_seen"], limit="y_max")
    return f"toward the magnet {above}; away from it {below}"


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
        "n_recovered": float((kind == "recovered").sum()),
        "n_suspended": float(up.sum()),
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


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval (95 % by default) of a fraction ``k`` of ``n`` draws;
    ``(0, 1)`` for no draws."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def fraction_text(k: int, n: int) -> str:
    """``"37 of 200 (18.5 %, 95 % interval 13.7-24.5 %)"``."""
    lo, hi = wilson(k, n)
    return f"{k} of {n} ({k / n:.1%}, 95 % interval {lo:.0%}-{hi:.0%})" if n else "no draws"
