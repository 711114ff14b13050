"""Every bad input the user can hand a command: one stderr line, ``mbss: error: ...``, exit 2.

Each input is generated here (into ``tmp_path``): scenario files and sweep specs that are a
folder, a FIFO, a device, TOML nested 3000 deep, not UTF-8 or too large; output places that are
files or devices; ``--name`` with a folder in it; ``--fmu-dir`` that is a file; malformed
``--scheduler`` addresses; a full disk while a trace or a sweep is written. Each test asserts the
exit code, that stderr is one line (no traceback) naming the file or option, and that nothing
was written. The FIFO and ``/dev/zero`` run in a subprocess with a timeout: a reader that opened
them would block or read forever, which no in-process test could survive.
(The FMU files and the parameters refused at initialisation: tests/test_bad_input_fmus.py.)
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli import main

SCENARIO = """\
description = "A short linear state-feedback run"
stop_time = 0.05
step = 0.001

[plant]
fmu = "MaglevLinearPlant"

[controller]
fmu = "MaglevStateFeedback"
"""

SWEEP = """\
[sweep]
scenario = "linear_state_feedback"
stop_time = 0.02

[grid]
"controller.p1" = [-5.0, -6.0, -7.0]
"""

DEPTH = 3000


def one_line(code: int, err: str, *needles: str) -> str:
    """The single stderr line of a refusal (exit 2) that names every one of ``needles``."""
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("mbss: error: "), err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _deep_array(head: str) -> str:
    return head + "x = " + "[" * DEPTH + "]" * DEPTH + "\n"


def _deep_table(head: str) -> str:
    return head + "x = " + "{a = " * DEPTH + "1" + "}" * DEPTH + "\n"


# What each bad TOML file holds, and what its one line says.
BAD_TOML = {
    "nested_arrays": (lambda base: _deep_array(base), "nested too deeply"),
    "nested_inline_tables": (lambda base: _deep_table(base), "nested too deeply"),
    "not_utf8": (lambda base: base + "# \udcff (a Latin-1 byte)\n", "not UTF-8 text"),
}


def _write_bad(path: Path, kind: str, base: str) -> Path:
    make, _ = BAD_TOML[kind]
    path.write_bytes(make(base).encode("utf-8", "surrogateescape"))
    return path


@pytest.mark.parametrize("kind", sorted(BAD_TOML))
def test_bad_scenario_file(kind, fmu_dir, tmp_path, capsys):
    path = _write_bad(tmp_path / f"{kind}.toml", kind, SCENARIO)
    out = tmp_path / "out"
    code = main(["run", str(path), "-o", str(out), "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, str(path), BAD_TOML[kind][1])
    assert not out.exists()


@pytest.mark.parametrize("kind", sorted(BAD_TOML))
def test_bad_sweep_spec(kind, fmu_dir, tmp_path, capsys):
    path = _write_bad(tmp_path / f"{kind}.toml", kind, SWEEP)
    out = tmp_path / "out"
    code = main(["sweep", str(path), "-o", str(out), "--workers", "0", "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, str(path), BAD_TOML[kind][1])
    assert not out.exists()


def test_a_scenario_over_the_size_limit(tmp_path, capsys, monkeypatch):
    path = tmp_path / "long.toml"
    path.write_text(SCENARIO + "# " + "x" * 200 + "\n")
    monkeypatch.setenv("MBSS_MAX_TOML_BYTES", "200")
    one_line(main(["check", str(path)]), capsys.readouterr().err, str(path), "more than 200 bytes",
             "MBSS_MAX_TOML_BYTES")


@pytest.mark.parametrize("command", ["run", "check", "sweep"])
def test_a_folder_is_named_a_folder(command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rig").mkdir()
    one_line(main([command, "rig"]), capsys.readouterr().err, "rig: is a folder")


def test_a_shipped_name_wins_over_a_folder_of_that_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "linear_lqr").mkdir()
    from harness.scenario import load_scenario

    assert load_scenario("linear_lqr").name == "linear_lqr"


@pytest.fixture
def fifo(tmp_path) -> Path:
    path = tmp_path / "scenario.fifo"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize(("command", "target", "what"), [
    ("run", "fifo", "is a FIFO (named pipe)"),
    ("sweep", "fifo", "is a FIFO (named pipe)"),
    ("run", "/dev/zero", "is a character device"),
])
def test_fifo_and_device_are_never_opened(command, target, what, fifo, tmp_path):
    """In a subprocess: opening the FIFO would block, reading /dev/zero would never end."""
    path = str(fifo) if target == "fifo" else target
    proc = subprocess.run([sys.executable, "-m", "harness", command, path, "-o",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=60,
                          cwd=Path(__file__).resolve().parents[1])
    one_line(proc.returncode, proc.stderr, f"{path}: {what}")


# -- output places -------------------------------------------------------------------------------

@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "taken"
    path.write_text("a file where a folder is expected\n")
    return path


def _sweep_spec(tmp_path: Path) -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SWEEP)
    return path


@pytest.mark.parametrize("command", ["run", "check", "sweep", "report", "build", "ssp"])
def test_an_output_folder_that_is_a_file(command, a_file, fmu_dir, tmp_path, capsys):
    option = "--dest" if command == "build" else "-o"
    argv = {"run": ["run", "linear_lqr", "--stop", "0.1"],
            "check": ["check", "linear_lqr"],
            "sweep": ["sweep", str(_sweep_spec(tmp_path)), "--workers", "0"],
            "report": ["report", "--no-studies", "--workers", "1"],
            "build": ["build", "--only", "MaglevPlant"],
            "ssp": ["ssp", "--all"]}[command]
    fmus = [] if command == "build" else ["--fmu-dir", str(fmu_dir)]
    code = main([*argv, option, str(a_file), *fmus])
    one_line(code, capsys.readouterr().err, f"{option} {a_file}: is a file; expected a folder")
    assert a_file.read_text().startswith("a file where")  # untouched


def test_an_output_folder_below_a_file(a_file, fmu_dir, capsys):
    code = main(["run", "linear_lqr", "-o", str(a_file / "sub"), "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, f"{a_file} is a file; expected a folder")


def test_an_output_folder_that_is_a_device(fmu_dir, capsys):
    code = main(["run", "linear_lqr", "-o", "/dev/full", "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, "-o /dev/full: is a character device")


@pytest.mark.parametrize("stem", ["../outside", "", "a/b", ".."])
def test_a_name_that_is_a_path(stem, fmu_dir, tmp_path, capsys):
    code = main(["run", "linear_lqr", "--stop", "0.1", "-o", str(tmp_path / "out"),
                 "--name", stem, "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, f"--name {stem!r}: expected a file stem")
    assert list(tmp_path.iterdir()) == []


def test_an_fmu_folder_that_is_a_file(a_file, tmp_path, capsys):
    code = main(["run", "linear_lqr", "-o", str(tmp_path / "out"), "--fmu-dir", str(a_file)])
    one_line(code, capsys.readouterr().err, f"--fmu-dir {a_file}: is a file")


@pytest.mark.parametrize("command", ["container", "ssp"])
def test_an_output_file_that_is_a_folder(command, fmu_dir, tmp_path, capsys):
    if command == "container":
        pytest.importorskip("fmu_manipulation_toolbox")
    folder = tmp_path / "taken.ssp"
    folder.mkdir()
    code = main([command, "linear_lqr", "-o", str(folder), "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, f"-o {folder}: is a folder; expected a file name")
    assert list(folder.iterdir()) == []


# -- a full disk ---------------------------------------------------------------------------------

def _no_space(*_args, **_kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_while_a_trace_is_written(fmu_dir, tmp_path, capsys, monkeypatch):
    import harness.csvtext

    monkeypatch.setattr(harness.csvtext, "write_rows", _no_space)
    out = tmp_path / "out"
    code = main(["run", "linear_lqr", "--stop", "0.1", "-o", str(out), "--name", "full",
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, str(out / "full.csv"), "No space left on device",
             "partial file removed")
    assert list(out.iterdir()) == []  # neither the partial trace nor its temporary file


def test_a_full_disk_while_a_sweep_appends(fmu_dir, tmp_path, capsys, monkeypatch):
    """The rows before are kept; --resume, once there is room, runs only the rest."""
    import harness.sweep.store as store

    real, calls = store.os.fsync, []

    def fsync(fd):  # the header's goes through; every later one finds the disk full
        calls.append(fd)
        return real(fd) if len(calls) == 1 else _no_space()

    monkeypatch.setattr(store.os, "fsync", fsync)
    spec, out = _sweep_spec(tmp_path), tmp_path / "out"
    argv = ["sweep", str(spec), "-o", str(out), "--workers", "0", "--fmu-dir", str(fmu_dir)]
    one_line(main(argv), capsys.readouterr().err, str(out / "results.csv"),
             "No space left on device", "--resume")
    monkeypatch.setattr(store.os, "fsync", real)
    assert main([*argv, "--resume"]) == 0
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 and rows[0].startswith("point,")


@pytest.mark.skipif(os.geteuid() != 0 or not sys.platform.startswith("linux"),
                    reason="mounting a small tmpfs needs root on Linux")
def test_a_really_full_disk(fmu_dir, tmp_path, capsys):
    small = tmp_path / "small"
    small.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(small)],
                      capture_output=True).returncode != 0:
        pytest.skip("this machine does not let a tmpfs be mounted")
    try:
        code = main(["run", "linear_lqr", "--stop", "2", "-o", str(small), "--name", "t",
                     "--fmu-dir", str(fmu_dir)])
        one_line(code, capsys.readouterr().err, str(small / "t.csv"), "No space left on device")
        assert list(small.iterdir()) == []
    finally:
        subprocess.run(["umount", str(small)], check=True)


# -- the scheduler address -----------------------------------------------------------------------

@pytest.mark.parametrize(("address", "says"), [
    ("tcp://", "expected tcp://HOST:PORT"),
    ("nonsense:::", "expected tcp://HOST:PORT"),
    ("tcp://127.0.0.1:99999", "Port out of range"),
    ("http://127.0.0.1:8786", "unknown scheme 'http'"),
    ("", "expected tcp://HOST:PORT"),
    ("tcp://[::1", "Invalid IPv6 URL"),
    ("tls://", "expected tls://HOST:PORT"),
])
def test_a_malformed_scheduler_address(address, says, fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["sweep", str(_sweep_spec(tmp_path)), "-o", str(out), "--scheduler", address,
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, f"--scheduler {address}", says)
    assert not out.exists()


# -- the command line ----------------------------------------------------------------------------

@pytest.mark.parametrize(("setting", "says"), [
    ("plant.M", "expected role.name=value"),
    ("M=0.3", "expected role.name=value"),
    ("plant.Q=3", "plant.Q: is not a variable of MaglevLinearPlant"),
    ("plant.M=abc", "expected a Real value"),
    ("plant.y=0.1", "is an output variable"),
    ("controller.paper_matrices=maybe", "expected a Boolean value"),
])
def test_a_bad_set(setting, says, fmu_dir, tmp_path, capsys):
    code = main(["run", "linear_lqr", "-o", str(tmp_path / "out"), "--set", setting,
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, says)


def test_huge_run_lengths_are_refused_in_short_numbers(fmu_dir, capsys):
    err = one_line(main(["run", "linear_lqr", "--stop", "1e300", "--fmu-dir", str(fmu_dir)]),
                   capsys.readouterr().err,
                   "1e+303 rows", "MBSS_MAX_ROWS")
    assert len(err) < 400


def test_too_many_sweep_workers(fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["sweep", str(_sweep_spec(tmp_path)), "-o", str(out), "--workers", "100000",
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, "--workers 100,000: more than the limit",
             "MBSS_MAX_WORKERS")
    assert not out.exists()


def test_a_bench_of_too_many_steps(fmu_dir, capsys):
    code = main(["bench", "--steps", "1000000000000", "--repeat", "1", "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, "mbss bench: 1,000,000,000,001 rows (--steps",
             "MBSS_MAX_ROWS")


@pytest.mark.parametrize("kind", ["folder", "fifo"])
def test_an_fmu_that_is_not_a_file(kind, tmp_path, capsys):
    """``mbss fmu X.fmu`` where X.fmu is a folder or a FIFO: named for what it is, not opened."""
    path = tmp_path / "Odd.fmu"
    path.mkdir() if kind == "folder" else os.mkfifo(path)
    what = "is a folder" if kind == "folder" else "is a FIFO (named pipe)"
    one_line(main(["fmu", str(path)]), capsys.readouterr().err, f"{path}: {what}")


def test_a_nul_in_a_scenario_name(fmu_dir, tmp_path, capsys):
    """TOML strings may hold U+0000; a file name may not (os.stat raises ValueError)."""
    spec = tmp_path / "nul.toml"
    spec.write_text(SWEEP.replace('"linear_state_feedback"', '"a\\u0000b"'))
    code = main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--workers", "0",
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, "is not a usable file name (embedded null byte)")


@pytest.mark.parametrize(("argv", "env", "says"), [
    (["--step", "1e-320"], {}, "step: expected a step that gives a finite number of steps"),
    ([], {"MBSS_MAX_ROWS": "1e400"}, "MBSS_MAX_ROWS='1e400': expected a whole number > 0"),
])
def test_numbers_that_overflow(argv, env, says, fmu_dir, tmp_path, capsys, monkeypatch):
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    code = main(["run", "linear_lqr", "--stop", "0.1", "-o", str(tmp_path / "out"), *argv,
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, says)


def test_a_scheduler_timeout_past_the_platforms_clock(fmu_dir, tmp_path, capsys):
    code = main(["sweep", str(_sweep_spec(tmp_path)), "-o", str(tmp_path / "out"),
                 "--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout", "1e308",
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, "--scheduler-timeout 1e+308: expected at most")


def test_a_run_of_no_step(fmu_dir, tmp_path, capsys):
    """stop_time within the grid's 1e-9 slack of start_time gave a trace of one row."""
    code = main(["run", "linear_lqr", "--stop", "1e-12", "-o", str(tmp_path / "out"),
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, "stop_time: expected at least one step of 0.001 s")


def test_a_sweep_range_to_infinity(fmu_dir, tmp_path, capsys):
    spec = tmp_path / "inf.toml"
    spec.write_text(SWEEP.replace("[-5.0, -6.0, -7.0]", "{ start = -5.0, stop = -inf, num = 3 }"))
    code = main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--workers", "0",
                 "--fmu-dir", str(fmu_dir)])
    one_line(code, capsys.readouterr().err, "grid.controller.p1.stop: expected a finite number")
