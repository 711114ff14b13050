"""The overlay figure of :mod:`harness.check`: trace, reference and their difference."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .result import SIGNAL_UNITS, SimulationResult

__all__ = ["plot_overlay"]


def plot_overlay(result: SimulationResult, path: Path, *,
                 ref_dir: Path | None = None) -> Path | None:
    """Trace, reference and their difference for every signal of the reference."""
    from .drawing import png_figure, trace
    from .reference_files import read_reference

    ref = read_reference(result.scenario, "ref", ref_dir)
    if ref is None:
        return None
    signals = [n for n in ref.dtype.names[1:] if n in result.names]
    t0, h = result.start_time, result.step
    k = np.rint((ref["time"] - t0) / h).astype(int)
    keep = k < len(result.array)
    with png_figure(path, figsize=(10, 1.9 * len(signals)), dpi=80, layout="tight") as fig:
        axes = fig.subplots(len(signals), 2, squeeze=False)
        for row, name in enumerate(signals):
            values = result[name][k[keep]]
            left, right = axes[row]
            trace(left, ref["time"][keep], values, label="trace")
            trace(left, ref["time"], ref[name], "--", lw=1, label="reference")
            left.set_ylabel(f"{name} [{SIGNAL_UNITS.get(name, '')}]")
            trace(right, ref["time"][keep], values - ref[name][keep], lw=0.8)
            right.set_ylabel(f"error [{SIGNAL_UNITS.get(name, '')}]")
            for ax in (left, right):
                ax.grid(True, alpha=0.3)
        axes[0][0].legend(fontsize=7)
        axes[0][0].set_title(f"{result.scenario}: trace vs reference")
        axes[0][1].set_title("trace - reference")
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
    return path
