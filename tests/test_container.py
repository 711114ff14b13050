"""``mbss container``: the closed loop as one FMU (fmu-manipulation-toolbox) runs the harness's
trace, bit for bit, under fmpy; it validates; bad input and the missing extra are typed errors."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.errors import (
    FMURefusedError,
    MissingExtraError,
    ScenarioValueError,
    UnknownScenarioError,
    UsageError,
)
from harness.scenario import load_scenario
from harness.session import simulate

toolbox = pytest.importorskip(
    "fmu_manipulation_toolbox", reason="fmu-manipulation-toolbox not installed (extra "
    "'container': pip install -e '.[container]')")

from harness.container import input_signals, write_container  # noqa: E402

# (scenario, stop time [s]): a linear and a nonlinear paper scenario, the observer (no
# feedthrough), and two servo scenarios fed through fmpy's input= (a set-point step at 2 s,
# a force step at 2 s); short runs, past the steps
CASES = [("linear_state_feedback", 1.0), ("nonlinear_state_feedback", 1.0),
         ("nonlinear_observer", 1.0), ("servo_setpoint_steps", 2.5), ("servo_force_step", 2.5)]
ALGORITHMS = ("jacobi", "gauss-seidel")


def _container_trace(container, name: str, stop: float):
    from fmpy import simulate_fmu

    scenario = load_scenario(name)
    messages = []

    def logger(component, instance, status, category, message):
        messages.append((status, message.decode()))

    result = simulate_fmu(str(container.path), stop_time=stop, output_interval=scenario.step,
                          input=input_signals(scenario, container, stop_time=stop),
                          debug_logging=True,
                          logger=logger)
    return result, messages


@pytest.fixture(scope="module")
def container(fmu_dir, tmp_path_factory):
    """``container(name, algorithm)``: the ContainerFMU, written once per module."""
    folder, cache = tmp_path_factory.mktemp("containers"), {}

    def make(name: str, algorithm: str):
        if (name, algorithm) not in cache:
            cache[name, algorithm] = write_container(
                name, output=folder / f"{name}-{algorithm}.fmu", algorithm=algorithm,
                fmu_dir=fmu_dir, build=False)
        return cache[name, algorithm]

    return make


@pytest.mark.parametrize(("name", "stop", "algorithm"), [
    (name, stop, algorithm) for name, stop in CASES for algorithm in ALGORITHMS
    # the servo has no gauss-seidel container: test_servo_gauss_seidel_refused
    if not (algorithm == "gauss-seidel" and name.startswith("servo_"))])
def test_container_trace_is_the_harness_trace(container, fmu_dir, name, stop, algorithm):
    out = container(name, algorithm)
    got, _ = _container_trace(out, name, stop)
    want = simulate(load_scenario(name), fmu_dir=fmu_dir, algorithm=algorithm,
                       stop_time=stop).array
    assert len(got) == len(want)
    np.testing.assert_array_equal(got["time"], want["time"])
    for column in out.outputs:
        scale = max(float(np.ptp(want[column].astype(float))), 1e-300)
        worst = float(np.max(np.abs(got[column].astype(float) - want[column].astype(float))))
        assert worst <= 1e-12 * scale, f"{column}: {worst:.3g} > 1e-12 of its range {scale:.3g}"
        # measured: bit for bit (the same FMUs, the same order of calls and values)
        np.testing.assert_array_equal(got[column], want[column], err_msg=column)


@pytest.mark.parametrize("name", ["servo_setpoint_steps", "servo_force_step"])
def test_servo_gauss_seidel_refused(fmu_dir, tmp_path, name):
    with pytest.raises(ScenarioValueError, match="^MaglevServoController: no exact "
                                                 "gauss-seidel schedule: .* expected "
                                                 "--algorithm jacobi"):
        write_container(name, output=tmp_path / "x.fmu", algorithm="gauss-seidel",
                        fmu_dir=fmu_dir, build=False)
    assert not (tmp_path / "x.fmu").exists()


def test_first_point_is_the_loops(container):
    """The first voltage is the controller's for the plant's start state (29.34 V), not the
    one for the FMUs' default inputs (8 V)."""
    out = container("nonlinear_state_feedback", "jacobi")
    got, _ = _container_trace(out, "nonlinear_state_feedback", 0.002)
    assert got["y"][0] == 0.065 and abs(got["e"][0] - 29.34) < 0.01


