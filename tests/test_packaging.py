"""mbss as an installed package: sdist and wheel, a non-editable install, the CLI outside a clone.

The wheel is built offline from this environment (``python -m build --no-isolation`` on a copy of
the source tree), installed with ``pip --no-deps --no-index`` into a fresh venv whose only other
packages are this environment's (a ``.pth`` line, so the dependencies need no download; the
editable install of this clone is not active there). Every command then runs from a temporary
folder outside the repository, with a temporary per-user data folder and no ``MBSS_FMU_DIR``.
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from reference import read_opt

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "linear_state_feedback"
_NOT_SOURCES = shutil.ignore_patterns(".venv", ".git", "dist", "out", "build", "*.egg-info",
                                      "__pycache__", ".pytest_cache", ".ruff_cache")


def run(args, **kwargs):
    # never the clone on the path (conftest gives it to the tests' processes): pip would take
    # its mbss.egg-info for an installed mbss and skip the wheel
    kwargs.setdefault("env", {k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    proc = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300,
                          **kwargs)
    assert proc.returncode == 0, f"{args}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    """``(sdist, wheel)`` built from a copy of the source tree (nothing is written here)."""
    tmp = tmp_path_factory.mktemp("packaging")
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=_NOT_SOURCES)
    run([sys.executable, "-m", "build", "--no-isolation", "--outdir", tmp / "dist", source])
    (sdist,), (wheel,) = (tmp / "dist").glob("*.tar.gz"), (tmp / "dist").glob("*.whl")
    return sdist, wheel


@pytest.fixture(scope="module")
def venv(dists, tmp_path_factory):
    """A fresh venv with the wheel installed (not editable); returns its folder."""
    folder = tmp_path_factory.mktemp("venv") / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", folder])
    python = folder / "bin" / "python"
    purelib = run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"])
    deps = "\n".join(site.getsitepackages()) + "\n"
    (Path(purelib.stdout.strip()) / "_mbss_test_dependencies.pth").write_text(deps)
    run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
         "--no-build-isolation", "--quiet", dists[1]])
    return folder


@pytest.fixture()
def outside(tmp_path):
    """``(cwd, env)``: a folder outside the clone and an environment with its own data dirs."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("MBSS_FMU_DIR", "PYTHONPATH", "VIRTUAL_ENV")}
    env.update(HOME=str(tmp_path / "home"), XDG_DATA_HOME=str(tmp_path / "data"),
               MPLBACKEND="Agg")
    cwd = tmp_path / "work"
    cwd.mkdir()
    return cwd, env


def files_under(folder: Path) -> set[Path]:
    return {p.relative_to(folder) for p in folder.rglob("*")}


def test_twine_accepts_the_sdist_and_the_wheel(dists):
    out = run([sys.executable, "-m", "twine", "check", "--strict", *dists]).stdout
    assert out.count("PASSED") == 2


#: the clone's folders -> where the wheel puts them (the one import name mbss)
INSTALLED = {"harness": "mbss", "reference": "mbss/reference", "fmu_src": "mbss/fmu_src"}


def installed_path(path: Path) -> str:
    """Where the wheel puts the clone's file ``path`` (relative to the clone)."""
    top, *rest = path.parts
    return "/".join((INSTALLED[top], *rest))


def test_the_wheel_carries_the_fmu_sources_references_and_license(dists):
    import zipfile

    names = set(zipfile.ZipFile(dists[1]).namelist())
    assert {"mbss/fmu_src/MaglevPlant.py", "mbss/fmu_src/mbss_fmu_base.py", "mbss/CONTRACT.md",
            f"mbss/reference/{SCENARIO}_ref.csv", f"mbss/reference/{SCENARIO}_ref.opt",
            f"mbss/scenarios/{SCENARIO}.toml", "mbss/cloop/mbss_loop.c"} <= names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    # one import name: nothing but mbss and its metadata at the top level
    assert {n.split("/")[0] for n in names} == {"mbss", "mbss-0.1.0.dist-info"}
    # every module of the source tree's packages, so that no subcommand is lost in an install
    sources = {installed_path(p.relative_to(ROOT)) for top in INSTALLED
               for p in (ROOT / top).rglob("*.py")}
    assert sources - names == set()
    # and the native editions' C sources, which mbss build compiles
    native = {installed_path(p.relative_to(ROOT)) for p in (ROOT / "fmu_src" / "native").rglob("*")
              if p.suffix in (".c", ".h") or p.name == "LICENSE.txt"}
    assert native and native - names == set()


