"""The servo study: the offset against the set point in force at the end, the two shipped
specs and their coarse versions, the offsets table, the set-point step's numbers and gains, and
the study's part of the report."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from harness.scenario import load_scenario
from harness.session import Session
from harness.summary import format_summary, summarize
from harness.sweep import servo_study
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.metrics import point_metrics
from harness.sweep.servo_study import (
    COARSE_CASES,
    case_label,
    meaning,
    offsets_table,
    set_point_step,
)
from harness.sweep.spec import load_spec, parse_spec, points
from harness.sweep.store import read_results
from harness.sweep.studies import STUDIES, coarse_of

STEADY_TOL = 1e-6  # m, as in test_servo_scenarios (the servo's transient residue after 4 s)
#: The cases the parameter-error study must cover: nominal, M and K off by -+5 % and -+20 %,
#: and both at the worst corner.
CASES = ("nominal", "M -5 %", "M +5 %", "M -20 %", "M +20 %", "K -5 %", "K +5 %", "K -20 %",
         "K +20 %", "M +20 %, K -20 %")


# ---------------------------------------------------------------------------------------------
# The offset with a moving set point


@pytest.mark.slow
def test_offset_is_against_the_last_y_ref_applied(fmu_dir):
    """servo_setpoint_steps ends at y_ref = 0.055 m while the controller's y_op stays 0.06 m:
    the offset is taken from the former (against y_op it would read -5 mm)."""
    with Session(load_scenario("servo_setpoint_steps"), fmu_dir=fmu_dir) as session:
        result = session.run()
    y_ref, y_op = float(result.array["y_ref"][-1]), result.parameters["controller"]["y_op"]
    assert y_ref == 0.055 and y_op == 0.06
    row = point_metrics(result, wall_s=0.0)
    assert row["offset"] == row["final_y"] - y_ref
    assert abs(row["offset"]) < STEADY_TOL
    summary = summarize(result)
    assert summary.set_point == y_ref and summary.offset == row["offset"]
    assert "offset:         y - y_ref = " in format_summary(summary)


def test_without_a_y_ref_signal_the_offset_is_against_y_op(fmu_dir):
    with Session(load_scenario("servo_force_step"), fmu_dir=fmu_dir) as session:
        result = session.run(stop_time=2.5)  # the force from t = 2 s has pushed the ball
    row = point_metrics(result, wall_s=0.0)
    assert "y_ref" not in result.names
    assert row["offset"] == row["final_y"] - result.parameters["controller"]["y_op"]
    assert abs(row["offset"]) > 1e-4
    assert "offset:         y - y_op = " in format_summary(summarize(result))


@pytest.mark.slow
def test_a_sweep_of_set_point_steps_reports_no_offset(tmp_path, fmu_dir):
    spec = parse_spec({"sweep": {"scenario": "servo_setpoint_steps"},
                       "grid": {"controller.Qz": [1e8, 3e8]}}, name="servo_steps")
    run_sweep(spec, tmp_path, options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False))
    rows = read_results(tmp_path)
    assert list(rows["status"]) == ["ok", "ok"]
    np.testing.assert_allclose(rows["final_y"], 0.055, rtol=0, atol=STEADY_TOL)
    assert (rows["offset"].abs() < STEADY_TOL).all()


# ---------------------------------------------------------------------------------------------
# The specs and their coarse versions


def test_the_parameter_error_spec_covers_every_case_for_every_design():
    spec = load_spec(servo_study.ERRORS)
    labels = [case_label(p.values) for p in points(spec)]
    designs = [p.values["scenario"] for p in points(spec)]
    assert sorted(set(labels)) == sorted(CASES) and len(labels) == 3 * len(CASES)
    assert set(designs) == {"nonlinear_state_feedback_keep_gap", "nonlinear_lqr_keep_gap",
                            "servo_keep_gap"}
    assert all(designs.count(d) == len(CASES) for d in set(designs))


def test_the_servo_monte_carlo_uses_the_draws_of_the_papers_designs():
    servo, lqr = load_spec(servo_study.MONTE_CARLO), load_spec("monte_carlo_lqr")
    assert servo.n_samples == lqr.n_samples and servo.settings == lqr.settings
    assert [dict(p.values) for p in points(servo)] == [dict(p.values) for p in points(lqr)]


def test_coarse_versions_keep_every_design_and_the_chosen_cases():
    errors = coarse_of(servo_study.ERRORS, max_points=4)
    assert errors.settings["stop_time"] == servo_study.COARSE_STOP
    labels = [case_label(p.values) for p in points(errors)]
    assert errors.n_points == 9 and sorted(set(labels)) == sorted(COARSE_CASES)
    assert errors.digest != load_spec(servo_study.ERRORS).digest
    mc = coarse_of(servo_study.MONTE_CARLO, max_points=4)
    assert mc.n_points == 4
    # the other studies keep the generic thinning
    assert coarse_of("monte_carlo_lqr", max_points=4).n_points == 4
    assert STUDIES["servo"].specs == (servo_study.ERRORS, servo_study.MONTE_CARLO)


@pytest.mark.parametrize("values, label", [
    ({"plant.M": 0.2, "plant.K": 0.01}, "nominal"),
    ({"plant.M": 0.19, "plant.K": 0.01}, "M -5 %"),
    ({"plant.M": 0.24, "plant.K": 0.008}, "M +20 %, K -20 %"),
    ({"plant.K": 0.0105}, "K +5 %"),
    ({"plant.M": math.nan, "plant.K": 0.012}, "K +20 %"),  # an empty cell: nominal
])
def test_case_label(values, label):
    assert case_label(values) == label


# ---------------------------------------------------------------------------------------------
# The table and what it means


def _frame() -> pd.DataFrame:
    scen = ["nonlinear_state_feedback_keep_gap"] * 3 + ["servo_keep_gap"] * 3
    return pd.DataFrame({
        "scenario": scen, "plant.M": [0.2, 0.21, 0.24] * 2, "plant.K": [0.01] * 6,
        "status": ["ok", "ok", "bound", "ok", "ok", "ok"],
        "final_v": [0.0, 0.0, 1.0, 0.0, 0.0, 0.5],
        "offset": [0.0, 0.0236, 0.44, 1e-9, -1e-9, 0.002]})


def test_offsets_table_cells():
    table = offsets_table(_frame())
    assert list(table.columns) == ["nominal", "M +5 %", "M +20 %"]
    assert list(table.index) == ["state feedback, keep gap", "servo, keep gap"]
    assert list(table.iloc[0]) == ["+0.000 mm", "+23.600 mm", "lost (fell past y_max)"]
    assert list(table.iloc[1]) == ["+0.000 mm", "-0.000 mm", "still moving, +2.000 mm"]
    assert servo_study.markdown(table).splitlines()[2].startswith(
        "| state feedback, keep gap | +0.000 mm | +23.600 mm |")


def test_meaning_counts_the_cases():
    text = meaning(_frame())
    assert "within 0.1 mm under 2 of 3 cases" in text
    assert "(1 of 3 runs)" in text and "keep a steady offset of 23.6 mm in 1 run," in text
    assert "in the other 1 run." in text
    # two offsets make a range; nothing lost reads so
    frame = _frame()
    frame.loc[2, ["status", "final_v", "offset"]] = ["ok", 0.0, -0.0131]
    text = meaning(frame)
    assert "keep a steady offset of 13.1 to 23.6 mm in 2 runs," in text
    assert text.endswith("(or are still moving) in 0 runs.")


# ---------------------------------------------------------------------------------------------
# Runs


@pytest.mark.slow
def test_the_papers_designs_keep_an_offset_where_the_servo_keeps_none(tmp_path, fmu_dir):
    """The full parameter-error study (30 runs of 50 s)."""
    run_sweep(load_spec(servo_study.ERRORS), tmp_path,
              options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False))
    f = read_results(tmp_path)
    rows = {(s.split("_")[1] if s.startswith("nonlinear") else "servo",
             case_label(r)): r for s, r in zip(f["scenario"], f.to_dict("records"))}
    for case in CASES:
        assert rows["servo", case]["status"] == "ok"
        assert abs(rows["servo", case]["offset"]) < STEADY_TOL
    for design in ("state", "lqr"):
        assert abs(rows[design, "nominal"]["offset"]) < STEADY_TOL
        for case in ("M +5 %", "K -5 %", "M -5 %", "K +5 %"):
            assert abs(rows[design, case]["offset"]) > 1e-3  # millimetres
        for case in ("M +20 %", "K -20 %", "M +20 %, K -20 %", "M -20 %", "K +20 %"):
            r = rows[design, case]
            assert r["status"] != "ok" or abs(r["offset"]) > 1e-3
    table = offsets_table(f)
    assert table.loc["servo, keep gap"].str.fullmatch(r"[+-]0\.000 mm").all()
    assert table.loc["LQR, keep gap", "M +20 %, K -20 %"].startswith("lost")


def test_set_point_step_reads_the_gains_back_from_the_fmu(fmu_dir):
    """The gains are the FMU's own, which the independent reference design reproduces."""
    from reference.servo import servo_gain

    step = set_point_step(fmu_dir=fmu_dir)
    with Session(load_scenario(servo_study.STEP_SCENARIO), fmu_dir=fmu_dir) as session:
        params = session.run(stop_time=0.01).parameters["controller"]
    p = dict(params, use_lqr=True, consistent_operating_point=True)
    np.testing.assert_allclose(list(step.gains.values()), servo_gain(p, 0.06, who="servo"),
                               rtol=1e-6)
    assert (step.t_step, step.y0, step.y1) == (2.0, 0.06, 0.07)
    # as test_servo_scenarios measures it on the whole run
    assert 0.05 < step.response.rise_time < 0.3 and 0.0 < step.response.overshoot < 0.3


