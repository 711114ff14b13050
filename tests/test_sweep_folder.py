"""One writer per output folder, and a --resume that reuses only rows it can vouch for.

Every process a test starts is stopped by it."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from harness.cli import main
from harness.errors import FolderInUseError
from harness.folder_lock import LOCK_NAME, hold
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "linear_state_feedback"
SPEC = {"sweep": {"scenario": SCENARIO, "stop_time": 0.2},
        "grid": {"plant.y_start": {"start": 0.055, "stop": 0.065, "num": 6}}}
SKIP = {"wall_s"}


def _spec_file(path: Path, num: int = 6, stop: float = 0.2) -> Path:
    path.write_text(f'[sweep]\nscenario = "{SCENARIO}"\nstop_time = {stop}\n[grid]\n'
                    f'"plant.y_start" = {{ start = 0.055, stop = 0.065, num = {num} }}\n')
    return path


def _rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "results.csv").open(newline="") as f:
        return [{k: v for k, v in r.items() if k not in SKIP} for r in csv.DictReader(f)]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)


def _holder(folder: Path) -> subprocess.Popen:
    """Another process holding ``folder``'s lock until it is killed."""
    code = textwrap.dedent(f"""
        import sys, time
        from harness.folder_lock import hold
        with hold({str(folder)!r}, "mbss sweep other"):
            print("held", flush=True)
            time.sleep(120)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)
    assert proc.stdout.readline().strip() == b"held"
    return proc


def test_a_folder_held_by_a_live_process_is_refused_and_its_holder_named(tmp_path, fmu_dir,
                                                                        capsys):
    out = tmp_path / "o"
    proc = _holder(out)
    try:
        refused = rf"in use by mbss sweep other \(pid {proc.pid}"
        with pytest.raises(FolderInUseError, match=refused), hold(out, "test"):
            pass
        code = main(["sweep", str(_spec_file(tmp_path / "s.toml")), "-o", str(out),
                     "--workers", "0", "--fmu-dir", str(fmu_dir)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and f"pid {proc.pid}" in err[0], err
        assert not (out / "results.csv").exists()  # refused before anything was written
    finally:
        _stop(proc)
    with hold(out, "test"):  # the holder died (SIGKILL): its lock went with it
        assert (out / LOCK_NAME).is_file()
    assert not (out / LOCK_NAME).exists()  # a lock released cleanly leaves nothing


def test_a_process_may_nest_holds_of_its_own_folder(tmp_path):
    with hold(tmp_path / "o", "outer"), hold(tmp_path / "o", "inner"):
        assert (tmp_path / "o" / LOCK_NAME).is_file()
    assert not (tmp_path / "o" / LOCK_NAME).exists()


def test_a_second_sweep_into_a_running_sweeps_folder_is_refused_and_loses_nothing(
        tmp_path, fmu_dir, capsys):
    spec = _spec_file(tmp_path / "long.toml", num=40, stop=1.0)
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "harness", "sweep", str(spec), "-o", str(out), "--workers",
           "0", "--fmu-dir", str(fmu_dir)]
    first = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        csv_file = out / "results.csv"
        while time.monotonic() < deadline and first.poll() is None:
            if csv_file.is_file() and csv_file.read_bytes().count(b"\n") >= 2:
                break
            time.sleep(0.01)
        assert first.poll() is None, "the first sweep ended before the second could start"
        code = main(cmd[3:])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and f"in use by mbss sweep long (pid {first.pid}" \
            in err[0], err
        _, first_err = first.communicate(timeout=300)
    finally:
        _stop(first)
    assert first.returncode == 0, first_err.decode()[-2000:]
    assert [int(r["point"]) for r in _rows(out)] == list(range(40))  # none of its rows lost


def _complete(tmp_path, fmu_dir) -> Path:
    whole = tmp_path / "whole"
    run_sweep(parse_spec(SPEC, name="small"), whole,
              options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False))
    return whole


def test_resume_reuses_only_rows_it_can_vouch_for_and_says_what_it_dropped(tmp_path, fmu_dir,
                                                                           capsys):
    whole = _complete(tmp_path, fmu_dir)
    lines = (whole / "results.csv").read_text().splitlines()
    header, rows = lines[0], lines[1:]
    out = tmp_path / "o"
    out.mkdir()
    (out / "sweep.json").write_bytes((whole / "sweep.json").read_bytes())

    def edited(line: str, column: int, value: str) -> str:
        cells = next(csv.reader([line]))
        cells[column] = value
        return ",".join(cells)

    bad = [
        edited(rows[0], 0, "99999"),            # not a point of this sweep
        edited(rows[0], 0, "-3"),               # not an index
        edited(rows[0], 0, "x"),                # not a number
        edited(rows[1], 1, "0.1"),              # a parameter edited: not point 1's
        edited(rows[2], header.split(",").index("t_end"), "soon"),  # a malformed metric
        edited(rows[3], header.split(",").index("status"), "fine"),  # an unknown status
        rows[4] + ",extra",                     # a cell too many
    ]
    kept = [rows[4], rows[5], rows[5]]          # good rows (one twice)
    (out / "results.csv").write_text("\n".join([header, *bad, *kept]) + "\n")
    spec = _spec_file(tmp_path / "small.toml")
    assert main(["sweep", str(spec), "-o", str(out), "--workers", "0", "--resume",
                 "--fmu-dir", str(fmu_dir)]) == 0
    text = capsys.readouterr().out
    assert "resumed: 2 of 6 points reused" in text and "8 row(s) of it dropped" in text, text
    for why in ["line 2: point 99999 is not one of this sweep's (0 to 5)",
                "line 3: point '-3' is not a whole number >= 0",
                "line 4: point 'x' is not a whole number >= 0",
                "line 5: point 1: plant.y_start = '0.1', the sweep's is '0.057'",
                "line 6: point 2: t_end = 'soon' is not a number",
                "line 7: point 3: status 'fine' is not one of ok, bound, contact, error",
                "line 8: 13 cells, expected 12".replace("13", str(len(header.split(",")) + 1))
                .replace("12", str(len(header.split(",")))),
                "line 11: point 5 again (its first row is kept)"]:
        assert why in text, (why, text)
    assert _rows(out) == _rows(whole)  # every point as a complete run gives it


def test_resume_of_a_results_file_that_is_not_text_is_refused(tmp_path, fmu_dir, capsys):
    whole = _complete(tmp_path, fmu_dir)
    (whole / "results.csv").write_bytes(b"\xff\xfe" + (whole / "results.csv").read_bytes())
    spec = _spec_file(tmp_path / "small.toml")
    code = main(["sweep", str(spec), "-o", str(whole), "--workers", "0", "--resume",
                 "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "not UTF-8 text" in err[0], err
