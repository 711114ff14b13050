"""Your own rig: [design] / --design, the run summary's design lines and warnings, --no-expect."""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest

from harness.cli import main as mbss
from harness.design_point import DesignError, derive, operating_point
from harness.scenario import Design, load_scenario
from reference.errors import ScenarioError
from reference.models import FMU_PARAMETERS
from reference.scenario import load_scenario as load_reference_scenario

RIG = """
description = "own rig"
stop_time = 2.0
step = 0.001
[plant]
fmu = "{plant}"
[plant.parameters]
M = {M!r}
K = {K!r}
[controller]
fmu = "{controller}"
[controller.parameters]
{controller_params}
[design]
operating_point = "{mode}"
{design_params}
"""


def _rig(tmp_path, *, plant="MaglevPlant", controller="MaglevLQR", M=0.25, K=0.008,
         mode="keep_gap", controller_params="", design_params="", name="rig"):
    path = tmp_path / f"{name}.toml"
    path.write_text(RIG.format(plant=plant, controller=controller, M=M, K=K, mode=mode,
                               controller_params=controller_params,
                               design_params=design_params))
    return path


@pytest.mark.parametrize("mode", ["keep_gap", "keep_voltage"])
def test_the_operating_point_is_an_equilibrium_of_eq_9(mode):
    rng = random.Random(20)
    for _ in range(200):
        M, K, R, g = (rng.uniform(0.05, 2), rng.uniform(1e-3, 0.1), rng.uniform(1, 50),
                      rng.uniform(1, 20))
        y, i, e = operating_point(mode, M=M, K=K, R=R, g=g, y_op=rng.uniform(0.01, 0.2),
                                  e_op=rng.uniform(1, 40))
        assert abs(g - K * i ** 2 / (M * y ** 2)) <= 1e-12 * g  # no residual acceleration
        assert abs(e - R * i) <= 1e-12 * e


def test_keep_gap_and_keep_voltage_by_hand():
    assert operating_point("keep_gap", M=0.25, K=0.008, R=10, g=9.8, y_op=0.06) == \
        pytest.approx((0.06, 1.05, 10.5), rel=1e-14)
    y, i, e = operating_point("keep_voltage", M=0.2, K=0.01, R=10, g=9.8, e_op=8.0)
    assert (i, e) == (0.8, 8.0) and y == pytest.approx(0.8 * math.sqrt(0.01 / (0.2 * 9.8)))


@pytest.mark.parametrize("bad", [{"M": 0.0}, {"K": -1.0}, {"y_op": 0.0}, {"y_op": math.nan}])
def test_a_design_out_of_range_names_the_parameter(bad):
    args = {"M": 0.25, "K": 0.008, "R": 10.0, "g": 9.8, "y_op": 0.06, **bad}
    with pytest.raises(DesignError, match=f"^{next(iter(bad))}: "):
        operating_point("keep_gap", **args)


CASES = [
    ("MaglevPlant", "MaglevLQR", "keep_gap", "", ""),
    ("MaglevPlant", "MaglevStateFeedback", "keep_voltage", "e_op = 9.0", ""),
    ("MaglevLinearPlant", "MaglevObserverController", "keep_gap", "", "y_op = 0.05"),
    ("MaglevPlant", "MaglevServoController", "keep_gap", "", ""),
    ("MaglevLinearPlant", "MaglevServoController", "keep_voltage",
     "consistent_operating_point = false", "e_op = 12.0"),
]


@pytest.mark.parametrize(("plant", "controller", "mode", "cparams", "dparams"), CASES)
def test_harness_and_reference_derive_the_same_parameters(tmp_path, plant, controller, mode,
                                                          cparams, dparams):
    """The two independent readers of [design] agree on every parameter it sets."""
    path = _rig(tmp_path, plant=plant, controller=controller, mode=mode,
                controller_params=cparams, design_params=dparams)
    scenario = load_scenario(path)
    force = {role: {**FMU_PARAMETERS[getattr(scenario, role).fmu],
                    **getattr(scenario, role).parameters} for role in ("plant", "controller")}
    derived = derive(scenario.design, plant_fmu=plant, plant=force["plant"],
                     controller_fmu=controller, controller=force["controller"], y_ref0=0.06)
    ref = load_reference_scenario(path)
    assert derived["controller.M"] == 0.25 and derived["controller.K"] == 0.008
    for key, value in derived.items():
        role, _, name = key.partition(".")
        assert getattr(ref, role).params[name] == value, key
    y, i, e = (ref.controller.params[n] for n in ("y_op", "i_op", "e_op"))
    if controller != "MaglevServoController" or "false" in cparams:
        assert abs(9.8 - 0.008 * i ** 2 / (0.25 * y ** 2)) < 1e-12 and e == 10.0 * i


