"""--set overrides (typed by the FMU, checked by the Session), the run's outputs and its JSON
sidecar, the summary's designed gains, and scenario-file errors that name the file and table."""

from __future__ import annotations

import json
import re

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.util import read_csv

from harness.cli import main
from harness.errors import ScenarioTypeError, UnknownParameterError, UsageError
from harness.overrides import configure, parse_sets, typed_overrides
from harness.record import output_stem
from harness.runs import run_scenario
from harness.scenario import load_scenario


@pytest.fixture
def fmus_env(monkeypatch, fmu_dir):
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mbss: error: "), err
    return err[0][len("mbss: error: "):]


# -- parsing and typing ------------------------------------------------------------------------

def test_set_is_typed_by_the_fmus_variable_type(fmu_dir):
    scenario = load_scenario("linear_state_feedback")
    sets = parse_sets(["controller.p1=-3", "plant.M=0.22", "controller.paper_matrices=false",
                       "plant.y_start=6.5e-2"])
    typed = typed_overrides(sets, scenario, fmu_dir=fmu_dir)
    assert typed == {"controller.p1": -3.0, "plant.M": 0.22,
                     "controller.paper_matrices": False, "plant.y_start": 0.065}
    assert type(typed["controller.p1"]) is float
    assert type(typed["controller.paper_matrices"]) is bool


def test_a_later_set_of_the_same_name_wins():
    assert parse_sets(["controller.p1=-3", "controller.p1 = -4"]) == {"controller.p1": "-4"}


@pytest.mark.parametrize(("text", "match"), [
    ("controller.p1", r"^--set controller\.p1: expected role\.name=value"),
    ("p1=-3", r"^--set p1=-3: expected role\.name=value"),
    ("controller.p1=", r"expected role\.name=value"),
    ("contrller.p1=-3", r"^--set contrller\.p1=-3: 'contrller' is not a role; did you mean "
                        r"'controller'\?"),
])
def test_bad_set_syntax_is_a_usage_error(text, match):
    with pytest.raises(UsageError, match=match):
        parse_sets([text])


@pytest.mark.parametrize(("argv", "match"), [
    (["--set", "controller.p1x=-3"], r"^controller\.p1x: is not a variable of MaglevStateFeedback "
                                     r"\(controller\); did you mean 'p1'\?"),
    (["--set", "controller.p1=abc"], r"^controller\.p1: expected a Real value for "
                                     r"MaglevStateFeedback \(controller\), got str 'abc'$"),
    (["--set", "controller.paper_matrices=maybe"], r"^controller\.paper_matrices: expected a "
                                                   r"Boolean value .* got str 'maybe'$"),
    (["--set", "controller.K1=1"], r"^controller\.K1: is a calculatedParameter variable"),
])
def test_bad_overrides_are_rejected_by_the_one_checker_exit_2(fmus_env, tmp_path, capsys, argv,
                                                              match):
    assert main(["run", "linear_state_feedback", "-o", str(tmp_path), *argv]) == 2
    assert re.match(match, one_error_line(capsys))
    assert list(tmp_path.iterdir()) == []


def test_the_same_names_fail_in_the_session_from_python(fmu_dir):
    from harness.session import simulate

    scenario = load_scenario("linear_state_feedback")
    with pytest.raises(UnknownParameterError, match="did you mean 'p1'"):
        simulate(scenario, {"controller.p1x": -3.0}, fmu_dir=fmu_dir)
    with pytest.raises(ScenarioTypeError, match="expected a Real value"):
        simulate(scenario, {"controller.p1": "abc"}, fmu_dir=fmu_dir)


def test_changes_ignore_the_scenarios_own_values():
    scenario = load_scenario("linear_state_feedback")  # p1 = -5.0, paper_matrices = true
    assert configure(scenario, {"controller.p1": -5.0}).changes == {}
    assert configure(scenario, {"controller.p1": -3.0}).changes == {"controller.p1": -3.0}
    assert configure(scenario, {"controller.paper_matrices": 1}).changes == {
        "controller.paper_matrices": 1}
    applied = configure(scenario, {"controller.p1": -3.0}, stop_time=2.0)
    assert applied.controller.parameters["p1"] == -3.0
    assert scenario.controller.parameters["p1"] == -5.0
    assert applied.changes == {"controller.p1": -3.0, "stop_time": 2.0}
    # configured again: the changes stay those over the file, the overrides accumulate
    again = configure(applied, {"plant.M": 0.22}, stop_time=scenario.stop_time)
    assert again.origin is scenario and again.overrides == {"controller.p1": -3.0,
                                                             "plant.M": 0.22}
    assert again.changes == {"controller.p1": -3.0, "plant.M": 0.22}


