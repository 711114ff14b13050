"""No temporary folder outlives a command: what mbss and its worker processes extract goes
under one folder of the process tree (harness.fmu_archive.temp_root), removed at exit by the
process that made it. Each command runs with a private TMPDIR, counted before and after."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ('[sweep]\nscenario = "linear_state_feedback"\nstop_time = 0.05\n'
         '[grid]\n"plant.y_start" = [0.058, 0.06, 0.062]\n')


@pytest.mark.slow  # whole commands in fresh processes
@pytest.mark.parametrize("command", [
    ["run", "linear_state_feedback", "--stop", "0.1"],
    ["check", "linear_state_feedback", "linear_observer", "linear_lqr"],  # a worker pool
    ["sweep", "{spec}", "--workers", "1"],  # a Dask worker process
])
def test_a_command_leaves_no_temporary_folder(command, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    spec = tmp_path / "three.toml"
    spec.write_text(SWEEP)
    args = [a.format(spec=spec) for a in command]
    env = {k: v for k, v in os.environ.items() if k != "MBSS_TEMP_ROOT"}
    env["TMPDIR"] = str(tmp)
    proc = subprocess.run([sys.executable, "-m", "harness", *args, "-o", str(tmp_path / "o"),
                           "--fmu-dir", str(fmu_dir)] if args[0] != "check" else
                          [sys.executable, "-m", "harness", *args, "--fmu-dir", str(fmu_dir)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]  # 1: an [expect] cut short by --stop
    left = sorted(p.name for p in tmp.iterdir() if p.name.startswith("mbss-"))
    assert left == [], f"mbss {args[0]} left {left} in its TMPDIR"