@pytest.mark.parametrize(("cparams", "dparams", "match"), [
    ("i_op = 0.84", "", "i_op"),
    ("paper_matrices = true", "", "paper_matrices"),
    ("", "e_op = 8.0", "e_op"),
])
def test_both_readers_refuse_a_file_the_design_contradicts(tmp_path, fmu_dir, cparams, dparams,
                                                           match):
    path = _rig(tmp_path, controller_params=cparams, design_params=dparams)
    with pytest.raises(ScenarioError, match=match):
        load_reference_scenario(path)
    assert mbss(["run", str(path), "-o", str(tmp_path), "--fmu-dir", str(fmu_dir)]) == 2


def test_the_servo_designing_at_y_ref_refuses_keep_voltage(tmp_path):
    path = _rig(tmp_path, controller="MaglevServoController", mode="keep_voltage")
    with pytest.raises(ScenarioError, match="equilibrium of its y_ref"):
        load_reference_scenario(path)
    scenario = load_scenario(path)
    force = {**FMU_PARAMETERS["MaglevServoController"]}
    with pytest.raises(DesignError, match="equilibrium of its y_ref"):
        derive(scenario.design, plant_fmu="MaglevPlant", plant=FMU_PARAMETERS["MaglevPlant"],
               controller_fmu="MaglevServoController", controller=force, y_ref0=0.06)


def _run(capsys, *argv):
    code = mbss(["run", *argv])
    return code, capsys.readouterr()


def test_design_from_the_command_line_gives_plain_parameters(fmu_dir, tmp_path, capsys):
    code, out = _run(capsys, "nonlinear_lqr_keep_gap", "--set", "plant.M=0.25", "--set",
                     "plant.K=0.008", "--design", "keep_gap", "--stop", "10", "-o",
                     str(tmp_path), "--fmu-dir", str(fmu_dir))
    assert code == 0, out
    assert "controller.i_op = 1.05" in out.out and "controller.paper_matrices = False" in out.out
    assert "at y_op = 0.06 m, i_op = 1.05 A, e_op = 10.5 V" in out.out
    assert "warning" not in out.out


def test_design_and_a_contradicting_set_is_a_usage_error(fmu_dir, tmp_path, capsys):
    code, out = _run(capsys, "nonlinear_lqr_keep_gap", "--set", "controller.i_op=1.0",
                     "--design", "keep_gap", "-o", str(tmp_path), "--fmu-dir", str(fmu_dir))
    assert code == 2
    assert out.err.startswith("mbss: error: --set controller.i_op=1.0: --design keep_gap sets")


def test_a_point_that_is_no_equilibrium_and_an_idle_parameter_are_named(fmu_dir, tmp_path,
                                                                        capsys):
    code, out = _run(capsys, "linear_lqr", "--set", "plant.M=0.25", "--set",
                     "controller.i_op=1.0", "--stop", "0.1", "-o", str(tmp_path), "--fmu-dir",
                     str(fmu_dir))
    warnings = [line for line in out.out.splitlines() if line.startswith("warning:")]
    assert any("is not an equilibrium of the plant" in w and "= -4.089 m/s^2" in w
               for w in warnings), warnings
    assert any(w.endswith("plant.M = 0.25: no effect, because paper_matrices = true (the "
                          "linear plant then runs the paper's printed matrices (eq. 20))")
               for w in warnings), warnings
    assert any("i_op = 1 vs 0.8 A" in w for w in warnings), warnings


def test_no_expect_reports_what_the_expectation_would_say(fmu_dir, tmp_path, capsys):
    args = ("nonlinear_lqr_keep_gap", "--set", "plant.M=0.25", "--set", "plant.K=0.008",
            "--stop", "3", "-o", str(tmp_path), "--fmu-dir", str(fmu_dir))
    code, out = _run(capsys, *args)
    assert code == 1 and "expectation:    NOT met: y: expected to settle" in out.out
    code, out = _run(capsys, *args, "--no-expect")
    assert code == 0
    assert "expectation:    not applied (--no-expect); it would be NOT met: y: expected" in out.out
    assert "|e| beyond physical sanity: above 1000 V ([sanity] e_abs_max)" in out.out


