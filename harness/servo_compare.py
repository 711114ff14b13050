"""The paper's regulators against the servo controller under the same parameter errors.

:func:`comparison` runs the paper's state feedback and LQR at the consistent operating point
(the keep-gap scenarios: the ball starts 5 mm below 0.06 m) and the servo controller from the
same start (``servo_keep_gap``) on the nonlinear plant, nominal and with the plant's M and K off
by 5 % and 20 % (the controllers keep the nominal model), and returns the steady offset of each
run.  Wire it into a report as ``markdown(comparison(fmu_dir=...))``.
:func:`step_response` measures the rise time and overshoot of a set-point step in a trace.
:func:`markdown` formats the comparison as a table (for a report section).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.scenario import load_scenario
from harness.session import Session

__all__ = ["CASES", "DESIGNS", "Offset", "StepResponse", "comparison", "markdown",
           "step_response"]

#: The parameter errors of the plant (the controllers keep M = 0.2 kg, K = 0.01 N m^2/A^2).
# 5 % already moves the paper's designs by centimetres; at 20 % they have no equilibrium left.
CASES: tuple[tuple[str, Mapping[str, float]], ...] = (
    ("nominal", {}),
    ("M +5 %", {"plant.M": 0.21}),
    ("K -5 %", {"plant.K": 0.0095}),
    ("M +20 %", {"plant.M": 0.24}),
    ("K -20 %", {"plant.K": 0.008}),
    ("M +20 %, K -20 %", {"plant.M": 0.24, "plant.K": 0.008}),
)
#: (label, scenario): each regulates the gap to 0.06 m from 0.065 m on the nonlinear plant.
DESIGNS: tuple[tuple[str, str], ...] = (
    ("state feedback (paper, consistent point)", "nonlinear_state_feedback_keep_gap"),
    ("LQR (paper, consistent point)", "nonlinear_lqr_keep_gap"),
    ("servo (integral action)", "servo_keep_gap"),
)
SET_POINT = 0.06  # m, the gap every design of DESIGNS holds


@dataclass(frozen=True)
class Offset:
    """One run: ``offset`` = final y - 0.06 m [m] (NaN unless the run reached its stop time)."""

    design: str
    case: str
    status: str
    final_y: float
    offset: float


@dataclass(frozen=True)
class StepResponse:
    """A set-point step from ``y0`` to ``y1`` [m] at ``t_step`` [s]: the 10-90 % ``rise_time``
    [s] and the ``overshoot`` beyond y1 as a fraction of |y1 - y0| (0 if none)."""

    rise_time: float
    overshoot: float


def comparison(*, fmu_dir: str | Path | None = None, stop_time: float = 50.0) -> list[Offset]:
    """Every design of :data:`DESIGNS` under every case of :data:`CASES`, ``stop_time`` s long."""
    rows = []
    for label, name in DESIGNS:
        scenario = load_scenario(name).with_overrides(stop_time=stop_time)
        with Session(scenario, fmu_dir=fmu_dir) as session:
            for case, overrides in CASES:
                result = session.run(dict(overrides))
                y = float(result.array["y"][-1])
                ok = result.status == "ok"
                rows.append(Offset(label, case, result.status, y,
                                   y - SET_POINT if ok else float("nan")))
    return rows


def step_response(time: np.ndarray, y: np.ndarray, *, t_step: float, y0: float, y1: float,
                  t_end: float | None = None) -> StepResponse:
    """Rise time and overshoot of ``y`` (shape (n,), m) after a set-point step at ``t_step``.

    Only the samples in [t_step, t_end) count (``t_end`` None: to the end of the trace).
    """
    keep = (time >= t_step) & (time < (np.inf if t_end is None else t_end))
    t, s = time[keep] - t_step, (y[keep] - y0) / (y1 - y0)  # s: 0 before, 1 at the new set point
    rise = float(t[np.argmax(s >= 0.9)] - t[np.argmax(s >= 0.1)])
    return StepResponse(rise_time=rise, overshoot=max(0.0, float(np.max(s)) - 1.0))


def markdown(rows: list[Offset]) -> str:
    """The comparison as a Markdown table: one row per design, one column per case (offset in
    mm, or how the run ended)."""
    cases = list(dict.fromkeys(r.case for r in rows))
    lines = ["| design | " + " | ".join(cases) + " |", "|---|" + "---|" * len(cases)]
    for design in dict.fromkeys(r.design for r in rows):
        cells = {r.case: (f"{r.offset * 1e3:+.3f} mm" if r.status == "ok" else r.status)
                 for r in rows if r.design == design}
        lines.append(f"| {design} | " + " | ".join(cells[c] for c in cases) + " |")
    return "\n".join(lines) + "\n"
