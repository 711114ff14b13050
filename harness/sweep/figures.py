"""The studies' headline figures (matplotlib's Agg backend, PNGs written atomically)."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from harness.plot import png_figure
from harness.sweep.analysis import OUTCOMES, outcome, suspended

__all__ = ["gap_figure", "heatmaps", "histograms", "observer_figure", "sampling_figure"]

#: One colour per outcome of :data:`harness.sweep.analysis.OUTCOMES`.
DPI = 90
COLOURS = ("#2ca02c", "#98df8a", "#bcbd22", "#17becf", "#d62728", "#9467bd", "#7f7f7f")


@contextlib.contextmanager
def _panels(path, n_panels: int, *, cols: int = 3, size=(4.0, 3.0)):
    """``(figure, axes)`` of a grid of ``n_panels``, saved as PNG at ``path`` at the end."""
    cols = max(1, min(cols, n_panels))
    rows = max(1, math.ceil(n_panels / cols))
    with png_figure(path, figsize=(size[0] * cols, size[1] * rows + 0.6), dpi=DPI) as fig:
        axes = fig.subplots(rows, cols, squeeze=False).ravel()
        for ax in axes[n_panels:]:
            ax.set_visible(False)
        yield fig, axes[:n_panels]


def heatmaps(panels: Mapping[str, pd.DataFrame], path, *, x: str, y: str, title: str,
             x_label: str, y_label: str, scale: float = 1e3) -> Path:
    """One outcome map per panel: ``x`` against ``y`` (scaled, e.g. m -> mm)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    with _panels(path, len(panels)) as (fig, axes):
        cmap = ListedColormap(COLOURS)
        norm = BoundaryNorm(np.arange(len(OUTCOMES) + 1) - 0.5, len(OUTCOMES))
        for ax, (label, frame) in zip(axes, panels.items()):
            code = outcome(frame).map({o: k for k, o in enumerate(OUTCOMES)})
            grid = pd.DataFrame({"x": frame[x] * scale, "y": frame[y] * scale, "c": code})
            table = grid.pivot_table(index="y", columns="x", values="c", aggfunc="first")
            xs, ys = table.columns.to_numpy(), table.index.to_numpy()
            ax.pcolormesh(_edges(xs), _edges(ys), table.to_numpy(), cmap=cmap, norm=norm)
            ax.set(title=label, xlabel=x_label, ylabel=y_label)
            ax.title.set_fontsize(9)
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


def histograms(panels: Mapping[str, pd.DataFrame], path, *, title: str) -> Path:
    """Monte Carlo: the steady offset |y - y_op| [mm] of the suspended runs, per design."""
    with _panels(path, len(panels)) as (fig, axes):
        for ax, (label, frame) in zip(axes, panels.items()):
            kind, held = outcome(frame), suspended(frame)
            ax.hist(frame.loc[held, "offset"] * 1e3, bins=30, color=COLOURS[0])
            ax.set(title=f"{label}\n{(kind == 'recovered').mean():.0%} recovered, "
                         f"{held.mean():.0%} suspended",
                   xlabel="final y - y_op [mm]", ylabel="draws")
            ax.title.set_fontsize(9)
        fig.suptitle(title)
    return Path(path)


def sampling_figure(rho: pd.DataFrame, fmu: pd.DataFrame, path) -> Path:
    """Left: spectral radius of the exact ZOH loop against h; right: the FMU runs' settling
    time relative to the continuous-time design (filled: recovered; x: not)."""
    with _panels(path, 2, cols=2, size=(6.0, 4.2)) as (fig, (left, right)):
        for (label, algorithm), group in rho.groupby(["design", "algorithm"], sort=False):
            style = "-" if algorithm == "gauss-seidel" else "--"
            left.plot(group["step"] * 1e3, group["rho"], style, label=f"{label} ({algorithm})")
        left.axhline(1.0, color="k", linewidth=0.8)
        left.set(xscale="log", xlabel="h [ms]", ylabel="spectral radius of the loop matrix",
                 title="exact ZOH loop, linear plant", ylim=(0.9, 1.2))
        left.legend(fontsize=7)
        import matplotlib

        palette = matplotlib.colormaps["tab20"].colors
        groups = fmu.groupby(["design", "algorithm"], sort=False)
        for k, ((label, algorithm), group) in enumerate(groups):
            style = "-" if algorithm == "gauss-seidel" else "--"
            ok = group["recovered"].to_numpy()
            h, distance = group["step"] * 1e3, np.maximum(group["distance"], 1e-5)
            line, = right.plot(h[ok], distance[ok], style + "o", color=palette[k % len(palette)],
                               label=f"{label} ({algorithm})")
            right.plot(h[~ok], np.full((~ok).sum(), 2.0), "x", color=line.get_color())
        right.set(xscale="log", yscale="log", xlabel="h [ms]", ylim=(5e-6, 5.0),
                  ylabel="|settling(h) / settling(continuous) - 1|",
                  title="FMU co-simulation (x at the top: not recovered)")
        if fmu["recovered"].any():
            right.legend(fontsize=7)
    return Path(path)


def observer_figure(table: pd.DataFrame, path) -> Path:
    """Observer poles: recoverable initial offsets and the voltage peak against pole speed."""
    with _panels(path, 2, cols=2, size=(5.0, 3.6)) as (fig, (left, right)):
        speed = table["speed"]
        left.plot(speed, table["below"] * 1e3, "o-", label="below y_op (away from the magnet)")
        left.plot(speed, table["above"] * 1e3, "s-", label="above y_op (toward the magnet)")
        left.set(xscale="log", xlabel="slowest observer pole |q1| [1/s]",
                 ylabel="recoverable start [mm]", title="recovered range of y_start")
        left.legend(fontsize=8)
        right.plot(speed, table["peak_e"], "o-")
        start = table["start_mm"].iloc[0]
        right.set(xscale="log", yscale="log", xlabel="slowest observer pole |q1| [1/s]",
                  ylabel="peak |e| [V]", title=f"voltage peak from {start:g} mm")
    return Path(path)


def gap_figure(ranges: pd.DataFrame, robust: pd.DataFrame | None, path) -> Path:
    """Operating gap: recoverable range (relative to y_op) and corner robustness per design."""
    with _panels(path, 2, cols=2, size=(5.0, 3.6)) as (fig, (left, right)):
        for label, group in ranges.groupby("design", sort=False):
            left.plot(group["y_op"] * 1e3, group["below"] / group["y_op"] * 100, "o-",
                      label=f"{label}: below")
            left.plot(group["y_op"] * 1e3, group["above"] / group["y_op"] * 100, "s--",
                      label=f"{label}: above")
        left.set(xlabel="operating gap y_op [mm]", ylabel="recoverable start [% of y_op]",
                 title="region of attraction along y")
        left.legend(fontsize=7)
        if robust is not None:
            for label, group in robust.groupby("design", sort=False):
                right.plot(group["y_op"] * 1e3, group["suspended"] * 100, "o-", label=label)
            right.legend(fontsize=8)
        right.set(xlabel="operating gap y_op [mm]", ylabel="+-20 % corners suspended [%]",
                  title="robustness to M, K, R, L", ylim=(-5, 105))
    return Path(path)
