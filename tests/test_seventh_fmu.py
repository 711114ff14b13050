"""A seventh FMU from one source file plus its reference model, through every command.

docs/examples/toy_pi/ holds ToyPI.py (an fmu_src-style model: a PI controller of the gap with
an integral advanced from its inputs, declared as ``STATE_FROM_INPUTS``), ToyPI_reference.py
(its second implementation for the reference) and a scenario. The test copies the two model
files into a temporary folder named by ``$MBSS_MODEL_PATH`` (the extension point of the FMU
registry and of reference.implemented) and runs, in fresh processes with that variable set:
``mbss run``, ``python -m reference.generate`` then ``mbss check``, ``mbss ssp``,
``mbss container`` (Gauss-Seidel refused from the declared property, Jacobi written and its
trace the harness's) and ``mbss sweep``; ``mbss build --edition native`` skips it with a note.
No file of the repository is edited to add it.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from harness import registry
from reference import implemented

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "examples" / "toy_pi"
SCENARIO = "toy_pi_model_error"


@dataclass(frozen=True)
class Toy:
    root: Path
    models: Path
    fmus: Path
    env: dict

    def run(self, *args: str, module: str = "harness") -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", module, *args], cwd=self.root,
                              env=self.env, capture_output=True, text=True, timeout=600)

    @property
    def scenario(self) -> str:
        return str(self.root / f"{SCENARIO}.toml")


@pytest.fixture(scope="module")
def toy(tmp_path_factory, built_fmus) -> Toy:
    root = tmp_path_factory.mktemp("seventh")
    models, fmus = root / "models", root / "fmus"
    models.mkdir()
    fmus.mkdir()
    for name in ("ToyPI.py", "ToyPI_reference.py"):
        shutil.copy(EXAMPLE / name, models / name)
    shutil.copy(EXAMPLE / f"{SCENARIO}.toml", root / f"{SCENARIO}.toml")
    shutil.copy(built_fmus["MaglevPlant"], fmus / "MaglevPlant.fmu")  # ToyPI: built on use
    env = {**os.environ, registry.MODEL_PATH_VARIABLE: str(models), "MBSS_FMU_DIR": str(fmus),
           "PYTHONPATH": str(ROOT)}
    return Toy(root, models, fmus, env)


@pytest.fixture(scope="module")
def ran(toy) -> subprocess.CompletedProcess:
    return toy.run("run", toy.scenario, "-o", str(toy.root / "out"))


def test_the_registry_and_the_reference_find_it_on_the_model_path(toy, monkeypatch):
    monkeypatch.setenv(registry.MODEL_PATH_VARIABLE, str(toy.models))
    source = registry.discover()["ToyPI"]
    assert source.script == toy.models / "ToyPI.py"
    assert {p.name for p in source.modules} >= {"mbss_controller_core.py", "mbss_fmu_base.py"}
    assert all(p.parent == registry.SOURCE_DIR for p in source.modules)
    assert dict(source.properties) == {"ROLE": "controller",
                                       "STATE_FROM_INPUTS": "its integral z of y - y_set",
                                       "DESIGN": None, "STEP_COST": 1.0, "NATIVE_MODEL": None}
    model = implemented.extra_models({implemented.MODEL_PATH_VARIABLE: str(toy.models)})
    assert model["ToyPI"].role == "controller" and model["ToyPI"].state_from_inputs
    assert model["ToyPI"].design is None


@pytest.mark.slow
def test_it_runs_and_meets_its_expectation(toy, ran):
    assert ran.returncode == 0, ran.stderr
    assert "expectation:    met" in ran.stdout
    assert "none: ToyPI has no model-based design" in ran.stdout
    assert (toy.fmus / "ToyPI.fmu").is_file() and (toy.root / "out" / f"{SCENARIO}.csv").is_file()


@pytest.mark.slow
def test_a_design_for_it_is_refused_from_its_declaration(toy, ran):
    refused = toy.run("run", toy.scenario, "--design", "keep_gap", "-o", str(toy.root / "x"))
    assert refused.returncode == 2
    assert refused.stderr.strip() == (
        "mbss: error: --design keep_gap: ToyPI has no model-based design (its model class "
        "declares DESIGN = None); expected no [design] table and no --design for it")


@pytest.mark.slow
def test_it_checks_against_the_reference_of_its_reference_model(toy, ran):
    refs = toy.root / "refs"
    made = toy.run(SCENARIO, "--scenario-dir", str(toy.root), "--out", str(refs),
                   module="reference.generate")
    assert made.returncode == 0, made.stderr
    assert (refs / f"{SCENARIO}_ref.opt").read_text().count("Controller, ToyPI") == 1
    checked = toy.run("check", toy.scenario, "--references", str(refs))
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "1 passed, 0 failed" in checked.stdout
    # teeth: a reference whose e is 1 mV off everywhere is refused
    wrong = toy.root / "wrong"
    shutil.copytree(refs, wrong)
    stored = wrong / f"{SCENARIO}_ref.csv"
    header, *body = stored.read_text().splitlines()
    e = [c.strip('"') for c in header.split(",")].index("e")
    shifted = []
    for line in body:
        cells = line.split(",")
        cells[e] = repr(float(cells[e]) + 1e-3)
        shifted.append(",".join(cells))
    stored.write_text("\n".join([header, *shifted]) + "\n")
    refused = toy.run("check", toy.scenario, "--references", str(wrong))
    assert refused.returncode == 1, refused.stdout + refused.stderr
    assert "0 passed, 1 failed" in refused.stdout


@pytest.mark.slow
def test_its_ssp_package_holds_it(toy, ran):
    out = toy.root / "toy.ssp"
    made = toy.run("ssp", toy.scenario, "-o", str(out))
    assert made.returncode == 0, made.stderr
    with zipfile.ZipFile(out) as z:
        names = z.namelist()
        ssd = z.read("SystemStructure.ssd").decode()
    assert {"resources/ToyPI.fmu", "resources/MaglevPlant.fmu"} <= set(names)
    assert 'source="resources/ToyPI.fmu"' in ssd
    assert '<ssd:Connector name="k_i" kind="parameter"' in ssd


_COMPARE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from fmpy import simulate_fmu
    from harness.container import input_signals, write_container
    from harness.session import simulate
    from harness.scenario import load_scenario
    path, out = sys.argv[1], sys.argv[2]
    scenario = load_scenario(path)
    box = write_container(path, output=out, algorithm="jacobi", build=False)
    got = simulate_fmu(out, stop_time=1.0, output_interval=scenario.step,
                       input=input_signals(scenario, box, stop_time=1.0))
    want = simulate(scenario, algorithm="jacobi", stop_time=1.0).array
    worst = {c: float(np.max(np.abs(got[c].astype(float) - want[c].astype(float))))
             for c in box.outputs}
    print(json.dumps({**worst, "rows": [len(got), len(want)]}))
""")


