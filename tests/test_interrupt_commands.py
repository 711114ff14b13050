"""SIGINT and SIGTERM during `mbss run`, `check`, `sweep` and `report`: a real signal at a
seeded instant, then what the command wrote, its exit code (128 + the signal), that no process
of its tree is left, and that its private TMPDIR is empty again.

SIGINT goes to the whole process group, as Ctrl-C in a terminal (the worker processes get it
too); SIGTERM to the command's process only, as ``kill PID`` (it must pass it on)."""

from __future__ import annotations

import csv
import json
import random
import re
import signal
import time

import pytest
from interrupt_support import Command, report

from harness.interrupt import exit_code
from harness.parallel import run_parallel

pytestmark = pytest.mark.slow  # whole commands in fresh processes, each a few seconds

SIGNALS = [signal.SIGINT, signal.SIGTERM]
#: The 20 tries of a long run: every stepping loop with every edition of the FMUs.
KINDS = [("python", []), ("compiled", []), ("python", ["--fmi-version", "3"]),
         ("compiled", ["--fmi-version", "3"]), ("python", ["--edition", "native"]),
         ("compiled", ["--edition", "native"]),
         ("python", ["--edition", "native", "--fmi-version", "3"]),
         ("compiled", ["--edition", "native", "--fmi-version", "3"])]


def _clean(done, tmp_name: str = "tmp") -> None:
    assert "Traceback" not in done.stderr, done.stderr[-3000:]  # no worker died of it either
    assert done.alive == [], f"processes left: {done.alive}"
    assert done.left == [], f"left in its {tmp_name}: {done.left}"


def _stepping(cpu: float):
    return lambda c: c.cpu() > cpu


def test_ctrl_c_during_a_long_run_keeps_the_trace_so_far_20_times_out_of_20(tmp_path, fmu_dir):
    rng = random.Random(20261218)
    runs = []
    for k in range(20):
        engine, extra = KINDS[k % len(KINDS)]
        # the compiled loop on native FMUs steps about 1000 s of this scenario per second
        stop = 4999 if engine == "compiled" and "native" in extra else 2000
        out = tmp_path / f"run{k}"
        cmd = Command(["run", "nonlinear_state_feedback", "--stop", stop, "--engine", engine,
                       *extra, "-o", out, "--fmu-dir", fmu_dir], tmp_path / f"tmp{k}")
        # start-up takes about 0.5 s of CPU; the compiled loop on native FMUs writes about a
        # million rows per second it runs (and its CSV takes seconds more): kept short
        fastest = stop > 2000
        cmd.wait_until(_stepping(0.8 if fastest else 1.5), "stepping")
        time.sleep(rng.uniform(0.3, 0.8 if fastest else 2.0))
        cmd.signal(signal.SIGINT)
        done = cmd.finish()
        runs.append(done)
        assert done.code == 130, (engine, extra, done.stderr[-2000:])
        assert "interrupted by SIGINT at t = " in done.stderr
        (csv_path,), (json_path,) = out.glob("*.csv"), out.glob("*.json")
        record = json.loads(json_path.read_text())["result"]
        rows, last = _rows_and_last(csv_path)
        assert record["status"] == "interrupted" and record["rows"] == rows > 1
        assert last == record["end_time"] < stop
        assert record["message"] == f"interrupted by SIGINT at t = {record['end_time']:.9g} s"
        _clean(done)
    report("Ctrl-C during mbss run (python/compiled x FMI 2/3 x python/native)", runs)


def _rows_and_last(path) -> tuple[int, float]:
    """The data rows of a trace CSV and the time of its last row (a complete line)."""
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    assert lines[-1] == b"", "the trace does not end with a complete line"
    assert len(lines[-2].split(b",")) == len(lines[0].split(b","))
    return len(lines) - 2, float(lines[-2].split(b",")[0])


def _verdicts(stdout: str) -> tuple[int, int]:
    found = re.search(r"^(\d+) passed, (\d+) failed$", stdout, re.M)
    assert found, stdout[-2000:]
    return int(found[1]), int(found[2])


