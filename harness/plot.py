"""Figures: the one way the harness makes one (:func:`png_figure`), and the run figure.

:func:`png_figure` is used by every figure of the project (this module's :func:`plot_result`,
the check overlays, the paper's Figs. 8-19 in the report): a bare matplotlib ``Figure`` on the
Agg canvas (headless, no pyplot state, nothing to close), written atomically as PNG.

:func:`plot_result` draws a run in the manner of the paper's figures. Left column: the output
response y(t) with the set point, and the coil voltage e(t). Right column: the states y, v, i,
each with the observer's estimate dashed when there is one.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

from harness.result import SimulationResult, atomic_output

__all__ = ["png_figure", "plot_result"]

#: (signal, estimate, axis label) of the state panels.
STATES = (
    ("y", "y_hat", "gap y [m]"),
    ("v", "v_hat", "velocity v [m/s]"),
    ("i", "i_hat", "current i [A]"),
)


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


def plot_result(result: SimulationResult, path: str | Path, *, title: str | None = None) -> Path:
    """Draw ``result`` and save it as PNG at ``path`` (atomically); returns the path."""
    with png_figure(path, figsize=(11, 7.5), dpi=100) as fig:
        _draw_result(fig, result, title)
    return Path(path)


def _draw_result(fig, result: SimulationResult, title: str | None) -> None:
    """The output, input and state panels of ``result`` on ``fig``."""
    arr, names = result.array, result.names
    t = arr["time"]
    grid = fig.add_gridspec(3, 2)
    ax_out = fig.add_subplot(grid[0:2, 0])
    ax_e = fig.add_subplot(grid[2, 0], sharex=ax_out)
    state_axes = [fig.add_subplot(grid[k, 1], sharex=ax_out) for k in range(3)]

    ax_out.plot(t, arr["y"], label="y")
    set_point = result.parameters.get("controller", {}).get("y_op")
    if set_point is not None:
        ax_out.axhline(set_point, color="k", linestyle=":", linewidth=1, label="set point y_op")
    ax_out.set(title="Output response", ylabel="gap y [m]")
    ax_out.legend(loc="best")
    if "e" in names:
        ax_e.plot(t, arr["e"], color="tab:red")
    ax_e.set(title="Control input", xlabel="time [s]", ylabel="coil voltage e [V]")

    for ax, (sig, est, label) in zip(state_axes, STATES, strict=True):
        if sig in names:
            ax.plot(t, arr[sig], label=sig)
        if est in names:
            ax.plot(t, arr[est], linestyle="--", label=est)
        ax.set(ylabel=label)
        if est in names:
            ax.legend(loc="best")
    state_axes[0].set_title("State response")
    state_axes[-1].set_xlabel("time [s]")
    for ax in [ax_out, ax_e, *state_axes]:
        ax.grid(True, alpha=0.3)

    heading = title or result.scenario
    if result.status != "ok":
        heading += f"  [{result.status} at t = {result.end_time:g} s]"
    fig.suptitle(heading)
