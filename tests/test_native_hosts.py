"""The native (C) editions in hosts other than the harness, rebuilt from their sources, and
under the sanitizers; and ``mbss check --all --edition native`` over every shipped scenario.

* The C host (tests/c_host/fmi2_host.c) runs each native FMU from an environment with no
  Python on PATH and no LD_PRELOAD; the dynamic loader's own list (LD_DEBUG=libs) shows no
  libpython loaded; the outputs are fmpy's for the same calls.
* ``fmpy.simulate_fmu`` of each native FMU gives the pythonfmu edition's trace.
* ``fmpy simulate <native>/MaglevStateFeedback.fmu --start-values p1 -2 p2 -2 p3 -2`` prints
  the reason and fails (no pretended normal run).
* The host compiler on an archive's ``sources/`` alone rebuilds a binary that gives the
  shipped binary's trace, bit for bit, in a harness scenario.
* An ASan + UBSan build of the FMUs runs scenarios in the harness without a report.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from harness.native_build import build_native_one, compile_sources, find_compiler
from harness.registry import FMU_NAMES
from harness.scenario import load_scenario, scenario_names
from tests.native_support import native_fmu_dir, native_paths, require_compiler
from tests.test_interop_c_host import CASES, FMU, HOST_SOURCE, assert_same, run_fmpy, run_host


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return native_fmu_dir(tmp_path_factory)


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    cc = require_compiler()
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe),
                    str(HOST_SOURCE), "-ldl"], check=True, capture_output=True, text=True)
    return exe


def bare_env(tmp_path: Path) -> dict[str, str]:
    """No Python anywhere: PATH is an empty folder, no PYTHON* variable, no LD_PRELOAD."""
    empty = tmp_path / "empty_path"
    empty.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PYTHON", "LD_", "VIRTUAL_ENV"))}
    env["PATH"] = str(empty)
    return env


@pytest.mark.parametrize("name", FMU_NAMES)
def test_c_host_with_no_interpreter(host, folder, tmp_path, name):
    fmu = FMU(native_paths(folder, 2)[name], tmp_path)
    case = CASES[name]
    env = {**bare_env(tmp_path), "LD_DEBUG": "libs"}
    c_rows, proc = run_host(host, fmu, **case, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    loaded = [line for line in proc.stderr.splitlines() if "calling init:" in line]
    assert any(f"{name}.so" in line for line in loaded), loaded  # the FMU is in the list
    assert not any("libpython" in line.lower() for line in loaded), loaded
    assert "[ERROR]" not in proc.stderr and "[FATAL]" not in proc.stderr
    assert_same(c_rows, run_fmpy(fmu, **case), case["outputs"])


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmpy_simulate_fmu_gives_the_pythonfmu_trace(folder, name):
    case = CASES[name]
    start = {**case["params"], **case["inputs"]}
    stop = case["n"] * 1e-3
    runs = [simulate_fmu(str(path), stop_time=stop, step_size=1e-3, output_interval=1e-3,
                         start_values=start, output=case["outputs"])
            for path in (folder / f"{name}.fmu", native_paths(folder, 2)[name])]
    assert len(runs[0]) == len(runs[1]) == case["n"] + 1
    for out in case["outputs"]:
        python, native = runs[0][out], runs[1][out]
        span = max(float(np.ptp(python)), float(np.max(np.abs(python))))
        assert float(np.max(np.abs(native - python))) <= 1e-9 * span, out


def test_fmpy_simulate_says_why_the_design_is_impossible(folder):
    path = native_paths(folder, 2)["MaglevStateFeedback"]
    fmpy = Path(sys.executable).parent / "fmpy"
    if not fmpy.is_file():
        pytest.skip(f"no fmpy command beside {sys.executable}")
    proc = subprocess.run([str(fmpy), "simulate", str(path), "--start-values", "p1", "-2", "p2",
                           "-2", "p3", "-2"], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0  # no pretended normal run
    text = proc.stdout + proc.stderr
    assert "[ERROR] fmi2ExitInitializationMode: p1: pole -2.0 is repeated 3 times" in text


def _rebuilt(path: Path, tmp: Path, *, extra=()) -> Path:
    """The archive at ``path`` with its binary compiled again from its sources/ alone."""
    out = tmp / path.name
    unpacked = tmp / "unpacked"
    with zipfile.ZipFile(path) as z:
        z.extractall(unpacked)
    (binary,) = (unpacked / "binaries").rglob("*.so")
    binary.unlink()
    compile_sources(unpacked / "sources", binary, extra_flags=extra)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for file in sorted(unpacked.rglob("*")):
            if file.is_file():
                z.write(file, file.relative_to(unpacked).as_posix())
    return out


@pytest.mark.slow  # compiles the FMUs again (ASan/UBSan, or from sources/)
@pytest.mark.parametrize("scenario", ["nonlinear_observer", "servo_setpoint_steps"])
def test_compiled_from_sources_alone_gives_the_same_trace(folder, tmp_path, scenario):
    from harness.session import simulate

    s = load_scenario(scenario).with_overrides(edition="native")
    shipped = {getattr(s, r).fmu: native_paths(folder, 2)[getattr(s, r).fmu]
               for r in ("plant", "controller")}
    rebuilt = {}
    for name, path in shipped.items():
        (tmp_path / name).mkdir()
        rebuilt[name] = _rebuilt(path, tmp_path / name)
    a, b = simulate(s, fmu_paths=shipped), simulate(s, fmu_paths=rebuilt)
    assert a.ok and b.ok and a.array.tobytes() == b.array.tobytes()


SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=undefined",
            "-fno-omit-frame-pointer", "-g")
_SANITIZED_RUN = """
import sys
from pathlib import Path
from harness.session import simulate
from harness.scenario import load_scenario
folder = Path(sys.argv[1])
for name in sys.argv[2:]:
    s = load_scenario(name).with_overrides(edition="native")
    paths = {getattr(s, r).fmu: folder / f"{getattr(s, r).fmu}.fmu"
             for r in ("plant", "controller")}
    r = simulate(s, fmu_paths=paths)
    print(name, r.status, len(r.array), flush=True)
