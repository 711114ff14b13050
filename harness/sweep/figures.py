"""The studies' headline figures (matplotlib's Agg backend, PNGs written atomically).

Every figure follows the rules of :mod:`harness.paper.figcheck` at the report's width (text of
at least 8 pt as shown, tick labels apart, no empty panel, legends outside the panels): each is
at most :data:`WIDTH` inches wide at :data:`DPI` (the page shows it at its natural size), and
the functions draw only what their data resolves. ``resolves_*`` say whether a figure has
anything to show; a headline that gets False says so in words instead.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from ..drawing import png_figure
from .analysis import OUTCOMES, outcome, suspended

__all__ = ["gap_figure", "heatmaps", "histograms", "observer_figure", "resolves_map",
           "sampling_figure"]

DPI = 90
#: The widest figure [in]: 1035 px at :data:`DPI`, inside the page's 1068 px column.
WIDTH = 11.5
NARROW = 7.0  # in: a figure of one panel
FONT = 10  # pt: tick labels, axis labels and legends (9.4 pt as shown at 90 dpi)
#: One colour per outcome of :data:`harness.sweep.analysis.OUTCOMES`.
COLOURS = ("#2ca02c", "#98df8a", "#bcbd22", "#17becf", "#d62728", "#9467bd", "#7f7f7f")


@contextlib.contextmanager
def _panels(path, n_panels: int, *, cols: int = 3, height: float = 3.0):
    """``(figure, axes)`` of a grid of ``n_panels`` :data:`WIDTH` wide, saved as PNG at
    ``path`` at the end."""
    import matplotlib

    cols = max(1, min(cols, n_panels))
    rows = max(1, math.ceil(n_panels / cols))
    with matplotlib.rc_context({"font.size": FONT, "axes.titlesize": FONT,
                                "legend.fontsize": FONT}), \
            png_figure(path, figsize=(WIDTH if cols > 1 else NARROW, height * rows + 0.8),
                       dpi=DPI) as fig:
        axes = fig.subplots(rows, cols, squeeze=False).ravel()
        for ax in axes[n_panels:]:
            ax.set_visible(False)
        yield fig, axes[:n_panels]


def _log_ticks(axis, values) -> None:
    """A log axis labelled at (up to 6 of) the data's own values, no minor labels: readable
    whether the data spans a factor of 2 or four decades."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    ticks = np.unique(np.asarray(values, dtype=float)[np.isfinite(values)])
    ticks = ticks[ticks > 0]
    if len(ticks) > 6:
        ticks = ticks[np.unique(np.round(np.geomspace(1, len(ticks), 6)).astype(int) - 1)]
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(NullLocator())


def resolves_map(panels: Mapping[str, pd.DataFrame], *, x: str, y: str) -> bool:
    """An outcome map needs at least 2 values of ``x`` and of ``y`` in some panel."""
    return any(f[x].nunique() >= 2 and f[y].nunique() >= 2 for f in panels.values())


def heatmaps(panels: Mapping[str, pd.DataFrame], path, *, x: str, y: str, title: str,
             x_label: str, y_label: str, scale: float = 1e3) -> Path:
    """One outcome map per panel: ``x`` against ``y`` (scaled, e.g. m -> mm)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    with _panels(path, len(panels), height=2.9) as (fig, axes):
        cmap = ListedColormap(COLOURS)
        norm = BoundaryNorm(np.arange(len(OUTCOMES) + 1) - 0.5, len(OUTCOMES))
        for ax, (label, frame) in zip(axes, panels.items()):
            code = outcome(frame).map({o: k for k, o in enumerate(OUTCOMES)})
            grid = pd.DataFrame({"x": frame[x] * scale, "y": frame[y] * scale, "c": code})
            table = grid.pivot_table(index="y", columns="x", values="c", aggfunc="first")
            xs, ys = table.columns.to_numpy(), table.index.to_numpy()
            ax.pcolormesh(_edges(xs), _edges(ys), table.to_numpy(), cmap=cmap, norm=norm)
            ax.set(title=label, xlabel=x_label, ylabel=y_label)
        handles = [Patch(color=c, label=o) for c, o in zip(COLOURS, OUTCOMES)]
        fig.legend(handles=handles, loc="outside lower center", ncols=len(OUTCOMES))
        fig.suptitle(title)
    return Path(path)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (for pcolormesh)."""
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def histograms(panels: Mapping[str, pd.DataFrame], path, *, title: str) -> Path | None:
    """Monte Carlo: the steady offset y - y_op [mm] of the suspended runs, one panel per design
    that has any (None, and nothing written, when no design has one)."""
    panels = {k: f for k, f in panels.items() if suspended(f).any()}
    if not panels:
        return None
    with _panels(path, len(panels), height=3.2) as (fig, axes):
        for ax, (label, frame) in zip(axes, panels.items()):
            kind, held = outcome(frame), suspended(frame)
            n = len(frame)
            ax.hist(frame.loc[held, "offset"] * 1e3, bins=30, color=COLOURS[0])
            ax.set(title=f"{label}: of {n} draws\n{(kind == 'recovered').sum()} recovered, "
                         f"{held.sum()} suspended",
                   xlabel="final y - y_op [mm]", ylabel="draws")
        fig.suptitle(title)
    return Path(path)


def _palette(labels) -> dict:
    import matplotlib

    colours = matplotlib.colormaps["tab10"].colors
    return {label: colours[k % len(colours)] for k, label in enumerate(dict.fromkeys(labels))}


