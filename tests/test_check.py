"""Every shipped scenario against its independent reference, and checks that have teeth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from harness.check import REFERENCE_DIR, check_result, format_table, load_reference
from harness.errors import ReferenceFormatError, ReferenceNotFoundError
from harness.scenario import Check, FMUSpec, load_scenario, scenario_names
from harness.session import simulate


@pytest.fixture(scope="module")
def runs(built_fmus, harness_run):
    """A shipped scenario by name (simulated once per session), or a modified scenario."""

    def run(name, scenario=None):
        if scenario is not None:
            return simulate(scenario, fmu_paths=built_fmus)
        return harness_run(name)

    return run


@pytest.mark.parametrize("name", scenario_names())
def test_scenario_matches_its_reference(runs, name):
    scenario = load_scenario(name)
    check = check_result(runs(name), scenario=scenario)
    assert check.passed, format_table([check])
    assert {s.signal for s in check.signals} >= {"y", "v", "i", "e"}


@pytest.mark.parametrize("name", scenario_names())
def test_reference_tolerances_are_at_most_the_schema_defaults(name):
    from reference.opt import read_opt

    opt = read_opt(REFERENCE_DIR / f"{name}_ref.opt")
    limit = 1e-9 if opt["Plant"] == "MaglevLinearPlant" else 1e-7
    scenario = load_scenario(name)
    for signal, tol in opt["signals"].items():
        assert tol["rtol"] <= limit, signal
        assert tol["tol"] == pytest.approx(tol["atol"] + tol["rtol"] * tol["range"])
        # the harness applies its scenario's [check], which the sidecar repeats
        assert scenario.check.tolerance(signal) == (tol["rtol"], tol["atol"]), signal


def test_a_mass_changed_by_a_tenth_of_a_percent_fails_the_check(runs):
    scenario = load_scenario("nonlinear_state_feedback")
    params = {**scenario.plant.parameters, "M": 0.2 * 1.001}
    heavier = dataclasses.replace(scenario, plant=FMUSpec(scenario.plant.fmu, params))
    check = check_result(runs(None, heavier), scenario=scenario)
    assert not check.passed
    failed = {s.signal for s in check.signals if not s.passed}
    assert {"y", "i"} <= failed, format_table([check])


@pytest.mark.parametrize("name", ["linear_state_feedback", "nonlinear_lqr"])
def test_a_one_step_delayed_controller_fails_the_check(runs, name):
    scenario = load_scenario(name)
    delayed = runs(None, scenario.with_overrides(algorithm="jacobi"))
    # relabel, so that only the numbers, not the algorithm field, can fail the check
    relabelled = dataclasses.replace(delayed, algorithm=scenario.algorithm)
    check = check_result(relabelled, scenario=scenario)
    assert not check.passed
    assert any(not s.passed for s in check.signals), format_table([check])
    assert check_result(delayed).problems[0].startswith("algorithm: trace ran jacobi")


def test_missing_signal_short_trace_and_grid_mismatch_are_named_failures(runs):
    result = runs("linear_lqr")
    names = [n for n in result.names if n != "v"]
    no_v = dataclasses.replace(result, array=result.array[names])
    assert any(p.startswith("v: signal missing") for p in check_result(no_v).problems)
    short = dataclasses.replace(result, array=result.array[: len(result.array) // 2])
    short_check = check_result(short)
    assert any(p.startswith("time: trace ends") for p in short_check.problems)
    assert short_check.signals and all(s.passed for s in short_check.signals)  # overlap agrees
    shifted = result.array.copy()
    shifted["time"] = shifted["time"] + 1e-6
    moved = dataclasses.replace(result, array=shifted)
    assert any(p.startswith("grid: trace time") for p in check_result(moved).problems)
    coarse = dataclasses.replace(result, step=2 * result.step)
    assert any(p.startswith("grid: trace has") for p in check_result(coarse).problems)


def test_missing_reference_is_a_typed_error(runs, tmp_path):
    with pytest.raises(ReferenceNotFoundError, match=r"^linear_lqr: no reference file .*"
                       r"linear_lqr_ref\.csv; run `python -m reference\.generate linear_lqr --out "
                       r"\S+`$"):
        check_result(runs("linear_lqr"), ref_dir=tmp_path)


def test_stale_reference_is_a_named_failure(runs, tmp_path):
    scenario = load_scenario("linear_lqr")
    edited = tmp_path / "linear_lqr.toml"
    edited.write_bytes(scenario.path.read_bytes() + b"\n# edited\n")
    check = check_result(runs("linear_lqr"), scenario=load_scenario(edited))
    assert any("stale" in p for p in check.problems)


def test_the_scenario_check_tolerances_are_applied(runs):
    scenario = load_scenario("linear_lqr")
    tight = dataclasses.replace(scenario, check=Check(rtol=0.0, atol=0.0, signals={"e": (1.0, 0)}))
    check = check_result(runs("linear_lqr"), scenario=tight)
    by_signal = {s.signal: s for s in check.signals}
    assert by_signal["e"].passed and by_signal["e"].tol > 1.0  # rtol 1 of the range of e
    assert not by_signal["y"].passed and by_signal["y"].tol == 0.0, format_table([check])
    unknown = dataclasses.replace(scenario, check=Check(signals={"y_hat": (1e-9, 0.0)}))
    problems = check_result(runs("linear_lqr"), scenario=unknown).problems
    assert problems == ["check.y_hat: the reference has no signal 'y_hat' (it has y, v, i, e)"]


def copied_reference(tmp_path, name="linear_lqr"):
    """The stored files of a scenario copied into ``tmp_path`` (to be broken by a test)."""
    for kind in ("ref.csv", "ct.csv", "ref.opt"):
        target = tmp_path / f"{name}_{kind}"
        target.write_bytes((REFERENCE_DIR / f"{name}_{kind}").read_bytes())
    return tmp_path


BROKEN_REFERENCES = {
    "opt_bad_line": ("ref.opt", lambda t: t.replace("Stride, ", "Stride "),
                     r"linear_lqr_ref\.opt:\d+: expected 'Key, value', got 'Stride \d+'"),
    "opt_missing_key": ("ref.opt", lambda t: t.replace("Status, ok\n", ""),
                        r"linear_lqr_ref\.opt: missing Status; regenerate"),
    "opt_bad_status": ("ref.opt", lambda t: t.replace("Status, ok", "Status, completed"),
                       r"linear_lqr_ref\.opt: Status 'completed' is not one of ok, bound, contact"),
    "opt_bad_number": ("ref.opt", lambda t: t.replace("Rows, ", "Rows, x"),
                       r"linear_lqr_ref\.opt:\d+: Rows: invalid literal"),
    "csv_not_numbers": ("ref.csv", lambda t: t.replace("0.0,", "zero,", 1),
                        r"linear_lqr_ref\.csv: not a reference CSV \(could not convert"),
    "csv_empty": ("ref.csv", lambda t: "", r"linear_lqr_ref\.csv: not a reference CSV"),
    "csv_short": ("ref.csv", lambda t: "".join(t.splitlines(keepends=True)[:-1]),
                  r"linear_lqr_ref\.csv: expected the columns time, y, v, i, e and 5001 rows "
                  r"of its sidecar, got time, y, v, i, e and 5000 rows"),
}


@pytest.mark.parametrize("case", list(BROKEN_REFERENCES))
def test_broken_reference_is_a_typed_error(tmp_path, case):
    kind, edit, pattern = BROKEN_REFERENCES[case]
    path = copied_reference(tmp_path) / f"linear_lqr_{kind}"
    path.write_text(edit(path.read_text()))
    with pytest.raises(ReferenceFormatError, match=pattern):
        load_reference("linear_lqr", tmp_path)


def test_table_lists_every_signal_and_the_verdict(runs):
    check = check_result(runs("linear_lqr"))
    table = format_table([check])
    for s in check.signals:
        assert "linear_lqr" in table and s.signal in table
    assert table.splitlines()[-1] == "1 passed, 0 failed"
    assert np.isfinite([s.max_abs for s in check.signals]).all()


def test_a_fail_names_the_first_and_the_worst_outlier_with_values_and_limits(runs):
    result = runs("linear_lqr")
    stored = load_reference("linear_lqr")
    tol = stored.opt["signals"]["y"]["tol"]
    rng = stored.opt["signals"]["y"]["range"]
    array = result.array.copy()
    array["y"][1000] += 3 * tol  # t = 1 s: over the tolerance, inside the band
    array["y"][2000] += 0.5 * rng  # t = 2 s: the worst, outside the band too
    check = check_result(dataclasses.replace(result, array=array))
    y = {s.signal: s for s in check.signals}["y"]
    assert not y.passed and (y.tight_outliers, y.band_outliers) == (2, 1)
    assert (y.tight_first.time, y.tight_worst.time, y.band_first.time) == (1.0, 2.0, 2.0)
    first = y.tight_first
    assert (first.value, first.ref) == (array["y"][1000],
                                        stored.ref["y"][stored.ref["time"] == 1.0][0])
    assert (first.low, first.high) == (first.ref - tol, first.ref + tol)
    assert y.band_first.low < y.band_first.ref < y.band_first.high < y.band_first.value
    table = format_table([check]).splitlines()
    lines = [line.strip() for line in table if line.startswith("    y: ")]
    assert lines == y.failures and len(lines) == 2
    assert lines[0].startswith(f"y: tight (tolerance {tol:.3g}): 2 row(s) outside, first at "
                               "t = 1 s: trace ")
    assert "; worst at t = 2 s: trace " in lines[0] and "allowed [" in lines[0]
    assert lines[1].startswith("y: band: 1 row(s) outside, first at t = 2 s: trace ")
    assert [s.signal for s in check.signals if not s.passed] == ["y"]
