"""``--engine`` on mbss run / check / sweep: the engine that ran is recorded, the numbers are the
same as the other engine's."""

from __future__ import annotations

import csv
import json

from harness.check import run_and_check
from harness.cli import main
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.spec import parse_spec

SCENARIO = "linear_state_feedback"


def test_run_records_the_engine_in_its_sidecar(tmp_path, fmu_dir, capsys):
    traces = {}
    for engine in ("python", "compiled"):
        out = tmp_path / engine
        main(["run", SCENARIO, "--stop", "0.2", "--engine", engine, "-o", str(out),
              "--fmu-dir", str(fmu_dir)])
        (sidecar,) = out.glob("*.json")
        assert json.loads(sidecar.read_text())["result"]["engine"] == engine
        traces[engine] = sidecar.with_suffix(".csv").read_bytes()
    assert traces["python"] == traces["compiled"]
    capsys.readouterr()


def test_a_bad_engine_is_one_error_line(fmu_dir, capsys):
    assert main(["check", SCENARIO, "--engine", "cython", "--fmu-dir", str(fmu_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["mbss: error: mbss check: argument --engine: invalid choice: 'cython' "
                   "(choose from 'compiled', 'python', 'auto')"]


def test_check_runs_the_engine_asked_for(fmu_dir):
    (python,), (compiled,) = (run_and_check([SCENARIO], fmu_dir=fmu_dir, workers=1,
                                            engine=engine) for engine in ("python", "compiled"))
    assert (python.result.engine, compiled.result.engine) == ("python", "compiled")
    assert python.result.array.tobytes() == compiled.result.array.tobytes()
    assert compiled.check.passed


def test_a_sweep_gives_the_same_rows_on_either_engine(tmp_path, fmu_dir):
    spec = {"sweep": {"scenario": "nonlinear_state_feedback_keep_gap", "stop_time": 0.3,
                      "y_max": 0.5},
            "grid": {"plant.y_start": [0.058, 0.07], "algorithm": ["gauss-seidel", "jacobi"]}}
    rows = {}
    for engine in ("python", "compiled"):
        run_sweep(parse_spec(spec, name="engines"), tmp_path / engine,
                  options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False,
                                       engine=engine))
        with (tmp_path / engine / "results.csv").open(newline="") as f:
            rows[engine] = [{k: v for k, v in r.items() if k != "wall_s"}
                            for r in csv.DictReader(f)]
    assert len(rows["python"]) == 4
    assert rows["python"] == rows["compiled"]
