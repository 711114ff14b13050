"""The paper's Figs. 8-19, regenerated from a co-simulation run, for the report.

Per paper scenario two PNGs, both as wide as the page so that neither leaves a blank beside the
other: Fig. N (the output response y) and Fig. N + 1 (the states y, v, i and the voltage e).
Each has the whole run on the left and, on the right, a zoom on the first seconds where the
transient happens (:func:`zoom_window`), unless the run is that short anyway. The continuous-time
loop of the same scenario (the paper's Simulink semantics, ``reference/<name>_ct.csv``) is dashed
over the co-simulation; an observer's estimate is dotted. Traces are decimated to the pixels
(:func:`harness.plot.trace`).
"""

from __future__ import annotations

from pathlib import Path

from ..check import read_reference
from ..drawing import png_figure, trace
from ..result import SIGNAL_UNITS, SimulationResult
from ..summary import settling_time

__all__ = ["paper_figures", "zoom_window"]

#: Shortest and default zoom [s]; the zoom is dropped when it would cover this much of the run.
ZOOM_MIN, ZOOM_DEFAULT, ZOOM_DROP = 0.5, 2.0, 0.6
#: Width [in] and dpi of both figures; the page shows them at their own size.
WIDTH, DPI = 10.0, 90


def zoom_window(result: SimulationResult) -> float | None:
    """End [s] of the zoomed panel: 1.5 times the 2 % settling time of y for a run that
    settles (at least :data:`ZOOM_MIN`), else :data:`ZOOM_DEFAULT`; None when that would show
    more than :data:`ZOOM_DROP` of the run (the whole run is the transient)."""
    t0, end = result.start_time, result.end_time
    zoom = ZOOM_DEFAULT
    if result.complete and "y" in result.names:
        zoom = max(ZOOM_MIN, 1.5 * (settling_time(result["time"], result["y"]) - t0))
    return None if zoom > ZOOM_DROP * (end - t0) else t0 + zoom


def paper_figures(result: SimulationResult, out_dir: Path, number: int, *,
                  ref_dir: Path | None = None, ct=None) -> tuple[Path, Path]:
    """Fig. ``number`` (output response y(t)) and ``number + 1`` (states and voltage).

    Written as ``fig<number>_<scenario>_output.png`` and ``fig<number + 1>_<scenario>_states.png``
    in ``out_dir``; ``ct`` is the scenario's continuous-time reference, read from ``ref_dir``
    (default: the package's) when not given.
    """
    ct = read_reference(result.scenario, "ct", ref_dir) if ct is None else ct
    zoom = zoom_window(result)
    columns = 1 if zoom is None else 2
    first = out_dir / f"fig{number:02d}_{result.scenario}_output.png"
    with png_figure(first, figsize=(WIDTH, 3.2), dpi=DPI) as fig:
        axes = fig.subplots(1, columns, squeeze=False)
        for ax, window in zip(axes[0], (None, zoom), strict=False):
            _panel(ax, result, ct, "y", window)
            ax.set_xlabel("time [s]")
        _titles(axes[0], result, zoom)
        _legend(fig, axes[0][0])
        fig.suptitle(f"Fig. {number}: output response, {result.scenario}", fontsize=11)
    second = out_dir / f"fig{number + 1:02d}_{result.scenario}_states.png"
    with png_figure(second, figsize=(WIDTH, 7.0), dpi=DPI) as fig:
        axes = fig.subplots(4, columns, sharex="col", squeeze=False)
        for row, name in enumerate(("y", "v", "i", "e")):
            for col, window in zip(range(columns), (None, zoom), strict=False):
                _panel(axes[row][col], result, ct, name, window)
        _legend(fig, axes[0][0])
        _titles(axes[0], result, zoom)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        fig.suptitle(f"Fig. {number + 1}: state responses and voltage, {result.scenario}",
                     fontsize=11)
    return first, second


def _panel(ax, result: SimulationResult, ct, name: str, window: float | None) -> None:
    """One signal (co-simulation, its estimate, the continuous loop) over the whole run or
    over ``[t0, window]``."""
    span = None if window is None else (result.start_time, window)
    h = result.step
    trace(ax, result["time"], result[name], color="C0", window=span,
          label=f"co-simulation, h = {h:g} s")
    hat = f"{name}_hat"
    if hat in result.names:
        trace(ax, result["time"], result[hat], ":", color="C1", window=span, label="estimate")
    if ct is not None and name in ct.dtype.names:
        trace(ax, ct["time"], ct[name], "--", color="C2", lw=1, window=span,
              label="continuous loop")
    ax.set_ylabel(f"{name} [{SIGNAL_UNITS[name]}]")
    ax.grid(True, alpha=0.3)


def _legend(fig, ax) -> None:
    """One legend for the figure, below it: every panel draws the same kinds of line, in the
    same colours (an observer's estimate only in the panels of y, v, i)."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=9)


def _titles(top_axes, result: SimulationResult, zoom: float | None) -> None:
    end = f"{result.end_time:g} s" + ("" if result.complete else f" ({result.status})")
    top_axes[0].set_title(f"whole run, to {end}", fontsize=9)
    if zoom is not None:
        top_axes[1].set_title(f"zoom: the first {zoom - result.start_time:.3g} s", fontsize=9)
