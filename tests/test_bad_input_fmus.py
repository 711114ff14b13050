"""Bad FMU files and parameters an FMU refuses: one stderr line and exit 2, never a traceback.

FMU files (generated from the built ones): a ``modelDescription.xml`` that is not well-formed
XML, a binary that is not ELF, one that starts as ELF but does not load, none for this platform,
a file that is not a zip given to ``mbss sweep``. Each is refused by the archive check that
``mbss run`` and ``mbss sweep`` share (:mod:`harness.fmu_archive`), before a point runs.

Parameters refused at initialisation (a negative mass, a start below the magnet face, a design
error of a controller) are configuration errors: exit 2 with one line naming the FMU, the
parameter and the reason, for the pythonfmu editions (FMI 2 and 3), the native ones (FMI 2 and 3)
and both stepping loops. A run that fails on its way stays exit 1 (tests/test_harness_errors.py).
"""

from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import pytest

from harness.cli import main
from harness.registry import FMU_NAMES
from tests import native_support
from tests.test_bad_input import SWEEP, one_line

PLANT = "MaglevLinearPlant"  # the plant of linear_state_feedback and of the sweep's scenario


def _rewritten(src: Path, dst: Path, change) -> None:
    """``src`` copied to ``dst`` with each member's bytes passed through ``change(name, data)``
    (``None`` drops the member)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = change(info.filename, zin.read(info.filename))
            if data is not None:
                zout.writestr(info.filename, data)


def _so(name: str) -> bool:
    return name.startswith("binaries/linux64/") and name.endswith(".so")


# name -> (what replaces the plant's FMU, what the one line says)
BAD_FMUS = {
    "malformed_xml": (lambda n, d: d[:200] if n == "modelDescription.xml" else d,
                      "modelDescription.xml is not a valid FMI model description"),
    "not_elf": (lambda n, d: b"not a shared library\n" * 8 if _so(n) else d,
                "is not a shared library of this system"),
    "truncated_elf": (lambda n, d: d[:4096] if _so(n) else d, "truncated: 4,096 bytes"),
    "elf_that_does_not_load": (lambda n, d: d[:64] + bytes(len(d) - 64) if _so(n) else d,
                               "its binary cannot be loaded"),
    "no_binary_here": (lambda n, d: None if _so(n) else d, "no binary for this platform"),
}


@pytest.fixture
def fmus_with(fmu_dir, tmp_path):
    """``fmus_with(kind)``: a folder of the six FMI 2.0 FMUs with the plant's made bad."""

    def make(kind: str) -> Path:
        folder = tmp_path / "fmus"
        folder.mkdir()
        for name in FMU_NAMES:
            if name != PLANT:
                shutil.copyfile(fmu_dir / f"{name}.fmu", folder / f"{name}.fmu")
        if kind == "not_a_zip":
            (folder / f"{PLANT}.fmu").write_bytes(b"PK but not really a zip archive\n")
        else:
            _rewritten(fmu_dir / f"{PLANT}.fmu", folder / f"{PLANT}.fmu", BAD_FMUS[kind][0])
        return folder

    return make


@pytest.mark.parametrize("kind", sorted(BAD_FMUS))
def test_run_refuses_a_bad_fmu(kind, fmus_with, tmp_path, capsys):
    folder, out, cwd = fmus_with(kind), tmp_path / "out", os.getcwd()
    code = main(["run", "linear_state_feedback", "--stop", "0.1", "-o", str(out),
                 "--fmu-dir", str(folder)])
    one_line(code, capsys.readouterr().err, f"{PLANT}.fmu", BAD_FMUS[kind][1])
    assert not out.exists()
    assert os.getcwd() == cwd  # fmpy's failed load leaves the binary's folder as the cwd


@pytest.mark.parametrize("kind", [*sorted(BAD_FMUS), "not_a_zip"])
def test_sweep_refuses_a_bad_fmu_before_any_point(kind, fmus_with, tmp_path, capsys):
    folder, out = fmus_with(kind), tmp_path / "out"
    spec = tmp_path / "small.toml"
    spec.write_text(SWEEP)
    code = main(["sweep", str(spec), "-o", str(out), "--workers", "0", "--fmu-dir", str(folder)])
    says = BAD_FMUS[kind][1] if kind in BAD_FMUS else "not a valid FMU (a zip archive)"
    if kind == "elf_that_does_not_load":  # a whole ELF header: only loading it can tell
        assert code == 0
        assert "its binary cannot be loaded" in (out / "results.csv").read_text()
        return
    one_line(code, capsys.readouterr().err, f"{PLANT}.fmu", says)
    assert not out.exists()