# ---------------------------------------------------------------------------------------------
# The report


def _servo_part(tmp_path, built_fmus, sweep_dir) -> tuple[str, object]:
    from harness.paper.report import write_report
    from harness.paper.study_page import StudyPlan

    plan = StudyPlan(sweep_dir=sweep_dir, max_points=2, keys=("servo",))
    report = write_report(tmp_path / "r", fmu_paths=built_fmus, names=["linear_lqr"],
                          workers=1, studies=plan)
    return (report.path.parent / "study-servo.html").read_text(), report


@pytest.mark.slow
def test_the_report_runs_the_servo_study_coarse_and_says_so(tmp_path, built_fmus):
    part, report = _servo_part(tmp_path, built_fmus, tmp_path / "empty")
    assert "<b>Coarse run</b> made by this report (at most about 2 points per spec)" in part
    for name in STUDIES["servo"].specs:
        assert f"<code>mbss sweep {name}</code>" in part
    table = part.split('<table class="study">')[1].split("</table>")[0]
    header = "".join(f"<th>{c}</th>" for c in ("design", *COARSE_CASES))
    assert table.startswith(f"<tr>{header}</tr>")
    assert table.count("<tr>") == 4 and "<td>servo, keep gap</td><td>" in table
    gains = ", ".join(f"{n} = {v:.6g}" for n, v in set_point_step(
        fmu_paths=built_fmus).gains.items())
    assert f"<td>servo gains (LQR, read back from the FMU)</td><td>{gains} " in part
    assert "<td>servo: 2 draws</td><td>recovered 2 of 2 (100.0%, 95 % interval" in part
    assert "rise time (10-90 %) " in part and "The servo holds the set point" in part
    assert {r.key: r for r in report.studies}["servo"].coarse


