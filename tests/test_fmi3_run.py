"""The harness runs the FMI 3.0 editions of the FMUs: the same traces as FMI 2.0, the same checks.

* every shipped scenario (the paper's six, the keep-gap/voltage variants, the servo scenarios
  with their ``[inputs]``) gives the same trace under FMI 3 as under FMI 2 to 1e-12 of each
  signal's range, the same status and rows, and passes the reference check (the same CSVs);
* ``mbss check --fmi-version 3`` and ``mbss run --fmi-version 3`` on the command line;
* a Session of FMI 3 FMUs: runs with overrides (and a failed run between them) equal fresh runs;
* the sweep engine in process runs FMI 3 points (the numbers of the FMI 2 points);
* a bad ``fmi_version`` and a missing FMI 3 FMU are typed errors that say what was expected.

The FMI 3 FMUs are ``<FMU folder>/fmi3/<Name>.fmu`` (``$MBSS_FMU_DIR/fmi3/`` when it is set);
the tests that run them skip, saying so, when they are not built.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from harness.check import check_result, format_table
from harness.cli import main
from harness.errors import FMUNotFoundError, ScenarioTypeError, ScenarioValueError
from harness.fmi3_compare import TOLERANCE, compare_results, markdown
from harness.registry import FMU_NAMES
from harness.scenario import SCENARIO_DIR, load_scenario, scenario_names
from harness.session import Session, simulate
from reference.errors import ScenarioError
from reference.scenario import parse_scenario

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

STOP = 2.0  # the Session tests' runs (the grid and loop of the 50 s ones)
# Overrides of the runs of one session, the one that must fail (a design error) last but one:
# the runs after it, and the scenario as it is again at the end, must not see any of it.
POLES = (
    {},
    {"controller.p1": -4.0, "controller.p2": -9.0, "plant.y_start": 0.062},
    {"plant.y_start": 0.07, "plant.v_start": -0.01, "controller.p3": -25},
    {"controller.p1": -5.0, "controller.p2": -5.0, "controller.p3": -5.0},  # repeated poles
    {},
)
SESSION_RUNS = {
    "linear_state_feedback": POLES,
    "nonlinear_observer": POLES,
    "servo_setpoint_steps": ({}, {"controller.Q1": 2e7, "plant.y_start": 0.062},
                             {"plant.M": 0.21}, {"controller.Ru": -1.0}, {}),  # Ru <= 0
}


@pytest.fixture(scope="session")
def fmi3_dir(fmu_dir) -> Path:
    """The FMU folder, with every FMU's FMI 3.0 edition in its fmi3/ (else the test skips)."""
    missing = [n for n in FMU_NAMES if not (fmu_dir / "fmi3" / f"{n}.fmu").is_file()]
    if missing:
        pytest.skip(f"the FMI 3.0 FMUs are not built in {fmu_dir / 'fmi3'} (missing "
                    f"{', '.join(missing)}): build them with python build_fmu.py --dest DIR")
    return fmu_dir


@pytest.fixture(scope="session")
def fmi3_run(fmi3_dir):
    """``fmi3_run(name)``: the FMI 3 SimulationResult of a shipped scenario, once per session."""
    cache = {}

    def run(name: str):
        if name not in cache:
            cache[name] = simulate(load_scenario(name).with_overrides(fmi_version=3),
                                   fmu_dir=fmi3_dir)
        return cache[name]

    return run


def same_run(a, b) -> None:
    """Bit for bit: the trace, status, message, log and the parameters read back."""
    assert a.array.dtype == b.array.dtype
    assert a.array.tobytes() == b.array.tobytes()
    assert (a.status, a.message, a.log) == (b.status, b.message, b.log)
    assert a.parameters == b.parameters


# -- the same traces, the same references -------------------------------------------------------


@pytest.mark.parametrize("name", scenario_names())
@pytest.mark.slow
def test_every_scenario_gives_the_fmi2_trace_under_fmi3(name, harness_run, fmi3_run):
    fmi2, fmi3 = harness_run(name), fmi3_run(name)
    diff = compare_results(fmi2, fmi3)
    assert fmi3.array.dtype == fmi2.array.dtype
    assert diff.rows[0] == diff.rows[1] and diff.statuses[0] == diff.statuses[1], diff
    assert diff.max_rel <= TOLERANCE, markdown([diff])
    assert diff.same


@pytest.mark.parametrize("name", scenario_names())
@pytest.mark.slow
def test_every_fmi3_trace_passes_the_reference_check(name, fmi3_run):
    scenario = load_scenario(name).with_overrides(fmi_version=3)
    check = check_result(fmi3_run(name), scenario=scenario)
    assert check.passed, format_table([check])


