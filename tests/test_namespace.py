"""One import name when installed: ``mbss`` (harness/ of the clone), with mbss.reference and
mbss.fmu_src inside it, and nothing else at the top level of site-packages (issue 21).

The fast tests read the sources: every package folder is in pyproject's list, and no library
module imports harness, reference, fmu_src or mbss by an absolute name (the intra-package
imports are relative; harness/layers.py alone names the reference, for both layouts) or gives
importlib a module name of the clone's layout. The slow
one installs the source tree with ``pip install --target`` and runs mbss from there: the public
API, ``python -m mbss``, the entry point and a build from the installed FMU sources.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
#: the clone's folders -> their import names when installed
LAYOUT = {"harness": "mbss", "reference": "mbss.reference", "fmu_src": "mbss.fmu_src"}
ROUTER = "harness/layers.py"
SCENARIO = "linear_state_feedback"


def _setuptools() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"]


def test_every_package_folder_is_installed_under_mbss():
    config = _setuptools()
    assert config["package-dir"] == {name: folder for folder, name in LAYOUT.items()}
    folders = sorted(p.parent.relative_to(ROOT) for top in LAYOUT
                     for p in (ROOT / top).rglob("__init__.py"))
    expected = {LAYOUT[f.parts[0]] + "".join(f".{part}" for part in f.parts[1:])
                for f in folders}
    assert set(config["packages"]) == expected


def test_the_entry_point_and_the_package_data_name_mbss():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["scripts"] == {"mbss": "mbss.cli:main"}
    data = _setuptools()["package-data"]
    assert set(data) <= set(_setuptools()["packages"])
    assert "scenarios/*.toml" in data["mbss"] and "*.csv" in data["mbss.reference"]


def absolute_imports(path: Path, root: Path = ROOT) -> list[str]:
    """``file:line: name`` of every import of harness, reference, fmu_src or mbss by its
    absolute name in ``path`` (also inside functions)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module or ""]
        else:
            continue
        found += [f"{path.relative_to(root).as_posix()}:{node.lineno}: {n}" for n in names
                  if n.split(".")[0] in (*LAYOUT, "mbss")]
    return found


def test_library_modules_import_their_package_relatively():
    offenders = [hit for top in ("harness", "reference") for p in sorted((ROOT / top).rglob("*.py"))
                 if p.relative_to(ROOT).as_posix() != ROUTER for hit in absolute_imports(p)]
    # fmu_src's scripts import their helpers by flat names (as inside an FMU): never fmu_src.x
    offenders += [hit for p in sorted((ROOT / "fmu_src").rglob("*.py"))
                  for hit in absolute_imports(p)]
    assert offenders == [], "absolute imports (use relative ones, or harness.layers):\n" + \
        "\n".join(offenders)


def test_the_lint_sees_an_absolute_import(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from . import x\n\ndef f():\n    from harness.errors import MbssError\n"
                     "    import reference.opt\n    import mbss\n")
    assert absolute_imports(probe, tmp_path) == [
        "probe.py:4: harness.errors", "probe.py:5: reference.opt", "probe.py:6: mbss"]


_BY_NAME = ("import_module", "files", "find_spec")


def named_modules(path: Path, root: Path = ROOT) -> list[str]:
    """``file:line: text`` of every literal module name of the clone's layout given to
    importlib (``import_module``, ``resources.files``, ``find_spec``) in ``path``: installed,
    it would name a package that is not there (use ``__package__`` or ``__name__``)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        func = getattr(node, "func", None)
        name = getattr(func, "attr", getattr(func, "id", None))
        if isinstance(node, ast.Call) and name in _BY_NAME and node.args:
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str) and \
                    arg.value.split(".")[0] in LAYOUT:
                found.append(f"{path.relative_to(root).as_posix()}:{node.lineno}: {arg.value}")
    return found


def test_no_module_is_named_by_its_clone_name_at_run_time(tmp_path):
    hits = [h for top in LAYOUT for p in sorted((ROOT / top).rglob("*.py"))
            for h in named_modules(p)]
    assert hits == []
    probe = tmp_path / "probe.py"
    probe.write_text("import importlib\nimportlib.import_module('harness.build')\n"
                     "importlib.import_module(f'{__package__}.build')\n")
    assert named_modules(probe, tmp_path) == ["probe.py:2: harness.build"]


def test_the_router_is_the_only_module_naming_the_reference():
    hits = absolute_imports(ROOT / ROUTER)
    assert hits and all(h.split(": ")[1].startswith("reference") for h in hits)


# ---------------------------------------------------------------------------------------------
# installed with pip --target

_CLEAN_SYS_PATH = """
import sys
# the editable install of the clone (a meta path finder) out of the way
sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
"""

_API = _CLEAN_SYS_PATH + """
import dataclasses, importlib.util, json
import mbss
for name in ("harness", "reference", "fmu_src"):
    assert importlib.util.find_spec(name) is None, name
