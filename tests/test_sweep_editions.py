"""A sweep whose scenarios run other FMI versions and editions of the same FMUs.

The scenario axis of a sweep may name scenarios that differ only in ``fmi_version`` and
``edition``: the same model identifiers, four FMU files each. The sweep checks every file once
(however many scenarios use it) and each point runs the files of its own scenario: its row is
that of the single run of its scenario, bit for bit. (Before the FMU files were keyed per
scenario, the last scenario's files were used by every point: the FMI 2.0 points failed with
"is an FMI 3.0 FMU" and the python points ran the native FMUs.)
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from harness.overrides import configure
from harness.scenario import SCENARIO_DIR, load_scenario
from harness.session import simulate
from harness.sweep import validate
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.metrics import point_metrics
from harness.sweep.spec import parse_spec
from harness.sweep.store import format_cell
from harness.sweep.validate import check_sweep
from tests.native_support import native_fmu_dir

BASE = "linear_lqr"  # its native and pythonfmu traces differ in the last bits: a mix-up shows
EDITIONS = [(2, "python"), (3, "python"), (2, "native"), (3, "native")]
STOP = 0.1
Y_STARTS = [0.062, 0.065]


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """(FMU folder, spec data, {scenario path: (FMI version, edition)}): one copy of BASE per
    edition and the shipped BASE itself (FMI 2.0, python: a second scenario of one file set)."""
    folder = native_fmu_dir(tmp_path_factory)
    where = tmp_path_factory.mktemp("mixed")
    text = (SCENARIO_DIR / f"{BASE}.toml").read_text()
    files = {}
    for version, edition in EDITIONS:
        path = where / f"{BASE}_fmi{version}_{edition}.toml"
        path.write_text(f'fmi_version = {version}\nedition = "{edition}"\n{text}')
        files[str(path)] = (version, edition)
    files[BASE] = (2, "python")
    data = {"sweep": {"scenario": BASE, "stop_time": STOP},
            "grid": {"scenario": list(files), "plant.y_start": Y_STARTS}}
    return folder, data, files


def _expected_file(folder: Path, fmu: str, version: int, edition: str) -> str:
    sub = {(2, "python"): "", (3, "python"): "fmi3", (2, "native"): "native",
           (3, "native"): "native/fmi3"}[version, edition]
    return str((folder / sub / f"{fmu}.fmu").resolve())


def test_each_fmu_file_is_checked_once_and_each_scenario_gets_its_own(mixed, monkeypatch):
    folder, data, files = mixed
    read = []
    original = validate._parameters
    monkeypatch.setattr(validate, "_parameters",
                        lambda path: read.append(str(Path(path).resolve())) or original(path))
    checked = check_sweep(parse_spec(data, name="mixed"), fmu_dir=folder)
    fmus = ("MaglevLinearPlant", "MaglevLQR")
    expected = {_expected_file(folder, f, v, e) for v, e in EDITIONS for f in fmus}
    assert sorted(read) == sorted(expected)  # 8 files, each read once (5 scenarios use them)
    for name, (version, edition) in files.items():
        assert checked.fmu_paths[name] == {f: _expected_file(folder, f, version, edition)
                                           for f in fmus}, name


def _single_run(name: str, y_start: float, folder: Path) -> dict[str, str]:
    scenario = configure(load_scenario(name), {"plant.y_start": y_start})
    metrics = point_metrics(simulate(scenario.with_overrides(stop_time=STOP), fmu_dir=folder),
                            wall_s=0.0)
    return {m: format_cell(v) for m, v in metrics.items() if m != "wall_s"}


@pytest.mark.slow  # ten points and ten single runs: about 5 s
def test_a_mixed_sweep_gives_each_point_its_own_editions_numbers(mixed, tmp_path):
    folder, data, files = mixed
    from tests.test_sweep_engine import cells

    outcome = run_sweep(parse_spec(data, name="mixed"), tmp_path / "out",
                        options=SweepOptions(workers=0, fmu_dir=folder, progress=False))
    rows = cells(tmp_path / "out")
    assert outcome.statuses == {"ok": len(files) * len(Y_STARTS)} == {"ok": len(rows)}
    finals = {}
    for row in rows:
        y_start = float(row["plant.y_start"])
        expected = _single_run(row["scenario"], y_start, folder)
        assert {m: row[m] for m in expected} == expected, (row["scenario"], y_start)
        finals[files[row["scenario"]], y_start] = row["final_v"]
    for y_start in Y_STARTS:  # the test's teeth: the editions' numbers are not all the same
        assert finals[(2, "python"), y_start] == finals[(3, "python"), y_start]
        assert finals[(2, "native"), y_start] == finals[(3, "native"), y_start]
        assert finals[(2, "python"), y_start] != finals[(2, "native"), y_start]
        assert math.isclose(float(finals[(2, "python"), y_start]),
                            float(finals[(2, "native"), y_start]), rel_tol=1e-9)


def test_the_edition_option_keeps_each_scenarios_fmi_version(mixed):
    """``--edition native`` makes every scenario native; their FMI versions stay their own."""
    folder, data, files = mixed
    checked = check_sweep(parse_spec(data, name="mixed"), fmu_dir=folder, edition="native")
    for name, (version, _) in files.items():
        assert checked.fmu_paths[name]["MaglevLQR"] == _expected_file(
            folder, "MaglevLQR", version, "native"), name
