"""The independent reference generator (reference/): steppers, semantics, files, errors.

Fast (a few seconds): nothing here reruns a full 50 s nonlinear scenario.
"""

from __future__ import annotations

import hashlib
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
from fmpy.util import read_csv, write_csv

from reference import models, read_opt
from reference.errors import ScenarioError
from reference.generate import (
    GENERATOR_VERSION,
    SIZE_LIMIT,
    build_reference,
    evaluate_expect,
    main,
    render_files,
    with_horizon,
)
from reference.loops import simulate_continuous, simulate_sampled
from reference.opt import format_opt
from reference.scenario import load_scenario, parse_scenario
from reference.tolerance import LAST_BITS_ULPS, file_kind, last_bit_problems

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_DIR = ROOT / "harness" / "scenarios"
REFERENCE_DIR = ROOT / "reference"
SCENARIOS = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
PHYS = models.FMU_PARAMETERS["MaglevPlant"]


def scenario(*, plant="MaglevLinearPlant", controller="MaglevStateFeedback", stop=0.05,
             step=1e-3, algorithm="gauss-seidel", plant_params=None, ctrl_params=None, **extra):
    """A scenario dict following harness/CONTRACT.md's schema, parsed."""
    data = {"description": "test", "stop_time": stop, "step": step, "algorithm": algorithm,
            "plant": {"fmu": plant, "parameters": {"y_start": 0.065, **(plant_params or {})}},
            "controller": {"fmu": controller, "parameters": dict(ctrl_params or {})}, **extra}
    return parse_scenario(data, name="test")


def first_difference(a: np.ndarray, b: np.ndarray) -> int:
    """Index of the first row in which any column of two structured arrays differs."""
    differs = np.zeros(len(a), dtype=bool)
    for name in a.dtype.names:
        differs |= a[name] != b[name]
    return int(np.argmax(differs)) if differs.any() else -1


# -- designs and steppers ----------------------------------------------------------------------

def test_gains_match_the_contract():
    sf = scenario().controller
    obs = scenario(controller="MaglevObserverController").controller
    lqr = scenario(controller="MaglevLQR").controller
    np.testing.assert_allclose(sf.K, [4268.07, 242.60, -281.67], atol=0.006)
    np.testing.assert_allclose(obs.G, [-33.8, -605.73, 28.32], atol=0.006)
    np.testing.assert_allclose(lqr.K, [4095.9, 238.0, -286.9], atol=0.06)


@pytest.mark.parametrize("paper_matrices", [True, False])
def test_zoh_step_equals_solve_ivp_of_the_held_input_ode(paper_matrices):
    p = {**models.FMU_PARAMETERS["MaglevLinearPlant"], "paper_matrices": paper_matrices,
         "i_op": 0.84, "e_op": 8.4}
    A, B = models.plant_matrices(p)
    h, dx, du = 1e-3, np.array([0.004, -0.03, 0.05]), 1.7
    Ad, Bd = models.zoh(A, B, h)
    sol = scipy.integrate.solve_ivp(lambda t, x: A @ x + B[:, 0] * du, (0, h), dx,
                                    method="DOP853", rtol=3e-14, atol=1e-18)
    np.testing.assert_allclose(Ad @ dx + Bd[:, 0] * du, sol.y[:, -1], rtol=1e-12, atol=0)


def test_observer_zoh_equals_solve_ivp():
    ctrl = scenario(controller="MaglevObserverController").controller
    A, B = models.plant_matrices(ctrl.params)
    Ao = A + np.outer(ctrl.G, models.C_OUT.ravel())
    z, du, dy, h = np.array([0.002, 0.01, -0.03]), -2.0, 0.003, 1e-3
    sol = scipy.integrate.solve_ivp(lambda t, w: Ao @ w + B[:, 0] * du - ctrl.G * dy, (0, h), z,
                                    method="DOP853", rtol=3e-14, atol=1e-18)
    np.testing.assert_allclose(ctrl.step(z, 8.0 + du, [0.06 + dy]), sol.y[:, -1], rtol=1e-12)


@pytest.mark.parametrize("x, e", [([0.065, 0.0, 0.8], 29.4), ([0.12, 0.3, 1.7], -40.0),
                                  ([0.01, -2.0, 3.0], 1000.0)])
