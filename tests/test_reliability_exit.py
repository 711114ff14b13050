"""The FMUs leave every host process able to exit cleanly (pythonfmu 0.7.0 and process exit).

A plain fmpy script that leaves the FMUs loaded at exit (instantiate, step, terminate, no
freeInstance) used to abort now and then after all its work was done: pythonfmu 0.7.0 releases its
interpreter state twice at exit (fmu_src/mbss_host_exit.py). The FMUs now register the early
release themselves; the harness's own guard is not used here (the script imports nothing of
mbss). A host that is not Python (the C host) must exit cleanly too: there the release of the
binary that started the interpreter runs while pythonfmu finalises it (before this, the C host
aborted at exit in "free(): corrupted unsorted chunks" with some extraction paths).
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from fmpy import extract

from harness.registry import FMU_NAMES

RUNS = 100
WORKERS = max(2, min(4, os.cpu_count() or 2))

# What a user's script or notebook does: no freeInstance, the libraries stay loaded until exit.
PLAIN_SCRIPT = """
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

kept = []
for folder in sys.argv[1:]:
    md = read_model_description(folder + "/modelDescription.xml")
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plain")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for k in range(10):
        s.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
    s.terminate()
    kept.append(s)
import mbss_host_exit  # the FMUs' own module (on sys.path through their resources folders)
print(len(kept), len(mbss_host_exit._PROTECTED))
"""


@pytest.fixture(scope="module")
def unzipped(built_fmus, tmp_path_factory) -> list[str]:
    root = tmp_path_factory.mktemp("plain")
    return [extract(str(built_fmus[n]), unzipdir=str(root / n)) for n in FMU_NAMES]


def _plain_run(folders: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return subprocess.run([sys.executable, "-c", PLAIN_SCRIPT, *folders], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_a_plain_fmpy_script_exits_cleanly_every_time(unzipped, tmp_path, capsys):
    with ThreadPoolExecutor(WORKERS) as pool:
        runs = list(pool.map(lambda _: _plain_run(unzipped, tmp_path), range(RUNS)))
    failed = [r for r in runs if r.returncode != 0]
    armed = [r.stdout.split() for r in runs if r.returncode == 0]
    with capsys.disabled():
        print(f"\n[reliability] host exit: {RUNS} runs of a plain fmpy script over the "
              f"{len(FMU_NAMES)} FMUs (no freeInstance): {len(failed)} non-zero exits "
              f"(exit codes {sorted({r.returncode for r in failed})})")
    assert not failed, f"{len(failed)} of {RUNS} failed; the first:\n{failed[0].stderr[-3000:]}"
    # every run left 5 instances loaded, and each FMU registered the release of its library
    assert all(a == [str(len(FMU_NAMES))] * 2 for a in armed), armed[:3]


def test_the_host_is_recognised_as_python_here():
    import mbss_host_exit  # fmu_src/ is on sys.path (conftest)

    assert mbss_host_exit.host_is_python()  # pytest runs in a Python executable
    assert mbss_host_exit.library_path(None, "MaglevPlant") is None


def test_the_release_never_loads_a_library(tmp_path):
    import mbss_host_exit  # fmu_src/ is on sys.path (conftest)

    fake = tmp_path / "binaries" / "linux64" / "Nothing.so"
    fake.parent.mkdir(parents=True)
    fake.write_bytes(b"not a library")
    assert mbss_host_exit.release_library(str(fake)) is False  # RTLD_NOLOAD: not loaded, no-op


@pytest.mark.slow
def test_a_non_python_host_exits_cleanly_every_time(built_fmus, tmp_path, capsys):
    """The C host (the interpreter is pythonfmu's), 5 runs per FMU from this test's long paths."""
    c_host = pytest.importorskip("test_interop_c_host")
    cc = c_host.shutil.which("cc")
    if not cc:
        pytest.skip("no C compiler `cc` on PATH")
    exe = tmp_path / "fmi2_host"
    subprocess.run([cc, "-std=c99", "-O2", "-o", str(exe), str(c_host.HOST_SOURCE), "-ldl"],
                   check=True, capture_output=True)
    env = c_host.host_env()
    missing = [name for name in FMU_NAMES if name not in c_host.CASES]
    assert not missing, f"the C host's table (tests/test_interop_c_host.py) lacks {missing}"
    jobs = [(name, k) for name in FMU_NAMES for k in range(5)]

    def one(job):
        name, k = job
        fmu = c_host.FMU(built_fmus[name], tmp_path / f"{name}{k}")
        _, proc = c_host.run_host(exe, fmu, **c_host.CASES[name], env=env)
        return name, proc

    with ThreadPoolExecutor(WORKERS) as pool:
        results = list(pool.map(one, jobs))
    failed = [(n, p.returncode) for n, p in results if p.returncode != 0 or "[ERROR]" in p.stderr]
    with capsys.disabled():
        print(f"\n[reliability] host exit: {len(jobs)} runs of the C host (5 per FMU): "
              f"{len(failed)} failed")
    assert not failed, [(n, p.returncode, p.stderr[-800:]) for n, p in results
                        if p.returncode != 0][:2]
