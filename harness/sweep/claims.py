"""The paper's qualitative claims, each judged from the studies' results.

:func:`verdicts` takes ``{spec name: results DataFrame}``
(:func:`harness.sweep.studies.load_frames`) and returns one :class:`Verdict` per claim: the
claim, the evidence as numbers, and a verdict: ``supported``, ``partly supported``, ``not
supported``, ``not evaluated`` when the results it needs are missing, or ``not decided (coarse
grid)`` when they are there but cannot tell (a comparison whose intervals overlap: a range
that one grid start cannot bound, 4 Monte Carlo draws, 1 of 16 corners). The rules and
thresholds are stated in the evidence; comparisons of fractions use 95 % Wilson intervals
(:func:`compare_fractions`), paired comparisons a sign test (:func:`paired_sign`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import headlines, zoh
from .analysis import extent_text, outcome, suspended, wilson

__all__ = ["CLAIMS", "UNDECIDED", "Verdict", "compare_fractions", "paired_sign", "verdicts"]

#: (key, where in the paper, the claim as printed)
CLAIMS = (
    ("lqr", "abstract",
     "The LQR-based control offered improved robustness and minimized control effort"),
    ("linear", "conclusion",
     "the linearized system will always perform satisfactorily irrespective of its initial "
     "conditions"),
    ("smallest", "conclusion", "it is recommended to use the smallest equilibrium point"),
    ("oscillations", "abstract",
     "the nonlinear system exhibited significant transient oscillations before stabilization"),
)
UNDECIDED = "not decided (coarse grid)"
PAPER_STEP = 0.001  # s: the paper's runs, and the shipped scenarios'
SWINGS_SIGNIFICANT = 2  # crossings of the final value beyond the 2 % band: an oscillation
START_OFFSET = 0.005  # m: the paper's start, 5 mm below y_op
RESTING = ("recovered", "converging", "elsewhere")  # outcomes of a loop that stabilised
#: Two fractions closer than this, with intervals inside it, are equal (not an improvement).
EQUAL_MARGIN = 0.05
#: The fewest paired comparisons a two-sided sign test can decide at 5 % (2 * 0.5^6 < 0.05).
MIN_PAIRS = 6

Frames = Mapping[str, pd.DataFrame]


@dataclass(frozen=True)
class Verdict:
    """One claim: where it is printed, what the studies measured, and the verdict."""

    key: str
    where: str
    claim: str
    evidence: str
    verdict: str


def _missing(*names: str) -> tuple[str, str]:
    return f"needs the results of {', '.join(names)}", "not evaluated"


def compare_fractions(k1: int, n1: int, k2: int, n2: int,
                      margin: float = EQUAL_MARGIN) -> str | None:
    """``"higher"``, ``"lower"`` or ``"equal"`` for fraction k1/n1 against k2/n2, or None when
    the draws cannot tell: Newcombe's 95 % interval of the difference (from the Wilson
    intervals) above 0, below 0, or inside +-``margin``."""
    if not n1 or not n2:
        return None
    p1, p2 = k1 / n1, k2 / n2
    (l1, u1), (l2, u2) = wilson(k1, n1), wilson(k2, n2)
    lo = p1 - p2 - math.hypot(p1 - l1, u2 - p2)
    hi = p1 - p2 + math.hypot(u1 - p1, p2 - l2)
    if lo > 0:
        return "higher"
    if hi < 0:
        return "lower"
    return "equal" if -margin <= lo and hi <= margin else None


def paired_sign(ratios) -> tuple[str | None, int]:
    """Paired ratios (e.g. LQR / state feedback effort at the same start): ``"lower"`` or
    ``"higher"`` than 1 by a two-sided sign test at 5 %, ``"equal"`` when it finds no
    difference, None with fewer than :data:`MIN_PAIRS` pairs; and the number of pairs."""
    from scipy.stats import binomtest

    r = np.asarray(ratios, dtype=float)
    r = r[np.isfinite(r) & (r != 1.0)]
    if len(r) < MIN_PAIRS:
        return None, len(r)
    below = int((r < 1.0).sum())
    if binomtest(below, len(r)).pvalue >= 0.05:
        return "equal", len(r)
    return ("lower" if below > len(r) / 2 else "higher"), len(r)


def _grade(hits: int, of: int) -> str:
    return "supported" if hits == of else ("not supported" if hits == 0 else "partly supported")


def _lqr(frames: Frames) -> tuple[str, str]:
    need = ("monte_carlo_state_feedback", "monte_carlo_lqr")
    if not all(n in frames for n in need):
        return _missing(*need)
    mc = headlines.monte_carlo_tables(frames).set_index("design")
    sf, lq = mc.loc["state feedback"], mc.loc["LQR"]
    robust = compare_fractions(int(lq["n_suspended"]), int(lq["n"]),
                               int(sf["n_suspended"]), int(sf["n"]))
    evidence = (f"+-20 % Monte Carlo: suspended {int(lq['n_suspended'])} of {int(lq['n'])} "
                f"(LQR) vs {int(sf['n_suspended'])} of {int(sf['n'])} (state feedback): "
                + {"higher": "LQR more robust", "lower": "LQR less robust",
                   "equal": f"equal within {EQUAL_MARGIN:.0%}", None: "the draws cannot tell "
                   "(95 % intervals overlap)"}[robust])
    effort, pairs, where = _effort(frames)
    evidence += (f"; effort integral (e - e_op)^2, LQR against state feedback at the same "
                 f"{where}: " + (f"{pairs} pairs, fewer than the {MIN_PAIRS} a sign test needs"
                                 if effort is None else f"{effort} in {pairs} pairs (sign test, "
                                 "5 %)"))
    if robust is None or effort is None:
        return evidence, UNDECIDED
    return evidence, _grade(int(robust == "higher") + int(effort == "lower"), 2)


def _effort(frames: Frames) -> tuple[str | None, int, str]:
    """LQR / state feedback effort at the same starts both recover (region of attraction),
    else at the same Monte Carlo draws both survive: :func:`paired_sign` and where."""
    ratios = _roa_ratios(frames)
    if len(ratios) >= MIN_PAIRS or "monte_carlo_lqr" not in frames:
        return (*paired_sign(ratios), "starts of the region-of-attraction grid, both recovered")
    sf, lq = (frames[f"monte_carlo_{d}"].set_index("point") for d in ("state_feedback", "lqr"))
    both = sf.index.intersection(lq.index)
    both = both[suspended(sf.loc[both]).to_numpy() & suspended(lq.loc[both]).to_numpy()]
    return (*paired_sign(lq.loc[both, "effort"] / sf.loc[both, "effort"]),
            "Monte Carlo draws (the same plant), both suspended")


def _roa_ratios(frames: Frames) -> np.ndarray:
    """LQR / state feedback effort over the starts both designs recover (no supply limit)."""
    if "region_of_attraction" not in frames:
        return np.array([])
    f = frames["region_of_attraction"]
    f = f[np.isinf(f["controller.e_max"])].assign(kind=outcome)
    keys = ["plant.y_start", "plant.v_start"]
    ratios = []
    for point in ("keep_gap", "keep_voltage"):
        sf = f[f["scenario"] == f"nonlinear_state_feedback_{point}"].set_index(keys)
        lq = f[f["scenario"] == f"nonlinear_lqr_{point}"].set_index(keys)
        both = sf.index[(sf["kind"] == "recovered") & (lq["kind"].reindex(sf.index) ==
                                                       "recovered")]
        ratios.append((lq.loc[both, "effort"] / sf.loc[both, "effort"]).to_numpy())
    return np.concatenate(ratios)


def _bounded(r: pd.Series) -> bool:
    """The grid shows a start that does not recover on some side of y_op."""
    return bool((r["below_seen"] and not r["open_below"]) or
                (r["above_seen"] and not r["open_above"]))


def _linear(frames: Frames) -> tuple[str, str]:
    A, B = zoh.paper_plant()
    rho = {k: zoh.spectral_radius(zoh.design(k, A, B), PAPER_STEP) for k in
           ("state_feedback", "lqr", "observer")}
    stable = all(r < 1.0 for r in rho.values())
    evidence = ("exact ZOH loop of the linear plant at h = 1 ms: spectral radius "
                + ", ".join(f"{k.replace('_', ' ')} {r:.6f}" for k, r in rho.items())
                + (" (< 1: stable from every initial condition)" if stable else ""))
    if not stable:
        return evidence, "not supported"
    tables = headlines.roa_tables(frames)
    if "ranges" not in tables:
        return evidence + "; nonlinear plant not evaluated (no region-of-attraction results)", (
            "supported")
    r = tables["ranges"]
    r = r[~r["design"].str.contains("supply")]
    bounded = [row["design"] for _, row in r.iterrows() if _bounded(row)]
    evidence += (f"; on the nonlinear plant the grid shows a start that does not recover for "
                 f"{len(bounded)} of {len(r)} designs without a supply limit"
                 + (f" ({'; '.join(bounded)})" if bounded else ""))
    return evidence, "partly supported" if bounded else UNDECIDED


def _relative(row: pd.Series) -> tuple[float, float] | None:
    """The recoverable start toward the magnet as a fraction of y_op: (at least, at most);
    None when the grid has no start on that side."""
    if not row["above_seen"]:
        return None
    return row["above"] / row["y_op"], row["above_max"] / row["y_op"]


def _smallest_ranges(t) -> tuple[list[str], int, int, bool]:
    """The range comparisons of :func:`_smallest`: parts, hits, comparisons, undecided."""
    parts, hits, of, open_ = [], 0, 0, False
    for design, g in t["ranges"].groupby("design", sort=False):
        g = g.sort_values("y_op")
        rel = [_relative(row) for _, row in g.iterrows()]
        lo = rel[0]
        others = [x for x in rel[1:] if x is not None]
        parts.append(f"{design}: recoverable start toward the magnet at the smallest gap "
                     f"({g['y_op'].iloc[0] * 1e3:.3g} mm) "
                     + extent_text(g["above"].iloc[0], g["above_max"].iloc[0],
                                             edge=g["open_above"].iloc[0],
                                             seen=g["above_seen"].iloc[0],
                                             limit="the magnet face")
                     + f", against {len(others)} larger gaps")
        if lo is None or not others:
            open_ = True
            continue
        of += 1
        if all(lo[0] >= hi for _, hi in others):
            hits += 1
        elif not any(o_lo > lo[1] for o_lo, _ in others):
            open_ = True
    return parts, hits, of, open_


def _smallest(frames: Frames) -> tuple[str, str]:
    """Is the smallest consistent gap the best? Judged on the recoverable start toward the
    magnet relative to y_op (decided only where the grid's intervals do not overlap) and on
    the fraction of +-20 % parameter corners that stay suspended (all 16 needed)."""
    t = headlines.gap_tables(frames)
    if "ranges" not in t:
        return _missing("operating_gap")
    parts, hits, of, undecided = _smallest_ranges(t)
    for design, g in t.get("robust", pd.DataFrame(columns=["design"])).groupby("design",
                                                                            sort=False):
        g = g.sort_values("y_op")
        parts.append(f"{design}: +-20 % corners suspended {int(g['k'].iloc[0])} of "
                     f"{int(g['n'].iloc[0])} at the smallest vs {int(g['k'].iloc[-1])} of "
                     f"{int(g['n'].iloc[-1])} at the largest gap")
        total = 16  # the corners not run could go either way
        low = g["k"].iloc[0] / total
        high = (g["k"] + total - g["n"]) / total
        if low >= high.max():
            hits += 1
            of += 1
        elif ((g["k"] / total).iloc[1:] > (g["k"].iloc[0] + total - g["n"].iloc[0]) / total).any():
            of += 1
        else:
            undecided = True
    evidence = ("; ".join(parts) + " (supported where the smallest gap is the best: "
                f"{hits} of {of} decided comparisons)")
    return evidence, UNDECIDED if undecided else _grade(hits, of)


def _oscillations(frames: Frames) -> tuple[str, str]:
    if "region_of_attraction" not in frames:
        return _missing("region_of_attraction")
    f = frames["region_of_attraction"]
    f = f[np.isinf(f["controller.e_max"]) & (f["plant.v_start"] == 0.0)].assign(kind=outcome)
    f = f.assign(design=headlines.design_labels(f))
    parts, oscillating, settled = [], 0, 0
    for design, g in f.groupby("design", sort=False):
        y_op = float(np.nanmedian(g["final_y"] - g["offset"]))
        k = (g["plant.y_start"] - (y_op + START_OFFSET)).abs().idxmin()
        row = g.loc[k]
        if row["kind"] in RESTING:
            settled += 1
            oscillating += int(row["swings"] >= SWINGS_SIGNIFICANT)
            parts.append(f"{design}: {row['kind']}, {row['swings']:.0f} swings, overshoot "
                         f"{row['overshoot']:.0%}")
        else:
            parts.append(f"{design}: {row['kind']} at t = {row['t_end']:g} s (not stabilised)")
    if "observer_poles" in frames:  # the observer from inside its region: 2 mm, paper poles
        f = frames["observer_poles"].assign(kind=outcome)
        f = f[f["controller.q1"] == -5.0]
        if len(f):
            row = f.loc[(f["plant.y_start"] - 0.062).abs().idxmin()]
            start = f"observer, keep gap, from {(row['plant.y_start'] - 0.06) * 1e3:.3g} mm"
            if row["kind"] in RESTING:
                settled += 1
                oscillating += int(row["swings"] >= SWINGS_SIGNIFICANT)
                parts.append(f"{start}: {row['kind']}, {row['swings']:.0f} swings, overshoot "
                             f"{row['overshoot']:.0%}")
            else:
                parts.append(f"{start}: {row['kind']} at t = {row['t_end']:g} s (not "
                             "stabilised)")
    evidence = ("nonlinear runs from about 5 mm below y_op at rest (3 s): " + "; ".join(parts)
                + f". An oscillation: >= {SWINGS_SIGNIFICANT} crossings of the final value "
                "beyond the 2 % band")
    return evidence, _grade(oscillating, settled) if settled else "not supported"


_JUDGES = {"lqr": _lqr, "linear": _linear, "smallest": _smallest, "oscillations": _oscillations}


def verdicts(frames: Frames) -> list[Verdict]:
    """One :class:`Verdict` per claim of :data:`CLAIMS`, from the results in ``frames``."""
    out = []
    for key, where, claim in CLAIMS:
        evidence, verdict = _JUDGES[key](frames)
        out.append(Verdict(key, where, claim, evidence, verdict))
    return out