# -- what a run writes -------------------------------------------------------------------------

def test_overrides_change_the_run_and_the_title(fmu_dir, tmp_path):
    out = run_scenario("linear_state_feedback", output_dir=tmp_path, stop_time=1.0, plot=True,
                       overrides={"controller.p1": -3.0}, fmu_dir=fmu_dir)
    params = out.result.parameters["controller"]
    assert params["p1"] == -3.0 and params["p2"] == -10.0
    from harness.plot import run_title

    title = run_title(out.result, overrides={"controller.p1": -3.0})
    assert "p = (-3, -10, -20) 1/s" in title and "controller.p1 = -3.0" in title
    assert "-5" not in title.split("K =")[0]  # not the description's stale "poles -5, -10, -20"


def test_two_runs_with_different_overrides_keep_both_outputs(fmu_dir, tmp_path):
    runs = [run_scenario("linear_state_feedback", output_dir=tmp_path, stop_time=0.5,
                         overrides={"controller.p1": p1}, fmu_dir=fmu_dir)
            for p1 in (-3.0, -4.0)]
    default = run_scenario("linear_state_feedback", output_dir=tmp_path, fmu_dir=fmu_dir)
    stems = [run.csv.stem for run in (*runs, default)]
    assert len(set(stems)) == 3 and stems[2] == "linear_state_feedback"
    assert all(re.fullmatch(r"linear_state_feedback-[0-9a-f]{8}", s) for s in stems[:2])
    for run in runs:
        assert run.json == run.csv.with_suffix(".json") and run.json.is_file()
        assert len(read_csv(run.csv)) == 501
    # the same changes give the same name (a rerun replaces its own files, nothing else)
    again = run_scenario("linear_state_feedback", output_dir=tmp_path, stop_time=0.5,
                         overrides={"controller.p1": -3.0}, fmu_dir=fmu_dir)
    assert again.csv == runs[0].csv
    assert len(list(tmp_path.glob("*.csv"))) == 3


def test_name_chooses_the_stem(fmu_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))
    argv = ["run", "linear_lqr", "-o", str(tmp_path), "--stop", "0.2", "--name", "mine",
            "--set", "controller.Q1=4"]
    assert main(argv) == 1  # 0.2 s: not settled yet
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.csv", "mine.json"]
    assert output_stem("linear_lqr", {"stop_time": 0.2}, name="mine") == "mine"


def test_the_sidecar_says_what_ran_and_its_gains_are_the_fmus(fmu_dir, tmp_path):
    overrides = {"controller.p1": -4.0, "plant.M": 0.22}
    out = run_scenario("linear_state_feedback", output_dir=tmp_path, stop_time=0.5,
                       overrides=overrides, fmu_dir=fmu_dir)
    record = json.loads(out.json.read_text())
    scenario = load_scenario("linear_state_feedback")
    assert record["scenario"]["name"] == "linear_state_feedback"
    import hashlib

    assert record["scenario"]["sha256"] == hashlib.sha256(scenario.path.read_bytes()).hexdigest()
    assert record["overrides"] == overrides
    assert record["settings"] == {"algorithm": "gauss-seidel", "start_time": 0.0,
                                  "stop_time": 0.5, "step": 0.001}
    assert record["parameters"]["controller"]["p1"] == -4.0
    assert record["parameters"]["plant"]["M"] == 0.22
    assert record["parameters"]["controller"]["paper_matrices"] is True
    assert record["parameters"]["controller"]["limit_voltage"] is False
    assert record["parameters"]["controller"]["e_max"] == 24.0
    assert record["mbss"].startswith("mbss ")
    for role in ("plant", "controller"):
        fmu = record["fmus"][role]
        assert fmu["guid"] == read_model_description(fmu["file"]).guid
    # the calculated parameters equal what a fresh instance of the controller FMU designs
    gains = record["calculated_parameters"]["controller"]
    assert set(gains) == {"K1", "K2", "K3"}
    assert [gains[k] for k in ("K1", "K2", "K3")] == _designed(
        fmu_dir / "MaglevStateFeedback.fmu", {**scenario.controller.parameters, "p1": -4.0})
    assert out.summary.calculated["K1"] == (gains["K1"], "V/m")