def test_nonlinear_interval_dop853_agrees_with_radau(x, e):
    f = models.maglev_rhs(PHYS)
    dop = models.advance_nonlinear(f, np.array(x), e, 1e-3)
    radau = models.advance_nonlinear(f, np.array(x), e, 1e-3, method="Radau", rtol=1e-13,
                                     atol=1e-16)
    np.testing.assert_allclose(dop, radau, rtol=1e-10, atol=0)


def test_contact_interval_holds_the_ball_and_follows_the_current_ode():
    f, p, h, e = models.maglev_rhs(PHYS), PHYS, 1e-3, 20.0
    x0 = np.array([0.0056, -1.0, 2.0])  # reaches y_min = 0.005 after about 0.6 ms
    x1, contact = models.advance_with_contact(f, x0, e, h, p)
    assert contact and x1[0] == p["y_min"] and x1[1] == 0.0

    def face(t, s):
        return s[0] - p["y_min"]

    face.terminal = True
    sol = scipy.integrate.solve_ivp(lambda t, s: f(t, s, e), (0, h), x0, method="Radau",
                                    rtol=1e-13, atol=1e-16, events=face)
    tau, i_hit = sol.t_events[0][0], sol.y_events[0][0][2]
    held = scipy.integrate.solve_ivp(lambda t, i: (p["y_min"] / p["L"]) * (e - p["R"] * i),
                                     (tau, h), [i_hit], method="DOP853", rtol=1e-13, atol=1e-16)
    assert x1[2] == pytest.approx(held.y[0, -1], rel=1e-10)


# -- sampled-data semantics --------------------------------------------------------------------

@pytest.mark.parametrize("controller", ["MaglevStateFeedback", "MaglevLQR"])
def test_jacobi_delays_feedthrough_controllers_by_one_step(controller):
    gs = simulate_sampled(scenario(controller=controller)).data
    jac = simulate_sampled(scenario(controller=controller, algorithm="jacobi")).data
    assert first_difference(gs, jac) == 1
    assert jac["e"][1] == gs["e"][0]  # e_1 = f(x_0)
    assert jac["y"][1] == gs["y"][1] and jac["y"][2] != gs["y"][2]
    sc = scenario(controller=controller)
    law = [sc.controller.output(None, np.array([r["y"], r["v"], r["i"]]))[0] for r in jac]
    np.testing.assert_array_equal(jac["e"][1:], law[:-1])  # e_k = f(x_{k-1}), also at t_N


def test_jacobi_equals_gauss_seidel_for_the_observer():
    kw = {"controller": "MaglevObserverController", "plant": "MaglevPlant"}
    gs = simulate_sampled(scenario(**kw)).data
    jac = simulate_sampled(scenario(algorithm="jacobi", **kw)).data
    assert first_difference(gs, jac) == -1


def test_grid_final_row_and_bound_rule():
    with pytest.raises(ScenarioError, match=r"step: expected \(stop_time - start_time\) to be a "
                       r"whole number of steps in test, got 10\.5\d* steps"):
        scenario(stop=0.0105, step=0.001)  # the grid must end at stop_time, as in the harness
    run = simulate_sampled(scenario(stop=0.010, step=0.001))
    assert len(run.data) == 11 and run.status == "ok"  # N = 10 steps, 11 rows
    np.testing.assert_array_equal(run.data["time"], np.arange(11) * 0.001)
    bound = scenario(plant="MaglevPlant", stop=2.0, bounds={"y_max": 0.07},
                     ctrl_params={"i_op": 0.84, "e_op": 8.4, "paper_matrices": False,
                                  "limit_voltage": True, "e_min": 0.0, "e_max": 15.0})
    run = simulate_sampled(bound)
    assert run.status == "bound" and run.data["y"][-1] > 0.07 >= run.data["y"][-2]


@pytest.mark.parametrize("plant", ["MaglevLinearPlant", "MaglevPlant"])
def test_continuous_gap_is_first_order_in_h(plant):
    gaps = []
    for h in (0.002, 0.001, 0.0005):
        run = simulate_sampled(scenario(plant=plant, stop=1.0, step=h)).data
        ct = simulate_continuous(scenario(plant=plant, stop=1.0, step=h), run["time"])
        gaps.append(np.max(np.abs(run["y"] - ct["y"])))
    ratios = [gaps[0] / gaps[1], gaps[1] / gaps[2]]
    assert gaps[1] > 1e-7  # O(h), far above the integration error
    assert all(1.8 < r < 2.2 for r in ratios), (gaps, ratios)


