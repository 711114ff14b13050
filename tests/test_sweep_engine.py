"""The sweep engine on Dask: the numbers of the points run one by one, resumable after a kill,
failures as rows, a worker that dies retried once, a separately started cluster.

Clusters here have at most 2 worker processes and every run is short (0.5-1 s scenarios).
Every Dask process a test starts is stopped by it (also on failure)."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import MappingProxyType

import pytest

from harness.cli import main
from harness.errors import SweepResultsMismatchError
from harness.scenario import FMUSpec, load_scenario
from harness.session import simulate
from harness.sweep.engine import SweepOptions, run_batch, run_sweep
from harness.sweep.metrics import METRICS, point_metrics
from harness.sweep.spec import parse_spec
from harness.sweep.store import format_cell, read_results

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "nonlinear_state_feedback_keep_gap"
SMALL = {
    "sweep": {"scenario": SCENARIO, "stop_time": 0.5, "y_max": 0.5},
    "grid": {"plant.y_start": [0.058, 0.066],
             # p2 = p1 repeats a pole: a design error, recorded as a row with its message
             "poles": {"controller.p1": [-5.0, -5.0], "controller.p2": [-10.0, -5.0]},
             "algorithm": ["gauss-seidel", "jacobi"]},
    "sample": {"n": 2, "seed": 11, "plant.M": {"uniform": [0.19, 0.21]},
               "plant.K": {"uniform": [0.0098, 0.0102]}},
}
SKIP = {"wall_s"}  # the only column that may differ between two runs of the same point


def cells(folder) -> list[dict[str, str]]:
    with (Path(folder) / "results.csv").open(newline="") as f:
        return [{k: v for k, v in row.items() if k not in SKIP} for row in csv.DictReader(f)]


def one_by_one(point_values: dict, fmu_dir) -> dict[str, str]:
    """A point as `mbss run` would run it: its own scenario, simulate(), the same metrics."""
    base = load_scenario(SCENARIO)
    params = {"plant": dict(base.plant.parameters), "controller": dict(base.controller.parameters)}
    for key, value in point_values.items():
        if key != "algorithm":
            role, _, name = key.partition(".")
            params[role][name] = value
    scenario = dataclasses.replace(
        base, plant=FMUSpec(base.plant.fmu, MappingProxyType(params["plant"])),
        controller=FMUSpec(base.controller.fmu, MappingProxyType(params["controller"])),
        bounds=dataclasses.replace(base.bounds, y_max=0.5),
    ).with_overrides(stop_time=0.5, algorithm=point_values.get("algorithm"))
    metrics = point_metrics(simulate(scenario, fmu_dir=fmu_dir), wall_s=0.0)
    return {m: format_cell(v) for m, v in metrics.items() if m not in SKIP}


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("local")
    outcome = run_sweep(parse_spec(SMALL, name="small"), out,
                        options=SweepOptions(workers=2, fmu_dir=fmu_dir, progress=False))
    return outcome, out


@pytest.mark.slow
def test_local_cluster_gives_the_numbers_of_single_runs(local_sweep, fmu_dir):
    outcome, out = local_sweep
    rows = cells(out)
    assert outcome.n_points == outcome.ran == len(rows) == 10
    assert [int(r["point"]) for r in rows] == list(range(10))
    columns = list(rows[0])
    varied = columns[1:columns.index("status")]
    for row in rows:
        values = {c: float(row[c]) if c.startswith(("plant.", "controller.")) else row[c]
                  for c in varied if row[c] != ""}
        expected = one_by_one(values, fmu_dir)
        assert {m: row[m] for m in expected} == expected, row["point"]
    statuses = [r["status"] for r in rows]
    assert statuses.count("error") == 4  # the repeated pole, both starts, both algorithms
    failed = [r for r in rows if r["status"] == "error"]
    assert all("p1: pole -5.0 is repeated" in r["message"] for r in failed)
    assert statuses.count("ok") == 6  # and the rest completed


@pytest.mark.slow
def test_results_parquet_and_read_back_exactly(local_sweep):
    pytest.importorskip("pyarrow")
    import pandas as pd

    _, out = local_sweep
    frame = read_results(out)
    parquet = pd.read_parquet(out / "results.parquet")
    assert list(frame.columns)[:2] == ["point", "plant.y_start"]
    pd.testing.assert_frame_equal(frame, parquet)
    raw = cells(out)
    assert [format_cell(float(v)) for v in frame["final_y"]] == [r["final_y"] for r in raw]
    assert set(METRICS) <= set(frame.columns)


@pytest.mark.slow
def test_sampled_sweep_reproducible(tmp_path, fmu_dir, local_sweep):
    _, first = local_sweep
    again = tmp_path / "again"
    run_sweep(parse_spec(SMALL, name="small"), again,
              options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False))
    assert cells(again) == cells(first)  # same seed, same draws, same numbers


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    """SIGTERM the process group (a dask CLI and the processes it spawned), SIGKILL stragglers."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and (proc.poll() is None or _group_alive(proc.pid)):
            time.sleep(0.1)
        if not _group_alive(proc.pid):
            break
    proc.wait(timeout=5)


def _group_alive(pgid: int) -> list[int]:
    alive = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            with contextlib.suppress(OSError):
                if os.getpgid(int(entry.name)) == pgid:
                    alive.append(int(entry.name))
    return alive


