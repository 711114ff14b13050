"""The paper's qualitative claims, each judged from the studies' results.

:func:`verdicts` takes ``{spec name: results DataFrame}``
(:func:`harness.sweep.studies.load_frames`) and returns one :class:`Verdict` per claim: the
claim, the evidence as numbers, and a verdict (``supported``, ``partly supported``,
``not supported``, or ``not evaluated`` when the results it needs are missing). The thresholds
are stated in the evidence.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from harness.sweep import headlines, zoh
from harness.sweep.analysis import outcome
from harness.sweep.headlines import mm_text

__all__ = ["CLAIMS", "Verdict", "verdicts"]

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
PAPER_STEP = 0.001  # s: the paper's runs, and the shipped scenarios'
SWINGS_SIGNIFICANT = 2  # crossings of the final value beyond the 2 % band: an oscillation
START_OFFSET = 0.005  # m: the paper's start, 5 mm below y_op
RESTING = ("recovered", "converging", "elsewhere")  # outcomes of a loop that stabilised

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


def _grade(hits: int, of: int) -> str:
    return "supported" if hits == of else ("not supported" if hits == 0 else "partly supported")


def _lqr(frames: Frames) -> tuple[str, str]:
    need = ("monte_carlo_state_feedback", "monte_carlo_lqr")
    if not all(n in frames for n in need):
        return _missing(*need)
    mc = headlines.monte_carlo_tables(frames).set_index("design")
    sf, lq = mc.loc["state feedback"], mc.loc["LQR"]
    robust = lq["suspended"] >= sf["suspended"]
    evidence = (f"+-20 % Monte Carlo ({int(sf['n'])} draws): suspended {lq['suspended']:.1%} "
                f"(LQR) vs {sf['suspended']:.1%} (state feedback), median steady |offset| "
                f"{mm_text(lq['offset_median'])} vs {mm_text(sf['offset_median'])}")
    ratio, peak = _effort_ratios(frames)
    if math.isnan(ratio):  # no common starts: the Monte Carlo medians
        ratio, peak = (lq["effort_median"] / sf["effort_median"],
                       lq["peak_e_median"] / sf["peak_e_median"])
        where = "Monte Carlo medians"
    else:
        where = "same starts of the region-of-attraction grid, both recovered"
    evidence += (f"; effort integral (e - e_op)^2 LQR / state feedback = {ratio:.3f}, peak |e| "
                 f"ratio {peak:.3f} ({where})")
    return evidence, _grade(int(robust) + int(ratio < 1.0), 2)


def _effort_ratios(frames: Frames) -> tuple[float, float]:
    """Median LQR / state feedback effort and peak |e| over starts both designs recover."""
    if "region_of_attraction" not in frames:
        return math.nan, math.nan
    f = frames["region_of_attraction"]
    f = f[np.isinf(f["controller.e_max"])].assign(kind=outcome)
    keys = ["plant.y_start", "plant.v_start"]
    ratios = []
    for point in ("keep_gap", "keep_voltage"):
        sf = f[f["scenario"] == f"nonlinear_state_feedback_{point}"].set_index(keys)
        lq = f[f["scenario"] == f"nonlinear_lqr_{point}"].set_index(keys)
        both = sf.index[(sf["kind"] == "recovered") & (lq["kind"].reindex(sf.index) ==
                                                       "recovered")]
        ratios.append(pd.DataFrame({"effort": lq.loc[both, "effort"] / sf.loc[both, "effort"],
                                    "peak": lq.loc[both, "peak_e"] / sf.loc[both, "peak_e"]}))
    both = pd.concat(ratios)
    if both.empty:
        return math.nan, math.nan
    return float(both["effort"].median()), float(both["peak"].median())


def _linear(frames: Frames) -> tuple[str, str]:
    A, B = zoh.paper_plant()
    rho = {k: zoh.spectral_radius(zoh.design(k, A, B), PAPER_STEP) for k in
           ("state_feedback", "lqr", "observer")}
    stable = all(r < 1.0 for r in rho.values())
    evidence = ("exact ZOH loop of the linear plant at h = 1 ms: spectral radius "
                + ", ".join(f"{k.replace('_', ' ')} {r:.6f}" for k, r in rho.items())
                + (" (< 1: stable from every initial condition)" if stable else ""))
    tables = headlines.roa_tables(frames)
    if "ranges" not in tables:
        return evidence + "; nonlinear plant not evaluated (no region-of-attraction results)", (
            "supported" if stable else "not supported")
    r = tables["ranges"]
    r = r[~r["design"].str.contains("supply")]
    widest = r.loc[(r["below"] + r["above"]).idxmax()] if r["below"].notna().any() else None
    evidence += ("; on the nonlinear plant every design has a bounded region: recoverable starts "
                 f"at rest from {np.nanmin(r['above']) * 1e3:.3g} to "
                 f"{np.nanmax(r['above']) * 1e3:.3g} mm above y_op and "
                 f"{np.nanmin(r['below']) * 1e3:.3g} to {np.nanmax(r['below']) * 1e3:.3g} mm "
                 "below it")
    if widest is not None:
        evidence += f" (widest: {widest['design']})"
    return evidence, "partly supported" if stable else "not supported"


def _smallest(frames: Frames) -> tuple[str, str]:
    """Is the smallest consistent gap the best? Judged on the recoverable start toward the
    magnet (relative to y_op; below y_op the range runs into the grid's end) and on the
    fraction of +-20 % parameter corners that stay suspended."""
    t = headlines.gap_tables(frames)
    if "ranges" not in t:
        return _missing("operating_gap")
    r = t["ranges"].assign(rel=lambda d: d["above"] / d["y_op"])
    hits, of, parts = 0, 0, []
    for design, g in r.groupby("design", sort=False):
        g = g.sort_values("y_op")
        lo, hi = g.iloc[0], g.iloc[-1]
        parts.append(f"{design}: recoverable start toward the magnet {lo['above'] * 1e3:.3g} mm "
                     f"({lo['rel']:.0%} of y_op) at y_op = {lo['y_op'] * 1e3:.3g} mm vs "
                     f"{hi['above'] * 1e3:.3g} mm ({hi['rel']:.0%}) at {hi['y_op'] * 1e3:.3g} mm"
                     f"; away from it {'>= ' if lo['open_below'] else ''}"
                     f"{lo['below'] * 1e3:.3g} vs {'>= ' if hi['open_below'] else ''}"
                     f"{hi['below'] * 1e3:.3g} mm")
        hits += int(lo["rel"] >= g["rel"].max())
        of += 1
    for design, g in t.get("robust", pd.DataFrame(columns=["design"])).groupby("design",
                                                                            sort=False):
        g = g.sort_values("y_op")
        parts.append(f"{design}: +-20 % corners suspended {g['suspended'].iloc[0]:.0%} at the "
                     f"smallest vs {g['suspended'].iloc[-1]:.0%} at the largest gap")
        hits += int(g["suspended"].iloc[0] >= g["suspended"].max())
        of += 1
    return ("; ".join(parts) + " (supported where the smallest gap is the best: "
            f"{hits} of {of} comparisons)"), _grade(hits, of)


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
            settled += row["kind"] in RESTING
            oscillating += row["kind"] in RESTING and row["swings"] >= SWINGS_SIGNIFICANT
            parts.append(f"observer, keep gap, from {(row['plant.y_start'] - 0.06) * 1e3:.3g} mm: "
                         f"{row['kind']}, {row['swings']:.0f} swings, overshoot "
                         f"{row['overshoot']:.0%}")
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