# -- files ----------------------------------------------------------------------------------------

def test_opt_round_trips_through_read_opt(tmp_path):
    reference = build_reference(with_horizon(load_scenario(SCENARIO_DIR /
                                                           "linear_observer.toml"), 0.2))
    fields = reference.opt_fields()
    path = tmp_path / "x_ref.opt"
    path.write_text(format_opt(fields))
    assert read_opt(path) == fields
    assert path.read_text().startswith("StartTime, 0.0\nStopTime, 0.2\nStepSize, 0.001\n")


def test_read_opt_names_the_bad_line(tmp_path):
    path = tmp_path / "bad.opt"
    path.write_text("StartTime, 0.0\nStride 10\n")
    with pytest.raises(ValueError, match=r"bad.opt:2: expected 'Key, value'"):
        read_opt(path)


@pytest.mark.parametrize("name", SCENARIOS)
def test_stored_reference_is_up_to_date_with_its_scenario(name):
    opt = read_opt(REFERENCE_DIR / f"{name}_ref.opt")
    sha = hashlib.sha256((SCENARIO_DIR / f"{name}.toml").read_bytes()).hexdigest()
    assert opt["ScenarioSha256"] == sha, f"{name}: stale, run python -m reference.generate {name}"
    assert opt["Generator"] == GENERATOR_VERSION
    for kind in ("ref", "ct"):
        path = REFERENCE_DIR / f"{name}_{kind}.csv"
        assert path.stat().st_size < SIZE_LIMIT
        data = read_csv(path)
        assert list(data.dtype.names[1:]) == opt["Signals"] and len(data) == opt["Rows"]
        assert data["time"][0] == opt["StartTime"] and data["time"][-1] == opt["EndTime"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_stored_reference_meets_the_scenario_expectation(name):
    """The [expect] table of every scenario holds on its reference (final rows as stored)."""
    from reference.generate import Reference

    sc = load_scenario(SCENARIO_DIR / f"{name}.toml")
    opt = read_opt(REFERENCE_DIR / f"{name}_ref.opt")
    ref = read_csv(REFERENCE_DIR / f"{name}_ref.csv")
    reference = Reference(sc, ref, ref, opt["Status"], opt["Steps"], opt["Stride"])
    assert evaluate_expect(reference) == []


@pytest.mark.parametrize("name, rows", [("linear_state_feedback", 300), ("linear_observer", 300),
                                        ("nonlinear_state_feedback", 200),
                                        ("nonlinear_observer_nominal_08", 30)])
def test_rerun_on_a_shorter_horizon_reproduces_the_stored_rows(name, rows):
    """Within the last bits of reference.tolerance: the files were written on another machine
    (tests/test_last_bits.py: nudged files still pass, a 1e-12 edit does not)."""
    opt = read_opt(REFERENCE_DIR / f"{name}_ref.opt")
    stored = read_csv(REFERENCE_DIR / f"{name}_ref.csv")
    rows = min(rows, len(stored))
    sc = load_scenario(SCENARIO_DIR / f"{name}.toml")
    stop = float(stored["time"][rows - 1])
    run = simulate_sampled(with_horizon(sc, stop)).data[:: opt["Stride"]][:rows]
    np.testing.assert_array_equal(run["time"], stored["time"][:rows])  # t0 + k h: exact
    assert last_bit_problems(stored[:rows], run, file_kind(opt["Plant"], "_ref.csv")) == []


def test_check_only_reports_up_to_date_and_stale(tmp_path, capsys):
    name = "nonlinear_observer_nominal_08"  # 29 steps: the quickest scenario
    assert main(["--check-only", name]) == 0
    assert f"{name}: up to date (last bits" in capsys.readouterr().out
    for fname in (f"{name}_ref.csv", f"{name}_ct.csv", f"{name}_ref.opt"):
        shutil.copy(REFERENCE_DIR / fname, tmp_path / fname)
    csv = tmp_path / f"{name}_ref.csv"
    data = read_csv(csv)
    # twice the allowance of a solve_ivp reference (a 1e-12 edit: tests/test_last_bits.py)
    data["y"][5] += 2 * LAST_BITS_ULPS["stepwise"] * np.spacing(np.ptp(data["y"]))
    write_csv(csv, data)
    assert main(["--check-only", "--out-dir", str(tmp_path), name]) == 1
    assert f"STALE {name}_ref.csv: y deviates" in capsys.readouterr().out


def test_generation_is_deterministic_and_writes_nothing_else(tmp_path):
    name = "nonlinear_observer_nominal_08"
    assert main(["--out-dir", str(tmp_path), name]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"{name}_ref.csv", f"{name}_ct.csv", f"{name}_ref.opt"])
    fresh = render_files(build_reference(load_scenario(SCENARIO_DIR / f"{name}.toml")))
    for fname, content in fresh.items():
        assert (tmp_path / fname).read_bytes() == content


