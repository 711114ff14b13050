"""The CLI in-process: list, run (CSV readable by fmpy.util.read_csv, PNG, summary), exit codes."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from harness.cli import build_parser, main
from harness.commands import COMMANDS, Subcommand, list_lines
from harness.result import write_csv
from harness.runs import run_scenario
from harness.scenario import scenario_names

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_list(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == scenario_names()
    assert lines == list_lines()
    nl = next(line for line in lines if line.startswith("nonlinear_lqr "))
    assert "LQR" in nl and "\n" not in nl


def test_subcommands_are_data():
    assert {"list", "run", "check", "paper", "report", "ssp"} <= set(COMMANDS)
    for command in COMMANDS.values():
        assert isinstance(command, Subcommand)
        assert command.help and callable(command.add_arguments) and callable(command.handler)
    # the parser has exactly the table's subcommands: one entry adds one
    subparsers = next(a for a in build_parser()._actions if a.dest == "command")
    assert list(subparsers.choices) == list(COMMANDS)


def test_every_subcommand_with_fmus_has_the_one_fmu_dir_option():
    subparsers = next(a for a in build_parser()._actions if a.dest == "command")
    with_option = {name for name, p in subparsers.choices.items()
                   if any("--fmu-dir" in a.option_strings for a in p._actions)}
    assert with_option == {"run", "check", "report", "ssp", "sweep", "fmu", "bench", "container"}


@pytest.mark.parametrize(
    ("name", "columns"),
    [
        ("linear_state_feedback", ["time", "y", "v", "i", "contact", "e"]),
        ("linear_observer", ["time", "y", "v", "i", "contact", "e", "y_hat", "v_hat", "i_hat"]),
    ],
)
def test_run_writes_csv_and_png(tmp_path, fmu_dir, capsys, name, columns):
    out = tmp_path / "out"
    argv = ["run", name, "-o", str(out), "--stop", "2", "--plot", "--fmu-dir", str(fmu_dir)]
    # 2 s instead of 50: the expectation (final y within 1e-6 of 0.06) is not met yet -> 1
    code = main(argv)
    stdout = capsys.readouterr().out
    assert code == 1 and "expectation:    NOT met: y: final value" in stdout
    for label in ("final state:", "offset:", "settling (2 %):", "peak |e|:", "peak |i|:",
                  "status:         ok"):  # fmt: skip
        assert label in stdout
    # --stop 2 changes the run: its files carry a short hash of the change
    stem = re.fullmatch(rf"({name}-[0-9a-f]{{8}})\.csv", next(out.glob("*.csv")).name)[1]
    trace = read_csv(out / f"{stem}.csv")
    assert list(trace.dtype.names) == columns
    assert len(trace) == 2001 and trace["time"][-1] == 2.0
    assert np.all(trace["contact"] == 0)
    assert (out / f"{stem}.png").read_bytes()[:8] == PNG_MAGIC
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{stem}.csv", f"{stem}.json", f"{stem}.png"])


def test_run_full_scenario_exit_0(tmp_path, fmu_dir, capsys):
    # A run that ends on contact after ~30 ms and so declares: exit 0, CSV of the short trace.
    out = tmp_path / "o"
    assert (
        main(["run", "nonlinear_observer_nominal_08", "-o", str(out), "--fmu-dir", str(fmu_dir)])
        == 0
    )
    stdout = capsys.readouterr().out
    assert "status:         contact" in stdout and "expectation:    met" in stdout
    trace = read_csv(out / "nonlinear_observer_nominal_08.csv")
    assert trace["contact"][-1] == 1 and np.all(trace["contact"][:-1] == 0)
    assert trace["y"][-1] == pytest.approx(0.005)


def test_csv_round_trip_is_exact(tmp_path, harness_run):
    result = harness_run("nonlinear_lqr")
    path = write_csv(result, tmp_path / "t.csv")
    trace = read_csv(path)
    for name in result.names:
        assert np.array_equal(trace[name], result[name].astype(float)), name


def test_csv_is_byte_for_byte_fmpys(tmp_path, harness_run):
    from fmpy.util import write_csv as fmpy_write_csv

    result = harness_run("nonlinear_observer_nominal_08")  # ends in contact: a true row
    arr = result.array
    as_fmpy = arr.astype([(n, np.int8 if arr.dtype[n] == np.bool_ else arr.dtype[n])
                          for n in arr.dtype.names])
    fmpy_write_csv(str(tmp_path / "fmpy.csv"), as_fmpy)
    ours = write_csv(result, tmp_path / "ours.csv")
    assert ours.read_bytes() == (tmp_path / "fmpy.csv").read_bytes()


def test_run_scenario_function_with_overrides(tmp_path, fmu_dir):
    out = run_scenario("linear_lqr", output_dir=tmp_path, algorithm="jacobi", step=0.002,
                       stop_time=1.0, plot=True, fmu_dir=fmu_dir)  # fmt: skip
    assert out.result.algorithm == "jacobi" and out.result.step == 0.002
    assert len(out.result.array) == 501 and out.csv.is_file() and out.png.is_file()


def test_run_builds_missing_fmus(tmp_path, monkeypatch, capsys, built_fmus):
    import shutil

    import harness.fmus

    calls = []

    def fake_build_all(dest):
        calls.append(dest)
        for name, path in built_fmus.items():
            shutil.copy(path, dest / f"{name}.fmu")
        return {n: dest / f"{n}.fmu" for n in built_fmus}

    class FakeBuild:
        build_all = staticmethod(fake_build_all)

    monkeypatch.setattr(harness.fmus, "_import_build_fmu", lambda: FakeBuild)
    empty = tmp_path / "fmus"
    empty.mkdir()
    argv = ["run", "nonlinear_observer_nominal_08", "-o", str(tmp_path), "--fmu-dir", str(empty)]
    assert main(argv) == 0
    assert calls == [empty]
    assert "FMUs missing in" in capsys.readouterr().err


def test_python_dash_m_harness():
    root = Path(__file__).resolve().parents[1]  # importable without an installed package
    proc = subprocess.run([sys.executable, "-m", "harness", "list"], capture_output=True,
                          text=True, timeout=120, cwd=root)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0].startswith("linear_lqr")


def test_help_exits_0(capsys):
    assert main(["--help"]) == 0
    assert "run" in capsys.readouterr().out