def _designed(path, parameters) -> list[float]:
    """K1..K3 read from a fresh instance of the FMU with these parameters (fmpy directly)."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    from fmpy import extract

    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="k")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    for name, value in parameters.items():
        if isinstance(value, bool):
            slave.setBoolean([vr[name]], [value])
        else:
            slave.setReal([vr[name]], [float(value)])
    slave.exitInitializationMode()
    gains = slave.getReal([vr["K1"], vr["K2"], vr["K3"]])
    slave.terminate()
    slave.freeInstance()
    return list(gains)


def test_summary_prints_the_designed_gains(fmus_env, tmp_path, capsys):
    assert main(["run", "linear_observer", "-o", str(tmp_path), "--stop", "0.1"]) == 1
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if line.startswith("calculated:"))
    assert re.search(r"K1 = 4268\.07 V/m, K2 = 242\.60\d V\.s/m, K3 = -281\.66\d V/A", line)
    assert re.search(r"G1 = -33\.8 1/s, G2 = -605\.7\d* 1/s2, G3 = 28\.3\d* A/\(m\.s\)", out)


def test_a_failed_runs_summary_has_no_nan_lines(fmus_env, tmp_path, capsys, monkeypatch):
    # A design error is refused at initialisation (exit 2, tests/test_bad_input.py); with that
    # refusal off, the summary of the failed run (no row) is what a run failed at t0 prints.
    from harness.result import SimulationResult

    monkeypatch.setattr(SimulationResult, "raise_if_refused", lambda self: None)
    argv = ["run", "linear_state_feedback", "-o", str(tmp_path), "--set", "controller.p2=-5",
            "--set", "controller.p3=-5"]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert "nan" not in out.lower()
    assert "status:         error (MaglevStateFeedback (controller) failed at t = 0 s" in out
    assert "pole -5.0 is repeated 3 times" in out
    assert "expectation:    NOT met: the run failed" in out
    for absent in ("final state:", "settling", "peak |e|"):
        assert absent not in out
    assert list(tmp_path.iterdir()) == []


def test_run_help_says_what_the_settling_band_is_relative_to(capsys):
    assert main(["run", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "within 2 % of its total change |y(t0) - y(end)| around its final value" in text


# -- scenario files: errors name the file and the table ---------------------------------------

def test_unknown_keys_are_reported_with_the_missing_ones(fmus_env, tmp_path, capsys):
    text = load_scenario("linear_lqr").path.read_text().replace("stop_time = 50.0", "stop = 10")
    path = tmp_path / "mine.toml"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    message = one_error_line(capsys)
    assert re.match(r"^stop: unknown key in .*mine\.toml \(the top level\); did you mean "
                    r"'stop_time'\?", message)
    assert re.search(r"; stop_time: missing required key in .*mine\.toml$", message)


@pytest.mark.parametrize(("old", "new", "match"), [
    ("p1 = -5.0", "p1x = -5.0", r"^p1x: is not a variable of MaglevStateFeedback \(controller\).*"
                                r" \(in \[controller\.parameters\] of .*mine\.toml\)$"),
    ("y_start = 0.065", 'y_start = "far"', r"^y_start: expected a Real value .*\(in "
                                           r"\[plant\.parameters\] of .*mine\.toml\)$"),
])
def test_parameter_errors_of_a_file_name_the_file_and_table(fmus_env, tmp_path, capsys, old,
                                                           new, match):
    text = load_scenario("linear_state_feedback").path.read_text()
    assert old in text
    path = tmp_path / "mine.toml"
    path.write_text(text.replace(old, new, 1))
    assert main(["run", str(path), "-o", str(tmp_path / "o")]) == 2
    assert re.match(match, one_error_line(capsys))


def test_check_and_ssp_take_set_too(fmus_env, tmp_path, capsys):
    from harness.ssp import SSD_NAME

    target = tmp_path / "lqr.ssp"
    assert main(["ssp", "linear_lqr", "--set", "controller.Q1=4", "-o", str(target)]) == 0
    import zipfile

    ssd = zipfile.ZipFile(target).read(SSD_NAME).decode()
    assert re.search(r'<ssv:Parameter name="Q1">\s*<ssv:Real value="4.0"', ssd)
    capsys.readouterr()
    # a check with overrides needs a reference generated with the same ones
    assert main(["check", "linear_lqr", "--set", "controller.Q1=4"]) == 1
    out = capsys.readouterr().out
    assert "overrides: the run set controller.Q1=4.0, the reference was generated with none" in out
