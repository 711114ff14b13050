"""The servo study: the paper's regulators against the servo controller under the same errors.

The numbers come from two shipped sweeps (``mbss sweep NAME``), read like every study's
(:mod:`harness.sweep.studies`):

* ``servo_parameter_errors``: the paper's state feedback and LQR at the consistent operating
  point (the keep-gap scenarios: the ball starts 5 mm below 0.06 m) and the servo controller
  from the same start (``servo_keep_gap``) on the nonlinear plant, nominal and with the plant's
  M and K off by 5 % and 20 % (the controllers keep the nominal model); :func:`offsets_table`
  gives the steady offset of each run, or how it was lost;
* ``servo_monte_carlo``: the servo under the seeded +-20 % draws of the paper's designs'
  Monte Carlo studies.

Besides, :func:`set_point_step` runs the set-point step scenario once: the servo's designed
gains as read back from the FMU, and the step's rise time and overshoot
(:func:`step_response`). :func:`servo_headline` puts them together for the report, and
:func:`coarse_version` is the study's coarse run (a report without full results).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .analysis import RECOVERED_SPEED, design_label, suspended_stats
from .spec import SweepSpec

__all__ = ["COARSE_CASES", "ERRORS", "MONTE_CARLO", "NOMINAL", "SetPointStep", "StepResponse",
           "case_label", "coarse_version", "markdown", "meaning", "offsets_table", "servo_headline",
           "set_point_step", "step_response"]  # fmt: skip

ERRORS = "servo_parameter_errors"
MONTE_CARLO = "servo_monte_carlo"
#: The model every design keeps (the plant's defaults): the errors are relative to these.
NOMINAL = {"plant.M": 0.2, "plant.K": 0.01}
#: The cases a coarse run keeps (9 runs of at most 5 s): the nominal loop, an error the paper's
#: designs survive with an offset, and the worst corner, which they do not survive.
COARSE_CASES = ("nominal", "M +5 %", "M +20 %, K -20 %")
COARSE_STOP = 5.0  # s: the servo has settled to well below 1 um; the LQR is still moving
#: The set-point step of :func:`set_point_step`: the first step of this scenario's y_ref.
STEP_SCENARIO = "servo_setpoint_steps"
GAINS = ("K1", "K2", "K3", "Kz")


@dataclass(frozen=True)
class StepResponse:
    """A set-point step from ``y0`` to ``y1`` [m] at ``t_step`` [s]: the 10-90 % ``rise_time``
    [s] and the ``overshoot`` beyond y1 as a fraction of |y1 - y0| (0 if none)."""

    rise_time: float
    overshoot: float


@dataclass(frozen=True)
class SetPointStep:
    """The servo's set-point step: its scenario, the step (``t_step`` [s], ``y0`` -> ``y1``
    [m]), the response, and the designed gains read back from the FMU (``{name: value}``,
    units V/m, V s/m, V/A, V/(m s))."""

    scenario: str
    t_step: float
    y0: float
    y1: float
    response: StepResponse
    gains: Mapping[str, float]


def step_response(time: np.ndarray, y: np.ndarray, *, t_step: float, y0: float, y1: float,
                  t_end: float | None = None) -> StepResponse:
    """Rise time and overshoot of ``y`` (shape (n,), m) after a set-point step at ``t_step``.

    Only the samples in [t_step, t_end) count (``t_end`` None: to the end of the trace).
    """
    keep = (time >= t_step) & (time < (np.inf if t_end is None else t_end))
    t, s = time[keep] - t_step, (y[keep] - y0) / (y1 - y0)  # s: 0 before, 1 at the new set point
    rise = float(t[np.argmax(s >= 0.9)] - t[np.argmax(s >= 0.1)])
    return StepResponse(rise_time=rise, overshoot=max(0.0, float(np.max(s)) - 1.0))


def set_point_step(*, fmu_dir=None, fmu_paths=None) -> SetPointStep:
    """Run :data:`STEP_SCENARIO` up to its second set-point step and measure the first one."""
    from ..scenario import load_scenario
    from ..session import Session

    scenario = load_scenario(STEP_SCENARIO)
    steps = scenario.inputs["controller.y_ref"]
    (_, y0), (t_step, y1) = steps[0], steps[1]
    t_end = steps[2][0] if len(steps) > 2 else scenario.stop_time
    with Session(scenario, fmu_dir=fmu_dir, fmu_paths=fmu_paths) as session:
        result = session.run(stop_time=t_end)
    arr = result.array
    response = step_response(arr["time"], arr["y"], t_step=t_step, y0=y0, y1=y1, t_end=t_end)
    controller = result.parameters.get("controller", {})
    return SetPointStep(STEP_SCENARIO, t_step, y0, y1, response,
                        {name: float(controller[name]) for name in GAINS})


def case_label(values: Mapping[str, float]) -> str:
    """``"nominal"``, ``"M +5 %"``, ``"M +20 %, K -20 %"``: the plant's errors in ``values``
    (``{"plant.M": kg, "plant.K": N m^2/A^2}``) relative to :data:`NOMINAL`."""
    parts = []
    for column, nominal in NOMINAL.items():
        value = values.get(column, nominal)
        percent = round((float(value) / nominal - 1.0) * 100.0, 6)
        if not (isinstance(value, float) and math.isnan(value)) and percent != 0:
            parts.append(f"{column.split('.')[1]} {percent:+g} %")
    return ", ".join(parts) or "nominal"


def _cell(row) -> str:
    """A run's steady offset [mm], or how it ended."""
    if row["status"] == "contact":
        return "lost (contact)"
    if row["status"] == "bound":
        return "lost (fell past y_max)"
    if row["status"] != "ok":
        return row["status"]
    mm = f"{row['offset'] * 1e3:+.3f} mm"
    return mm if abs(row["final_v"]) <= RECOVERED_SPEED else f"still moving, {mm}"


