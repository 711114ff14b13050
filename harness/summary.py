"""A few numbers that describe one run: final state, offset, settling time, peaks, the designed
gains, verdict.

The 2 % settling time is that of the gap y: the first time from which y stays within 2 % of its
total change, ``0.02 |y(t0) - y(end)|``, around its final value (:func:`settling_time`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .expect import check_expectation
from .result import SIGNAL_UNITS, SimulationResult
from .scenario import Scenario

__all__ = ["RUN_EPILOG", "Summary", "format_summary", "set_point", "settling_time", "summarize"]

#: What ``mbss run --help`` says about the summary's numbers.
RUN_EPILOG = (
    "The summary gives the final state, the offset from the set point (y_op; the servo's "
    "y_ref, the last value a scenario's [inputs] applied), the 2 % settling "
    "time of the gap y (the first time from which y stays within 2 % of its total change "
    "|y(t0) - y(end)| around its final value y(end)), the peak |e| and |i|, the gains the "
    "controller designed (read back from the FMU), what the design was made on (the "
    "controller's model and operating point), one warning line each for a model that differs "
    "from the plant's, an operating point that is not an equilibrium, parameters without "
    "effect and values beyond physical sanity ([sanity]), the status and whether the "
    "scenario's expectation was met (with --no-expect: would have been). NAME.json beside "
    "NAME.csv records what ran."
)

#: Signals reported in the final state, in this order, when the result has them.
STATE_SIGNALS = ("y", "v", "i", "y_hat", "v_hat", "i_hat", "e")


@dataclass(frozen=True)
class Summary:
    """Summary of one run (units: m, m/s, A, V, s).

    ``settling_time`` is the 2 % settling time of y (None if the run did not complete);
    ``offset`` is final y minus the set point in force at the end (:func:`set_point`);
    ``problems`` are the unmet
    parts of the scenario's expectation (``expectation_met`` is None without one).
    ``calculated`` holds the calculated parameters read back from the FMUs (the designed gains)
    as ``{name: (value, unit)}``; ``overrides`` the run's ``--set`` values;
    ``set_point_name`` says which set point ``set_point`` is (``y_op`` or ``y_ref``: the
    servo's, its start value when no ``[inputs]`` drive it).
    """

    scenario: str
    status: str
    message: str
    end_time: float
    final: dict[str, float]
    set_point: float | None
    offset: float | None
    settling_time: float | None
    peak_abs_e: float
    peak_abs_i: float
    wall_time: float
    has_expectation: bool = False
    problems: list[str] = field(default_factory=list)
    calculated: Mapping[str, tuple[float, str]] = field(default_factory=dict)
    overrides: Mapping[str, object] = field(default_factory=dict)
    set_point_name: str = "y_op"  # or y_ref: the last value a scenario's [inputs] applied
    #: what the design was made on (:mod:`harness.run_notes`), and one line per warning
    design: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    #: the Booleans in force by role (the figure tells LQR from placed poles by them)
    switches: Mapping[str, Mapping[str, bool]] = field(default_factory=dict)
    #: False with ``--no-expect``: the expectation is judged and reported, not failed on
    expect_applied: bool = True

    @property
    def expectation_met(self) -> bool | None:
        return (not self.problems) if self.has_expectation else None

    @property
    def success(self) -> bool:
        """The run did not fail and met its expectation (if it declares one and it is
        applied)."""
        return self.status != "error" and not (self.problems and self.expect_applied)


def settling_time(t: np.ndarray, y: np.ndarray, *, fraction: float = 0.02) -> float:
    """Time after which ``y`` stays within ``fraction`` of its total change around its final value.

    Parameters
    ----------
    t, y : ndarray, shape (n,)
        Time [s] and signal.
    fraction : float
        Band half-width relative to ``|y[0] - y[-1]|`` (0.02: the 2 % settling time).

    Returns
    -------
    float
        ``t[k]`` of the first sample from which on the signal stays inside the band
        (``t[0]`` if it never leaves it).
    """
    final = y[-1]
    band = fraction * abs(y[0] - final)
    outside = np.flatnonzero(np.abs(y - final) > band)
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[min(last + 1, len(t) - 1)])


def set_point(result: SimulationResult) -> float | None:
    """The gap set point in force at the end of ``result`` [m] (None if it has none).

    A scenario whose ``[inputs]`` drive the controller's ``y_ref`` records it as a trace
    column: the set point at the end is the last value applied, not the operating point the
    controller was designed at. Otherwise it is the controller's ``y_op`` as read back.
    """
    if "y_ref" in result.names and len(result.array):
        return float(result.array["y_ref"][-1])
    return result.parameters.get("controller", {}).get("y_op")


def summarize(result: SimulationResult, scenario: Scenario | None = None, *,
              calculated: Mapping[str, tuple[float, str]] | None = None,
              fmus: Mapping | None = None, expect: bool = True) -> Summary:
    """Summarise ``result``; with a scenario (``scenario``, else the one that ran,
    ``result.configured``), also judge its ``[expect]`` section (and fail on it unless
    ``expect=False``).

    ``calculated`` (``{name: (value, unit)}``, read back from the FMUs) is carried into the
    summary as given, the overrides are the configured scenario's (see :class:`Summary`); with
    ``fmus`` (``{role: FMUDescription}``) the design lines and warnings of
    :mod:`harness.run_notes`.
    """
    ran = result.configured if result.configured is not None else scenario
    scenario = scenario if scenario is not None else ran
    arr = result.array
    names = result.names
    final = {n: result.final(n) for n in STATE_SIGNALS if n in names and len(arr)}
    notes = _notes(result, ran, fmus)
    target = set_point(result) if notes.set_point is None else notes.set_point
    y_final = final.get("y")
    offset = y_final - target if (target is not None and y_final is not None) else None
    settle = settling_time(arr["time"], arr["y"]) if result.complete and "y" in names else None

    def peak(name: str) -> float:
        return float(np.max(np.abs(arr[name]))) if name in names and len(arr) else math.nan

    expectation = scenario.expect if scenario is not None else None
    return Summary(
        scenario=result.scenario,
        status=result.status,
        message=result.message,
        end_time=result.end_time,
        final=final,
        set_point=target,
        offset=offset,
        settling_time=settle,
        peak_abs_e=peak("e"),
        peak_abs_i=peak("i"),
        wall_time=result.wall_time,
        has_expectation=expectation is not None,
        problems=check_expectation(result, expectation),
        calculated=dict(calculated or {}),
        overrides=dict(ran.overrides) if ran is not None else {},
        set_point_name="y_ref" if "y_ref" in names or notes.set_point is not None else "y_op",
        design=notes.design,
        warnings=notes.warnings,
        switches=notes.switches,
        expect_applied=expect,
    )


def _notes(result, scenario, fmus):
    from .run_notes import RunNotes, run_notes

    if scenario is None or not fmus or not result.parameters:
        return RunNotes()
    from .design_point import defaults_of

    defaults = {role: defaults_of(fmu.variables) for role, fmu in fmus.items()}
    return run_notes(result, scenario, defaults)


def format_summary(s: Summary) -> str:
    """Human-readable multi-line text of a :class:`Summary`.

    Lines whose number is not finite are left out (a failed run has no final state or peaks);
    a failed run's status line says what failed (the FMU, the time and its message).
    """
    lines = [f"scenario:       {s.scenario}"]
    if s.overrides:
        lines.append("overrides:      " + ", ".join(f"{k} = {v!r}" for k, v in s.overrides.items()))
    lines.append(f"status:         {s.status}" + (f" ({s.message})" if s.message else ""))
    lines += _calculated_lines(s.calculated)
    lines += [f"{'design:' if k == 0 else '':<16}{line}" for k, line in enumerate(s.design)]
    state = ", ".join(f"{n} = {v:.6g} {SIGNAL_UNITS.get(n, '')}".rstrip()
                      for n, v in s.final.items() if math.isfinite(v))
    if state:
        lines.append(f"final state:    t = {s.end_time:g} s: {state}")
    if s.offset is not None and math.isfinite(s.offset):
        lines.append(
            f"offset:         y - {s.set_point_name} = {s.offset:.3g} m "
            f"(set point {s.set_point_name} = {s.set_point:.9g} m)"
        )
    if s.status != "error":
        lines.append("settling (2 %): " + (f"{s.settling_time:g} s" if s.settling_time is not None
                                           else "n/a (run did not complete)"))
    lines += [f"{label:<16}{value:.6g} {unit}" for label, value, unit in (
        ("peak |e|:", s.peak_abs_e, "V"), ("peak |i|:", s.peak_abs_i, "A"))
        if math.isfinite(value)]
    lines.append(f"wall time:      {s.wall_time:.2f} s")
    lines.append(_expectation_line(s))
    lines += [f"warning:        {line}" for line in s.warnings]
    return "\n".join(lines)


def _calculated_lines(calculated: Mapping[str, tuple[float, str]]) -> list[str]:
    """The designed gains, three to a line (the K row, then the G row)."""
    shown = [f"{n} = {v:.6g} {u}".rstrip() for n, (v, u) in calculated.items()
             if math.isfinite(v)]
    rows = [", ".join(shown[k:k + 3]) for k in range(0, len(shown), 3)]
    return [f"{'calculated:' if k == 0 else '':<16}{row}" for k, row in enumerate(rows)]


def _expectation_line(s: Summary) -> str:
    if not s.expect_applied and s.expectation_met is not None:
        verdict = _expectation_line(dataclasses.replace(s, expect_applied=True))
        return ("expectation:    not applied (--no-expect); it would be "
                + verdict.split(":", 1)[1].strip())
    if s.expectation_met is None:
        return "expectation:    none declared"
    if s.expectation_met:
        return "expectation:    met"
    if s.status == "error":
        return "expectation:    NOT met: the run failed (see its status)"
    return "expectation:    NOT met: " + "; ".join(s.problems)