scenario = dataclasses.replace(mbss.load_scenario(sys.argv[1]), stop_time=0.2)
result = mbss.simulate(scenario, fmu_dir=sys.argv[2])
from mbss.registry import SOURCE_DIR, FMU_SOURCES
from mbss import layers
print(json.dumps({"mbss": mbss.__file__, "status": result.status, "rows": len(result.array),
                  "y0": float(result.array["y"][0]), "api": sorted(mbss.__all__),
                  "sources": str(SOURCE_DIR), "fmus": sorted(FMU_SOURCES),
                  "reference": layers.REFERENCE, "reference_dir": str(layers.REFERENCE_DIR),
                  "scenario_dir": str(layers.load("generate").SCENARIO_DIR)}))
"""


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    """A copy of the source tree installed with ``pip install --no-deps --target``."""
    tmp = tmp_path_factory.mktemp("namespace")
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".venv", ".git", "dist", "out", "build", "*.egg-info", "__pycache__", ".*_cache"))
    folder = tmp / "site"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # not the clone's
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index",
                           "--no-build-isolation", "--quiet", "--target", str(folder),
                           str(source)], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    return folder


def _run(args, folder: Path, cwd: Path):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MBSS_FMU_DIR")}
    env.update(PYTHONPATH=str(folder), HOME=str(cwd), XDG_DATA_HOME=str(cwd / "data"),
               MPLBACKEND="Agg")
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=600)


@pytest.mark.slow
def test_installed_mbss_is_the_only_top_level_name(target, built_fmus, tmp_path):
    tops = {p.name for p in target.iterdir()}
    assert tops == {"mbss", "mbss-0.1.0.dist-info", "bin"}, tops
    assert (target / "mbss" / "reference" / f"{SCENARIO}_ref.csv").is_file()
    assert (target / "mbss" / "scenarios" / f"{SCENARIO}.toml").is_file()
    fmu_dir = next(iter(built_fmus.values())).resolve().parent
    proc = _run([sys.executable, "-c", _API, SCENARIO, fmu_dir], target, tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert Path(out["mbss"]).is_relative_to(target)
    assert (out["status"], out["rows"], out["y0"]) == ("ok", 201, 0.065)
    assert {"simulate", "Session", "SimulationResult", "load_scenario", "check_result"} <= set(
        out["api"])
    assert Path(out["sources"]) == target / "mbss" / "fmu_src"
    assert len(out["fmus"]) >= 6 and "MaglevPlant" in out["fmus"]
    assert out["reference"] == "mbss.reference"
    assert Path(out["reference_dir"]) == target / "mbss" / "reference"
    assert Path(out["scenario_dir"]) == target / "mbss" / "scenarios"  # the reference's --all


@pytest.mark.slow
def test_python_m_mbss_and_the_entry_point(target, tmp_path):
    # (the editable install's finder comes after sys.path: the target's mbss is found first)
    proc = _run([sys.executable, "-m", "mbss", "--help"], target, tmp_path)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: mbss"), proc.stderr
    proc = _run([target / "bin" / "mbss", "--version"], target, tmp_path)
    assert proc.returncode == 0 and proc.stdout.strip() == "mbss 0.1.0", proc.stderr
    proc = _run([sys.executable, "-m", "harness", "--help"], target, tmp_path)
    assert proc.returncode == 1 and "No module named harness" in proc.stderr


@pytest.mark.slow
def test_the_installed_fmu_sources_build(target, tmp_path):
    """pythonfmu builds an FMU from mbss/fmu_src/ of the install (not from the clone)."""
    proc = _run([sys.executable, "-m", "mbss", "build", "--only", "MaglevStateFeedback",
                 "--fmi-version", "2", "--dest", "fmus"], target, tmp_path)
    assert proc.returncode == 0, proc.stderr
    built = tmp_path / "fmus" / "MaglevStateFeedback.fmu"
    assert built.is_file()
    import zipfile

    names = zipfile.ZipFile(built).namelist()
    assert "resources/MaglevStateFeedback.py" in names and "resources/mbss_fmu_base.py" in names