@pytest.mark.slow
def test_the_report_reads_the_servo_study_from_the_sweep_folder(tmp_path, built_fmus):
    sweep_dir = tmp_path / "sweep"
    tiny = coarse_of(servo_study.MONTE_CARLO, max_points=2)
    run_sweep(tiny, sweep_dir / servo_study.MONTE_CARLO,
              options=SweepOptions(workers=0, fmu_paths=built_fmus, progress=False))
    part, report = _servo_part(tmp_path, built_fmus, sweep_dir)
    assert "Full results of <code>mbss sweep</code>" in part and "coarse" not in part.lower()
    assert f"Not run yet: <code>mbss sweep {servo_study.ERRORS}</code>." in part
    assert '<table class="study">' not in part  # no parameter-error results: no table
    assert ("<td>servo: 2 draws</td><td>recovered 2 of 2 (100.0%, 95 % interval 34%-100%); "
            "suspended 2 of 2 (100.0%") in part
    assert not {r.key: r for r in report.studies}["servo"].coarse


def test_the_built_fmu_declares_feedthrough_from_all_four_inputs(built_fmus):
    """The modelDescription (not only the FMU source) says e depends on y, v, i and y_ref."""
    from fmpy import read_model_description

    md = read_model_description(str(built_fmus["MaglevServoController"]))
    (e,) = [u for u in md.outputs if u.variable.name == "e"]
    assert sorted(v.name for v in e.dependencies) == ["i", "v", "y", "y_ref"]
    assert set(e.dependenciesKind) == {"dependent"}


@pytest.mark.slow
def test_sweep_studies_prints_the_offsets_table(tmp_path, fmu_dir):
    from harness.sweep.subcommand import studies_lines

    run_sweep(coarse_of(servo_study.ERRORS, max_points=4), tmp_path / servo_study.ERRORS,
              options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False))
    lines = studies_lines(str(tmp_path), fmu_dir=fmu_dir)
    start = lines.index("## Servo controller against the paper's designs")
    assert lines[start + 2] == "   design | " + " | ".join(COARSE_CASES)
    servo = lines[start + 5]
    assert servo.startswith("   servo, keep gap | ") and servo.count(".000 mm") == 3
    assert lines[start + 6].startswith("   servo gains (LQR, read back from the FMU): K1 = ")