# -- bad input ----------------------------------------------------------------------------------

@pytest.mark.parametrize("change, match", [
    ({"algorithm": "gauss"}, r"^scenario 'bad': algorithm: expected one of gauss-seidel, jacobi "
                             r"in bad, got 'gauss'$"),
    ({"plant": {"fmu": "MaglevPlantX"}}, r"\[plant\] fmu 'MaglevPlantX' is unknown"),
    ({"controller": {"fmu": "PID"}}, r"\[controller\] fmu 'PID' is unknown"),
    ({"controller": {"fmu": "MaglevLQR", "parameters": {"q1": -5.0}}},
     r"'q1' is not a parameter of MaglevLQR"),
    ({"controller": {"fmu": "MaglevLQR", "parameters": {"Ru": 0.0}}}, r"Ru must be > 0"),
    ({"connections": {"controller.y": "plant.e"}}, r"controller.y = 'plant.e' is not supported"),
    ({"stop": 1.0}, r"^scenario 'bad': stop: unknown key in bad \(the top level\); did you "
                    r"mean 'step'\?"),
    ({"step": "1ms"}, r"^scenario 'bad': step: expected a number in bad, got str '1ms'"),
])
def test_bad_scenario_input_names_the_offender(change, match):
    data = {"description": "bad", "stop_time": 1.0, "step": 1e-3,
            "plant": {"fmu": "MaglevPlant"}, "controller": {"fmu": "MaglevStateFeedback"},
            **change}
    with pytest.raises(ScenarioError, match=match):
        parse_scenario(data, name="bad")


def test_unknown_scenario_name_is_an_error(capsys):
    assert main(["no_such_scenario"]) == 2
    assert "scenario 'no_such_scenario'" in capsys.readouterr().err


@pytest.mark.parametrize("fname, text, problem", [
    ("_ref.opt", "StartTime, 0.0\nStride 10\n", r"_ref\.opt: .*_ref\.opt:2: expected 'Key, value'"),
    ("_ref.opt", None, r"_ref\.opt: .*: Status 'completed' is not one of ok, bound, contact"),
    ("_ref.csv", '"time","y"\n', r"_ref\.csv: does not read as a CSV"),
])
def test_check_only_reports_a_broken_stored_file_as_stale(tmp_path, capsys, fname, text, problem):
    name = "nonlinear_observer_nominal_08"
    for kind in ("_ref.csv", "_ct.csv", "_ref.opt"):
        shutil.copy(REFERENCE_DIR / f"{name}{kind}", tmp_path / f"{name}{kind}")
    target = tmp_path / f"{name}{fname}"
    target.write_text(text if text is not None else
                      target.read_text().replace("Status, contact", "Status, completed"))
    assert main(["--check-only", "--out-dir", str(tmp_path), name]) == 1
    out = capsys.readouterr().out
    assert re.search(rf"STALE {name}{problem}", out), out


def test_read_opt_raises_a_typed_error_for_a_missing_key_or_file(tmp_path):
    from reference.errors import SidecarError

    path = tmp_path / "x_ref.opt"
    text = (REFERENCE_DIR / "linear_lqr_ref.opt").read_text()
    path.write_text(text.replace("\ntol.e, ", "\ntolerance.e, "))
    with pytest.raises(SidecarError, match=r"x_ref\.opt: missing tol\.e; regenerate"):
        read_opt(path)
    with pytest.raises(SidecarError, match=r"nothing_ref\.opt: cannot read the sidecar"):
        read_opt(tmp_path / "nothing_ref.opt")
