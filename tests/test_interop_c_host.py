"""The FMUs in a host that is not Python: tests/c_host/fmi2_host.c, compiled with the system cc.

The host dlopens binaries/linux64/<id>.so and calls the FMI 2.0 functions directly. A
pythonfmu 0.7 binary does not link libpython (its Python symbols are undefined) and starts an
embedded interpreter on first use, so on Linux a non-Python host needs

* ``LD_PRELOAD=<libpython3.X.so>`` of the Python the FMU's packages are installed for (without
  it the dlopen fails: a test shows it), and
* that Python's ``bin`` folder first on ``PATH``: the embedded interpreter is configured from the
  first ``python3`` on PATH, and a ``python3`` of a venv brings the venv's site-packages (found
  via its ``pyvenv.cfg``), so numpy and scipy come from there. No PYTHONHOME or PYTHONPATH is
  needed (a test checks which numpy the embedded interpreter imports).

Each FMU's outputs through the C host are compared with the same calls made through fmpy.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from tests import fmu_error_hosts

pytestmark = pytest.mark.slow  # a C host compiled and run against every FMU: .ci/run runs them

HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "fmi2_host.c"
H = 1e-3  # s


def libpython() -> Path:
    """This interpreter's shared libpython, or skip: a static Python cannot be preloaded."""
    path = fmu_error_hosts.libpython()
    if path is None:
        pytest.skip(f"{sys.executable} has no shared libpython (Py_ENABLE_SHARED = "
                    f"{sysconfig.get_config_var('Py_ENABLE_SHARED')}, LIBDIR = "
                    f"{sysconfig.get_config_var('LIBDIR')}): a non-Python host cannot load "
                    "pythonfmu FMUs with it")
    return path


def host_env(*, preload: bool = True, verbose: bool = False) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONHOME", "PYTHONPATH")}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    if preload:
        env["LD_PRELOAD"] = str(libpython())
    else:
        env.pop("LD_PRELOAD", None)
    if verbose:
        env["PYTHONVERBOSE"] = "1"
    return env


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    """The compiled host (warnings are errors)."""
    cc = shutil.which("cc")
    assert cc, "no C compiler `cc` on PATH: install one (Debian: apt-get install gcc)"
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe),
                    str(HOST_SOURCE), "-ldl"], check=True, capture_output=True, text=True)
    return exe


class FMU:
    """One built FMU: extracted folder, GUID, value references and types by name."""

    def __init__(self, path: Path, tmp: Path):
        self.path = path
        self.md = read_model_description(str(path))
        self.id = self.md.coSimulation.modelIdentifier
        self.dir = Path(extract(str(path), unzipdir=str(tmp / self.id)))
        self.vars = {v.name: v for v in self.md.modelVariables}

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference


def run_host(host, fmu, *, params, inputs, outputs, n, env=None):
    """Run the C host; returns (rows array (n+1, 1 + len(outputs)), completed process)."""
    specs = []
    for name, value in params.items():
        if fmu.vars[name].type == "Boolean":
            specs.append(f"b:{fmu.vr(name)}={int(bool(value))}")
        else:
            specs.append(f"p:{fmu.vr(name)}={value!r}")
    specs += [f"u:{fmu.vr(k)}={v!r}" for k, v in inputs.items()]
    specs += [f"y:{fmu.vr(k)}" for k in outputs]
    proc = subprocess.run([str(host), str(fmu.dir), fmu.id, fmu.md.guid, "0", repr(H), str(n),
                           *specs], env=env or host_env(), capture_output=True, text=True,
                          timeout=300)
    rows = np.loadtxt(proc.stdout.splitlines(), ndmin=2) if proc.stdout.strip() else None
    return rows, proc


def run_fmpy(fmu, *, params, inputs, outputs, n):
    """The same call sequence through fmpy, in this process."""
    slave = FMU2Slave(guid=fmu.md.guid, unzipDirectory=str(fmu.dir), modelIdentifier=fmu.id,
                      instanceName="fmpy")
    slave.instantiate(loggingOn=False)
    try:
        slave.setupExperiment(startTime=0.0, stopTime=n * H)
        slave.enterInitializationMode()
        for name, value in params.items():
            if fmu.vars[name].type == "Boolean":
                slave.setBoolean([fmu.vr(name)], [bool(value)])
            else:
                slave.setReal([fmu.vr(name)], [float(value)])
        slave.exitInitializationMode()
        rows = []
        for k in range(n + 1):
            t = k * H
            slave.setReal([fmu.vr(x) for x in inputs], list(inputs.values()))
            rows.append([t, *slave.getReal([fmu.vr(x) for x in outputs])])
            if k < n:
                slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(rows)


