"""The built FMUs' modelDescription.xml against the golden files (tests/golden/), every FMU in
every edition: pythonfmu FMI 2.0 and FMI 3.0, native FMI 2.0 and FMI 3.0 (with a C compiler).

What a host reads from an FMU (variables, value references, units, starts, causalities,
ModelStructure, capability flags, DefaultExperiment) changes only on purpose: a difference
fails with what changed, by name, the unified diff, and the command that regenerates the files
(``python -m tests.golden --update``); then the change is reviewed in git like any other.
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import pytest

from harness.registry import FMU_NAMES
from tests.golden import EDITIONS, GOLDEN_DIR, canonical, compare, fmu_file, model_description
from tests.golden.__main__ import main as golden_main
from tests.native_support import native_fmu_dir


@pytest.fixture(scope="module")
def folders(fmu_dir, tmp_path_factory):
    """``folder(edition)``: the FMU folder holding that edition (native: skips without cc)."""
    def folder(edition: str) -> Path:
        return fmu_dir if edition.startswith("python") else native_fmu_dir(tmp_path_factory)
    return folder


@pytest.mark.parametrize("name", FMU_NAMES)
@pytest.mark.parametrize("edition", list(EDITIONS))
def test_the_model_description_is_the_golden_one(folders, edition, name):
    folder = folders(edition)
    problem = compare(fmu_file(folder, edition, name), edition, name, fmu_dir=folder)
    if problem:
        pytest.fail(problem, pytrace=False)


def test_there_is_one_golden_file_per_fmu_and_edition():
    found = {p.relative_to(GOLDEN_DIR).as_posix() for p in GOLDEN_DIR.glob("*/*.xml")}
    assert found == {f"{e}/{n}.xml" for e in EDITIONS for n in FMU_NAMES}


def _edited(fmu: Path, tmp_path: Path, *edits: tuple[str, str]) -> Path:
    """A copy of ``fmu`` whose modelDescription.xml has each (old, new) replaced once."""
    text = model_description(fmu).decode()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    out = tmp_path / fmu.name
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = text.encode() if item.filename == "modelDescription.xml" else src.read(item)
            dst.writestr(item, data)
    return out


def test_a_change_is_explained_by_name_with_a_diff(fmu_dir, tmp_path):
    name = "MaglevStateFeedback"
    fmu = _edited(fmu_dir / f"{name}.fmu", tmp_path,
                  ('start="-5.0"', 'start="-4.0"'),  # p1's start value
                  ('dependencies="1 2 3"', 'dependencies="1 2"'),  # e no longer depends on i
                  ('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"'))
    problem = compare(fmu, "python-fmi2", name, fmu_dir="dist")
    assert problem is not None
    lines = problem.splitlines()
    assert lines[0].startswith(f"{name} (pythonfmu edition, FMI 2.0, {fmu})"), lines[0]
    assert "  variable p1: start '-5.0' -> '-4.0'" in lines
    assert "  ModelStructure Outputs e: dependencies 'y v i' -> 'y v'" in lines
    assert "  CoSimulation: canGetAndSetFMUstate 'true' -> 'false'" in lines
    assert f"--- golden python-fmi2/{name}.xml" in lines
    assert '-      <Real start="-5.0" unit="1/s" />' in lines
    assert '+      <Real start="-4.0" unit="1/s" />' in lines
    assert lines[-1].endswith("python -m tests.golden --update --fmu-dir dist "
                              "&& git diff tests/golden")
    assert len(lines) < 40  # a few lines of context, not the whole file


def test_a_removed_variable_and_an_fmi3_dependency_are_named(fmu_dir, tmp_path):
    name = "MaglevLQR"
    fmu3 = fmu_dir / "fmi3" / f"{name}.fmu"
    text = model_description(fmu3).decode()
    q2 = re.search(r'\s*<Float64 name="Q2"[^>]*/>', text).group(0)
    problem = compare(_edited(fmu3, tmp_path, (q2, ""), ('dependencies="0 1 2"',
                                                        'dependencies="0 1 2 23"')),
                      "python-fmi3", name)
    assert "  variable Q2: removed" in problem.splitlines()
    assert "ModelStructure Output e: dependencies 'y v i' -> 'y v i time'" in problem
    assert "pythonfmu3 edition, FMI 3.0" in problem.splitlines()[0]


def test_masked_attributes_and_attribute_order_do_not_count(fmu_dir):
    xml = model_description(fmu_dir / "MaglevPlant.fmu").decode()
    again = re.sub(r'guid="[^"]*"', 'guid="{0b5e4c2e-1111-4a3b-9c3d-2f1e0d9c8b7a}"', xml)
    again = re.sub(r'generationDateAndTime="[^"]*"', 'generationDateAndTime="2001-02-03T04:05:06Z"',
                   again)
    # the same elements with their attributes in another order and other indentation
    again = re.sub(r'<(\w+) (\w+="[^"]*") (\w+="[^"]*")', r'<\1 \3 \2', again).replace("  ", "\t")
    assert again != xml and canonical(again) == canonical(xml)
    masked = canonical(xml)
    assert 'guid="masked"' in masked and 'generationDateAndTime="masked"' in masked


def test_a_masked_attribute_must_still_be_well_formed(fmu_dir, tmp_path):
    fmu = _edited(fmu_dir / "MaglevPlant.fmu", tmp_path, ('guid="', 'guid="not-a-uuid'))
    problem = compare(fmu, "python-fmi2", "MaglevPlant")
    assert "cannot be compared" in problem and "guid='not-a-uuid" in problem


def test_the_command_compares_and_regenerates(fmu_dir, tmp_path, capsys):
    assert golden_main(["--fmu-dir", str(fmu_dir), "--edition", "python-fmi2",
                        "--edition", "python-fmi3"]) == 0
    assert "0 modelDescription(s) differ" in capsys.readouterr().out
    shutil.copytree(GOLDEN_DIR, tmp_path / "golden", ignore=shutil.ignore_patterns("*.py*"))
    stale = tmp_path / "golden" / "python-fmi3" / "MaglevPlant.xml"
    stale.write_text(stale.read_text().replace('unit="m"', 'unit="mm"', 1))
    args = ["--fmu-dir", str(fmu_dir), "--golden-dir", str(tmp_path / "golden"),
            "--edition", "python-fmi3", "--only", "MaglevPlant"]
    assert golden_main(args) == 1
    out = capsys.readouterr().out
    assert "MaglevPlant (pythonfmu3 edition, FMI 3.0" in out
    assert "1 modelDescription(s) differ" in out
    assert golden_main(["--update", *args]) == 0
    assert "1 golden file(s) rewritten" in capsys.readouterr().out
    assert stale.read_text() == (GOLDEN_DIR / "python-fmi3" / "MaglevPlant.xml").read_text()
