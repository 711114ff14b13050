"""The fmpy command-line recipe of docs/hosts.md: a recorded input replayed into one FMU.

A harness trace's ``e`` column, given to ``fmpy simulate MaglevPlant.fmu --input-file``, drives
the plant alone through the same trajectory: its ``y, v, i`` are the closed loop's.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.result import write_csv
from harness.scenario import load_scenario
from harness.session import simulate

# the open-loop plant is unstable (a pole near +17 /s): a replay leaves the loop's trajectory as
# e^(17 t) times the rounding difference, so the point is made on a short run
STOP = 0.5


def _fmpy() -> str:
    found = shutil.which("fmpy", path=str(Path(sys.executable).parent))
    if found is None:
        pytest.skip("fmpy's command line is not beside this Python")
    return found


@pytest.mark.parametrize("name", ["nonlinear_state_feedback", "linear_lqr"])
def test_replayed_voltage_gives_the_plants_trace(fmu_dir, tmp_path, name):
    scenario = load_scenario(name)
    trace = simulate(scenario, fmu_dir=fmu_dir, stop_time=STOP)
    recorded = write_csv(trace, tmp_path / "trace.csv")
    with open(recorded) as f, open(tmp_path / "e.csv", "w", newline="") as g:
        rows = csv.DictReader(f)
        out = csv.writer(g)
        out.writerow(["time", "e"])  # the input file: time and the plant's input by name
        out.writerows([row["time"], row["e"]] for row in rows)
    starts = [x for k, v in scenario.plant.parameters.items() for x in (k, str(v).lower())]
    run = subprocess.run([_fmpy(), "simulate", str(fmu_dir / f"{scenario.plant.fmu}.fmu"),
                          "--start-values", *starts, "--input-file", str(tmp_path / "e.csv"),
                          "--output-interval", str(scenario.step), "--stop-time", str(STOP),
                          "--output-file", str(tmp_path / "plant.csv")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    got = np.genfromtxt(tmp_path / "plant.csv", delimiter=",", names=True)
    want = trace.array
    assert len(got) == len(want)
    for column in ("y", "v", "i"):
        scale = float(np.ptp(want[column]))
        worst = float(np.max(np.abs(got[column] - want[column])))
        # fmpy steps by t_{k+1} - t_k, which is h only to a few ulps; the plant's integrator
        # turns that into ~1e-10 of the range (the harness passes h itself)
        assert worst <= 1e-9 * scale, f"{column}: {worst:.3g} > 1e-9 of its range {scale:.3g}"