def assert_same(c_rows, py_rows, names, rtol=1e-12):
    assert c_rows.shape == py_rows.shape
    assert np.array_equal(c_rows[:, 0], py_rows[:, 0])  # t_k = k h in both
    for j, name in enumerate(names, start=1):
        span = max(float(np.ptp(py_rows[:, j])), abs(float(py_rows[0, j])))
        err = float(np.max(np.abs(c_rows[:, j] - py_rows[:, j])))
        assert err <= rtol * span, f"{name}: max |C host - fmpy| = {err:.3e}, range {span:.3e}"


CASES = {
    # open loop, held e: 9 V from 5 mm below the operating point (the ball drifts; 0.3 s)
    "MaglevPlant": dict(params={"y_start": 0.065, "i_start": 0.8}, inputs={"e": 9.0},
                        outputs=["y", "v", "i"], n=300),
    "MaglevLinearPlant": dict(params={"y_start": 0.065, "paper_matrices": True},
                              inputs={"e": 9.0}, outputs=["y", "v", "i"], n=300),
    "MaglevStateFeedback": dict(params={"p1": -4.0, "y_op": 0.06, "i_op": 0.84, "e_op": 8.4,
                                        "paper_matrices": False},
                                inputs={"y": 0.065, "v": 0.01, "i": 0.81},
                                outputs=["e", "K1", "K2", "K3"], n=3),
    "MaglevLQR": dict(params={"Q1": 9.0, "Ru": 2.0}, inputs={"y": 0.065, "v": 0.01, "i": 0.81},
                      outputs=["e", "K1", "K2", "K3"], n=3),
    "MaglevObserverController": dict(params={"estimate_from_operating_point": False,
                                             "y_hat_start": 0.06}, inputs={"y": 0.065},
                                     outputs=["e", "y_hat", "v_hat", "i_hat"], n=100),
    # the integral z moves e over the steps (y off its reference)
    "MaglevServoController": dict(params={"Qz": 2e8}, inputs={"y": 0.065, "v": 0.01,
                                                              "i": 0.81, "y_ref": 0.06},
                                  outputs=["e", "K1", "K2", "K3", "Kz"], n=20),
}


@pytest.mark.parametrize("name", list(CASES))
def test_c_host_gives_fmpy_s_outputs(host, built_fmus, tmp_path, name):
    fmu = FMU(built_fmus[name], tmp_path)
    case = CASES[name]
    c_rows, proc = run_host(host, fmu, **case)
    assert proc.returncode == 0, proc.stderr
    assert "[ERROR]" not in proc.stderr and "[FATAL]" not in proc.stderr, proc.stderr
    py_rows = run_fmpy(fmu, **case)
    assert_same(c_rows, py_rows, case["outputs"])
    # not a comparison of defaults: the plants and the observer move, the static laws see
    # their inputs (e != e_op)
    if name in ("MaglevStateFeedback", "MaglevLQR"):
        assert abs(py_rows[0, 1] - case["params"].get("e_op", 8.0)) > 1.0
    else:
        assert np.ptp(py_rows[:, 1]) > 0


def test_embedded_interpreter_uses_this_python_s_packages(host, built_fmus, tmp_path):
    """With this Python's bin first on PATH the FMU imports the numpy and scipy this test does.

    (MaglevLQR designs with scipy; PYTHONVERBOSE makes the embedded interpreter print the file
    of every module it imports.)
    """
    import scipy

    fmu = FMU(built_fmus["MaglevLQR"], tmp_path)
    _, proc = run_host(host, fmu, params={}, inputs={}, outputs=["e"], n=1,
                       env=host_env(verbose=True))
    assert proc.returncode == 0, proc.stderr[-2000:]
    for module in (np, scipy):
        init = str(Path(module.__file__).resolve())
        assert init in proc.stderr, (
            f"the embedded interpreter did not import {init}; what it imported:\n"
            + "\n".join(line for line in proc.stderr.splitlines()
                        if f"{module.__name__}/__init__" in line))


def test_without_ld_preload_the_fmu_binary_does_not_load(host, built_fmus, tmp_path):
    fmu = FMU(built_fmus["MaglevPlant"], tmp_path)
    _, proc = run_host(host, fmu, params={}, inputs={"e": 8.0}, outputs=["y"], n=1,
                       env=host_env(preload=False))
    assert proc.returncode == 2
    assert "undefined symbol" in proc.stderr and "Py" in proc.stderr, proc.stderr


def test_a_design_error_reaches_the_host_s_logger(host, built_fmus, tmp_path):
    """Ru <= 0: exitInitializationMode logs fmi2Error (and returns OK, see harness/CONTRACT.md)."""
    fmu = FMU(built_fmus["MaglevLQR"], tmp_path)
    _, proc = run_host(host, fmu, params={"Ru": 0.0}, inputs={}, outputs=["e"], n=2)
    assert proc.returncode == 1
    errors = [line for line in proc.stderr.splitlines() if line.startswith("[ERROR] host")]
    assert errors and any("Ru" in line for line in errors), proc.stderr