def test_servo_inputs_are_container_inputs(container):
    out = container("servo_force_step", "jacobi")
    assert out.inputs == ("f_d", "y_ref")
    assert out.outputs == ("y", "v", "i", "contact", "e")


def test_observer_estimates_are_outputs(container):
    assert container("nonlinear_observer", "jacobi").outputs[-3:] == ("y_hat", "v_hat", "i_hat")


def test_model_description_has_units_and_the_scenarios_experiment(container):
    from fmpy import read_model_description

    out = container("nonlinear_observer", "gauss-seidel")
    md = read_model_description(str(out.path))
    units = {v.name: v.unit for v in md.modelVariables}
    assert [units[n] for n in ("y", "v", "i", "e", "y_hat", "f_d", "plant.y")] == \
        ["m", "m/s", "A", "V", "m", "N", "m"]
    assert {u.name for u in md.unitDefinitions} >= {"m", "m/s", "A", "V", "N"}
    scenario = load_scenario("nonlinear_observer")
    experiment = md.defaultExperiment
    assert (float(experiment.startTime), float(experiment.stopTime),
            float(experiment.stepSize)) == (0.0, scenario.stop_time, scenario.step)


@pytest.mark.parametrize(("name", "algorithm"), [("linear_observer", "gauss-seidel"),
                                               ("servo_setpoint_steps", "jacobi")])
def test_container_validates(container, name, algorithm):
    from fmpy.validation import validate_fmu

    out = container(name, algorithm)
    assert validate_fmu(str(out.path)) == []
    fmutool = shutil.which("fmutool", path=str(Path(sys.executable).parent))
    if fmutool is None:
        pytest.skip("fmutool (fmu-manipulation-toolbox's CLI) not beside this Python")
    run = subprocess.run([fmutool, "-input", str(out.path), "-check"], capture_output=True,
                         text=True, timeout=120)
    text = run.stdout + run.stderr
    assert run.returncode == 0, text
    assert "No semantic error against the FMI-2 standard" in text
    assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", "")


def test_set_overrides_are_start_values(container, fmu_dir, tmp_path):
    out = write_container("linear_state_feedback", output=tmp_path / "p1.fmu",
                          overrides={"controller.p1": -3.0, "plant.y_start": 0.066},
                          fmu_dir=fmu_dir, build=False)
    got, _ = _container_trace(out, "linear_state_feedback", 0.2)
    want = simulate(load_scenario("linear_state_feedback"),
                       {"controller.p1": -3.0, "plant.y_start": 0.066}, fmu_dir=fmu_dir,
                       stop_time=0.2).array
    np.testing.assert_array_equal(got["e"], want["e"])
    assert got["y"][0] == 0.066


def test_runtime_messages_are_the_documented_ones(container):
    """The container's own log on a normal run: what docs/container.md explains, no FMU error."""
    out = container("linear_lqr", "jacobi")
    _, messages = _container_trace(out, "linear_lqr", 0.01)
    errors = [text for status, text in messages if status >= 3]  # fmi2Error and worse
    assert errors and all(text.startswith("Solver configure") for text in errors), errors


def test_cli_writes_the_container(fmu_dir, tmp_path, capsys):
    target = tmp_path / "loop.fmu"
    code = main(["container", "servo_setpoint_steps", "-o", str(target), "--algorithm",
                 "jacobi", "--set", "controller.Qz=2e8", "--fmu-dir", str(fmu_dir)])
    captured = capsys.readouterr()
    assert code == 0 and target.is_file()
    assert captured.out.startswith(f"wrote {target} (servo_setpoint_steps, jacobi, step 0.001 s;")
    assert "inputs: f_d, y_ref" in captured.out


def test_bad_name_is_a_typed_error(fmu_dir, tmp_path):
    with pytest.raises(UnknownScenarioError, match="^linear_lqq: unknown scenario; did you mean "
                                                   "'linear_lqr'"):
        write_container("linear_lqq", output=tmp_path / "x.fmu", fmu_dir=fmu_dir, build=False)
    assert not (tmp_path / "x.fmu").exists()


def test_bad_algorithm_is_a_typed_error(fmu_dir, tmp_path):
    with pytest.raises(UsageError, match="^euler: unknown algorithm; expected one of"):
        write_container("linear_lqr", output=tmp_path / "x.fmu", algorithm="euler",
                        fmu_dir=fmu_dir, build=False)