def sampling_figure(rho: pd.DataFrame, fmu: pd.DataFrame, path) -> Path:
    """Left: spectral radius of the exact ZOH loop against h; right (when the runs have at
    least 2 steps): the FMU runs' settling time relative to the continuous-time design (o:
    recovered; x at the top: not). Colour: the design; line: the algorithm; one legend below."""
    from matplotlib.lines import Line2D

    both = fmu["step"].nunique() >= 2
    colour = _palette([*rho["design"], *(fmu["design"] if both else ())])
    styles = {"gauss-seidel": "-", "jacobi": "--"}
    with _panels(path, 1 + both, cols=2, height=4.0) as (fig, axes):
        left = axes[0]
        for (label, algorithm), group in rho.groupby(["design", "algorithm"], sort=False):
            left.plot(group["step"] * 1e3, group["rho"], styles[algorithm], color=colour[label])
        left.axhline(1.0, color="k", linewidth=0.8)
        left.set(xscale="log", xlabel="h [ms]", ylabel="spectral radius of the loop matrix",
                 title="exact ZOH loop, linear plant", ylim=(0.9, 1.2))
        _log_ticks(left.xaxis, [0.1, 1.0, 10.0, 60.0])
        if both:
            right = axes[1]
            for (label, algorithm), group in fmu.groupby(["design", "algorithm"], sort=False):
                ok = group["recovered"].to_numpy()
                h, distance = group["step"] * 1e3, np.maximum(group["distance"], 1e-5)
                right.plot(h[ok], distance[ok], styles[algorithm] + "o", color=colour[label],
                           markersize=4)
                right.plot(h[~ok], np.full((~ok).sum(), 2.0), "x", color=colour[label])
            right.set(xscale="log", yscale="log", xlabel="h [ms]", ylim=(5e-6, 5.0),
                      ylabel="|settling(h) / settling(cont.) - 1|",
                      title="FMU co-simulation (x at the top: not recovered)")
            _log_ticks(right.xaxis, fmu["step"] * 1e3)
        handles = [Line2D([], [], color=c, label=label) for label, c in colour.items()]
        handles += [Line2D([], [], color="k", linestyle=st, label=a) for a, st in styles.items()]
        fig.legend(handles=handles, loc="outside lower center", ncols=4 if both else 2)
    return Path(path)


def observer_figure(table: pd.DataFrame, path, *, ranges: bool = True) -> Path:
    """Observer poles against pole speed: the voltage peak, and (``ranges``: the grid has
    starts on both sides of y_op) the recoverable initial offsets (filled: bounded by a start
    that fails; open: at least, the grid's end)."""
    with _panels(path, 1 + ranges, cols=2, height=3.8) as (fig, axes):
        speed = table["speed"]
        if ranges:
            left = axes[0]
            for side, marker, words in (("below", "o", "below y_op (away from the magnet)"),
                                        ("above", "s", "above y_op (toward the magnet)")):
                line, = left.plot(speed, table[side] * 1e3, marker + "-", label=words)
                edge = table[f"open_{side}"].to_numpy(dtype=bool)
                left.plot(speed[edge], table[side][edge] * 1e3, marker, markersize=9,
                          markerfacecolor="white", color=line.get_color())
            left.set(xscale="log", xlabel="slowest observer pole |q1| [1/s]",
                     ylabel="recoverable start [mm]", title="recovered range of y_start")
            _log_ticks(left.xaxis, speed)
            fig.legend(loc="outside lower center", ncols=2)
        right = axes[-1]
        right.plot(speed, table["peak_e"], "o-")
        start = table["start_mm"].iloc[0]
        right.set(xscale="log", yscale="log", xlabel="slowest observer pole |q1| [1/s]",
                  ylabel="peak |e| [V]", title=f"voltage peak from {start:g} mm")
        _log_ticks(right.xaxis, speed)
        _log_ticks(right.yaxis, np.round(table["peak_e"], 0))
    return Path(path)


def gap_figure(ranges: pd.DataFrame | None, robust: pd.DataFrame | None, path) -> Path | None:
    """Operating gap: the recoverable range relative to y_op (``ranges``; open markers: at
    least, the grid's end) and the fraction of +-20 % corners suspended (``robust``) per design;
    either may be None (not resolved); None, and nothing written, when both are."""
    parts = [p for p in (ranges, robust) if p is not None]
    if not parts:
        return None
    with _panels(path, len(parts), cols=2, height=3.8) as (fig, axes):
        colour = _palette(pd.concat([p["design"] for p in parts]))
        k = 0
        if ranges is not None:
            ax = axes[k]
            k += 1
            for label, group in ranges.groupby("design", sort=False):
                for side, marker, style in (("below", "o", "-"), ("above", "s", "--")):
                    seen = group[group[f"{side}_seen"]]
                    x, y = seen["y_op"] * 1e3, seen[side] / seen["y_op"] * 100
                    ax.plot(x, y, marker + style, color=colour[label],
                            label=f"{label}: {side} y_op")
                    edge = seen[f"open_{side}"].to_numpy(dtype=bool)
                    ax.plot(x[edge], y[edge], marker, markersize=9, markerfacecolor="white",
                            color=colour[label])
            ax.set(xlabel="operating gap y_op [mm]", ylabel="recoverable start [% of y_op]",
                   title="region of attraction along y", ylim=(0, None))
        if robust is not None:
            ax = axes[k]
            for label, group in robust.groupby("design", sort=False):
                ax.plot(group["y_op"] * 1e3, group["suspended"] * 100, "o-",
                        color=colour[label], label=label if ranges is None else None)
            n = int(robust["n"].max())
            ax.set(xlabel="operating gap y_op [mm]", ylabel=f"of {n} corners suspended [%]",
                   title="+-20 % in M, K, R, L", ylim=(-5, 105))
        fig.legend(loc="outside lower center", ncols=4)
    return Path(path)
