"""Does a result meet its scenario's declared ``[expect]`` outcome?

:func:`check_expectation` returns a list of problems (empty: met), each naming the signal and
the time, never a bare boolean.
"""

from __future__ import annotations

import math

from .layers import OUTCOME_STATUS
from .result import SimulationResult
from .scenario import Expectation

__all__ = ["check_expectation", "expectation_lines"]

#: The status each ending outcome requires (the scenario schema's ``[outcome_status]``):
#: ``bound`` (y > y_max) or ``contact`` (the ball at the magnet face).
ENDING_STATUS = {outcome: status for outcome, status in OUTCOME_STATUS.items()
                 if outcome != "settles"}


def check_expectation(result: SimulationResult, expect: Expectation | None) -> list[str]:
    """Problems with ``result`` against ``expect`` (an empty list if it is met or absent).

    ``settles``: the run reached its stop time (status ``ok``) and
    ``|final(signal) - value| <= atol``. ``crosses_bound``: the run ended on the gap bound
    (status ``bound``: y > y_max) at a time ``<= by``. ``contact``: the ball reached the magnet
    face (status ``contact``) at a time ``<= by``.
    """
    if expect is None:
        return []
    if result.status == "error":
        return [f"{result.scenario}: the simulation failed ({result.message})"]
    if expect.outcome == "settles":
        return _settles(result, expect)
    if expect.outcome in ENDING_STATUS:
        return _ends(result, expect)
    return [f"expect.outcome: unknown outcome {expect.outcome!r}"]


def _settles(result: SimulationResult, expect: Expectation) -> list[str]:
    if result.status != OUTCOME_STATUS["settles"]:
        return [
            f"{expect.signal}: expected to settle at {expect.value:g}, but the run ended with "
            f"status {result.status} at t = {result.end_time:g} s ({result.message})"
        ]
    if expect.signal not in result.names:
        return [f"{expect.signal}: no such signal (the result has {', '.join(result.names)})"]
    final = result.final(expect.signal)
    if not (math.isfinite(final) and abs(final - expect.value) <= expect.atol):
        return [
            f"{expect.signal}: final value {final:.9g} at t = {result.end_time:g} s is "
            f"{abs(final - expect.value):.3g} from the expected {expect.value:.9g} "
            f"(atol {expect.atol:g})"
        ]
    return []


def _ends(result: SimulationResult, expect: Expectation) -> list[str]:
    wanted = ENDING_STATUS[expect.outcome]
    what = "cross the gap bound" if wanted == "bound" else "reach the magnet face"
    if result.status != wanted:
        final = result.final(expect.signal) if expect.signal in result.names else math.nan
        return [
            f"{expect.signal}: expected to {what} by t = {expect.by:g} s, but the run "
            f"ended at t = {result.end_time:g} s with {expect.signal} = {final:.6g} "
            f"(status {result.status}{': ' + result.message if result.message else ''})"
        ]
    if result.end_time > expect.by:
        return [
            f"{expect.signal}: expected to {what} by t = {expect.by:g} s, but it did at "
            f"t = {result.end_time:g} s ({result.message})"
        ]
    return []


def expectation_lines(runs, *, applied: bool = True) -> tuple[list[str], bool]:
    """The ``[expect]`` verdict of each checked run that declares one, as lines, and whether
    one is unmet and ``applied`` (``mbss check --no-expect``: reported, not failed on).

    ``runs`` are :class:`harness.check.CheckedRun` (``scenario``, ``result``).
    """
    lines, unmet = [], False
    for run in runs:
        if run.scenario.expect is None:
            continue
        problems = check_expectation(run.result, run.scenario.expect)
        verdict = "met" if not problems else "NOT met: " + "; ".join(problems)
        if applied:
            lines.append(f"expectation {run.result.scenario}: {verdict}")
        else:
            lines.append(f"expectation {run.result.scenario}: not applied (--no-expect); it "
                         f"would be {verdict}")
        unmet |= bool(problems) and applied
    return lines, unmet
