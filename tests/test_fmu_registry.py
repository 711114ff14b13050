"""The FMU scripts in fmu_src/ are the one registry; every other list of FMUs agrees with it."""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from harness import fmus
from harness.errors import FMUBuildError, FMUNotFoundError
from harness.registry import FMU_NAMES, FMU_SOURCES, REQUIREMENTS, SOURCE_DIR, discover
from harness.scenario import load_scenario, scenario_names
from harness.xsd import xs_double
from reference import models as ref_models
from reference import scenario as ref_scenario

ROOT = Path(__file__).resolve().parents[1]
ROLES = ("plant", "controller")


def by_role(role):
    return {name for name, source in FMU_SOURCES.items() if source.role == role}


def test_the_registry_is_every_script_that_defines_its_own_slave_class():
    from mbss_fmu_base import MbssModel

    assert (ROOT / "fmu_src").resolve() == SOURCE_DIR
    assert tuple(sorted(FMU_NAMES)) == FMU_NAMES and "MaglevPlant" in FMU_NAMES
    for path in sorted(SOURCE_DIR.glob("*.py")):
        module = __import__(path.stem) if path.stem != "__init__" else None
        cls = getattr(module, path.stem, None)
        # what the source reading found agrees with what importing finds
        is_slave = isinstance(cls, type) and issubclass(cls, MbssModel)
        assert is_slave == (path.stem in FMU_NAMES), path.name
    for name, source in FMU_SOURCES.items():
        cls = source.slave_class()
        assert source.script == SOURCE_DIR / f"{name}.py"
        assert cls.__name__ == name and cls.ROLE in ROLES
        assert cls(instance_name="t").modelName == name


def test_the_build_discovers_a_new_script_with_its_helpers_and_packages(tmp_path):
    (tmp_path / "mbss_helper.py").write_text("import numpy\nimport json\n")
    (tmp_path / "MaglevNew.py").write_text(
        "import math\nimport mbss_helper\nfrom pythonfmu import Fmi2Slave\n\n\n"
        "class MaglevNew(Fmi2Slave):\n    pass\n")
    (tmp_path / "mbss_other.py").write_text("class Other:\n    pass\n")
    found = discover(tmp_path)
    assert list(found) == ["MaglevNew"]
    assert found["MaglevNew"].modules == (tmp_path / "mbss_helper.py",)
    assert found["MaglevNew"].requirements() == [REQUIREMENTS["numpy"]]


def test_a_package_without_a_requirement_line_is_named(tmp_path):
    (tmp_path / "MaglevNew.py").write_text("import pandas\n\n\nclass MaglevNew:\n    pass\n")
    with pytest.raises(FMUBuildError, match="MaglevNew: imports 'pandas', which has no "):
        discover(tmp_path)["MaglevNew"].requirements()


def test_the_harness_lists_the_registry():
    assert fmus.FMU_NAMES == FMU_NAMES
    with pytest.raises(FMUNotFoundError, match=f"expected one of {', '.join(FMU_NAMES)}"):
        fmus.fmu_path("MaglevNothing", fmu_dir=ROOT)


@pytest.mark.parametrize("role, implemented", [("plant", ref_scenario.PLANT_FMUS),
                                               ("controller", ref_scenario.CONTROLLER_FMUS)])
def test_the_reference_implements_every_fmu_of_its_role(role, implemented):
    assert sorted(implemented) == sorted(by_role(role))


@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_reference_defaults_are_the_variable_tables(name):
    expected = FMU_SOURCES[name].parameter_defaults()
    documented = ref_models.FMU_PARAMETERS[name]
    assert list(documented) == [n for n in documented if n in expected]
    assert set(documented) == set(expected)
    for key, value in documented.items():
        # None in the reference: "follows another parameter", which the FMU writes as NaN
        assert (math.isnan(expected[key]) if value is None else value == expected[key]), key


@pytest.mark.parametrize("name", scenario_names())
def test_scenarios_name_fmus_of_the_registry_in_their_role(name):
    scenario = load_scenario(name)
    assert scenario.plant.fmu in by_role("plant")
    assert scenario.controller.fmu in by_role("controller")


def test_the_contract_describes_every_fmu():
    # the site's FMU tables are generated from the registry: tests/test_docs_site.py
    contract = (ROOT / "harness" / "CONTRACT.md").read_text()
    headings = re.findall(r"^(Maglev\w+)", contract, flags=re.MULTILINE)
    assert sorted(headings) == sorted(FMU_NAMES)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_the_built_model_description_is_the_variable_table(built_fmus, name):
    with zipfile.ZipFile(built_fmus[name]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert root.find("CoSimulation").get("modelIdentifier") == name
    variables = FMU_SOURCES[name].slave_class().VARIABLES
    described = list(root.find("ModelVariables"))
    assert [sv.get("name") for sv in described] == [v.name for v in variables]
    for sv, var in zip(described, variables):
        assert (sv.get("causality"), sv.get("description")) == (var.causality, var.description)
        typed = sv.find(var.kind)
        assert typed is not None, var.name
        if var.kind == "Real":
            assert typed.get("unit") == (var.unit or "1"), var.name
            start = None if var.start is None else xs_double(var.start)
            assert typed.get("start") == start, var.name