"""


@pytest.mark.slow  # compiles the FMUs again (ASan/UBSan, or from sources/)
def test_sanitized_build_runs_scenarios_cleanly(tmp_path):
    cc = require_compiler()
    runtime = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                             text=True).stdout.strip()
    if not Path(runtime).is_file():
        pytest.skip(f"{cc} has no AddressSanitizer runtime (libasan.so)")
    for name in FMU_NAMES:
        build_native_one(name, 2, tmp_path, compiler=find_compiler(), extra_flags=SANITIZE)
    scenarios = ["linear_observer", "nonlinear_state_feedback_keep_gap_saturated",
                 "nonlinear_lqr", "servo_setpoint_steps", "servo_force_step_linear"]
    env = {**os.environ, "LD_PRELOAD": runtime, "ASAN_OPTIONS": "detect_leaks=0",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}
    proc = subprocess.run([sys.executable, "-c", _SANITIZED_RUN, str(tmp_path), *scenarios],
                          env=env, capture_output=True, text=True, timeout=1800,
                          cwd=Path(__file__).resolve().parents[1])
    report = proc.stderr[-4000:]
    assert proc.returncode == 0, report
    assert "AddressSanitizer" not in proc.stderr and "runtime error" not in proc.stderr, report
    assert [line.split()[0] for line in proc.stdout.splitlines()] == scenarios


@pytest.mark.parametrize("version", [2, 3])
def test_mbss_check_all_native_passes(folder, version):
    from harness.check import run_and_check

    runs = run_and_check(scenario_names(), fmu_dir=folder, workers=1, fmi_version=version,
                         edition="native")
    failed = [(r.check.scenario, r.check.problems) for r in runs if not r.check.passed]
    assert len(runs) == len(scenario_names()) and not failed, failed


def test_no_compiler_is_one_line_and_the_python_editions(monkeypatch, tmp_path, capsys):
    from harness.cli import main

    monkeypatch.setenv("CC", "no-such-compiler-mbss")
    assert main(["build", "--only", "MaglevPlant", "--dest", str(tmp_path),
                 "--fmi-version", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith("mbss build: no C compiler found") and len(out) == 2
    assert (tmp_path / "MaglevPlant.fmu").is_file() and not (tmp_path / "native").exists()
    assert main(["build", "--edition", "native", "--dest", str(tmp_path)]) == 2
    assert shutil.which("no-such-compiler-mbss") is None


def test_a_native_sweep_gives_the_python_sweep_s_points(folder, tmp_path):
    import csv

    from harness.cli import main

    spec = tmp_path / "gaps.toml"
    spec.write_text('[sweep]\nscenario = "nonlinear_state_feedback_keep_gap"\nstop_time = 0.5\n'
                    'y_max = 0.5\n[grid]\n"plant.y_start" = { start = 0.055, stop = 0.1, '
                    'num = 10 }\n')
    rows = {}
    for edition in ("python", "native"):
        out = tmp_path / edition
        assert main(["sweep", str(spec), "-o", str(out), "--workers", "0", "--fmu-dir",
                     str(folder), "--edition", edition]) == 0
        rows[edition] = sorted(csv.DictReader((out / "results.csv").open()),
                               key=lambda r: int(r["point"]))
    assert [r["status"] for r in rows["python"]] == [r["status"] for r in rows["native"]]
    assert len({r["final_y"] for r in rows["native"]}) == 10  # ten different runs
    for a, b in zip(rows["python"], rows["native"]):
        assert abs(float(a["final_y"]) - float(b["final_y"])) <= 1e-9 * 0.1
    # a native results folder is not resumed by a python sweep
    assert main(["sweep", str(spec), "-o", str(tmp_path / "native"), "--workers", "0",
                 "--fmu-dir", str(folder), "--resume"]) == 2