def test_sanity_bounds_are_configurable(fmu_dir, tmp_path, capsys):
    text = (load_scenario("servo_keep_gap").path.read_text()
            + "\n[sanity]\ne_abs_max = 5.0\ny_max = 0.0605\n")
    path = tmp_path / "tight.toml"
    path.write_text(text)
    code, out = _run(capsys, str(path), "--stop", "2", "--no-expect", "-o", str(tmp_path),
                     "--fmu-dir", str(fmu_dir))
    assert code == 0
    assert "|e| beyond physical sanity: above 5 V ([sanity] e_abs_max)" in out.out
    assert "y beyond physical sanity: above 0.0605 m ([sanity] y_max) from t = 0 s" in out.out


def test_check_reports_the_expectation_and_no_expect_keeps_it_from_failing(fmu_dir, tmp_path,
                                                                          capsys):
    from reference.generate import main as generate

    args = ["--set", "plant.M=0.25", "--set", "plant.K=0.008"]
    assert generate(["nonlinear_state_feedback_keep_gap_saturation_lost", *args, "--out",
                     str(tmp_path)]) == 0
    capsys.readouterr()
    check = ["check", "nonlinear_state_feedback_keep_gap_saturation_lost", *args,
             "--references", str(tmp_path), "--fmu-dir", str(fmu_dir)]
    assert mbss(check) in (0, 1)
    first = capsys.readouterr().out
    assert "expectation nonlinear_state_feedback_keep_gap_saturation_lost: " in first
    code = mbss([*check, "--no-expect"])
    out = capsys.readouterr().out
    assert "not applied (--no-expect); it would be" in out
    assert code == (0 if "1 passed" in out else 1)


def test_a_design_in_the_scenario_is_made_for_each_runs_plant(fmu_dir, tmp_path):
    """--set plant.M redesigns a [design] scenario (as the reference generator's --set does)."""
    from harness.session import simulate

    scenario = load_scenario(_rig(tmp_path))
    r = simulate(scenario, {"plant.M": 0.3}, fmu_dir=fmu_dir, stop_time=0.01)
    c = r.parameters["controller"]
    assert c["M"] == 0.3 and c["i_op"] == pytest.approx(0.06 * math.sqrt(0.3 * 9.8 / 0.008))
    assert isinstance(scenario.design, Design)


def test_an_ssp_of_a_design_scenario_holds_the_plain_parameters(fmu_dir, tmp_path, capsys):
    import zipfile

    path = _rig(tmp_path)
    assert mbss(["ssp", str(path), "-o", str(tmp_path / "rig.ssp"), "--fmu-dir",
                 str(fmu_dir)]) == 0
    ssd = zipfile.ZipFile(tmp_path / "rig.ssp").read("SystemStructure.ssd").decode()
    controller = ssd[ssd.index('name="controller"'):]
    for name, value in (("i_op", "1.05"), ("e_op", "10.5"), ("M", "0.25"), ("K", "0.008")):
        assert f'<ssv:Parameter name="{name}">\n' in controller
        block = controller.split(f'<ssv:Parameter name="{name}">', 1)[1][:80]
        assert f'value="{value}"' in block, (name, block)
    assert '<ssv:Boolean value="false" />' in controller.split('"paper_matrices">', 1)[1][:80]


def test_check_with_design_prints_a_generator_command_that_works(fmu_dir, tmp_path, capsys,
                                                                 monkeypatch):
    """mbss check --design without a matching reference says how to make one; pasted, the
    generator makes it and the check against it passes."""
    import re
    import shlex

    from reference.generate import main as generate

    fmu_dir = Path(fmu_dir).resolve()
    monkeypatch.chdir(tmp_path)  # the hint's folders are relative to where the check ran
    text = load_scenario("nonlinear_lqr_keep_gap").path.read_text()
    Path("short.toml").write_text(text.replace("stop_time = 50.0", "stop_time = 1.0"))
    check = ["check", "short.toml", "--set", "plant.M=0.25", "--set", "plant.K=0.008",
             "--design", "keep_gap", "--no-expect", "--fmu-dir", str(fmu_dir)]
    assert generate(["short.toml", "--out", "refs"]) == 0
    assert mbss([*check, "--references", "refs"]) == 1
    line = next(p for p in capsys.readouterr().out.splitlines() if "overrides:" in p)
    make, again = re.findall(r"`([^`]+)`", line)
    argv = shlex.split(make)
    assert argv[:4] == ["python", "-m", "reference.generate", "short.toml"]
    assert "controller.i_op=1.05" in make and "controller.paper_matrices=false" in make
    assert generate(argv[3:]) == 0  # as pasted (the module's own main)
    capsys.readouterr()
    out = shlex.split(again)
    assert out[:2] == ["mbss", "check"]
    code = mbss(["check", *out[2:], "--no-expect", "--fmu-dir", str(fmu_dir)])
    assert code == 0, capsys.readouterr().out  # the expectation is about 50 s, not 1 s


