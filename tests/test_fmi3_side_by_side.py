"""An FMI 2 and an FMI 3 edition of the same FMUs loaded and run side by side in one process.

pythonfmu and pythonfmu3 both put the FMU's resources folder on the host interpreter's
``sys.path`` and import the FMU's script by its name.  The two editions' scripts have names of
their own (``<Name>_fmi2``, ``<Name>_fmi3``), as do the front ends (``mbss_fmi2`` with
``pythonfmu``, ``mbss_fmi3`` with ``pythonfmu3``); the model (``<Name>``) and the cores
(``mbss_*``) import neither package and are shared: whichever FMU is loaded first provides them,
and both editions of one build ship the same files.  Each order is run in a fresh interpreter
(the test process has the cores imported from ``fmu_src/`` already), the closed loops of both
editions advancing together.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from test_fmi3_fmus import fmi3_editions

PAIR = ("MaglevPlant", "MaglevStateFeedback")

# One closed loop per edition, stepped together: plant outputs -> controller inputs -> e.
_RUN = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

paths, order = json.loads(sys.argv[1]), json.loads(sys.argv[2])

class Inst:
    def __init__(self, path, version, **params):
        md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        cls = FMU3Slave if version == 3 else FMU2Slave
        self.s = cls(guid=md.guid, unzipDirectory=extract(path), instanceName=path,
                     modelIdentifier=md.coSimulation.modelIdentifier)
        self.s.instantiate()
        if version == 3:
            self.s.enterInitializationMode(startTime=0.0)
            self.get, self.set = self.s.getFloat64, self.s.setFloat64
        else:
            self.s.setupExperiment(startTime=0.0)
            self.s.enterInitializationMode()
            self.get, self.set = self.s.getReal, self.s.setReal
        self.write(**params)
        self.s.exitInitializationMode()

    def read(self, *names):
        return self.get([self.vr[n] for n in names])

    def write(self, **values):
        self.set([self.vr[n] for n in values], list(values.values()))

loops = {}
for version in order:  # all instances of the first edition are made before the second's
    loops[version] = [Inst(paths[str(version)]["plant"], version, y_start=0.065),
                      Inst(paths[str(version)]["ctrl"], version)]
traces = {v: [] for v in loops}
for k in range(200):
    for version, (plant, ctrl) in loops.items():
        y, v, i = plant.read("y", "v", "i")
        ctrl.write(y=y, v=v, i=i)
        (e,) = ctrl.read("e")
        plant.write(e=e)
        plant.s.doStep(k * 1e-3, 1e-3)
        ctrl.s.doStep(k * 1e-3, 1e-3)
        traces[version].append([y, v, i, e])
modules = {name: getattr(sys.modules.get(name), "__file__", None)
           for name in ("MaglevPlant", "MaglevPlant_fmi2", "MaglevPlant_fmi3", "mbss_fmu_base",
                        "mbss_fmi2", "mbss_fmi3", "pythonfmu", "pythonfmu3")}
for (plant, ctrl) in loops.values():
    for inst in (plant, ctrl):
        inst.s.terminate()
        inst.s.freeInstance()
print(json.dumps({"traces": {str(k): v for k, v in traces.items()}, "modules": modules}))
"""


@pytest.fixture(scope="module")
def pair_paths(built_fmus) -> dict[str, dict[str, str]]:
    """``{"2": {"plant": path, "ctrl": path}, "3": {...}}`` of the two FMUs of :data:`PAIR`."""
    built = fmi3_editions(built_fmus)
    return {str(v): {"plant": str(built[v][PAIR[0]]), "ctrl": str(built[v][PAIR[1]])}
            for v in (2, 3)}


