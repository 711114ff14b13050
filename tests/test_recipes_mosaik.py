"""The mosaik recipe (harness/recipes/mosaik_pair.py) gives the harness's traces bit for bit.

Runs only where mosaik and mosaik-fmi (with fmipp) are importable: they are not in the test
extra (fmipp builds from source with swig and Boost), so CI skips this file.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from harness.scenario import load_scenario
from harness.session import simulate

pytest.importorskip("mosaik_components.fmi.mosaik_fmi",
                    reason="mosaik-fmi (with fmipp) not installed: see docs/hosts.md, "
                           "'mosaik 3 with mosaik-fmi'")

CASES = [("nonlinear_state_feedback", "jacobi"), ("nonlinear_state_feedback", "gauss-seidel"),
         ("linear_observer", "gauss-seidel"), ("linear_lqr", "jacobi")]
STOP = 0.5


def _recipe(fmu_dir, *argv: str) -> subprocess.CompletedProcess:
    # a process of its own: fmipp and the pythonfmu binaries stay out of the test process
    env = {**os.environ, "MBSS_FMU_DIR": str(fmu_dir)}
    return subprocess.run([sys.executable, "-m", "harness.recipes.mosaik_pair", *argv],
                          capture_output=True, text=True, env=env, timeout=300)


@pytest.mark.parametrize(("name", "algorithm"), CASES)
def test_mosaik_trace_is_the_harness_trace(fmu_dir, tmp_path, name, algorithm):
    out = tmp_path / "trace.csv"
    run = _recipe(fmu_dir, name, "--algorithm", algorithm, "--stop", str(STOP), "-o", str(out))
    assert run.returncode == 0, run.stderr[-2000:]
    got = np.genfromtxt(out, delimiter=",", names=True)
    want = simulate(load_scenario(name), fmu_dir=fmu_dir, algorithm=algorithm,
                       stop_time=STOP).array
    assert got.dtype.names == want.dtype.names
    for column in want.dtype.names:
        np.testing.assert_array_equal(got[column], want[column].astype(float), err_msg=column)


def test_scenario_with_inputs_is_refused(fmu_dir, tmp_path):
    run = _recipe(fmu_dir, "servo_setpoint_steps", "--algorithm", "jacobi", "-o",
                  str(tmp_path / "x.csv"))
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1].startswith(
        "mosaik_pair: error: servo_setpoint_steps: has [inputs] (controller.y_ref)")