def test_the_comparison_sees_a_difference(harness_run):
    """compare_results is no rubber stamp: a trace off by 1e-9 of a range, a flipped
    Boolean, a shorter trace all fail."""
    fmi2 = harness_run("linear_state_feedback")
    array = fmi2.array.copy()
    array["y"][100] += 1e-9 * (fmi2["y"].max() - fmi2["y"].min())
    off = compare_results(fmi2, dataclasses.replace(fmi2, array=array))
    assert off.signal == "y" and not off.same and not off.identical
    assert off.max_rel == pytest.approx(1e-9, rel=1e-3)
    array = fmi2.array.copy()
    array["contact"][5] = not array["contact"][5]
    assert not compare_results(fmi2, dataclasses.replace(fmi2, array=array)).same
    assert not compare_results(fmi2, dataclasses.replace(fmi2, array=fmi2.array[:-1])).same
    assert compare_results(fmi2, fmi2).identical


@pytest.mark.slow
def test_mbss_check_fmi_version_3_passes(fmi3_dir, capsys):
    code = main(["check", "--fmi-version", "3", "linear_lqr", "servo_setpoint_steps",
                 "--fmu-dir", str(fmi3_dir)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.strip().endswith("2 passed, 0 failed")


def test_mbss_run_fmi_version_3_records_the_fmi3_fmus(fmi3_dir, tmp_path, capsys):
    args = ["run", "linear_observer", "--stop", "0.5", "-o", str(tmp_path),
            "--fmu-dir", str(fmi3_dir)]
    # 0.5 s is too short for the scenario's expectation: both runs exit 1, having written
    codes = (main([*args, "--fmi-version", "3"]), main(args))
    assert codes == (1, 1), capsys.readouterr()
    capsys.readouterr()
    records = {json.loads(p.read_text())["fmi_version"]: p for p in tmp_path.glob("*.json")}
    assert set(records) == {2, 3}  # two runs, two stems: the FMI version is a change
    fmi3 = json.loads(records[3].read_text())
    # the sidecar's changes are what the output name hashes: the FMI version is one of them
    assert fmi3["changes"] == {"stop_time": 0.5, "fmi_version": 3}
    assert json.loads(records[2].read_text())["changes"] == {"stop_time": 0.5}
    for role in ("plant", "controller"):
        assert Path(fmi3["fmus"][role]["file"]).parent.name == "fmi3"
    traces = [np.genfromtxt(p.with_suffix(".csv"), delimiter=",", names=True)
              for p in (records[2], records[3])]
    for name in traces[0].dtype.names:
        scale = np.ptp(traces[0][name]) or 1.0
        assert np.max(np.abs(traces[0][name] - traces[1][name])) <= TOLERANCE * scale, name


# -- a Session of FMI 3 FMUs ------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(SESSION_RUNS))
def test_session_runs_equal_fresh_fmi3_runs(name, fmi3_dir):
    """Reset (fmi3Reset) between runs: each run is the fresh run of its overrides, also after
    a run that failed (a design error the FMU logs: status error, its message captured)."""
    base = load_scenario(name).with_overrides(stop_time=STOP, fmi_version=3)
    sets = SESSION_RUNS[name]
    with Session(base, fmu_dir=fmi3_dir) as session:
        runs = [session.run(overrides) for overrides in sets]
    for overrides, run in zip(sets, runs, strict=True):
        with Session(base, fmu_dir=fmi3_dir) as fresh:
            same_run(run, fresh.run(overrides))
    # (the nonlinear observer loop may end on the magnet face: status contact, not an error)
    assert [r.status == "error" for r in runs] == [False, False, False, True, False]
    assert "logged an error" in runs[-2].message and "[ERROR]" in " ".join(runs[-2].log)
    same_run(runs[0], runs[-1])


def test_an_fmi3_session_is_the_fmi2_session_of_the_same_runs(fmu_dir, fmi3_dir):
    base = load_scenario("linear_lqr").with_overrides(stop_time=STOP)
    overrides = {"controller.Q1": 16.0, "plant.y_start": 0.065}
    with Session(base, fmu_dir=fmu_dir) as s2, \
            Session(base.with_overrides(fmi_version=3), fmu_dir=fmi3_dir) as s3:
        for algorithm in ("gauss-seidel", "jacobi"):
            diff = compare_results(s2.run(overrides, algorithm=algorithm),
                                   s3.run(overrides, algorithm=algorithm))
            assert diff.same, markdown([diff])


# -- the sweep engine --------------------------------------------------------------------------


def test_the_sweep_engine_runs_fmi3_points_in_process(fmi3_dir, tmp_path):
    from harness.sweep.engine import SweepOptions, run_sweep
    from harness.sweep.spec import parse_spec
    from harness.sweep.store import read_results

    text = (SCENARIO_DIR / "nonlinear_state_feedback_keep_gap.toml").read_text()
    files = {}
    for version in (2, 3):
        files[version] = tmp_path / f"keep_gap_fmi{version}.toml"
        files[version].write_text(f"fmi_version = {version}\n{text}")
    rows = {}
    for version, path in files.items():
        spec = parse_spec({"sweep": {"scenario": str(path), "stop_time": 0.5},
                           "grid": {"plant.y_start": [0.058, 0.066],
                                    "algorithm": ["gauss-seidel", "jacobi"]}},
                          name=f"fmi{version}")
        outcome = run_sweep(spec, tmp_path / f"out{version}",
                            options=SweepOptions(workers=0, fmu_dir=fmi3_dir, progress=False))
        assert outcome.ran == 4 and outcome.statuses == {"ok": 4}, outcome.summary_line()
        rows[version] = read_results(tmp_path / f"out{version}")
    assert list(rows[2].columns) == list(rows[3].columns)
    for name in rows[2].columns:
        if name == "wall_s":  # the only column that may differ between runs of a point
            continue
        a, b = rows[2][name].to_numpy(), rows[3][name].to_numpy()
        if a.dtype.kind == "f":
            assert np.allclose(a, b, rtol=1e-12, atol=0.0, equal_nan=True), name
        else:
            assert list(a) == list(b), name


# -- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("line", "error", "match"), [
    ("fmi_version = 4", ScenarioValueError, r"^fmi_version: expected one of 2, 3 in .*got 4"),
    ("fmi_version = 2.0", ScenarioTypeError, r"^fmi_version: expected an integer in .*got float"),
    ('fmi_version = "3"', ScenarioTypeError, r"^fmi_version: expected an integer"),
    ("fmi_version = true", ScenarioTypeError, r"^fmi_version: expected an integer"),
])
def test_a_bad_fmi_version_is_refused_by_both_readers(tmp_path, line, error, match):
    path = tmp_path / "bad.toml"
    path.write_text(f"{line}\n{(SCENARIO_DIR / 'linear_lqr.toml').read_text()}")
    with pytest.raises(error, match=match) as harness_error:
        load_scenario(path)
    with pytest.raises(ScenarioError) as reference_error:
        parse_scenario(tomllib.loads(path.read_text()), name="bad", source=str(path))
    assert str(harness_error.value) in str(reference_error.value)  # the same words