def test_fmu_describes_no_malformed_fmu(fmus_with, capsys):
    path = fmus_with("malformed_xml") / f"{PLANT}.fmu"
    one_line(main(["fmu", str(path)]), capsys.readouterr().err, str(path), "XMLSyntaxError")


# -- parameters refused at initialisation -------------------------------------------------------

REFUSED = {
    "negative_mass": ("nonlinear_state_feedback", ["plant.M=-1"], "MaglevPlant (plant)",
                      "M must be > 0, got -1.0"),
    "below_the_magnet_face": ("nonlinear_state_feedback", ["plant.y_start=0.001"],
                              "MaglevPlant (plant)", "y_start must be >= y_min = 0.005"),
    "repeated_poles": ("nonlinear_state_feedback",
                       ["controller.p1=-5", "controller.p2=-5", "controller.p3=-5"],
                       "MaglevStateFeedback (controller)", "p1: pole -5.0 is repeated 3 times"),
    "negative_input_weight": ("nonlinear_lqr", ["controller.Ru=-1"], "MaglevLQR (controller)",
                              "Ru must be > 0"),
}


def _refused(case: str, folder: Path, out: Path, capsys, *extra: str) -> str:
    scenario, sets, who, reason = REFUSED[case]
    argv = ["run", scenario, "--stop", "0.1", "-o", str(out), "--fmu-dir", str(folder), *extra]
    for setting in sets:
        argv += ["--set", setting]
    line = one_line(main(argv), capsys.readouterr().err, f"{scenario}: {who} refused its "
                    "configuration at initialisation", reason)
    assert not out.exists()
    return line


@pytest.mark.parametrize("case", sorted(REFUSED))
@pytest.mark.parametrize("fmi_version", ["2", "3"])
def test_a_refused_parameter_is_exit_2(case, fmi_version, fmu_dir, tmp_path, capsys):
    _refused(case, fmu_dir, tmp_path / "out", capsys, "--fmi-version", fmi_version)


@pytest.mark.parametrize("engine", ["python", "compiled"])
@pytest.mark.parametrize("fmi_version", ["2", "3"])
@pytest.mark.parametrize("case", ["negative_mass", "repeated_poles"])
def test_a_refused_parameter_of_a_native_fmu(case, fmi_version, engine, tmp_path_factory,
                                              tmp_path, capsys):
    folder = native_support.native_fmu_dir(tmp_path_factory)
    _refused(case, folder, tmp_path / "out", capsys, "--edition", "native", "--fmi-version",
             fmi_version, "--engine", engine)


def test_the_compiled_loop_with_pythonfmu_editions(tmp_path_factory, tmp_path, capsys):
    folder = native_support.native_fmu_dir(tmp_path_factory)  # the compiled loop is beside it
    _refused("negative_mass", folder, tmp_path / "out", capsys, "--engine", "compiled")


def test_check_of_a_refused_parameter_prints_its_table_then_exits_2(fmu_dir, capsys):
    code = main(["check", "linear_lqr", "--set", "plant.M=-1", "--fmu-dir", str(fmu_dir)])
    captured = capsys.readouterr()
    assert code == 2 and "Traceback" not in captured.err
    assert "0 passed, 1 failed" in captured.out  # the table is kept
    last = captured.err.strip().splitlines()[-1]
    assert last.startswith("mbss: error: linear_lqr: MaglevLinearPlant (plant) refused its "
                           "configuration at initialisation: ") and "M must be > 0" in last


def test_a_sweep_point_refused_is_a_row(fmu_dir, tmp_path):
    """In a sweep a refused point is data (its row says why); the sweep goes on."""
    import csv

    spec, out = tmp_path / "small.toml", tmp_path / "out"
    # p1 = -10 repeats the default p2 = -10: the second point's design is refused
    spec.write_text(SWEEP.replace("[-5.0, -6.0, -7.0]", "[-5.0, -10.0]"))
    assert main(["sweep", str(spec), "-o", str(out), "--workers", "0",
                 "--fmu-dir", str(fmu_dir)]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "error"]
    assert "pole -10.0 is repeated" in rows[1]["message"]
