"""Every shipped scenario loads; the paper's six and the others run and meet their expectations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.expect import check_expectation
from harness.scenario import PAPER_SCENARIOS, load_scenario, scenario_names
from harness.summary import settling_time, summarize

PAPER_SIX = PAPER_SCENARIOS
OTHERS = tuple(n for n in scenario_names() if n not in PAPER_SIX)

#: What each paper scenario does, independently of its [expect] table (the rows of
#: `mbss paper`; our runs).
PAPER_OUTCOME = {
    "linear_state_feedback": ("ok", 0.06),
    "linear_observer": ("ok", 0.06),
    "linear_lqr": ("ok", 0.06),
    "nonlinear_state_feedback": ("ok", 0.1232),  # not 0.06: mbss paper row nl_state_feedback
    "nonlinear_observer": ("contact", 0.005),  # pulled to the magnet face
    "nonlinear_lqr": ("bound", None),  # no equilibrium: drifts away (row nl_lqr)
}


@pytest.mark.parametrize("name", scenario_names())
def test_scenario_loads(name):
    s = load_scenario(name)
    assert s.name == name and s.title and s.expect is not None
    assert s.n_steps * s.step == pytest.approx(s.stop_time - s.start_time)


def test_the_paper_scenarios_are_shipped():
    assert set(PAPER_SIX) <= set(scenario_names())
    assert {"nonlinear_observer_nominal_08", "nonlinear_lqr_keep_voltage"} <= set(scenario_names())


@pytest.mark.parametrize("name", PAPER_SIX)
def test_paper_scenario_meets_its_expectation(harness_run, name):
    result = harness_run(name)
    assert check_expectation(result, load_scenario(name).expect) == []


@pytest.mark.parametrize("name", PAPER_SIX)
def test_paper_scenario_outcome(harness_run, name):
    result = harness_run(name)
    status, y_end = PAPER_OUTCOME[name]
    assert result.status == status, result.message
    for column in result.names:
        assert np.all(np.isfinite(result[column].astype(float))), column
    if y_end is not None:
        assert result.final("y") == pytest.approx(y_end, abs=5e-4)
    if name == "nonlinear_lqr":  # row nl_lqr: y about 0.66 m at 5 s; here y_max = 0.5 m
        assert 3.0 < result.end_time < 5.0 and result.final("y") > 0.5


@pytest.mark.parametrize("name", OTHERS)
def test_other_scenario_meets_its_expectation(harness_run, name):
    result = harness_run(name)
    assert result.status != "error", result.message
    assert check_expectation(result, load_scenario(name).expect) == []


def test_saturated_scenario_really_saturates(harness_run):
    result = harness_run("nonlinear_state_feedback_keep_gap_saturated")
    at_limit = np.count_nonzero(result["e"] >= 20.0)
    assert at_limit > 10 and result["e"].max() == 20.0 and result["e"].min() >= 0.0


def test_summary_of_a_paper_scenario(harness_run):
    name = "nonlinear_state_feedback"
    s = summarize(harness_run(name), load_scenario(name))
    assert s.success and s.expectation_met is True
    assert s.set_point == 0.06 and s.offset == pytest.approx(0.0632, abs=5e-4)
    assert 0 < s.settling_time < 50 and s.peak_abs_e > 8 and s.peak_abs_i > 0.8
    assert set(s.final) == {"y", "v", "i", "e"}


def test_summary_of_an_early_end(harness_run):
    name = "nonlinear_lqr"
    s = summarize(harness_run(name), load_scenario(name))
    assert s.status == "bound" and s.settling_time is None and s.success


def test_settling_time_closed_form():
    t = np.linspace(0.0, 10.0, 10001)
    y = 1.0 - np.exp(-t)  # 2 % band around 1: |exp(-t)| <= 0.02 from t = ln 50
    assert settling_time(t, y) == pytest.approx(math.log(50.0), abs=5e-3)
