"""The run figure and its title; the drawing every figure uses (:func:`png_figure`,
:func:`trace`, :func:`decimate`) is :mod:`harness.drawing`, importable from here too.

:func:`plot_result` draws a run (:mod:`harness.run_figure`): one row per signal (y with the set
point, e with the supply limits, v, i, f_d when driven), the full run beside a zoom on its
transient, under a title naming the design used (:func:`run_title`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from .drawing import column_index, decimate, png_figure, trace
from .result import SimulationResult
from .run_figure import draw_run

__all__ = ["column_index", "decimate", "design_text", "parameter_text", "png_figure", "plot_result",
           "run_title", "trace"]

#: The run figure's size in inches (11 in wide: traces are decimated to its 1100 px columns).
FIGSIZE = (11, 9.5)

#: Parameter groups shown in a run's title, in this order: (label, names, unit). A group is
#: shown when the FMU has all of its names (read back after initialisation).
TITLE_GROUPS = (
    ("controller", "p", ("p1", "p2", "p3"), "1/s"),
    ("controller", "q", ("q1", "q2", "q3"), "1/s"),
    ("controller", "Q", ("Q1", "Q2", "Q3"), ""),
    ("controller", "Ru", ("Ru",), ""),
    ("controller", "K", ("K1", "K2", "K3"), ""),
    ("controller", "G", ("G1", "G2", "G3"), ""),
    ("plant", "y(0)", ("y_start",), "m"),
    ("controller", "y_op", ("y_op",), "m"),
)


def parameter_text(result: SimulationResult, *, labels: tuple[str, ...] | None = None) -> str:
    """The parameters in force as read back from the FMUs, by :data:`TITLE_GROUPS` (those
    of ``labels`` only, if given): ``"p = (-3, -10, -20) 1/s, K = (3895.48, 220.079, -265)"``."""
    parts = []
    for role, label, names, unit in TITLE_GROUPS:
        values = result.parameters.get(role, {})
        if (labels is None or label in labels) and all(n in values for n in names):
            text = ", ".join(f"{values[n]:.6g}" for n in names)
            parts.append(f"{label} = {f'({text})' if len(names) > 1 else text} {unit}".rstrip())
    return ", ".join(parts)


def design_text(result: SimulationResult, switches: Mapping[str, Mapping] | None = None) -> str:
    """The design actually used, from the values read back: LQR weights (and Kz for the
    servo) for an LQR design, poles only where poles were placed, then the gains.

    ``switches`` (``{role: {name: bool}}``, the Booleans in force) tell the servo's LQR from
    its pole placement (default: LQR, the FMU's default)."""
    c = result.parameters.get("controller", {})
    use_lqr = bool((switches or {}).get("controller", {}).get("use_lqr", True))
    fmt = ", ".join
    if "Qz" in c:  # the servo: LQR on the augmented model, or four placed poles
        gains = f"K = ({fmt(f'{c[n]:.6g}' for n in ('K1', 'K2', 'K3'))}), Kz = {c['Kz']:.6g}"
        if use_lqr:
            q = fmt(f"{c[n]:.3g}" for n in ("Q1", "Q2", "Q3", "Qz"))
            return f"servo LQR Q = diag({q}), Ru = {c['Ru']:.3g}: {gains}"
        poles = fmt(f"{c[n]:g}" for n in ("p1", "p2", "p3", "p4"))
        return f"servo poles p = ({poles}) 1/s: {gains}"
    labels = ("Q", "Ru", "K") if "Q1" in c else ("p", "q", "K", "G")
    kind = "LQR" if "Q1" in c else ("observer" if "q1" in c else "state feedback")
    text = parameter_text(result, labels=labels)
    return f"{kind}: {text}" if text else ""


def run_title(result: SimulationResult, *, overrides: Mapping[str, object] | None = None,
              switches: Mapping[str, Mapping] | None = None) -> str:
    """A run's title from the design in force (read back from the FMUs, by
    :func:`design_text`), not from the scenario's description, plus the ``--set``
    overrides on a further line."""
    text = design_text(result, switches)
    title = f"{result.scenario}: {text}" if text else result.scenario
    if overrides:
        title += "\nset: " + ", ".join(f"{k} = {v!r}" for k, v in overrides.items())
    return title


def plot_result(result: SimulationResult, path: str | Path, *, title: str | None = None,
                overrides: Mapping[str, object] | None = None, summary=None) -> Path:
    """Draw ``result`` and save it as PNG at ``path`` (atomically); returns the path.

    The title defaults to :func:`run_title` (the design the run used; ``overrides`` as there).
    ``summary`` (:class:`harness.summary.Summary`) gives the Booleans in force (LQR or placed
    poles, whether the voltage is limited) and the set point. The layout is
    :mod:`harness.run_figure`'s.
    """
    switches = summary.switches if summary is not None else None
    with png_figure(path, figsize=FIGSIZE, dpi=100) as fig:
        _draw_result(fig, result, title or run_title(result, overrides=overrides,
                                                     switches=switches), summary=summary)
    return Path(path)


def _draw_result(fig, result: SimulationResult, title: str | None, *, summary=None) -> None:
    """The run's panels on ``fig`` (:func:`harness.run_figure.draw_run`)."""
    set_point = None
    if summary is not None and summary.set_point is not None and "y_ref" not in result.names:
        set_point = (summary.set_point_name, summary.set_point)
    draw_run(fig, result, title, switches=summary.switches if summary is not None else None,
             set_point=set_point)
