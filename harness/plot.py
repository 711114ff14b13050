"""Figures in the manner of the paper's: the output response y(t) and the state responses.

Left column: the output response y(t) with the set point, and the coil voltage e(t).
Right column: the states y, v, i, each with the observer's estimate dashed when there is one.
Headless (matplotlib's Agg backend); the PNG is written atomically.
"""

from __future__ import annotations

from pathlib import Path

from harness.result import SimulationResult, atomic_output

__all__ = ["plot_result"]

#: (signal, estimate, axis label) of the state panels.
STATES = (
    ("y", "y_hat", "gap y [m]"),
    ("v", "v_hat", "velocity v [m/s]"),
    ("i", "i_hat", "current i [A]"),
)


def plot_result(result: SimulationResult, path: str | Path, *, title: str | None = None) -> Path:
    """Draw ``result`` and save it as PNG at ``path`` (atomically); returns the path."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    arr, names = result.array, result.names
    t = arr["time"]
    fig = Figure(figsize=(11, 7.5), layout="constrained")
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
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return Path(path)