def test_both_readers_record_the_fmi_version(tmp_path):
    path = tmp_path / "three.toml"
    path.write_text(f"fmi_version = 3\n{(SCENARIO_DIR / 'linear_lqr.toml').read_text()}")
    assert load_scenario(path).fmi_version == 3
    assert parse_scenario(tomllib.loads(path.read_text()), name="three").fmi_version == 3
    assert load_scenario("linear_lqr").fmi_version == 2  # the default


@pytest.mark.parametrize("version", [1, 4, True, "3"])
def test_a_bad_fmi_version_setting_is_refused(version):
    with pytest.raises(ScenarioValueError, match=r"^fmi_version: expected one of 2, 3"):
        load_scenario("linear_lqr").with_overrides(fmi_version=version)


@pytest.mark.parametrize("value", ["4", "x"])
def test_the_cli_refuses_a_bad_fmi_version_in_one_line(value, capsys):
    assert main(["run", "linear_lqr", "--fmi-version", value]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("mbss: error: ")
    assert "fmi_version: expected one of 2, 3" in err or "--fmi-version" in err


def test_a_missing_fmi3_fmu_says_how_to_build_it(tmp_path):
    scenario = load_scenario("linear_lqr").with_overrides(fmi_version=3)
    with pytest.raises(FMUNotFoundError, match=r"^MaglevLinearPlant: no FMU file .*fmi3"
                                               r".*build it with `mbss build --dest DIR`"):
        Session(scenario, fmu_dir=tmp_path)


def test_an_fmi2_file_is_not_run_as_fmi3(built_fmus):
    scenario = load_scenario("linear_lqr").with_overrides(fmi_version=3)
    with pytest.raises(ScenarioValueError, match=r"^fmi_version: .* is an FMI 2.0 FMU; "
                                                  r"expected an FMI 3.0 FMU"):
        Session(scenario, fmu_paths=built_fmus)


def test_a_session_refuses_an_fmi_version_it_has_no_instance_for():
    scenario = dataclasses.replace(load_scenario("linear_lqr"), fmi_version=4)  # unchecked
    with pytest.raises(ScenarioValueError, match=r"^fmi_version: expected one of 2, 3, got 4"):
        Session(scenario)