@pytest.mark.slow
def test_its_container_follows_its_declared_state_from_inputs(toy, ran):
    pytest.importorskip("fmu_manipulation_toolbox")
    refused = toy.run("container", toy.scenario, "-o", str(toy.root / "gs.fmu"))
    assert refused.returncode == 2
    assert refused.stderr.startswith("mbss: error: ToyPI: no exact gauss-seidel schedule")
    assert "advances its integral z of y - y_set with the plant's outputs" in refused.stderr
    assert not (toy.root / "gs.fmu").exists()
    compared = subprocess.run([sys.executable, "-c", _COMPARE, toy.scenario,
                               str(toy.root / "jacobi.fmu")], cwd=toy.root, env=toy.env,
                              capture_output=True, text=True, timeout=600)
    assert compared.returncode == 0, compared.stderr
    worst = json.loads(compared.stdout.splitlines()[-1])
    assert worst.pop("rows") == [1001, 1001]
    assert set(worst) == {"y", "v", "i", "contact", "e"}
    assert all(value == 0.0 for value in worst.values()), worst  # bit for bit


@pytest.mark.slow
def test_it_sweeps(toy, ran):
    spec = toy.root / "toy_pi_gain.toml"
    spec.write_text(f'[sweep]\ndescription = "ToyPI: the integral gain halved and doubled."\n'
                    f'scenario = {json.dumps(toy.scenario)}\nstop_time = 3.0\n'
                    '[grid]\n"controller.k_i" = [1440.0, 2880.0, 5760.0]\n')
    out = toy.root / "sweep"
    swept = toy.run("sweep", str(spec), "--workers", "0", "-o", str(out))
    assert swept.returncode == 0, swept.stdout + swept.stderr
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["controller.k_i"]) for r in rows] == [1440.0, 2880.0, 5760.0]
    assert {r["status"] for r in rows} == {"ok"}
    finals = {r["final_y"] for r in rows}
    assert len(finals) == 3  # the gain changes the trace


@pytest.mark.slow
def test_the_native_build_skips_it_with_a_note(toy):
    from harness.native_build import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler: the native build is refused before any FMU")
    built = toy.run("build", "--edition", "native", "--only", "ToyPI", "--dest",
                    str(toy.root / "native_dest"))
    assert built.returncode == 0, built.stderr
    assert ("ToyPI: no native edition (its model class declares NATIVE_MODEL = None"
            in built.stdout)
    assert not list((toy.root / "native_dest").rglob("ToyPI.fmu"))
