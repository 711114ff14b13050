"""Killed at any moment, the commands never leave a file that looks complete but is not.

``mbss run``, ``mbss report``, ``mbss ssp`` and ``mbss sweep`` are each run once to the end (the
files a complete run writes) and then killed with SIGKILL (their whole process group) at a few
instants drawn from a fixed seed over that run's duration. Every file left in the output folder
must then be complete: the same bytes as the complete run's, or (for files that carry a date or
a wall time) a JSON that parses, an HTML page that ends, a PNG that ends with its IEND chunk.
Temporary files of the atomic writes (``.<name>.<random>.tmp``) look incomplete by their name
and are allowed. A killed sweep's ``results.csv`` holds complete rows only, and ``--resume``
then completes it with the complete run's rows.
"""

from __future__ import annotations

import csv
import io
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from harness.errors import FolderInUseError
from harness.folder_lock import LOCK_NAME, hold

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(os.name != "posix", reason="SIGKILL of a process group")]

MBSS = [sys.executable, "-m", "harness"]
TEMPORARY = re.compile(r"^\..+\.tmp$")
SWEEP = """\
[sweep]
scenario = "linear_state_feedback"
stop_time = 1.0

[grid]
"plant.y_start" = { start = 0.055, stop = 0.065, num = 41 }
"""
COMMANDS = {  # name: (arguments before -o, output flag, kills)
    "run": (["run", "nonlinear_observer", "--plot"], "-o", 3),
    "report": (["report", "--workers", "2"], "-o", 2),
    "ssp": (["ssp", "--all"], "-o", 3),
    "sweep": (["sweep", "{spec}", "--workers", "2"], "-o", 3),
}
RNG = random.Random(20240611)
COUNTS = {"kills": 0, "files": 0, "temporary": 0, "stale locks taken over": 0}


def _start(args: list[str], out: Path, env: dict) -> subprocess.Popen:
    return subprocess.Popen([*MBSS, *args, str(out)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True,
                            cwd=Path(__file__).resolve().parents[1])


def _complete(args, out: Path, env) -> float:
    t0 = time.perf_counter()
    proc = _start(args, out, env)
    _, err = proc.communicate(timeout=900)
    assert proc.returncode in (0, 1), err.decode()[-2000:]  # 1: a scenario's expectation
    return time.perf_counter() - t0


def _killed(args, out: Path, env, after: float) -> None:
    proc = _start(args, out, env)
    try:
        proc.wait(timeout=after)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the command and the workers it started
        proc.wait()
    COUNTS["kills"] += 1


def _files(folder: Path) -> dict[str, Path]:
    return {str(p.relative_to(folder)): p for p in folder.rglob("*") if p.is_file()}


def _sweep_rows(path: Path) -> list[dict]:
    """The rows without the wall time of each point (the one column that varies)."""
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def _by_point(path: Path) -> list[dict]:
    return sorted(_sweep_rows(path), key=lambda r: int(r["point"]))


def _complete_file(path: Path, whole: Path) -> str:
    """``""`` if ``path`` is complete (compared with the complete run's ``whole``), else why."""
    data, good = path.read_bytes(), whole.read_bytes()
    if data == good:
        return ""
    suffix = path.suffix
    if suffix == ".json":
        try:
            return "" if json.loads(data).keys() == json.loads(good).keys() else "other keys"
        except ValueError as exc:
            return f"not JSON: {exc}"
    if suffix == ".html":
        return "" if data.rstrip().endswith(b"</html>") else "the page does not end"
    if suffix == ".png":
        return "" if data.startswith(b"\x89PNG") and data.endswith(b"IEND\xaeB`\x82") else "cut"
    if path.name == "results.csv":
        rows, all_rows = _sweep_rows(path), _sweep_rows(whole)
        return "" if all(r in all_rows for r in rows) else "a row that is not a complete row"
    if suffix == ".parquet":  # complete = readable, with the complete run's rows (wall_s aside)
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path).drop_columns(["wall_s"])
        except Exception as exc:  # noqa: BLE001 - any failure to read is a cut file
            return f"not a readable parquet file: {exc}"
        same = table.equals(pq.read_table(whole).drop_columns(["wall_s"]))
        return "" if same else "other rows than the complete run's"
    if suffix == ".ssp":
        with zipfile.ZipFile(path) as z, zipfile.ZipFile(whole) as w:
            return "" if z.testzip() is None and z.namelist() == w.namelist() else "bad zip"
    return "differs from the complete run's file"


def _take_over(folder: Path) -> None:
    """Take the lock a killed command left; its last processes may take a moment to be gone
    (killpg sends the signal; the test waited only for the command itself)."""
    deadline = time.monotonic() + 30
    while True:
        try:
            with hold(folder, "test"):
                return
        except FolderInUseError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def _check_folder(out: Path, whole: dict[str, Path]) -> list[str]:
    problems = []
    for rel, path in _files(out).items():
        if TEMPORARY.match(path.name):
            COUNTS["temporary"] += 1
            continue
        if path.name == LOCK_NAME:  # the killed writer's: its flock dies with its processes
            _take_over(path.parent)
            COUNTS["stale locks taken over"] += 1
            continue
        COUNTS["files"] += 1
        if rel not in whole:
            problems.append(f"{rel}: not a file the complete run writes")
        elif why := _complete_file(path, whole[rel]):
            problems.append(f"{rel}: {why}")
    return problems


@pytest.mark.parametrize("name", list(COMMANDS))
def test_a_killed_command_leaves_no_half_written_file(name, fmu_dir, tmp_path, capsys):
    args, flag, kills = COMMANDS[name]
    spec = tmp_path / "kill_sweep.toml"
    spec.write_text(SWEEP)
    args = [a.format(spec=spec) for a in args] + ["--fmu-dir", str(fmu_dir), flag]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    whole_dir = tmp_path / "complete"
    duration = _complete(args, whole_dir, env)
    whole = _files(whole_dir)
    assert whole, f"mbss {name} wrote nothing"
    problems = []
    for k in range(kills):
        out = tmp_path / f"killed{k}"
        _killed(args, out, env, after=RNG.uniform(0.15, 0.9) * duration)
        if out.exists():
            problems += _check_folder(out, whole)
            if name == "sweep":  # a killed sweep resumes to the complete run's rows
                _complete(args[:-1] + ["--resume", flag], out, env)
                assert _by_point(out / "results.csv") == _by_point(whole_dir / "results.csv")
        shutil.rmtree(out, ignore_errors=True)
    with capsys.disabled():
        print(f"\n[reliability] kill: mbss {name}: {kills} SIGKILLs over a {duration:.1f} s run; "
              f"totals so far: {COUNTS['kills']} kills, {COUNTS['files']} files left checked "
              f"complete, {COUNTS['temporary']} temporary files; {len(problems)} problems")
    assert not problems, problems