@pytest.mark.parametrize("signum", SIGNALS)
def test_a_signal_during_mbss_check_prints_the_verdicts_so_far(signum, tmp_path, fmu_dir):
    rng = random.Random(24 + signum)
    # every scenario: the dearest first (50 000 steps of the nonlinear plant, seconds of CPU)
    cmd = Command(["check", "--all", "--fmu-dir", fmu_dir], tmp_path / "tmp")
    cmd.wait_until(lambda c: c.cpu(workers=True) > 1.0, "a worker stepping")
    time.sleep(rng.uniform(0.3, 1.0))
    cmd.signal(signum)
    done = cmd.finish()
    name = signal.Signals(signum).name
    assert done.code == exit_code(signum), done.stderr[-2000:]
    last = done.stderr.strip().splitlines()[-1]
    found = re.fullmatch(rf"mbss check: interrupted by {name}; (\d+) of (\d+) scenarios run .*",
                         last)
    assert found, last
    passed, failed = _verdicts(done.stdout)
    assert passed + failed == int(found[1]) >= 1  # the runs under way end, and are checked
    assert int(found[1]) < int(found[2])  # and the rest are not started
    assert f"FAIL: status: trace ended 'interrupted' (interrupted by {name} at t = " in done.stdout
    _clean(done)
    report(f"{name} during mbss check", [done])


def _fork_server_started(cmd) -> bool:
    import psutil

    try:
        kids = psutil.Process(cmd.proc.pid).children()
        return any("forkserver" in " ".join(k.cmdline()) for k in kids)
    except psutil.Error:
        return False


def test_ctrl_c_while_the_pool_starts_kills_no_worker(tmp_path, fmu_dir):
    """The fork server imports for about a second and its workers start: a Ctrl-C then (to the
    whole group) kills neither with a traceback; the command stops as ever."""
    cmd = Command(["check", "--all", "--fmu-dir", fmu_dir], tmp_path / "tmp")
    cmd.wait_until(_fork_server_started, "the fork server started")
    cmd.signal(signal.SIGINT)
    done = cmd.finish()
    assert done.code == 130, done.stderr[-2000:]
    assert done.stderr.strip().splitlines()[-1].startswith("mbss check: interrupted by SIGINT; ")
    _clean(done)


#: 24 points of about 0.5 s each, in batches of 6 (the first row comes with the first batch)
SPEC = ('[sweep]\nscenario = "nonlinear_state_feedback"\nstop_time = 6.0\n'
        '[grid]\n"plant.y_start" = {start = 0.056, stop = 0.064, num = 12}\n'
        '"controller.p1" = [-4.0, -6.0]\n')


def _rows(path) -> list[dict]:
    """results.csv, every line complete: as many cells as the header, a known status."""
    with open(path, newline="", encoding="utf-8") as f:
        lines = list(csv.reader(f))
    header, body = lines[0], lines[1:]
    assert all(len(line) == len(header) for line in body), "a half-written line"
    rows = [dict(zip(header, line, strict=True)) for line in body]
    assert all(r["status"] in {"ok", "contact", "bound", "error"} for r in rows), rows
    points = [int(r["point"]) for r in rows]
    assert len(set(points)) == len(points) and all(0 <= p < 24 for p in points)
    return rows


@pytest.mark.parametrize("signum, workers", [(signal.SIGINT, 1), (signal.SIGTERM, 1),
                                             (signal.SIGINT, 0)])
