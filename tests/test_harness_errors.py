"""Bad input: each case raises its typed exception (message leading with the offending name),
and through the CLI gives exit code 2 with one line on stderr. FMU failures are data."""

from __future__ import annotations

import dataclasses
import re
from types import MappingProxyType

import pytest

import harness.loop
from harness.cli import main
from harness.errors import (
    ConfigurationError,
    FMUNotFoundError,
    MbssError,
    OutputError,
    ReferenceFormatError,
    ReferenceNotFoundError,
    ScenarioSyntaxError,
    ScenarioTypeError,
    ScenarioValueError,
    UnknownKeyError,
    UnknownParameterError,
    UnknownScenarioError,
    UnknownVariableError,
)
from harness.result import atomic_output
from harness.scenario import load_scenario
from harness.session import simulate

BASE = load_scenario("linear_state_feedback").path.read_text()


def scenario_file(tmp_path, text: str, name: str = "bad"):
    path = tmp_path / f"{name}.toml"
    path.write_bytes(text.encode("utf-8", errors="surrogateescape"))  # "\udcff": a 0xff byte
    return path


def edited(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def with_params(role: str, **params):
    s = load_scenario("linear_state_feedback")
    spec = getattr(s, role)
    spec = dataclasses.replace(spec, parameters=MappingProxyType({**spec.parameters, **params}))
    return dataclasses.replace(s, **{role: spec})


# ------------------------------------------------------------------------------------------
# Scenario files: (file text, exception, message pattern)

FILE_CASES = {
    "toml_syntax": (
        edited("stop_time = 50.0", "stop_time = = 50.0"),
        ScenarioSyntaxError,
        r"bad\.toml:\d+: TOML syntax error at line \d+, column \d+",
    ),
    "not_utf8": (
        BASE.replace("Paper", "Paper \udcff", 1),
        ScenarioSyntaxError,
        r"bad\.toml: not UTF-8 text \(invalid start byte at byte \d+\)",
    ),
    "unknown_top_key": (
        edited("stop_time = 50.0", "stop_tme = 50.0\nstop_time = 50.0"),
        UnknownKeyError,
        r"^stop_tme: unknown key in .*bad\.toml \(the top level\); did you mean 'stop_time'\?",
    ),
    "unknown_nested_key": (
        BASE + "\n[bounds]\ny_mx = 1.0\n",
        UnknownKeyError,
        r"^bounds\.y_mx: unknown key .*\(table \[bounds\]\); did you mean 'y_max'\?",
    ),
    "wrong_type": (
        edited("step = 0.001", 'step = "0.001"'),
        ScenarioTypeError,
        r"^step: expected a number in .*bad\.toml, got str '0\.001'",
    ),
    "wrong_type_bool_for_number": (
        edited("stop_time = 50.0", "stop_time = true"),
        ScenarioTypeError,
        r"^stop_time: expected a number .*got bool True",
    ),
    "negative_step": (
        edited("step = 0.001", "step = -0.001"),
        ScenarioValueError,
        r"^step: expected a positive number",
    ),
    "step_not_dividing": (
        edited("step = 0.001", "step = 0.0007"),
        ScenarioValueError,
        r"^step: expected \(stop_time - start_time\) to be a whole number of steps",
    ),
    "unknown_algorithm": (
        edited('algorithm = "gauss-seidel"', 'algorithm = "jacobii"'),
        ScenarioValueError,
        r"^algorithm: expected one of gauss-seidel, jacobi .*'jacobii'; did you mean 'jacobi'\?",
    ),
    "missing_required": (
        edited("stop_time = 50.0\n", ""),
        ScenarioValueError,
        r"^stop_time: missing required key",
    ),
    "bad_outcome": (
        edited('outcome = "settles"', 'outcome = "settle"'),
        ScenarioValueError,
        r"^expect\.outcome: expected one of settles, crosses_bound, contact "
        r".*did you mean 'settles'\?",
    ),
}


@pytest.mark.parametrize("case", list(FILE_CASES))
def test_bad_scenario_file_raises(tmp_path, case):
    text, exc, pattern = FILE_CASES[case]
    with pytest.raises(exc, match=pattern):
        load_scenario(scenario_file(tmp_path, text))


@pytest.mark.parametrize("case", list(FILE_CASES))
def test_bad_scenario_file_cli_exit_2(tmp_path, capsys, case):
    text, _, pattern = FILE_CASES[case]
    path = scenario_file(tmp_path, text)
    assert main(["run", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("mbss: error: ")
    assert re.search(pattern, err.removeprefix("mbss: error: ")), err
    assert not (tmp_path / "out").exists()


def test_unknown_scenario_lists_the_known_ones(capsys):
    with pytest.raises(UnknownScenarioError, match=r"^linear_stat: unknown scenario; did you mean"):
        load_scenario("linear_stat")
    with pytest.raises(UnknownScenarioError, match=r"known: linear_lqr, linear_observer, "):
        load_scenario("nonexistent")
    assert main(["run", "nonexistent"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mbss: error: nonexistent: unknown scenario") and "linear_lqr" in err
    assert len(err.strip().splitlines()) == 1


def test_errors_subclass_builtins():
    assert issubclass(UnknownScenarioError, LookupError)
    assert issubclass(ScenarioTypeError, TypeError)
    assert issubclass(FMUNotFoundError, FileNotFoundError)
    assert issubclass(UnknownKeyError, KeyError)
    assert str(UnknownKeyError("x: msg")) == "x: msg"  # not KeyError's quoted repr
    for exc in (UnknownParameterError, UnknownVariableError, ScenarioSyntaxError):
        assert issubclass(exc, ConfigurationError)
    assert issubclass(ReferenceNotFoundError, FileNotFoundError)
    assert issubclass(ReferenceFormatError, ValueError)
    assert issubclass(OutputError, OSError)
    for exc in (ConfigurationError, ReferenceNotFoundError, ReferenceFormatError, OutputError):
        assert issubclass(exc, MbssError)  # what the CLI turns into exit code 2


# ------------------------------------------------------------------------------------------
# Against the FMUs' model descriptions (raised before anything is instantiated)

FMU_CASES = {
    "missing_fmu_file": (
        edited('fmu = "MaglevLinearPlant"', 'fmu = "MaglevLinearPlnt"'),
        FMUNotFoundError,
        r"^MaglevLinearPlnt: no FMU file .*MaglevLinearPlnt\.fmu; "
        r"did you mean 'MaglevLinearPlant'\?",
    ),
    "connection_unknown_input": (
        BASE + '\n[connections]\n"controller.z" = "plant.y"\n',
        UnknownVariableError,
        r"^controller\.z: MaglevStateFeedback \(controller\) has no Real input 'z'",
    ),
    "connection_unknown_output": (
        BASE + '\n[connections]\n"controller.v" = "plant.vv"\n',
        UnknownVariableError,
        r"^plant\.vv: MaglevLinearPlant \(plant\) has no Real output 'vv'; did you mean 'v'\?",
    ),
    "connection_bad_role": (
        BASE + '\n[connections]\n"ctrl.y" = "plant.y"\n',
        UnknownVariableError,
        r"^ctrl\.y: expected 'plant\.<input>' or 'controller\.<input>'",
    ),
    "unknown_parameter": (
        edited("y_start = 0.065", "y_strat = 0.065"),
        UnknownParameterError,
        r"^y_strat: is not a variable of MaglevLinearPlant \(plant\); did you mean 'y_start'\?",
    ),
    "calculated_parameter": (
        edited("p1 = -5.0", "p1 = -5.0\nK1 = 4000.0"),
        UnknownParameterError,
        r"^K1: is a calculatedParameter variable of MaglevStateFeedback \(controller\)",
    ),
    "parameter_wrong_type": (
        edited("p1 = -5.0", "p1 = true"),
        ScenarioTypeError,
        r"^p1: expected a Real value for MaglevStateFeedback \(controller\), got bool True",
    ),
    "boolean_parameter_as_number": (
        edited("paper_matrices = true\np1", "paper_matrices = 1\np1"),
        ScenarioTypeError,
        r"^paper_matrices: expected a Boolean value for MaglevStateFeedback",
    ),
}


@pytest.mark.parametrize("case", list(FMU_CASES))
def test_bad_fmu_configuration_raises(tmp_path, fmu_dir, case):
    text, exc, pattern = FMU_CASES[case]
    scenario = load_scenario(scenario_file(tmp_path, text))
    with pytest.raises(exc, match=pattern):
        simulate(scenario, fmu_dir=fmu_dir)


@pytest.mark.parametrize("case", list(FMU_CASES))
def test_bad_fmu_configuration_cli_exit_2(tmp_path, fmu_dir, capsys, case):
    text, _, pattern = FMU_CASES[case]
    path = scenario_file(tmp_path, text)
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "--fmu-dir", str(fmu_dir)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("mbss: error: ")
    assert re.search(pattern, err.removeprefix("mbss: error: ")), err
    assert not out.exists()


def test_missing_fmu_folder(tmp_path):
    with pytest.raises(FMUNotFoundError, match=r"^MaglevLinearPlant: no FMU file .* holds no FMUs"):
        simulate(load_scenario("linear_state_feedback"), fmu_dir=tmp_path / "empty")


# ------------------------------------------------------------------------------------------
# CLI usage


@pytest.mark.parametrize(
    "argv",
    [
        ["frobnicate"],
        [],
        ["run"],
        ["run", "linear_lqr", "--algorithm", "sideways"],
        ["run", "linear_lqr", "--step", "abc"],
        ["run", "linear_lqr", "--stop", "-1"],
        ["list", "--bogus"],
    ],
    ids=[
        "unknown_command",
        "no_command",
        "run_no_scenario",
        "bad_algorithm",
        "bad_step",
        "negative_stop",
        "unknown_option",
    ],  # fmt: skip
)
def test_bad_usage_exit_2(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("mbss: error: mbss"), err


def test_override_making_the_grid_invalid_is_exit_2(capsys):
    assert main(["run", "linear_lqr", "--step", "0.0007"]) == 2
    assert "step: expected (stop_time - start_time) to be a whole number" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------
# FMU failures are results with status "error", not exceptions


def test_design_error_logged_at_initialisation_is_a_failure(fmu_dir):
    result = simulate(with_params("controller", p1=-5.0, p2=-5.0, p3=-5.0), fmu_dir=fmu_dir)
    assert result.status == "error" and not result.ok
    assert result.message.startswith("MaglevStateFeedback (controller) failed at t = 0 s:")
    assert "repeated" in result.message and "p1" in result.message
    assert len(result.array) == 0
    assert result.refused.startswith("MaglevStateFeedback (controller) refused its "
                                     "configuration at initialisation: exitInitializationMode: "
                                     "p1: pole -5.0 is repeated")


def test_discard_in_do_step_names_the_fmu_and_time(fmu_dir, monkeypatch):
    # Without the check of logged errors the first doStep returns fmi2Discard (harness/CONTRACT.md).
    monkeypatch.setattr(harness.loop, "check_logged_errors", lambda errors, t: None)
    result = simulate(with_params("controller", p1=-5.0, p2=-5.0, p3=-5.0), fmu_dir=fmu_dir)
    assert result.status == "error"
    assert result.message.startswith(
        "MaglevStateFeedback (controller) failed at t = 0 s: fmi2DoStep"
    )
    assert "discard" in result.message and "FMU log:" in result.message
    assert len(result.array) == 1  # the row at t_0, recorded before the failing step
    assert result.refused == ""  # it failed on its way, not at initialisation


def test_refused_at_initialisation_cli_exit_2_writes_nothing(tmp_path, fmu_dir, capsys):
    text = edited("p2 = -10.0", "p2 = -5.0").replace("p3 = -20.0", "p3 = -5.0")
    path = scenario_file(tmp_path, text, "repeated_poles")
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "--fmu-dir", str(fmu_dir)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("mbss: error: repeated_poles: MaglevStateFeedback "
                                   "(controller) refused its configuration at initialisation: ")
    assert "p1: pole -5.0 is repeated" in captured.err and len(captured.err.splitlines()) == 1
    assert not out.exists()


def test_failed_run_cli_exit_1_writes_nothing(tmp_path, fmu_dir, capsys, monkeypatch):
    # With the check of logged errors off, the design error is the first doStep's discard: a
    # run that fails on its way (exit 1), not a refusal at initialisation (exit 2).
    monkeypatch.setattr(harness.loop, "check_logged_errors", lambda errors, t: None)
    text = edited("p2 = -10.0", "p2 = -5.0").replace("p3 = -20.0", "p3 = -5.0")
    path = scenario_file(tmp_path, text, "repeated_poles")
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "--fmu-dir", str(fmu_dir)]) == 1
    captured = capsys.readouterr()
    assert (
        "status:         error (MaglevStateFeedback (controller) failed at t = 0 s" in captured.out
    )
    assert "simulation failed, no output written" in captured.err
    assert not (out / "repeated_poles.csv").exists()


def test_atomic_output_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "x.csv"
    with pytest.raises(RuntimeError), atomic_output(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    with atomic_output(target) as tmp:
        tmp.write_text("whole")
    assert target.read_text() == "whole" and list(tmp_path.iterdir()) == [target]


def test_atomic_output_into_an_unwritable_place_is_a_typed_error(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError, match=r"^.*a_file/x\.csv: cannot write there \("), \
            atomic_output(blocker / "x.csv"):
        pass
    assert list(tmp_path.iterdir()) == [blocker]


def test_each_message_is_attributed_to_the_fmu_that_logged_it(fmu_dir):
    # fmpy's logger proxy keeps ONE static logger: without a dispatcher the plant's message
    # would be reported as the controller's (the one instantiated last).
    result = simulate(with_params("plant", y_start=float("nan")), fmu_dir=fmu_dir)
    assert result.status == "error"
    assert result.message.startswith("MaglevLinearPlant (plant) failed at t = 0 s: logged an error")
    assert "y_start" in result.message
    assert all(line.startswith("[ERROR] MaglevLinearPlant: ") for line in result.log)


def test_contact_warning_is_in_the_log(harness_run):
    result = harness_run("nonlinear_observer")
    assert result.status == "contact"
    assert any(line.startswith("[WARNING] MaglevPlant: ") for line in result.log), result.log