def run_side_by_side(paths, order):
    proc = subprocess.run([sys.executable, "-c", _RUN, json.dumps(paths), json.dumps(order)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.mark.parametrize("order", [[2, 3], [3, 2]], ids=["fmi2-first", "fmi3-first"])
def test_fmi2_and_fmi3_editions_run_side_by_side(pair_paths, order):
    out = run_side_by_side(pair_paths, order)
    traces, modules = out["traces"], out["modules"]
    assert traces["2"] == traces["3"]  # the same loop, bit for bit, in both editions
    assert traces["2"][-1] != traces["2"][0]  # and it moved (the state feedback's transient)
    # each edition imported its own script and front end, from its own resources folder
    for version in (2, 3):
        for name in (f"MaglevPlant_fmi{version}", f"mbss_fmi{version}"):
            assert modules[name] and "resources" in modules[name], name
    assert modules["pythonfmu"] and modules["pythonfmu3"]
    # the model and the cores: one copy, from the FMU loaded first
    shared = Path(modules["MaglevPlant"]).parent
    assert Path(modules["mbss_fmu_base"]).parent == shared
    assert Path(modules[f"MaglevPlant_fmi{order[0]}"]).parent == shared
    assert Path(modules[f"MaglevPlant_fmi{order[1]}"]).parent != shared


def test_side_by_side_matches_one_edition_alone(pair_paths):
    alone = run_side_by_side({"2": pair_paths["2"]}, [2])
    both = run_side_by_side(pair_paths, [3, 2])
    assert both["traces"]["2"] == alone["traces"]["2"]
    assert alone["modules"]["MaglevPlant_fmi3"] is None and alone["modules"]["pythonfmu3"] is None


_MIXED = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

first, other = sys.argv[1], sys.argv[2]
md = read_model_description(first)
a = FMU2Slave(guid=md.guid, unzipDirectory=extract(first), instanceName="first",
              modelIdentifier=md.coSimulation.modelIdentifier)
a.instantiate()
md = read_model_description(other)
b = FMU3Slave(guid=md.guid, unzipDirectory=extract(other), instanceName="other",
              modelIdentifier=md.coSimulation.modelIdentifier)
messages = []
log = fmi3LogMessageCallback(lambda env, status, category, m: messages.append(m.decode()))
try:
    b.instantiate(logMessage=log, loggingOn=True)
    b.enterInitializationMode(startTime=0.0)  # (the messages of instantiation come with it)
    made = True
except Exception:
    made = False
print(json.dumps({"made": made, "messages": messages}))
"""


def _another_build(path: Path, into: Path) -> Path:
    """A copy of the FMU ``path`` whose ``mbss_plant_core.py`` differs (as another build's)."""
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(into, "w") as out:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "resources/mbss_plant_core.py":
                data += b"\n# another build\n"
            out.writestr(item, data)
    return into


def test_an_fmu_of_another_build_warns_by_name(pair_paths, tmp_path):
    other = _another_build(Path(pair_paths["3"]["plant"]), tmp_path / "MaglevPlant.fmu")
    proc = subprocess.run([sys.executable, "-c", _MIXED, pair_paths["2"]["plant"], str(other)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["made"]
    warned = [m for m in out["messages"] if m.startswith("mbss_plant_core: this process runs")]
    assert len(warned) == 1 and "expected FMUs of one mbss build per process" in warned[0]
    assert str(tmp_path) not in warned[0].split(", not ")[0]  # the file run is the first FMU's
    # the modules both builds share unchanged are not named
    assert not any(m.startswith("mbss_fmu_base:") for m in out["messages"])


_SIMULATE = r"""
import json, math, sys
from fmpy import simulate_fmu

paths, lines = json.loads(sys.argv[1]), []
for path in paths:  # each run extracts the FMU into a folder of its own and deletes it after
    result = simulate_fmu(path, stop_time=2.0, output_interval=1e-3,
                          logger=lambda *a: lines.append(a[-1].decode()),
                          debug_logging=False)
    assert abs(result["time"][-1] - 2.0) < 1e-9 and len(result) == 2001, path
    assert all(math.isfinite(float(x)) for c in result.dtype.names for x in result[c]), path
print(json.dumps(lines))
"""


def test_every_edition_simulates_in_one_process_without_a_warning(built_fmus):
    """fmpy.simulate_fmu of all twelve FMUs, one after the other in one process: the folders of
    the FMUs run before are gone, and the modules they loaded are not taken for another build's."""
    paths = [str(p) for v in (2, 3) for p in fmi3_editions(built_fmus)[v].values()]
    proc = subprocess.run([sys.executable, "-c", _SIMULATE, json.dumps(paths)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert [m for m in json.loads(proc.stdout.splitlines()[-1]) if "this process runs" in m] == []