def test_a_signal_during_mbss_sweep_keeps_the_rows_done_for_resume(signum, workers, tmp_path,
                                                                   fmu_dir):
    rng = random.Random(2400 + signum + workers)
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    results = out / "results.csv"
    args = ["sweep", spec, "-o", out, "--workers", workers, "--fmu-dir", fmu_dir]
    cmd = Command(args, tmp_path / "tmp")
    cmd.wait_until(lambda c: results.is_file() and len(results.read_text().splitlines()) > 1,
                   "a first row written")
    time.sleep(rng.uniform(0.3, 1.5))
    cmd.signal(signum)
    done = cmd.finish()
    name = signal.Signals(signum).name
    assert done.code == exit_code(signum), done.stderr[-2000:]
    rows = _rows(results)
    assert len(rows) < 24  # cut short
    last = done.stderr.strip().splitlines()[-1]
    assert re.fullmatch(rf"mbss sweep: interrupted by {name}; {len(rows)} of 24 points written "
                        rf"to .*results\.csv; go on with: mbss sweep .* --resume", last), last
    _clean(done)
    again = Command(["sweep", spec, "-o", out, "--workers", 0, "--resume", "--fmu-dir",
                     fmu_dir], tmp_path / "tmp2").finish(timeout=300)
    assert again.code == 0, again.stderr[-2000:]
    assert f"resumed: {len(rows)} of 24 points reused" in again.stdout
    assert sorted(int(r["point"]) for r in _rows(results)) == list(range(24))
    _clean(again, "TMPDIR (resumed)")
    report(f"{name} during mbss sweep --workers {workers} ({len(rows)} of 24 rows kept)", [done])


@pytest.mark.parametrize("signum", [signal.SIGINT])  # (a kill of the parent alone: as check's)
def test_a_signal_during_mbss_report_writes_no_half_page(signum, tmp_path, fmu_dir):
    rng = random.Random(2424 + signum)
    out = tmp_path / "report"
    out.mkdir()
    index = out / "index.html"
    index.write_text("<html>an earlier report</html>")
    cmd = Command(["report", "-o", out, "--sweep-dir", tmp_path / "none", "--fmu-dir",
                   fmu_dir], tmp_path / "tmp")
    cmd.wait_until(lambda c: c.cpu(workers=True) > 1.0, "a worker busy")
    time.sleep(rng.uniform(0.3, 1.5))
    cmd.signal(signum)
    done = cmd.finish()
    name = signal.Signals(signum).name
    assert done.code == exit_code(signum), done.stderr[-2000:]
    last = done.stderr.strip().splitlines()[-1]
    found = re.fullmatch(rf"mbss report: interrupted by {name}; (\d+) of (\d+) jobs finished; "
                         rf"no page written \({re.escape(str(index))} as it was\).*", last)
    assert found and int(found[1]) < int(found[2]), last
    assert index.read_text() == "<html>an earlier report</html>"
    assert sorted(p.name for p in out.glob("*.html")) == ["index.html"]
    _clean(done)
    report(f"{name} during mbss report", [done])


def _wait_for_stop(task: tuple[float, str]) -> tuple[int, int]:
    """A pool job: say it started (a file in ``task[1]``), then wait until this worker is
    asked to stop (or ``task[0]`` seconds pass)."""
    import os
    from pathlib import Path

    from harness.interrupt import REQUESTED

    seconds, folder = task
    (Path(folder) / str(os.getpid())).touch()
    deadline = time.monotonic() + seconds
    while not REQUESTED[0] and time.monotonic() < deadline:
        time.sleep(0.01)
    return REQUESTED[0], 1


def test_a_signal_to_the_pool_parent_alone_reaches_its_workers(tmp_path):
    """A kill of the parent only (no terminal): the parent passes it on, the jobs under way
    return what they have, none starts; the entries of the jobs never run are None."""
    import os
    import threading

    from harness.interrupt import interrupted, stop_on_signals

    def kill_when_both_started():
        deadline = time.monotonic() + 120
        while len(list(tmp_path.iterdir())) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)

    timer = threading.Thread(target=kill_when_both_started)
    with stop_on_signals():
        timer.start()
        out = run_parallel(_wait_for_stop, [(60.0, str(tmp_path))] * 6, workers=2)
    timer.join()
    assert interrupted() == signal.SIGTERM
    assert out[:2] == [(signal.SIGTERM, 1)] * 2 and out[2:] == [None] * 4, out