def test_the_installed_package_resolves_into_the_new_venv(venv, outside):
    cwd, env = outside
    code = ("import importlib.util, mbss, mbss.fmu_src, mbss.reference; "
            "print(mbss.__file__, mbss.fmu_src.__file__, mbss.reference.__file__); "
            "print(*(importlib.util.find_spec(n) for n in ('harness', 'reference', 'fmu_src')))")
    paths, others = run([venv / "bin" / "python", "-c", code], cwd=cwd, env=env).stdout.splitlines()
    assert all(Path(p).resolve().is_relative_to(venv.resolve()) for p in paths.split()), paths
    assert others == "None None None"
    version = run([venv / "bin" / "mbss", "--version"], cwd=cwd, env=env).stdout
    assert version.strip() == "mbss 0.1.0"


def test_build_run_check_from_outside_the_clone(venv, outside):
    cwd, env = outside
    mbss = venv / "bin" / "mbss"
    site_packages = next((venv / "lib").glob("python*/site-packages"))
    before = files_under(site_packages)
    built = run([mbss, "build"], cwd=cwd, env=env).stdout
    fmu_dir = Path(env["XDG_DATA_HOME"]) / "mbss" / "0.1.0" / "fmus"
    assert f"MaglevPlant: {fmu_dir / 'MaglevPlant.fmu'}" in built
    run([mbss, "run", SCENARIO, "-o", "out"], cwd=cwd, env=env)
    checked = run([mbss, "check", SCENARIO, "-o", "out/check"], cwd=cwd, env=env).stdout
    assert "1 passed, 0 failed" in checked
    assert_matches_reference(cwd / "out" / f"{SCENARIO}.csv")
    assert files_under(site_packages) == before  # an installed mbss never writes there


def test_a_missing_fmu_is_built_on_first_use_with_one_notice(venv, outside):
    cwd, env = outside
    proc = run([venv / "bin" / "mbss", "run", SCENARIO, "-o", "out"], cwd=cwd, env=env)
    notices = [line for line in proc.stderr.splitlines() if line.strip()]
    fmu_dir = Path(env["XDG_DATA_HOME"]) / "mbss" / "0.1.0" / "fmus"
    assert len(notices) == 1 and notices[0].startswith(f"FMUs missing in {fmu_dir} ("), notices
    assert (fmu_dir / "MaglevStateFeedback.fmu").is_file()
    assert (cwd / "out" / f"{SCENARIO}.csv").is_file()


def assert_matches_reference(csv: Path) -> None:
    """Every reference signal within its stored tolerance, at the reference's time points."""
    trace = np.genfromtxt(csv, delimiter=",", names=True)
    ref = np.genfromtxt(ROOT / "reference" / f"{SCENARIO}_ref.csv", delimiter=",", names=True)
    opt = read_opt(ROOT / "reference" / f"{SCENARIO}_ref.opt")
    rows = np.searchsorted(trace["time"], ref["time"] - 1e-9)
    np.testing.assert_allclose(trace["time"][rows], ref["time"], rtol=0, atol=1e-9)
    for signal in opt["Signals"]:
        error = np.max(np.abs(trace[signal][rows] - ref[signal]))
        assert error <= opt["signals"][signal]["tol"], (signal, error)


def test_every_subcommand_answers_help_when_installed(venv, outside):
    cwd, env = outside
    from harness.commands import COMMANDS

    for name in COMMANDS:  # each imports its own modules for its arguments
        run([venv / "bin" / "mbss", name, "--help"], cwd=cwd, env=env)
