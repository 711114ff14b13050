"""Each shipped study's headline tables, figures and numbers, from its results folders.

Every ``*_tables`` function takes ``{spec name: results DataFrame}`` and returns small
DataFrames (shared with the verdicts of :mod:`harness.sweep.claims`); every ``*_headline``
function draws the figures into a folder and returns ``(text, figures, numbers)``, where
``numbers`` is a list of ``(what, value)`` strings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from ..summary import settling_time
from . import figures, zoh
from .analysis import (
    design_label,
    fraction_text,
    largest_stable,
    outcome,
    recoverable_ranges,
    span_text,
    suspended,
    suspended_stats,
)

__all__ = ["design_labels", "gap_headline", "gap_tables", "mm_text", "monte_carlo_headline",
           "monte_carlo_number", "monte_carlo_tables", "observer_headline", "observer_tables",
           "rho_table", "roa_headline", "roa_tables", "sampling_headline",
           "sampling_tables"]  # fmt: skip

Frames = Mapping[str, pd.DataFrame]
#: Designs of the sampling-period study on the linear plant (eq. 20 as printed).
LINEAR = {"linear_state_feedback": "state_feedback", "linear_lqr": "lqr",
          "linear_observer": "observer"}  # fmt: skip
INITIAL_OFFSET = 0.005  # m: the linear scenarios start 5 mm below y_op
MONTE_CARLO = ("monte_carlo_state_feedback", "monte_carlo_lqr", "monte_carlo_observer")


def mm_text(value: float, open_ended: bool = False) -> str:
    """``value`` [m] in mm (3 digits), ``at least`` before it if ``open_ended``; ``none`` if
    not finite (the median offset of no suspended draw: there is nothing to take it of)."""
    if not math.isfinite(value):
        return "none"
    return f"{'at least ' if open_ended else ''}{value * 1e3:.3g} mm"


#: The columns of a :func:`recoverable_ranges` row that :func:`span_text` reads.
SPAN = ("below", "above", "below_max", "above_max", "open_below", "open_above", "below_seen",
        "above_seen")
_span = span_text


def design_labels(frame: pd.DataFrame) -> pd.Series:
    """:func:`harness.sweep.analysis.design_label` of each row (scenario and supply limit)."""
    e_max = frame["controller.e_max"] if "controller.e_max" in frame else pd.Series(
        math.inf, index=frame.index)
    return pd.Series([design_label(s, m) for s, m in zip(frame["scenario"], e_max)],
                     index=frame.index)


# ---------------------------------------------------------------------------------------------
# Region of attraction


def roa_tables(frames: Frames) -> dict[str, pd.DataFrame]:
    """``ranges``: recoverable y_start at rest per design; ``estimate``: per observer point."""
    out = {}
    if "region_of_attraction" in frames:
        f = frames["region_of_attraction"].assign(design=lambda d: design_labels(d))
        speeds = f["plant.v_start"].to_numpy()
        at_rest = f[f["plant.v_start"] == speeds[np.argmin(np.abs(speeds))]]
        out["ranges"] = recoverable_ranges(at_rest, ["design", "scenario"])
        out["roa"] = f
    if "region_of_attraction_estimate" in frames:
        f = frames["region_of_attraction_estimate"].assign(design=lambda d: design_labels(d))
        rows = []
        for design, group in f.groupby("design", sort=False):
            y_op = float(np.nanmedian(group["final_y"] - group["offset"]))
            hats = group["controller.y_hat_start"].to_numpy()
            near = hats[np.argmin(np.abs(hats - y_op))]
            line = recoverable_ranges(group[group["controller.y_hat_start"] == near],
                                      ["design"]).iloc[0]
            rows.append({"design": design, "y_op": y_op, "estimate_at": near,
                         **{k: line[k] for k in SPAN}})
        out["estimate"] = pd.DataFrame(rows)
        out["roa_estimate"] = f
    return out


def _not_drawn(what: str, panels: Mapping[str, pd.DataFrame], x: str, y: str) -> str:
    f = next(iter(panels.values()))
    return (f" Not drawn: the {what} needs at least 2 values of each axis; these results have "
            f"{f[x].nunique()} x {f[y].nunique()} per design.")


def roa_headline(frames: Frames, folder: Path):
    t = roa_tables(frames)
    figs, numbers, notes = [], [], ""
    if "roa" in t:
        panels = {d: g for d, g in t["roa"].groupby("design", sort=False)}
        axes = dict(x="plant.y_start", y="plant.v_start")
        if figures.resolves_map(panels, **axes):
            figs.append(figures.heatmaps(
                panels, folder / "region_of_attraction.png", **axes,
                title="Outcome by initial gap and velocity (3 s runs, estimate at y_op)",
                x_label="y_start [mm]", y_label="v_start [mm/s]"))
        else:
            notes += _not_drawn("outcome map of initial gap and velocity", panels, **axes)
        for _, r in t["ranges"].iterrows():
            numbers.append((f"recoverable y_start at rest, {r['design']}",
                            f"y_op = {r['y_op'] * 1e3:.4g} mm: {_span(r)}"))
    if "roa_estimate" in t:
        panels = {d: g for d, g in t["roa_estimate"].groupby("design", sort=False)}
        axes = dict(x="plant.y_start", y="controller.y_hat_start")
        if figures.resolves_map(panels, **axes):
            figs.append(figures.heatmaps(
                panels, folder / "region_of_attraction_estimate.png", **axes,
                title="Observer: outcome by initial gap and estimate",
                x_label="y_start [mm]", y_label="y_hat_start [mm]"))
        else:
            notes += _not_drawn("observer's map of initial gap and estimate", panels, **axes)
        for _, r in t["estimate"].iterrows():
            numbers.append((f"recoverable y_start, {r['design']}, estimate at "
                            f"{r['estimate_at'] * 1e3:.4g} mm", _span(r)))
    text = ("Each design on the nonlinear plant, started at rest or moving at every grid point "
            "for 3 s: 'recovered' is back within 2 % of y_op and at rest, 'converging' closer to "
            "y_op than at the start and moving toward it. The recoverable range on each side of "
            "y_op is the run of recovered or converging starts at rest from y_op outward: "
            "'a to b mm' means every grid start up to a recovers and the one at b does not; "
            "'at least' that the run reaches the grid's end (never past the magnet face)."
            + notes)
    return text, figs, numbers


# ---------------------------------------------------------------------------------------------
# Monte Carlo


def monte_carlo_tables(frames: Frames) -> pd.DataFrame:
    """One row per design: :func:`harness.sweep.analysis.suspended_stats`."""
    rows = []
    for name in MONTE_CARLO:
        if name in frames:
            design = name.removeprefix("monte_carlo_").replace("_", " ")
            rows.append({"design": "LQR" if design == "lqr" else design,
                         **suspended_stats(frames[name])})
    return pd.DataFrame(rows)


def monte_carlo_number(design: str, stats: Mapping[str, float]) -> tuple[str, str]:
    """One design's Monte Carlo line from its :func:`~harness.sweep.analysis.suspended_stats`:
    counts with their 95 % intervals, and the medians over the suspended draws (when any)."""
    n = int(stats["n"])
    value = (f"recovered {fraction_text(int(stats['n_recovered']), n)}; suspended "
             f"{fraction_text(int(stats['n_suspended']), n)}")
    if stats["n_suspended"]:
        value += (f"; |offset| median {mm_text(stats['offset_median'])}, 95 % "
                  f"{mm_text(stats['offset_p95'])}; effort median "
                  f"{stats['effort_median']:.3g} V^2 s")
    else:
        value += "; no draw stayed suspended, so no offset or effort to take a median of"
    return f"{design}: {n} draws", value


def monte_carlo_headline(frames: Frames, folder: Path):
    table = monte_carlo_tables(frames)
    panels = {r: frames[n] for r, n in zip(table["design"], [n for n in MONTE_CARLO
                                                              if n in frames])}
    figure = figures.histograms(panels, folder / "monte_carlo.png",
                                title="Steady offset under +-20 % errors in M, K, R, L")
    numbers = [monte_carlo_number(r["design"], r) for _, r in table.iterrows()]
    empty = [d for d, f in panels.items() if not suspended(f).any()]
    text = ("The plant's M, K, R, L drawn uniformly within +-20 % (the same draws for every "
            "design), the design at nominal values; 5 s runs from 5 mm below y_op (observer: "
            "2 mm, inside its region). Fractions with their 95 % Wilson intervals."
            + (f" No histogram for {', '.join(empty)}: no draw stayed suspended."
               if empty else ""))
    return text, [figure] if figure is not None else [], numbers


# ---------------------------------------------------------------------------------------------
# Sampling period


def _continuous_settling(kind: str) -> tuple[float, float]:
    """Settling time [s] and peak |e| [V] of the continuous-time design (linear plant)."""
    d = zoh.design(kind, *zoh.paper_plant())
    t = np.linspace(0.0, 6.0, 60001)
    dy, du = zoh.continuous_response(d, [INITIAL_OFFSET, 0.0, 0.0], t)
    return settling_time(t, 0.06 + dy), float(np.max(np.abs(8.0 + du)))


def rho_table(steps=None) -> pd.DataFrame:
    """Spectral radius of the exact ZOH loop per linear design, algorithm and h."""
    steps = np.geomspace(1e-4, 0.06, 61) if steps is None else np.asarray(steps)
    A, B = zoh.paper_plant()
    rows = []
    for scenario, kind in LINEAR.items():
        d = zoh.design(kind, A, B)
        for algorithm in ("gauss-seidel", "jacobi"):
            for h in steps:
                rows.append({"design": design_label(scenario), "kind": kind,
                             "algorithm": algorithm, "step": float(h),
                             "rho": zoh.spectral_radius(d, float(h), algorithm)})
    return pd.DataFrame(rows)


def sampling_tables(frames: Frames) -> dict[str, pd.DataFrame]:
    """``rho`` (exact), ``fmu`` (distance per point), ``largest`` (largest stable h)."""
    rho = rho_table()
    out = {"rho": rho}
    if "sampling_period" not in frames:
        return out
    f = frames["sampling_period"].assign(design=lambda d: design_labels(d),
                                         recovered=lambda d: outcome(d) == "recovered")
    ct = {s: _continuous_settling(k)[0] for s, k in LINEAR.items()}
    finest = f.loc[f["step"] == f["step"].min()].set_index(["scenario", "algorithm"])
    ref = [ct.get(s, finest["settling_time"].get((s, a), math.nan))
           for s, a in zip(f["scenario"], f["algorithm"])]
    f["distance"] = (f["settling_time"] / np.array(ref) - 1.0).abs()
    out["fmu"] = f
    rows = []
    for (design, scenario, algorithm), group in f.groupby(["design", "scenario", "algorithm"],
                                                          sort=False):
        row = {"design": design, "algorithm": algorithm, "fmu_largest": largest_stable(group)}
        if scenario in LINEAR:
            d = zoh.design(LINEAR[scenario], *zoh.paper_plant())
            row["zoh_largest"] = zoh.largest_stable_step(d, algorithm, np.geomspace(1e-4, 0.1, 400))
            row["rho_1ms"] = zoh.spectral_radius(d, 0.001, algorithm)
        rows.append(row)
    out["largest"] = pd.DataFrame(rows)
    return out


def largest_text(largest: float, steps) -> str:
    """The largest recovered h of a design in words: the grid bounds it on both sides."""
    steps = np.unique(np.asarray(steps, dtype=float))
    if not math.isfinite(largest):
        return f"none: not even the smallest h of the grid ({steps[0] * 1e3:.3g} ms) recovers"
    above = steps[steps > largest]
    if not len(above):
        return (f"at least {largest * 1e3:.3g} ms (every h of the grid recovers; its largest "
                "is this one)")
    return f"{largest * 1e3:.3g} ms (the next h of the grid, {above[0] * 1e3:.3g} ms, does not)"


def sampling_headline(frames: Frames, folder: Path):
    t = sampling_tables(frames)
    figs, numbers = [], []
    note = ""
    if "fmu" in t:
        figs.append(figures.sampling_figure(t["rho"], t["fmu"], folder / "sampling_period.png"))
        steps = t["fmu"]["step"]
        if steps.nunique() < 2:
            note = (f" These results have one h ({steps.iloc[0] * 1e3:g} ms): the FMU runs "
                    "against h are not drawn.")
        for _, r in t["largest"].iterrows():
            exact = (f"; exact ZOH loop stable up to {r['zoh_largest'] * 1e3:.3g} ms, "
                     f"rho(1 ms) = {r['rho_1ms']:.6f}" if "zoh_largest" in r and
                     math.isfinite(r.get("zoh_largest", math.nan)) else "")
            numbers.append((f"largest h recovered, {r['design']} ({r['algorithm']})",
                            largest_text(r["fmu_largest"], steps) + exact))
    text = ("h from 0.1 ms to 60 ms on a grid that divides the 6 s run. Left: the spectral "
            "radius of the exact sampled-data loop of the linear plant (numpy/scipy, no FMU). "
            "Right: the FMU runs' 2 % settling time relative to the continuous-time design "
            "(linear plant: computed exactly; nonlinear plant: the 0.1 ms run stands for it)."
            + note)
    return text, figs, numbers


# ---------------------------------------------------------------------------------------------
# Observer poles and operating gap


def observer_tables(frames: Frames, *, start_offset: float = 0.002) -> pd.DataFrame:
    """Per observer pole set: speed |q1|, recoverable range, peak |e| from ``start_offset``."""
    f = frames["observer_poles"]
    ranges = recoverable_ranges(f, ["controller.q1", "controller.q2", "controller.q3"])
    rows = []
    for _, r in ranges.iterrows():
        group = f[f["controller.q1"] == r["controller.q1"]]
        starts = group["plant.y_start"].to_numpy()
        k = int(np.argmin(np.abs(starts - (r["y_op"] + start_offset))))
        rows.append({"speed": abs(r["controller.q1"]), "peak_e": float(group["peak_e"].iloc[k]),
                     "start_mm": round((starts[k] - r["y_op"]) * 1e3, 3),
                     **{c: r[c] for c in SPAN}})
    return pd.DataFrame(rows)


def observer_headline(frames: Frames, folder: Path):
    table = observer_tables(frames)
    starts = frames["observer_poles"]["plant.y_start"].nunique()
    figs = [figures.observer_figure(table, folder / "observer_poles.png",
                                    ranges=starts >= 3)]
    numbers = [(f"observer poles |q| = {r['speed']:g}, {2 * r['speed']:g}, {4 * r['speed']:g}",
                f"recovers {_span(r)}; peak |e| {r['peak_e']:.3g} V from {r['start_mm']:g} mm")
               for _, r in table.iterrows()]
    text = ("Observer poles q = s (-5, -10, -20), controller poles fixed, keep-gap point on the "
            "nonlinear plant, estimate started at the operating point."
            + ("" if starts >= 3 else f" These results have {starts} initial gap per pole set: "
               "the recoverable range against pole speed is not drawn."))
    return text, figs, numbers


def gap_tables(frames: Frames) -> dict[str, pd.DataFrame]:
    """``ranges`` per design and y_op; ``robust``: fraction of the +-20 % corners suspended,
    with ``n`` the corners run (16 in the full study)."""
    out = {}
    if "operating_gap" in frames:
        f = frames["operating_gap"].assign(design=lambda d: design_labels(d).str.split(",").str[0])
        out["ranges"] = recoverable_ranges(f, ["design", "controller.y_op"],
                                           y_op="controller.y_op")
        out["starts"] = int(f.groupby(["design", "controller.y_op"])["plant.y_start"]
                            .nunique().min())
    if "operating_gap_robustness" in frames:
        f = frames["operating_gap_robustness"].assign(
            design=lambda d: design_labels(d).str.split(",").str[0],
            suspended=suspended)
        out["robust"] = (f.groupby(["design", "controller.y_op"], sort=False)["suspended"]
                         .agg(["mean", "sum", "size"]).reset_index()
                         .rename(columns={"controller.y_op": "y_op", "mean": "suspended",
                                          "sum": "k", "size": "n"}))
    return out


def gap_headline(frames: Frames, folder: Path):
    t = gap_tables(frames)
    numbers, notes = [], ""
    ranges, robust = t.get("ranges"), t.get("robust")
    if ranges is not None and t["starts"] < 3:
        notes += (f" These results have {t['starts']} start per gap: the recoverable range "
                  "against y_op is not drawn.")
        drawn_ranges = None
    else:
        drawn_ranges = ranges
    drawn_robust = robust if robust is not None and robust["n"].min() >= 2 else None
    if robust is not None and drawn_robust is None:
        notes += " One parameter corner per gap: the corners' fraction is not drawn."
    figure = figures.gap_figure(drawn_ranges, drawn_robust, folder / "operating_gap.png")
    for _, r in (ranges if ranges is not None else pd.DataFrame()).iterrows():
        numbers.append((f"{r['design']} at y_op = {r['y_op'] * 1e3:.3g} mm",
                        f"recovers {_span(r)}"))
    for _, r in (robust if robust is not None else pd.DataFrame()).iterrows():
        numbers.append((f"{r['design']} at y_op = {r['y_op'] * 1e3:.3g} mm, +-20 % corners",
                        f"{int(r['k'])} of {int(r['n'])} corners run stay suspended"
                        + ("" if r["n"] >= 16 else " (the full study runs all 16)")))
    text = ("Consistent equilibria y_op = 0.02 .. 0.10 m (i_op = 14 y_op, e_op = 10 i_op), each "
            "design redone there; recoverable starts at rest (3 mm grid), and the 16 corners of "
            "+-20 % in M, K, R, L from 10 % of y_op below." + notes)
    return text, [figure] if figure is not None else [], numbers