def test_cli_bad_name_exits_2(fmu_dir, capsys):
    assert main(["container", "no_such_scenario", "--fmu-dir", str(fmu_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mbss: error: no_such_scenario: unknown scenario")


def test_missing_extra_is_a_typed_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox", None)  # import fails
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox.assembly", None)
    with pytest.raises(MissingExtraError, match=r"^fmu-manipulation-toolbox: not installed; "
                                                r"expected the optional extra 'container'"):
        write_container("linear_lqr", output=tmp_path / "x.fmu")
    assert isinstance(MissingExtraError("x"), ImportError)
    assert main(["container", "linear_lqr", "-o", str(tmp_path / "x.fmu")]) == 2
    assert "pip install 'mbss[container]'" in capsys.readouterr().err


@pytest.mark.slow
def test_the_docs_example_runs(monkeypatch, fmu_dir, tmp_path, capsys):
    page = (Path(__file__).resolve().parents[1] / "docs" / "container.md").read_text()
    code = page.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/container.md", "exec"), {})
    printed = capsys.readouterr().out.strip()
    assert printed.startswith("('f_d', 'y_ref') ('y', 'v', 'i', 'contact', 'e')")
    assert abs(float(printed.split()[-1]) - 0.055) < 1e-6  # the last set point, reached


def test_cli_bad_set_exits_2_as_run_does(fmu_dir, capsys):
    argv = ["linear_lqr", "--set", "controller.Q9=1", "--fmu-dir", str(fmu_dir)]
    assert main(["container", *argv, "-o", "unused.fmu"]) == 2
    container_err = capsys.readouterr().err.strip().splitlines()
    assert main(["run", *argv, "-o", "unused"]) == 2
    assert container_err == capsys.readouterr().err.strip().splitlines()
    assert container_err[0].startswith("mbss: error: controller.Q9: is not a variable of "
                                       "MaglevLQR (controller)")


def test_bad_design_is_refused_before_building(fmu_dir, tmp_path):
    # the line mbss run gives for a parameter an FMU refuses at initialisation
    with pytest.raises(FMURefusedError, match=r"^linear_lqr: MaglevLQR \(controller\) refused "
                                              "its configuration at initialisation: .*Ru must "
                                              "be > 0"):
        write_container("linear_lqr", output=tmp_path / "x.fmu", overrides={"controller.Ru": 0.0},
                        fmu_dir=fmu_dir, build=False)
    assert not (tmp_path / "x.fmu").exists()


def test_a_scenario_for_fmi3_gets_the_fmi2_editions(container, fmu_dir, tmp_path):
    """The container is FMI 2.0: a scenario written for the FMI 3.0 editions is assembled from
    their FMI 2.0 editions (bit-equal traces), not refused for a version it did not choose."""
    source = Path(load_scenario("linear_state_feedback").path).read_text()
    scenario = tmp_path / "linear_state_feedback_fmi3.toml"
    scenario.write_text("fmi_version = 3\n" + source)
    out = write_container(str(scenario), output=tmp_path / "x.fmu", algorithm="jacobi",
                          fmu_dir=fmu_dir, build=False)
    got, _ = _container_trace(out, "linear_state_feedback", 0.2)
    want, _ = _container_trace(container("linear_state_feedback", "jacobi"),
                               "linear_state_feedback", 0.2)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize(("name", "stop"), CASES)
def test_native_container_trace_is_the_harness_native_trace(tmp_path_factory, tmp_path, name,
                                                            stop):
    """The native (C) editions contained: the harness's native trace, bit for bit."""
    from tests.native_support import native_fmu_dir

    folder = native_fmu_dir(tmp_path_factory)
    out = write_container(name, output=tmp_path / f"{name}.fmu", algorithm="jacobi",
                          fmu_dir=folder, build=False, edition="native")
    got, messages = _container_trace(out, name, stop)
    want = simulate(load_scenario(name).with_overrides(edition="native"), fmu_dir=folder,
                       algorithm="jacobi", stop_time=stop).array
    assert len(got) == len(want)
    assert not [m for _, m in messages if "refused" in m or "fmi2" in m], messages  # ours none
    for column in out.outputs:
        np.testing.assert_array_equal(got[column], want[column], err_msg=column)
