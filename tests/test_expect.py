"""Declared outcomes are judged by the status they name: a contact is not a bound crossing."""

from __future__ import annotations

import numpy as np
import pytest

from harness.errors import ScenarioValueError
from harness.expect import check_expectation
from harness.result import SimulationResult
from harness.scenario import Expectation, load_scenario


def result(status, end_time, y_end):
    t = np.linspace(0.0, end_time, 11)
    arr = np.zeros(11, dtype=[("time", float), ("y", float)])
    arr["time"], arr["y"] = t, np.linspace(0.065, y_end, 11)
    return SimulationResult(arr, status, f"ended: {status}", "synthetic", "gauss-seidel", 1e-3)


@pytest.mark.parametrize("outcome, status, met", [
    ("contact", "contact", True), ("contact", "bound", False), ("contact", "ok", False),
    ("crosses_bound", "bound", True), ("crosses_bound", "contact", False),
    ("crosses_bound", "ok", False),
])
def test_ending_outcomes_need_their_own_status(outcome, status, met):
    problems = check_expectation(result(status, 2.0, 0.005), Expectation(outcome, by=3.0))
    assert (problems == []) is met, problems


def test_ending_too_late_is_named():
    problems = check_expectation(result("contact", 5.0, 0.005), Expectation("contact", by=3.0))
    assert problems == ["y: expected to reach the magnet face by t = 3 s, but it did at t = 5 s "
                        "(ended: contact)"]


def test_crosses_bound_without_a_bound_is_a_configuration_error(tmp_path):
    text = load_scenario("nonlinear_lqr").path.read_text()
    bad = tmp_path / "no_bound.toml"
    bad.write_text(text.replace("[bounds]\ny_max = 0.5\n", ""))
    assert "[bounds]" not in bad.read_text()
    with pytest.raises(ScenarioValueError, match="'crosses_bound' needs bounds.y_max"):
        load_scenario(bad)
