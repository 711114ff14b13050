"""The figure of ``mbss run --plot``: the full run beside a zoom on its transient.

One row per signal, each with its unit: the gap y with the set point in force (y_ref as applied,
or y_op), the coil voltage e with the supply limits when the voltage is limited, the velocity v
and the current i (the observer's estimates dashed), and the disturbance force f_d when the
scenario drives it. Left column: the whole run; right column: the zoom
(:func:`transient_window`: the first transient of a run that reached its stop time, the end of
one that ended early). The title names the design actually used (:func:`harness.plot.run_title`)
and is wrapped to the figure's width.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping

import numpy as np

from .drawing import trace
from .result import SimulationResult

__all__ = ["ROWS", "draw_run", "transient_window", "wrap_title"]

#: (signal, estimate, axis label with unit) of the rows, in order (f_d only when driven).
ROWS = (
    ("y", "y_hat", "gap y [m]"),
    ("e", None, "coil voltage e [V]"),
    ("v", "v_hat", "velocity v [m/s]"),
    ("i", "i_hat", "current i [A]"),
    ("f_d", None, "force f_d [N]"),
)
#: Title font size (pt) and the width of one character in units of it (a sans-serif average).
TITLE_PT, CHAR_EM = 10.0, 0.6


def transient_window(result: SimulationResult) -> tuple[tuple[float, float], str]:
    """``((t_a, t_b), what)``: the zoom's time window [s] and what it shows.

    A run that reached its stop time is cut into segments at the changes of its driven inputs
    (y_ref, f_d); the zoom shows the segment where y moves farthest from the value it settles
    at, from a little before its start to 1.5 times the time it takes to stay within 2 % of
    that excursion (at least 2 % of the run and 10 steps). A run that ended early (bound,
    contact): its last quarter.
    """
    t, y = result.array["time"], result.array["y"]
    t0, t_end, h = float(t[0]), float(t[-1]), result.step
    span = t_end - t0
    if len(t) < 3 or not span > 0:
        return (t0, t0 + h), "start"
    if result.status != "ok":
        return (max(t0, t_end - max(0.25 * span, 10 * h)), t_end), "end"
    starts = sorted({0, *(int(k) + 1 for n in ("y_ref", "f_d") if n in result.names
                          for k in np.flatnonzero(np.diff(result.array[n]) != 0))})
    bounds = [*starts, len(t)]
    segments = [(a, b) for a, b in zip(bounds, bounds[1:]) if b - a >= 2]
    a, b = max(segments, key=lambda s: float(np.max(np.abs(y[s[0]:s[1]] - y[s[1] - 1]))))
    settle = _settle(t[a:b], y[a:b]) - t[a]
    length = max(1.5 * settle, 0.02 * span, 10 * h)
    lead = 0.0 if a == 0 else 0.05 * length
    window = (max(t0, float(t[a]) - lead), min(float(t[a]) + length, float(t[b - 1])))
    what = "first transient" if a == 0 else f"transient after t = {t[a]:g} s"
    return window, what


def _settle(t, y) -> float:
    """When y stays within 2 % of its largest excursion from its final value (a step of the
    force leaves y where it was: the excursion, not the net change, is the transient's size)."""
    deviation = np.abs(y - y[-1])
    outside = np.flatnonzero(deviation > 0.02 * deviation.max())
    return float(t[min(outside[-1] + 1, len(t) - 1)]) if outside.size else float(t[0])


def wrap_title(title: str, fig) -> str:
    """``title`` wrapped (each of its lines) to the width of ``fig``."""
    width_pt = fig.get_figwidth() * 72.0
    chars = max(20, int(width_pt / (TITLE_PT * CHAR_EM)) - 4)
    return "\n".join(textwrap.fill(line, chars) for line in title.splitlines())


def draw_run(fig, result: SimulationResult, title: str | None, *,
             switches: Mapping[str, Mapping] | None = None,
             set_point: tuple[str, float] | None = None) -> None:
    """Draw ``result`` on ``fig`` (see the module notes); ``switches`` are the Booleans in force
    by role (``limit_voltage`` decides whether the supply limits are drawn); ``set_point``
    ``(name, value [m])`` a constant set point (default: a y_ref column, else y_op)."""
    names = result.names
    rows = [row for row in ROWS if row[0] in names]
    window, what = transient_window(result)
    axes = fig.subplots(len(rows), 2, sharex="col", squeeze=False)
    limits = _supply_limits(result, switches)
    for k, (sig, est, label) in enumerate(rows):
        full, zoom = axes[k]
        _draw_signal(full, result, sig, None, est=None, limits=limits, set_point=set_point)
        _draw_signal(zoom, result, sig, window, est=est, limits=limits, set_point=set_point)
        zoom.set_xlim(*window)
        for ax in (full, zoom):
            ax.set_ylabel(label, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.ticklabel_format(axis="y", useOffset=False)
            ax.grid(True, alpha=0.3)
            if k < len(rows) - 1:
                ax.tick_params(labelbottom=False)
        for ax in (full, zoom) if sig != "y" else (full,):
            if len(ax.get_lines()) > 1:
                ax.legend(loc="best", fontsize=7)
        if sig == "y" and len(zoom.get_lines()) > 1:
            zoom.legend(loc="best", fontsize=7)
    t0, t_end = result.array["time"][0], result.array["time"][-1]
    axes[0][0].set_title(f"full run, {t0:g} to {t_end:g} s", fontsize=9)
    axes[0][1].set_title(f"zoom on the {what}, {window[0]:.4g} to {window[1]:.4g} s",
                         fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    heading = title or result.scenario
    if result.status != "ok":
        heading += f"  [{result.status} at t = {result.end_time:g} s]"
    fig.suptitle(wrap_title(heading, fig), fontsize=TITLE_PT)


def _supply_limits(result: SimulationResult, switches) -> tuple[float, float] | None:
    limited = bool((switches or {}).get("controller", {}).get("limit_voltage", False))
    c = result.parameters.get("controller", {})
    if not limited or "e_min" not in c or "e_max" not in c:
        return None
    return float(c["e_min"]), float(c["e_max"])


def _draw_signal(ax, result: SimulationResult, sig: str, window, *, est, limits,
                 set_point=None) -> None:
    arr, names = result.array, result.names
    t = arr["time"]
    style = {"drawstyle": "steps-post"} if sig == "f_d" else {}
    trace(ax, t, arr[sig], window=window, label=sig, **style)
    if est is not None and est in names:
        trace(ax, t, arr[est], "--", window=window, label=est)
    if sig == "y":
        if "y_ref" in names:  # a set point the scenario moves: the one applied at each step
            trace(ax, t, arr["y_ref"], color="k", linestyle=":", window=window,
                  label="set point y_ref")
        elif set_point is not None:  # e.g. the servo's y_ref at its start value
            ax.axhline(set_point[1], color="k", linestyle=":", linewidth=1,
                       label=f"set point {set_point[0]}")
        elif "y_op" in result.parameters.get("controller", {}):
            ax.axhline(result.parameters["controller"]["y_op"], color="k", linestyle=":",
                       linewidth=1, label="set point y_op")
    if sig == "e" and limits is not None:
        for k, value in enumerate(limits):
            if math.isfinite(value):
                ax.axhline(value, color="tab:gray", linestyle="--", linewidth=1,
                           label="supply limits e_min, e_max" if k == 0 else None)
