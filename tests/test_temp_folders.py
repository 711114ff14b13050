"""No temporary folder outlives a command: what mbss and its worker processes extract goes
under one folder of the process tree (harness.fmu_archive.temp_root), removed at exit by the
process that made it (Dask's scratch space too). Each command runs with a private, empty
TMPDIR, which must be empty again after it. tests/test_interrupt_commands.py counts it after a
signal."""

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
    ["sweep", "{spec}", "--workers", "1"],  # a Dask worker process (and Dask's scratch space)
])
def test_a_command_leaves_no_temporary_folder(command, tmp_path, fmu_dir):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    spec = tmp_path / "three.toml"
    spec.write_text(SWEEP)
    args = [a.format(spec=spec) for a in command]
    env = {k: v for k, v in os.environ.items() if k != "MBSS_TEMP_ROOT"}
    env["TMPDIR"] = str(tmp)
    out = [] if args[0] == "check" else ["-o", str(tmp_path / "o")]
    proc = subprocess.run([sys.executable, "-m", "harness", *args, *out, "--fmu-dir",
                           str(fmu_dir)], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]  # 1: an [expect] cut short by --stop
    left = sorted(p.name for p in tmp.iterdir())  # anything: ours, Dask's, matplotlib's
    assert left == [], f"mbss {args[0]} left {left} in its TMPDIR"


REPORT = ("import sys\nfrom harness.paper.report import write_report\n"
          "if __name__ == '__main__':\n"
          "    write_report(sys.argv[1], fmu_dir=sys.argv[2], workers=2,\n"
          "                 names=['linear_state_feedback', 'nonlinear_lqr'])\n")


@pytest.mark.slow
def test_a_report_leaves_no_temporary_folder(tmp_path, fmu_dir):
    """What `mbss report` does, on two scenarios (the whole report takes a minute): a pool of
    two workers that extract FMUs and draw figures, and the paper table."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    script = tmp_path / "report.py"
    script.write_text(REPORT)
    env = {k: v for k, v in os.environ.items() if k != "MBSS_TEMP_ROOT"}
    env.update(TMPDIR=str(tmp), PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "r"), str(fmu_dir)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "r" / "index.html").is_file()
    left = sorted(p.name for p in tmp.iterdir())
    assert left == [], f"a report left {left} in its TMPDIR"
