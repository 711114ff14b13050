"""Instantiate/free and reset cycles of the built FMUs: memory measured and bounded; 50 instances.

Where the memory of an instantiate/free cycle goes (measured with tracemalloc and RSS):
pythonfmu 0.7.0 compiles and runs the FMU's script again at every ``fmi2Instantiate`` and keeps
a reference to each class it makes, so the class, its methods and their code stay alive: the
growth per cycle is about the size of the compiled script (a four-line pythonfmu FMU grows
5.5 kB per cycle). It also put the resources folder into ``sys.path`` once more per
instantiation; the FMUs now drop the repeats (``mbss_host_exit.drop_repeated_path``). Nothing of
an instance stays alive after ``fmi2FreeInstance``, and reset cycles do not grow at all after
the allocator's first few hundred cycles.

Each FMU runs in its own process (the RSS of one FMU is measured alone), two at a time.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from harness.registry import FMU_NAMES

CYCLES = 1000
#: kB of resident memory per instantiate/free cycle, at most (measured: 10 to 33 kB)
FREE_CYCLE_BOUND_KB = 48.0
#: kB per reset cycle over the second half of the run, at most (measured: 0.1 to 0.5 kB, the
#: allocator still settling: over 3000 cycles the growth falls to 0; one leaked slave would be
#: several kB per cycle)
RESET_CYCLE_BOUND_KB = 1.0

CHILD = """
import gc, json, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

folder, n, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
errors = []
logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: errors.append(msg)
                                if status >= 3 else None)
cb = fmi2CallbackFunctions(logger=logger)
md = read_model_description(folder + "/modelDescription.xml")
name = md.coSimulation.modelIdentifier
s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=name, instanceName="cycle")


def rss_kb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * (__import__("os").sysconf("SC_PAGE_SIZE") // 1024)


def run():
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for k in range(10):
        s.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
    s.reset()


def cycle():
    s.instantiate(callbacks=cb, loggingOn=True)
    run()
    s.fmi2FreeInstance(s.component)
    s.component = None


if mode == "reset":
    s.instantiate(callbacks=cb, loggingOn=True)
one = run if mode == "reset" else cycle
marks, paths = [], []
for k in range(n):
    one()
    if k + 1 in (n // 2, n):
        gc.collect()
        marks.append(rss_kb())
        paths.append(len(sys.path))
alive = sum(type(o).__name__ == name for o in gc.get_objects())
print(json.dumps({"rss_kb": marks, "sys_path": paths, "alive": alive, "errors": errors[:3]}))
"""


@pytest.fixture(scope="module")
def folders(built_fmus, tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("cycles")
    return {n: str(extract(str(built_fmus[n]), unzipdir=str(root / n))) for n in FMU_NAMES}


def _cycles(folder: str, mode: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, folder, str(CYCLES), mode],
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def measured(folders) -> dict[tuple[str, str], dict]:
    jobs = [(n, m) for n in FMU_NAMES for m in ("free", "reset")]
    with ThreadPoolExecutor(max(1, min(2, os.cpu_count() or 1))) as pool:
        results = pool.map(lambda job: _cycles(folders[job[0]], job[1]), jobs)
    return dict(zip(jobs, results))


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/statm")
@pytest.mark.parametrize("name", FMU_NAMES)
def test_instantiate_free_cycles_grow_memory_within_the_bound(measured, name, capsys):
    m = measured[(name, "free")]
    first, last = m["rss_kb"]
    per_cycle = (last - first) / (CYCLES - CYCLES // 2)
    with capsys.disabled():
        print(f"\n[reliability] lifecycle: {name}: {CYCLES} instantiate/initialise/step/reset/"
              f"free cycles, {per_cycle:.1f} kB per cycle (bound {FREE_CYCLE_BOUND_KB:g}); "
              f"sys.path {m['sys_path'][0]} -> {m['sys_path'][1]} entries")
    assert m["errors"] == []
    assert m["alive"] == 0  # no instance outlives fmi2FreeInstance
    assert m["sys_path"][0] == m["sys_path"][1]  # the resources folder is not added again
    assert per_cycle <= FREE_CYCLE_BOUND_KB


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/statm")
@pytest.mark.parametrize("name", FMU_NAMES)
def test_reset_cycles_do_not_grow_memory(measured, name, capsys):
    m = measured[(name, "reset")]
    first, last = m["rss_kb"]
    per_cycle = (last - first) / (CYCLES - CYCLES // 2)
    with capsys.disabled():
        print(f"\n[reliability] lifecycle: {name}: {CYCLES} initialise/step/reset cycles, "
              f"{per_cycle:.2f} kB per cycle over the last {CYCLES // 2} (bound "
              f"{RESET_CYCLE_BOUND_KB:g})")
    assert m["errors"] == []
    assert m["alive"] == 1  # the one instance
    assert per_cycle <= RESET_CYCLE_BOUND_KB


# -- 50 instances alive at once ------------------------------------------------------------------

INSTANCES = 50


def _vr(md, name):
    return next(v.valueReference for v in md.modelVariables if v.name == name)


@pytest.mark.parametrize("name", ["MaglevPlant", "MaglevObserverController"])
def test_fifty_instances_alive_at_once_stay_independent(folders, name):
    """Each instance gets its own start, all step interleaved, each ends where it would alone."""
    folder = folders[name]
    md = read_model_description(folder + "/modelDescription.xml")
    start = "y_start" if name == "MaglevPlant" else "y_hat_start"
    watch = "y" if name == "MaglevPlant" else "y_hat"
    slaves = []
    for k in range(INSTANCES + 1):  # the last one runs alone afterwards, as the witness
        s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=name,
                      instanceName=f"i{k}")
        slaves.append(s)

    def start_up(s, k):
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        if name == "MaglevObserverController":
            s.setBoolean([_vr(md, "estimate_from_operating_point")], [False])
        s.setReal([_vr(md, start)], [0.055 + 1e-4 * (k % INSTANCES)])
        s.exitInitializationMode()

    for k, s in enumerate(slaves[:-1]):
        start_up(s, k)
    for step in range(100):  # interleaved: every instance one step, then the next step
        for s in slaves[:-1]:
            s.doStep(currentCommunicationPoint=step * 1e-3, communicationStepSize=1e-3)
    ends = [s.getReal([_vr(md, watch)])[0] for s in slaves[:-1]]
    assert len(set(ends)) == INSTANCES and all(math.isfinite(e) for e in ends)
    for k in (0, 17, INSTANCES - 1):  # a lone instance with the same start ends bit-identically
        alone = slaves[-1]
        start_up(alone, k)
        for step in range(100):
            alone.doStep(currentCommunicationPoint=step * 1e-3, communicationStepSize=1e-3)
        assert alone.getReal([_vr(md, watch)])[0] == ends[k]
        alone.fmi2FreeInstance(alone.component)
    for s in slaves[:-1]:
        s.terminate()
        s.fmi2FreeInstance(s.component)
