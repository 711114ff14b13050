"""The drawing every figure of the project uses: one way to make a figure, one way to draw a trace.

:func:`png_figure` (the run figure, the check overlays, the paper's Figs. 8-19, the studies'
figures): a bare matplotlib ``Figure`` on the Agg canvas (headless, no pyplot state, nothing to
close), written atomically as PNG.

Traces are drawn decimated to what a screen shows (:func:`decimate`, through :func:`trace`):
per pixel column only the smallest and the largest sample, in time order, so a 50,000-point run
costs a few thousand points and shows the same envelope (every column's min and max are kept).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .result import atomic_output

__all__ = ["column_index", "decimate", "png_figure", "trace"]


@contextlib.contextmanager
def png_figure(path: str | Path, *, figsize: tuple[float, float], dpi: int,
               layout: str = "constrained") -> Iterator:
    """A headless figure, saved as PNG at ``path`` (atomically) when the block ends.

    Parameters
    ----------
    path : str or Path
        The PNG file; its folder is created. Nothing is written if the block raises.
    figsize : (float, float)
        Width and height in inches.
    dpi : int
        Resolution of the PNG, dots per inch.
    layout : {"constrained", "tight"}
        matplotlib's layout engine.

    Yields
    ------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout=None if layout == "tight" else layout)
    FigureCanvasAgg(fig)
    yield fig
    if layout == "tight":
        # Laid out once at the figure's own dpi (as tight_layout() always was here); the
        # "tight" layout engine would lay out again at the PNG's dpi and move the axes.
        fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)


def column_index(t: np.ndarray, columns: int, span: tuple[float, float] | None = None):
    """The pixel column of each time in ``t`` when ``span`` (default ``t[0], t[-1]``) is drawn
    ``columns`` pixels wide: ints in ``0 .. columns - 1``, non-decreasing for sorted ``t``."""
    t = np.asarray(t, dtype=float)
    lo, hi = span if span is not None else (t[0], t[-1])
    if not hi > lo:
        return np.zeros(len(t), dtype=int)
    return np.clip(((t - lo) / (hi - lo) * columns).astype(int), 0, columns - 1)


def decimate(t, y, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """The samples a plot ``columns`` pixels wide needs: per column its min and its max.

    Parameters
    ----------
    t, y : array_like, shape (n,)
        Sorted times [s] and the signal.
    columns : int
        Width of the drawing in pixel columns (:func:`column_index`).

    Returns
    -------
    t, y : ndarray, shape (m,)
        A subsequence in time order, with ``m <= 2 columns + 2``: the first and the last sample
        and, for every column, a sample where the signal is smallest and one where it is
        largest there, so every column's min and max are those of the full trace. Returned as
        is when ``n <= 2 columns``.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = len(t)
    if columns < 1 or n <= 2 * columns:
        return t, y
    col = column_index(t, columns)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    ends = np.r_[starts[1:], n] - 1
    # Sorted by column, then by value: a column's first entry is its min, its last its max.
    order = np.lexsort((y, col))
    keep = np.unique(np.r_[0, order[starts], order[ends], n - 1])
    return t[keep], y[keep]


def trace(ax, t, y, *args, window: tuple[float, float] | None = None, **kwargs):
    """``ax.plot`` of ``(t, y)`` decimated to the figure's width in pixels (no axes is wider;
    see :func:`decimate`).

    ``window`` (s): draw only ``window[0] <= t <= window[1]`` (a zoomed panel), decimated on
    its own so the zoom keeps its detail.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if window is not None:
        inside = (t >= window[0]) & (t <= window[1])
        t, y = t[inside], y[inside]
    fig = ax.get_figure()
    columns = max(1, math.ceil(fig.get_figwidth() * fig.dpi))
    return ax.plot(*decimate(t, y, columns), *args, **kwargs)
