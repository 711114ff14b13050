"""The one FMU lookup order, and building FMUs with `mbss build` / `python build_fmu.py`."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

import build_fmu
from harness import fmus
from harness.build import markdown_tables
from harness.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def no_env(monkeypatch, tmp_path):
    monkeypatch.delenv("MBSS_FMU_DIR", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    return tmp_path


def test_this_checkout_is_recognised_as_a_clone():
    assert fmus.clone_root() == ROOT


@pytest.mark.parametrize("layout, is_clone", [
    ("lib/python3.11/site-packages", False),  # an installed package, even with the marker files
    ("lib/python3.11/dist-packages", False),
    ("src/mbss", True),
])
def test_a_clone_has_the_marker_files_outside_site_packages(monkeypatch, tmp_path, layout,
                                                            is_clone):
    folder = tmp_path / layout
    folder.mkdir(parents=True)
    for name in ("build_fmu.py", "pyproject.toml"):
        (folder / name).write_text("")
    monkeypatch.setattr(fmus, "REPO_ROOT", folder)
    assert fmus.clone_root() == (folder if is_clone else None)
    (folder / "build_fmu.py").unlink()
    assert fmus.clone_root() is None


def test_lookup_order_explicit_then_environment_then_clone_then_user(monkeypatch, no_env):
    assert fmus.resolve_fmu_dir(None) == ROOT / "dist"
    monkeypatch.setattr(fmus, "clone_root", lambda: None)
    user = fmus.resolve_fmu_dir(None)
    assert user == no_env / "data" / "mbss" / fmus.package_version() / "fmus"
    assert user == fmus.user_fmu_dir()
    monkeypatch.setenv("MBSS_FMU_DIR", str(no_env / "env"))
    assert fmus.resolve_fmu_dir(None) == no_env / "env"
    assert fmus.resolve_fmu_dir(no_env / "given") == no_env / "given"


def test_fmu_dir_help_states_the_lookup_order(capsys):
    assert main(["run", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "$MBSS_FMU_DIR, else dist/ of the repository clone, else the per-user data" in text


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"mbss {fmus.package_version()}"


def test_mbss_build_only_one_into_dest(tmp_path, capsys):
    assert main(["build", "--only", "MaglevPlant", "--dest", str(tmp_path), "--edition", "python",
                 "--fmi-version", "2"]) == 0
    path = tmp_path / "MaglevPlant.fmu"
    assert capsys.readouterr().out == f"MaglevPlant: {path} (validate_fmu: no problems)\n"
    assert [p.name for p in tmp_path.iterdir()] == ["MaglevPlant.fmu"]
    assert "resources/mbss_plant_core.py" in zipfile.ZipFile(path).namelist()


@pytest.mark.parametrize("version, folders", [("3", ["fmi3"]), ("both", ["", "fmi3"])])
def test_mbss_build_fmi_version_picks_the_editions(tmp_path, capsys, version, folders):
    assert main(["build", "--only", "MaglevPlant", "--dest", str(tmp_path), "--edition", "python",
                 "--fmi-version", version]) == 0
    paths = [tmp_path / folder / "MaglevPlant.fmu" for folder in folders]
    assert capsys.readouterr().out == "".join(
        f"MaglevPlant: {p} (validate_fmu: no problems)\n" for p in paths)
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.fmu")) == sorted(
        p.relative_to(tmp_path).as_posix() for p in paths)
    for path in paths:
        assert "resources/mbss_plant_core.py" in zipfile.ZipFile(path).namelist()


@pytest.mark.slow  # a whole build
def test_mbss_build_defaults_to_the_fmu_folder(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("MBSS_FMU_DIR", str(tmp_path))
    assert build_fmu.main(["--only", "MaglevStateFeedback"]) == 0
    assert (tmp_path / "MaglevStateFeedback.fmu").is_file()


def test_an_unknown_fmu_is_a_usage_error(tmp_path, capsys):
    assert build_fmu.main(["--only", "MaglevPlnt", "--dest", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mbss: error: mbss build: argument --only: invalid choice: 'MaglevPlnt'")
    assert not any(tmp_path.iterdir())


def test_build_fmu_markdown_prints_the_readme_tables(capsys):
    assert build_fmu.main(["--markdown"]) == 0
    assert capsys.readouterr().out == markdown_tables() + "\n"