@pytest.mark.slow
def test_separate_scheduler_and_worker_same_results(tmp_path, fmu_dir, local_sweep):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    dask = [sys.executable, "-m", "dask"]
    scheduler = worker = None
    try:
        scheduler = subprocess.Popen(
            dask + ["scheduler", "--host", "127.0.0.1", "--port", str(port),
                    "--dashboard-address", "127.0.0.1:0"],
            cwd=tmp_path, env=env, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        worker = subprocess.Popen(
            dask + ["worker", address, "--nworkers", "1", "--nthreads", "1",
                    "--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0"],
            cwd=tmp_path, env=env, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "remote"
        outcome = run_sweep(parse_spec(SMALL, name="small"), out,
                            options=SweepOptions(scheduler=address, fmu_dir=fmu_dir,
                                                 progress=False))
        assert address in outcome.summary_line()
        assert cells(out) == cells(local_sweep[1])
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                _stop(proc)
    for proc in (worker, scheduler):
        assert not _group_alive(proc.pid), "a dask process outlived the test"


RESUMABLE = {"sweep": {"scenario": SCENARIO, "stop_time": 1.0, "y_max": 0.5},
             "grid": {"plant.y_start": {"start": 0.055, "stop": 0.07, "num": 40}}}


def _toml_resumable(path: Path) -> Path:
    path.write_text(f'[sweep]\nscenario = "{SCENARIO}"\nstop_time = 1.0\ny_max = 0.5\n'
                    '[grid]\n"plant.y_start" = { start = 0.055, stop = 0.07, num = 40 }\n')
    return path


@pytest.mark.slow
def test_resume_after_sigkill_recomputes_nothing_finished(tmp_path, fmu_dir):
    spec_file = _toml_resumable(tmp_path / "resumable.toml")
    out = tmp_path / "out"
    csv_file = out / "results.csv"
    cmd = [sys.executable, "-m", "harness", "sweep", str(spec_file), "-o", str(out),
           "--workers", "1", "--fmu-dir", str(fmu_dir)]
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            if csv_file.is_file() and csv_file.read_bytes().count(b"\n") >= 2:
                break
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its cluster, at once, midway
    finally:
        _stop(proc)
    finished = cells(out)
    assert 1 <= len(finished) < 40, "the kill did not land midway"
    with csv_file.open("ab") as f:  # what a kill in the middle of a write leaves
        f.write(b"39,0.07,ok,,1.0,0.0")
    ran = []

    def counting(job, batch):
        ran.extend(p.index for p in batch)
        return run_batch(job, batch)

    outcome = run_sweep(parse_spec(RESUMABLE, name="resumable"), out, task=counting,
                        options=SweepOptions(workers=0, resume=True, fmu_dir=fmu_dir,
                                             progress=False))
    done = {int(r["point"]) for r in finished}
    assert outcome.reused == len(done)
    assert sorted(ran) == sorted(set(range(40)) - done)  # nothing finished is recomputed
    final = cells(out)
    assert [int(r["point"]) for r in final] == list(range(40))
    assert [r for r in final if int(r["point"]) in done] == sorted(
        finished, key=lambda r: int(r["point"]))
    assert not _group_alive(proc.pid)


def test_different_spec_in_same_folder_refused(tmp_path, fmu_dir, capsys):
    out = tmp_path / "out"
    options = SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False)
    run_sweep(parse_spec(RESUMABLE | {"grid": {"plant.y_start": [0.06]}}, name="a"), out,
              options=options)
    other = parse_spec(RESUMABLE | {"grid": {"plant.y_start": [0.061]}}, name="b")
    with pytest.raises(SweepResultsMismatchError, match="holds results of a different sweep"):
        run_sweep(other, out, options=dataclasses.replace(options, resume=True))
    spec_file = _toml_resumable(tmp_path / "resumable.toml")
    code = main(["sweep", str(spec_file), "-o", str(out), "--workers", "0",
                 "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "different sweep spec" in err[0]


def test_cli_summary_line_and_resume_count(tmp_path, fmu_dir, capsys):
    spec_file = tmp_path / "two.toml"
    spec_file.write_text(f'[sweep]\nscenario = "{SCENARIO}"\nstop_time = 0.5\n'
                         '[grid]\n"plant.y_start" = [0.06, 0.062]\n')
    argv = ["sweep", str(spec_file), "-o", str(tmp_path / "o"), "--workers", "0",
            "--fmu-dir", str(fmu_dir)]
    assert main(argv) == 0
    out = capsys.readouterr()
    assert out.out.count("\n") == 1 and "2 points (0 reused, 2 run" in out.out
    assert out.err == ""  # no progress bar off a terminal
    assert main(argv + ["--resume"]) == 0
    assert "resumed: 2 of 2 points reused" in capsys.readouterr().out


@pytest.mark.slow
def test_worker_that_dies_is_retried_once_then_reported(tmp_path, fmu_dir):
    def dying(job, batch):  # pickled by value: a local function
        import os

        from harness.sweep.engine import run_batch

        if any(p.index == 2 for p in batch):
            os._exit(3)
        return run_batch(job, batch)

    spec = parse_spec({"sweep": {"scenario": SCENARIO, "stop_time": 0.5},
                       "grid": {"plant.y_start": {"start": 0.058, "stop": 0.064, "num": 4}}},
                      name="dying")
    outcome = run_sweep(spec, tmp_path, task=dying,
                        options=SweepOptions(workers=2, fmu_dir=fmu_dir, progress=False))
    rows = cells(tmp_path)
    assert outcome.lost_batches == 1
    assert [r["status"] for r in rows] == ["ok", "ok", "error", "ok"]
    assert "worker failed twice running this batch: KilledWorker" in rows[2]["message"]