def offsets_table(frame: pd.DataFrame) -> pd.DataFrame:
    """The ``servo_parameter_errors`` results as design x case (cells: :func:`_cell`), rows
    and columns in the spec's order."""
    f = frame.assign(design=[design_label(s) for s in frame["scenario"]],
                     case=[case_label(r) for r in frame[list(NOMINAL)].to_dict("records")],
                     cell=frame.apply(_cell, axis=1))
    table = f.pivot(index="design", columns="case", values="cell")
    return table.loc[list(dict.fromkeys(f["design"])), list(dict.fromkeys(f["case"]))]


def markdown(table: pd.DataFrame) -> str:
    """:func:`offsets_table` as a Markdown table."""
    lines = ["| design | " + " | ".join(table.columns) + " |",
             "|---|" + "---|" * len(table.columns)]
    lines += [f"| {d} | " + " | ".join(row) + " |" for d, row in table.iterrows()]
    return "\n".join(lines) + "\n"


def coarse_version(spec: SweepSpec, *, max_points: int) -> SweepSpec:
    """The coarse run of a servo spec: the Monte Carlo's first ``max_points`` draws; the
    parameter errors' :data:`COARSE_CASES` for every design, :data:`COARSE_STOP` s long."""
    from .coarse import coarse_spec

    coarse = coarse_spec(spec, max_points=max_points)
    if spec.name != ERRORS:
        return coarse
    axes = tuple(dataclasses.replace(a, levels=tuple(
        level for level in a.levels if case_label(dict(zip(a.columns, level))) in COARSE_CASES))
        if a.name == "error" else a for a in coarse.axes)
    settings = {**coarse.settings, "stop_time": COARSE_STOP}
    return dataclasses.replace(coarse, axes=axes, settings=settings,
                               digest=f"{coarse.digest}-cases")


def servo_headline(frames: Mapping[str, pd.DataFrame], folder: Path, *, fmu_dir=None,
                   fmu_paths=None):
    """The servo study's ``(text, figures, numbers, table)`` (no figures; ``table``: the
    offsets as rows of strings, the header first)."""
    from .headlines import monte_carlo_number

    step = set_point_step(fmu_dir=fmu_dir, fmu_paths=fmu_paths)
    r = step.response
    numbers = [("servo gains (LQR, read back from the FMU)",
                ", ".join(f"{n} = {v:.6g}" for n, v in step.gains.items())
                + " (V/m, V s/m, V/A, V/(m s))"),
               (f"set-point step {step.y0 * 1e3:g} -> {step.y1 * 1e3:g} mm ({step.scenario})",
                f"rise time (10-90 %) {r.rise_time:.3g} s, overshoot {r.overshoot:.1%}")]
    if MONTE_CARLO in frames:
        numbers.append(monte_carlo_number("servo", suspended_stats(frames[MONTE_CARLO])))
    table = ()
    if ERRORS in frames:
        t = offsets_table(frames[ERRORS])
        table = (("design", *t.columns), *((d, *row) for d, row in t.iterrows()))
    text = ("The paper's state feedback and LQR (designed at the consistent point 0.06 m, "
            "0.84 A) and the servo controller, from the same start 5 mm below 0.06 m on the "
            "nonlinear plant whose M and K are off while every design keeps the nominal model: "
            "the steady offset y - 0.06 m at the end of the run, or how the ball was lost. "
            + (meaning(frames[ERRORS]) if ERRORS in frames else "")
            + " The Monte Carlo line uses the draws of the Monte Carlo robustness study above.")
    return text, [], numbers, table


def meaning(frame: pd.DataFrame, *, tol: float = 1e-4) -> str:
    """What the parameter-error results say, in a sentence (``tol``: a steady offset [m] this
    small counts as none)."""
    servo = frame["scenario"].str.startswith("servo")
    held = (frame["status"] == "ok") & (frame["final_v"].abs() <= RECOVERED_SPEED)
    exact = held & (frame["offset"].abs() <= tol)
    paper = frame[~servo]
    off = paper.loc[held[~servo] & ~exact[~servo], "offset"].abs()
    n, lost = int(servo.sum()), len(paper) - int(exact[~servo].sum()) - len(off)
    low, high = (f"{x * 1e3:.3g}" for x in (off.min(), off.max())) if len(off) else ("", "")
    offsets = (f"keep a steady offset of {low if low == high else f'{low} to {high}'} mm in "
               f"{_runs(len(off))}" if len(off) else "keep no steady offset")
    return (f"The servo holds the set point within {tol * 1e3:g} mm under "
            f"{int(exact[servo].sum())} of {n} cases; the paper's designs hold it only without "
            f"error ({int(exact[~servo].sum())} of {_runs(len(paper))}), {offsets}, and lose "
            f"the ball (or are still moving) in {'the other ' if lost else ''}{_runs(lost)}.")


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"
