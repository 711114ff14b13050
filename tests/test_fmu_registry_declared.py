"""What differs between FMUs is declared on their model classes and read from there, once.

The registry reads the declared properties from the sources (harness.declared); the harness
asks the registry, never an FMU name; the reference's own table (reference.implemented.MODELS)
agrees with the declarations and with the variable tables.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from harness.declared import PROPERTIES, declared_properties
from harness.errors import FMUBuildError
from harness.native_sources import NATIVE_DIR, native_names
from harness.registry import FMU_NAMES, FMU_SOURCES, SOURCE_DIR, declared, discover
from reference.errors import ScenarioError
from reference.implemented import MODELS, PLANT_OUTPUTS, extra_models

ROOT = Path(__file__).resolve().parents[1]
#: The FMU names the harness may still write, and why: examples in docstrings and help texts.
NAMED_IN_HARNESS = {
    "harness/commands.py": 1,        # --help of `mbss fmu`: "model identifier (e.g. ...)"
    "harness/fmus.py": 1,            # fmu_path's docstring: an example identifier
    "harness/wiring.py": 2,          # FMUInterface's docstring: examples of names in messages
    "harness/sweep/analysis.py": 1,  # a comment: where the magnet face's value comes from
}


@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_properties_read_from_the_source_are_the_classes(name):
    source = FMU_SOURCES[name]
    cls = source.model_class()
    assert dict(source.properties) == {key: getattr(cls, key) for key in PROPERTIES}


@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_reference_table_agrees_with_the_declarations(name):
    props, model = FMU_SOURCES[name].properties, MODELS[name]
    assert model.role == props["ROLE"]
    assert model.design == props["DESIGN"]
    assert model.state_from_inputs == (props["STATE_FROM_INPUTS"] is not None)
    inputs = [v for v in FMU_SOURCES[name].model_class().VARIABLES if v.causality == "input"]
    connected = PLANT_OUTPUTS if model.role == "controller" else ("e",)
    if model.role == "controller":  # the plant outputs it reads, in the FMU's order
        assert model.inputs == tuple(v.name for v in inputs if v.name in PLANT_OUTPUTS)
    assert dict(model.free_inputs) == {v.name: v.start for v in inputs
                                       if v.name not in connected}


def test_the_declared_native_models_are_the_c_models():
    declared_files = {FMU_SOURCES[n].properties["NATIVE_MODEL"] for n in native_names()}
    assert all((NATIVE_DIR / "models" / f).is_file() for f in declared_files)
    on_disk = {p.name for p in (NATIVE_DIR / "models").glob("*.c")
               if not p.name.startswith("mbss_")}
    assert declared_files == on_disk


def test_an_fmu_outside_the_registry_has_its_roles_defaults():
    assert declared("elsewhere.fmu", "controller")["DESIGN"] == "operating_point"
    assert declared("elsewhere.fmu", "plant")["DESIGN"] is None
    assert declared("elsewhere.fmu", "controller")["STATE_FROM_INPUTS"] is None


def _model(tmp_path, body: str) -> Path:
    (tmp_path / "NewModel.py").write_text(
        "from mbss_controller_core import ControllerModel\n\n\n"
        f"class NewModel(ControllerModel):\n{body}")
    return tmp_path / "NewModel.py"


def test_a_model_inherits_the_declarations_of_its_bases(tmp_path):
    path = _model(tmp_path, "    STATE_FROM_INPUTS = 'its integral'\n")
    got = declared_properties(path, "NewModel", (tmp_path, SOURCE_DIR))
    assert got == {"ROLE": "controller", "STATE_FROM_INPUTS": "its integral",
                   "DESIGN": "operating_point", "STEP_COST": 1.0, "NATIVE_MODEL": None}
    assert discover(tmp_path)["NewModel"].role == "controller"


@pytest.mark.parametrize("body, message", [
    ("    DESIGN = 'sometimes'\n", r"NewModel: DESIGN = 'sometimes'; expected one of "
                                   r"'operating_point', 'set_point', None"),
    ("    STEP_COST = 2 * 1.5\n", r"NewModel.py:5: NewModel.STEP_COST must be a literal"),
    ("    ROLE = 'observer'\n", r"NewModel: ROLE = 'observer'; expected one of 'plant'"),
])
def test_a_bad_declaration_is_named(tmp_path, body, message):
    path = _model(tmp_path, body)
    with pytest.raises(FMUBuildError, match=message):
        declared_properties(path, "NewModel", (tmp_path, SOURCE_DIR))


def test_a_model_without_the_base_declarations_is_named(tmp_path):
    (tmp_path / "Bare.py").write_text("class Bare:\n    ROLE = 'plant'\n")
    with pytest.raises(FMUBuildError, match="Bare: no class of its chain declares "
                                            "STATE_FROM_INPUTS"):
        dict(discover(tmp_path)["Bare"].properties)


def test_no_harness_module_names_an_fmu_but_in_examples():
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, FMU_NAMES)) + r")\b")
    found = {}
    for path in sorted((ROOT / "harness").rglob("*.py")):
        count = len(pattern.findall(path.read_text(encoding="utf-8")))
        if count:
            found[path.relative_to(ROOT).as_posix()] = count
    assert found == NAMED_IN_HARNESS
    assert not pattern.findall((ROOT / "build_fmu.py").read_text())


def test_the_model_path_adds_folders_and_cannot_replace_a_shipped_fmu(tmp_path, monkeypatch):
    (tmp_path / "MaglevPlant.py").write_text("class MaglevPlant:\n    pass\n")
    (tmp_path / "Extra.py").write_text(
        "from mbss_plant_core import PlantModel\n\n\nclass Extra(PlantModel):\n    pass\n")
    monkeypatch.setenv("MBSS_MODEL_PATH", f"{tmp_path / 'missing'}{os.pathsep}{tmp_path}")
    with pytest.warns(UserWarning, match=r"MaglevPlant\.py: MaglevPlant is .*fmu_src.*"
                                         r"MaglevPlant\.py already; this one is left out"):
        found = discover()
    assert found["MaglevPlant"].script == SOURCE_DIR / "MaglevPlant.py"
    assert found["Extra"].role == "plant" and found["Extra"].script == tmp_path / "Extra.py"
    assert set(found) == {*FMU_NAMES, "Extra"}


def test_the_reference_model_path_cannot_replace_a_shipped_model(tmp_path):
    (tmp_path / "MaglevLQR_reference.py").write_text("MODEL = None\n")
    (tmp_path / "Wrong_reference.py").write_text("MODEL = 3\n")
    env = {"MBSS_MODEL_PATH": str(tmp_path)}
    with pytest.warns(UserWarning, match="MaglevLQR is implemented already"), \
            pytest.raises(ScenarioError, match=r"Wrong_reference\.py: expected MODEL = "):
        extra_models(env)
