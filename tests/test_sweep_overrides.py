"""``mbss sweep --set role.name=value``: base overrides of the sweep's scenario, under each
point's own values, checked before any point runs, part of what identifies the sweep."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from harness.cli import main
from harness.errors import ScenarioTypeError, UnknownParameterError
from harness.scenario import SCENARIO_DIR
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.spec import parse_spec

SCENARIO = "nonlinear_state_feedback_keep_gap"
SKIP = {"wall_s"}  # the only column that may differ between two runs of the same point


def _spec(scenario: str) -> dict:
    return {"sweep": {"scenario": scenario, "stop_time": 0.5, "y_max": 0.5},
            "grid": {"plant.y_start": [0.058, 0.064]}}


def _cells(folder: Path) -> list[dict[str, str]]:
    with (folder / "results.csv").open(newline="") as f:
        return [{k: v for k, v in row.items() if k not in SKIP} for row in csv.DictReader(f)]


def _spec_file(tmp_path: Path) -> Path:
    path = tmp_path / "two.toml"
    path.write_text(f'[sweep]\nscenario = "{SCENARIO}"\nstop_time = 0.5\ny_max = 0.5\n'
                    '[grid]\n"plant.y_start" = [0.058, 0.064]\n')
    return path


def test_an_override_gives_the_results_of_the_same_value_in_the_scenario(tmp_path, fmu_dir):
    # the scenario file with M = 0.23 written into its plant table
    text = (SCENARIO_DIR / f"{SCENARIO}.toml").read_text()
    own = tmp_path / "heavier.toml"
    own.write_text(text.replace("[plant.parameters]\n", "[plant.parameters]\nM = 0.23\n"))
    options = SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False)
    run_sweep(parse_spec(_spec(str(own)), name="file"), tmp_path / "file", options=options)
    run_sweep(parse_spec(_spec(SCENARIO), name="set"), tmp_path / "set",
              options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False,
                                   overrides={"plant.M": 0.23}))
    run_sweep(parse_spec(_spec(SCENARIO), name="plain"), tmp_path / "plain", options=options)
    overridden = _cells(tmp_path / "set")
    assert overridden == _cells(tmp_path / "file")
    assert overridden != _cells(tmp_path / "plain")  # the override took effect
    manifest = json.loads((tmp_path / "set" / "sweep.json").read_text())
    assert manifest["overrides"] == {"plant.M": 0.23}


def test_a_points_own_value_wins_over_the_override(tmp_path, fmu_dir):
    options = SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False)
    run_sweep(parse_spec(_spec(SCENARIO), name="a"), tmp_path / "a", options=options)
    run_sweep(parse_spec(_spec(SCENARIO), name="b"), tmp_path / "b",
              options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False,
                                   overrides={"plant.y_start": 0.07}))
    assert _cells(tmp_path / "a") == _cells(tmp_path / "b")


def test_an_override_is_typed_and_checked_like_a_varied_parameter(tmp_path, fmu_dir):
    spec = parse_spec(_spec(SCENARIO), name="t")
    for overrides, error, match in (
            ({"plant.Mass": 0.2}, UnknownParameterError,
             r"plant\.Mass: 'Mass' is not a settable parameter of MaglevPlant"),
            ({"controller.paper_matrices": 0.5}, ScenarioTypeError,
             r"controller\.paper_matrices: expected a Boolean value")):
        with pytest.raises(error, match=match):
            run_sweep(spec, tmp_path / "t", options=SweepOptions(
                workers=0, fmu_dir=fmu_dir, progress=False, overrides=overrides))
        assert not (tmp_path / "t").exists()  # refused before any point ran


def test_cli_unknown_override_is_exit_2_before_any_point(tmp_path, fmu_dir, capsys):
    out = tmp_path / "o"
    code = main(["sweep", str(_spec_file(tmp_path)), "-o", str(out), "--workers", "0",
                 "--fmu-dir", str(fmu_dir), "--set", "controller.p9=-3"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("mbss: error: controller.p9")
    assert not (out / "results.csv").exists()


def test_cli_resume_with_other_overrides_is_refused(tmp_path, fmu_dir, capsys):
    out = tmp_path / "o"
    argv = ["sweep", str(_spec_file(tmp_path)), "-o", str(out), "--workers", "0",
            "--fmu-dir", str(fmu_dir)]
    assert main(argv + ["--set", "controller.p1=-4"]) == 0
    capsys.readouterr()
    assert main(argv + ["--set", "controller.p1=-4", "--resume"]) == 0
    assert "resumed: 2 of 2 points reused" in capsys.readouterr().out
    for other in (["--set", "controller.p1=-6"], []):
        code = main(argv + other + ["--resume"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, err
        assert "made with --set controller.p1=-4.0" in err[0]