def test_sweep_design_is_made_once_on_the_base_plant(fmu_dir, tmp_path, capsys):
    import json

    spec = tmp_path / "two.toml"
    spec.write_text('[sweep]\ndescription = "two starts"\nscenario = "nonlinear_lqr_keep_gap"\n'
                    'stop_time = 0.05\n[grid]\n"plant.y_start" = [0.065, 0.066]\n')
    out = tmp_path / "out"
    assert mbss(["sweep", str(spec), "--workers", "0", "--set", "plant.M=0.25", "--set",
                 "plant.K=0.008", "--design", "keep_gap", "-o", str(out), "--fmu-dir",
                 str(fmu_dir)]) == 0
    overrides = json.loads((out / "sweep.json").read_text())["overrides"]
    assert overrides["controller.M"] == 0.25 and overrides["controller.i_op"] == 1.05
    assert overrides["controller.paper_matrices"] is False


@pytest.mark.parametrize("seed", range(3))
def test_the_two_readers_agree_on_random_rigs(tmp_path, seed):
    """60 random rigs, designs and controllers: the parameters the harness derives are those
    the independent reference reader builds its controller and plant from, bit for bit."""
    rng = random.Random(seed)
    kinds = ["MaglevStateFeedback", "MaglevLQR", "MaglevObserverController",
             "MaglevServoController"]
    for k in range(20):
        controller, plant = rng.choice(kinds), rng.choice(["MaglevPlant", "MaglevLinearPlant"])
        mode = "keep_gap" if controller == "MaglevServoController" else \
            rng.choice(["keep_gap", "keep_voltage"])
        kept = {"keep_gap": f"y_op = {rng.uniform(0.01, 0.12)!r}",
                "keep_voltage": f"e_op = {rng.uniform(2.0, 30.0)!r}"}[mode]
        path = _rig(tmp_path, plant=plant, controller=controller, mode=mode,
                    M=rng.uniform(0.05, 1.0), K=rng.uniform(0.002, 0.05),
                    design_params=kept if controller != "MaglevServoController" else "",
                    name=f"rig{k}")
        scenario = load_scenario(path)
        force = {role: {**FMU_PARAMETERS[getattr(scenario, role).fmu],
                        **getattr(scenario, role).parameters} for role in ("plant", "controller")}
        derived = derive(scenario.design, plant_fmu=plant, plant=force["plant"],
                         controller_fmu=controller, controller=force["controller"], y_ref0=0.06)
        ref = load_reference_scenario(path)
        got = {f"{role}.{name}": getattr(ref, role).params[name]
               for role, _, name in (key.partition(".") for key in derived)}
        assert got == derived, (path.read_text(), got, derived)


def test_the_run_record_holds_the_parameters_the_design_set(fmu_dir, tmp_path):
    from harness.runs import run_scenario

    out = run_scenario(_rig(tmp_path), output_dir=tmp_path, stop_time=0.05, fmu_dir=fmu_dir,
                       expect=False)
    controller = out.record["parameters"]["controller"]
    assert controller["paper_matrices"] is False  # a Boolean: not read back, set by [design]
    assert (controller["M"], controller["i_op"], controller["e_op"]) == (0.25, 1.05, 10.5)


def test_both_readers_reject_a_bad_design_table_with_the_same_message(tmp_path):
    from harness.errors import ScenarioValueError

    path = _rig(tmp_path, mode="keep_current")
    with pytest.raises(ScenarioValueError) as harness_error:
        load_scenario(path)
    with pytest.raises(ScenarioError) as reference_error:
        load_reference_scenario(path)
    message = str(harness_error.value)
    assert message.startswith("design.operating_point: expected one of keep_gap, keep_voltage")
    assert message in str(reference_error.value)

