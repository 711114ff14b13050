"""Teeth at the tolerance's own scale: the tight tolerance applied to each signal is the one its
reference's sidecar states (``tol.<signal>``), a trace offset by 10 times it fails and one offset
by a tenth of it passes, for every shipped scenario and signal."""

from __future__ import annotations

import dataclasses

import pytest

from harness.check import check_result, format_table, load_reference
from harness.scenario import load_scenario, scenario_names


def offset(result, signal: str, amount: float):
    """The trace with ``amount`` added to ``signal`` at every row."""
    array = result.array.copy()
    array[signal] = array[signal] + amount
    return dataclasses.replace(result, array=array)


@pytest.mark.parametrize("name", scenario_names())
def test_the_applied_tolerance_is_the_sidecars_and_bites_at_its_scale(harness_run, name):
    scenario, stored = load_scenario(name), load_reference(name)
    result = harness_run(name)
    stated = {s: stored.opt["signals"][s]["tol"] for s in stored.opt["Signals"]}
    for given in (scenario, None):  # the scenario's [check], or the sidecar's own
        applied = {s.signal: s.tol for s in check_result(result, scenario=given).signals}
        assert applied == stated
    for signal, tol in stated.items():
        if tol == 0 or result.array.dtype[signal].kind != "f":
            continue  # a signal that never moves (exact equality), or the Boolean contact
        for factor, passes in ((10.0, False), (-10.0, False), (0.1, True), (-0.1, True)):
            check = check_result(offset(result, signal, factor * tol), scenario=scenario)
            by_signal = {s.signal: s for s in check.signals}
            assert by_signal[signal].passed is passes, (factor, format_table([check]))
            assert check.passed is passes
            if not passes:  # every row is over by 9 x tol: the tight check, not the band
                mine = by_signal[signal]
                assert mine.band_outliers == 0 and mine.tight_outliers == len(stored.ref)
                assert mine.max_abs == pytest.approx(10 * tol, rel=0.1)


def test_the_tolerance_of_a_signal_of_its_own_is_applied(harness_run):
    """A [check.<signal>] tolerance of the scenario is the one applied (and the sidecar's)."""
    name = "servo_setpoint_steps"
    scenario, stored = load_scenario(name), load_reference(name)
    result = harness_run(name)
    wider = dataclasses.replace(scenario.check, signals={"e": (1e-5, 0.0)})
    check = check_result(result, scenario=dataclasses.replace(scenario, check=wider))
    e = {s.signal: s for s in check.signals}["e"]
    assert e.tol == pytest.approx(1e-5 * stored.opt["signals"]["e"]["range"], rel=1e-15)
    assert e.tol > 10 * stored.opt["signals"]["e"]["tol"]
