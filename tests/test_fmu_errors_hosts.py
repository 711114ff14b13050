"""An error in an FMU reaches the user of every host's default mode (issue 24).

pythonfmu 0.7.0 drops every message while the host leaves logging off and cannot return
fmi2Error; pythonfmu3 0.3.4 forwards every message, logging on or off.  The FMUs therefore write
an error the host's logger does not receive to standard error, once (fmu_src/mbss_host_log.py;
the native FMI 3 editions likewise).  Checked here in this process through fmpy's API (the
logger's state read from the wrapper, nothing printed twice, ``MBSS_FMU_STDERR=0``), and as a
user runs them: ``fmpy simulate`` and the C host ``fmusim`` in subprocesses, for a design error,
a non-finite input and a start below the magnet face, in each edition.  What each host then
shows is the table of docs/reliability.md ("What each host shows"); ``EXIT`` below is its exit
column, asserted so that the table cannot drift from what the hosts do.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from tests import native_support
from tests.fmu_error_hosts import (
    EDITIONS,
    ERROR_KINDS,
    STEP,
    csv_rows,
    fmu_path,
    fmusim,
    libpython,
    run_fmpy_cli,
    run_fmusim,
)

KINDS = {kind.name: kind for kind in ERROR_KINDS}
DESIGN = KINDS["design error"]
SUFFIX = "[FMI logging is off; MBSS_FMU_STDERR=0 hides these lines]"

#: (host, edition) -> exit status per error kind (design, non-finite input, below the face).
#: pythonfmu cannot return an error status: a failed initialisation surfaces as the first
#: step's fmi2Discard with fmi2Terminated (fmusim: a normal end) or fmi3Discard (an error end);
#: a refused input is ignored (the run goes on with the value before it).
EXIT = {
    ("fmpy", "python FMI 2"): (0, 0, 0),
    ("fmpy", "python FMI 3"): (1, 0, 1),
    ("fmpy", "native FMI 2"): (1, 1, 1),
    ("fmpy", "native FMI 3"): (1, 1, 1),
    ("fmusim", "python FMI 2"): (0, 0, 0),
    ("fmusim", "python FMI 3"): (2, 0, 2),
    ("fmusim", "native FMI 2"): (3, 3, 3),
    ("fmusim", "native FMI 3"): (3, 3, 3),
}


def _folder(edition, fmu_dir, tmp_path_factory) -> Path:
    if edition.startswith("native"):
        return native_support.native_fmu_dir(tmp_path_factory)
    return fmu_dir


class Slave:
    """An FMU of one edition opened with fmpy's API in this process, default callbacks."""

    def __init__(self, path: Path, tmp: Path, version: int, logging_on: bool):
        self.md = read_model_description(str(path))
        folder = extract(str(path), unzipdir=str(tmp / f"x{version}{int(logging_on)}"))
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=folder, instanceName="ctrl",
                       modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.fmu.instantiate(loggingOn=logging_on)
        self.version = version
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}

    def start(self, values: dict) -> None:
        fmu = self.fmu
        if self.version == 2:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])
        else:
            fmu.enterInitializationMode(startTime=0.0)
            fmu.setFloat64([self.vr[k] for k in values], [float(v) for v in values.values()])
        fmu.exitInitializationMode()

    def step(self, t: float) -> None:
        # (fmpy raises for fmi3Discard; the status is not what these tests look at)
        with contextlib.suppress(Exception):
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)

    def free(self) -> None:
        self.fmu.freeInstance()


def _rerun_alone(request, fmu_dir) -> bool:
    """Run this test again, alone, in a fresh interpreter; True in the parent (the child's
    verdict is asserted), False in the child.  For the tests with host logging on: after a
    harness Session in the same process, a pythonfmu 0.7 FMU loaded later delivers nothing to
    fmpy's default logger (seen with the shipped FMUs before and after the stderr lines; open,
    docs/reliability.md), and a host that loads one FMU is what these tests stand for."""
    if os.environ.get("MBSS_TEST_ALONE") == request.node.nodeid:
        return False
    env = {**os.environ, "MBSS_TEST_ALONE": request.node.nodeid, "MBSS_FMU_DIR": str(fmu_dir)}
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           request.node.nodeid], cwd=Path(__file__).resolve().parents[1],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    return True


def _our_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.endswith(SUFFIX)]


@pytest.mark.parametrize("version", [2, 3])
def test_a_design_error_with_logging_off_is_one_stderr_line(version, fmu_dir, tmp_path, capfd):
    folder = fmu_dir if version == 2 else fmu_dir / "fmi3"
    slave = Slave(folder / "MaglevStateFeedback.fmu", tmp_path, version, logging_on=False)
    try:
        slave.start({"p1": -2, "p2": -2, "p3": -2})
        for k in range(3):  # every step is refused, and says so to the logger only
            slave.step(k * STEP)
        slave.fmu.terminate()
    finally:
        slave.free()
    out, err = capfd.readouterr()
    lines = _our_lines(err)
    assert len(lines) == 1, err
    assert lines[0].startswith(f"MaglevStateFeedback (instance 'ctrl', FMI {version}): error: "
                               "exitInitializationMode: p1: pole -2.0 is repeated 3 times")
    # FMI 3.0 section 2.3.1: no logMessage at all with logging off (fmpy would print it)
    assert "[ERROR]" not in out


@pytest.mark.parametrize("version", [2, 3])
def test_with_logging_on_the_logger_carries_it_and_nothing_is_printed_twice(
        version, fmu_dir, tmp_path, capfd, request):
    if _rerun_alone(request, fmu_dir):
        return
    folder = fmu_dir if version == 2 else fmu_dir / "fmi3"
    slave = Slave(folder / "MaglevStateFeedback.fmu", tmp_path, version, logging_on=True)
    try:
        slave.start({"p1": -2, "p2": -2, "p3": -2})
        slave.step(0.0)
    finally:
        slave.free()
    out, err = capfd.readouterr()
    assert _our_lines(err) == []
    assert "[ERROR] exitInitializationMode: p1: pole -2.0 is repeated 3 times" in out


@pytest.mark.parametrize("version", [2, 3])
def test_logging_turned_off_later_is_seen(version, fmu_dir, tmp_path, capfd, request):
    """fmi2SetDebugLogging / fmi3SetDebugLogging after instantiation: read at each error."""
    if _rerun_alone(request, fmu_dir):
        return
    folder = fmu_dir if version == 2 else fmu_dir / "fmi3"
    slave = Slave(folder / "MaglevPlant.fmu", tmp_path, version, logging_on=True)
    try:
        slave.fmu.setDebugLogging(False, [])
        slave.start({"y_start": 0.001})
    finally:
        slave.free()
    _, err = capfd.readouterr()
    assert [line.split(": error: ")[1] for line in _our_lines(err)] == [
        f"exitInitializationMode: y_start must be >= y_min = 0.005, got 0.001 {SUFFIX}"]


def test_mbss_fmu_stderr_0_silences_it(fmu_dir, tmp_path, capfd, monkeypatch):
    monkeypatch.setenv("MBSS_FMU_STDERR", "0")
    slave = Slave(fmu_dir / "MaglevStateFeedback.fmu", tmp_path, 2, logging_on=False)
    try:
        slave.start({"p1": -2, "p2": -2, "p3": -2})
    finally:
        slave.free()
    assert _our_lines(capfd.readouterr().err) == []


def test_a_refused_input_at_every_step_is_one_line(fmu_dir, tmp_path, capfd):
    slave = Slave(fmu_dir / "fmi3" / "MaglevStateFeedback.fmu", tmp_path, 3, logging_on=False)
    try:
        slave.start({})
        for k in range(5):
            slave.fmu.setFloat64([slave.vr["y"]], [float("nan")])
            slave.step(k * STEP)
    finally:
        slave.free()
    lines = _our_lines(capfd.readouterr().err)
    assert len(lines) == 1 and "fmi3SetFloat64 refused: y: an input must be a finite" in lines[0]


def test_event_mode_is_refused_not_fatal(fmu_dir, tmp_path, capfd):
    """eventModeUsed without hasEventMode: fmi3UpdateDiscreteStates asks to terminate."""
    md = read_model_description(str(fmu_dir / "fmi3" / "MaglevStateFeedback.fmu"))
    assert md.coSimulation.hasEventMode is not True
    folder = extract(str(fmu_dir / "fmi3" / "MaglevStateFeedback.fmu"), unzipdir=str(tmp_path))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="MaglevStateFeedback",
                    instanceName="ev")
    fmu.instantiate(loggingOn=False, eventModeUsed=True)
    try:
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        result = fmu.updateDiscreteStates()  # fmpy raises for any status above fmi3Warning
        assert result[1], "terminateSimulation"
    finally:
        fmu.freeInstance()
    lines = _our_lines(capfd.readouterr().err)
    assert len(lines) == 1
    assert "fmi3UpdateDiscreteStates refused: the FMU has no event mode" in lines[0]


def _check_run(proc, kind, out, host, edition):
    text = proc.stdout + proc.stderr
    assert text.count(kind.reason) == 1, f"{host}, {edition}, {kind.name}:\n{text}"
    expected = EXIT[(host, edition)][ERROR_KINDS.index(kind)]
    assert proc.returncode == expected, f"{host}, {edition}, {kind.name}:\n{text}"
    if kind.name != "non-finite input":  # an initialisation that failed: no step is computed
        assert csv_rows(out) <= 2, Path(out).read_text()


@pytest.mark.slow  # 12 subprocesses of fmpy simulate (about 1.5 s each)
@pytest.mark.parametrize("edition", list(EDITIONS))
@pytest.mark.parametrize("kind", ERROR_KINDS, ids=lambda k: k.name)
def test_fmpy_simulate_shows_the_reason(kind, edition, fmu_dir, tmp_path, tmp_path_factory):
    path = fmu_path(_folder(edition, fmu_dir, tmp_path_factory), edition, kind.fmu)
    out = tmp_path / "out.csv"
    _check_run(run_fmpy_cli(path, kind.start, out), kind, out, "fmpy", edition)


@pytest.mark.slow
@pytest.mark.parametrize("edition", ["python FMI 2", "python FMI 3"])
def test_fmpy_simulate_with_debug_logging_prints_the_reason_once(edition, fmu_dir, tmp_path):
    path = fmu_path(fmu_dir, edition, DESIGN.fmu)
    proc = run_fmpy_cli(path, DESIGN.start, tmp_path / "o.csv", debug_logging=True)
    # the logger's messages (the later refusals repeat the first cause), none of ours
    lines = (proc.stdout + proc.stderr).splitlines()
    assert sum(line.startswith("[ERROR] exitInitializationMode: p1: pole") for line in lines) == 1
    assert not _our_lines(proc.stderr)


@pytest.fixture(scope="module")
def c_host() -> Path:
    exe = fmusim()
    if exe is None:
        pytest.skip("fmusim (the Reference-FMUs C host) not found: set MBSS_FMUSIM or put it on "
                    "PATH; docs/reliability.md says how to build it")
    if libpython() is None:
        pytest.skip("this Python has no shared libpython: a C host cannot load pythonfmu FMUs")
    return exe


@pytest.mark.slow  # 12 fmusim runs, most starting an embedded Python
@pytest.mark.parametrize("edition", list(EDITIONS))
@pytest.mark.parametrize("kind", ERROR_KINDS, ids=lambda k: k.name)
def test_the_c_host_shows_the_reason(kind, edition, c_host, fmu_dir, tmp_path,
                                     tmp_path_factory):
    path = fmu_path(_folder(edition, fmu_dir, tmp_path_factory), edition, kind.fmu)
    out = tmp_path / "out.csv"
    _check_run(run_fmusim(c_host, path, kind.start, out), kind, out, "fmusim", edition)


@pytest.mark.slow
def test_the_c_host_fmi2_and_fmi3_python_editions_stop_alike(c_host, fmu_dir, tmp_path):
    """Both stop at the first step and say why; only the exit status differs (see EXIT)."""
    runs = {}
    for edition in ("python FMI 2", "python FMI 3"):
        out = tmp_path / f"{edition[-1]}.csv"
        proc = run_fmusim(c_host, fmu_path(fmu_dir, edition, DESIGN.fmu), DESIGN.start, out)
        runs[edition] = (_our_lines(proc.stderr), csv_rows(out))
    (lines2, rows2), (lines3, rows3) = runs.values()
    assert [line.split(": error: ")[1] for line in lines2] == [
        line.split(": error: ")[1] for line in lines3]
    assert len(lines2) == 1 and rows2 <= 2 and rows3 <= 2


@pytest.mark.slow
def test_fmi3_in_a_c_host_imports_the_venv_of_path(c_host, fmu_dir, tmp_path):
    """The FMI 3 editions' embedded interpreter takes numpy from the venv first on PATH."""
    import numpy

    if sys.prefix == sys.base_prefix:
        pytest.skip("the tests do not run in a venv: no venv and base packages to tell apart")

    proc = run_fmusim(c_host, fmu_dir / "fmi3" / "MaglevLQR.fmu", {}, tmp_path / "o.csv",
                      PYTHONVERBOSE="1")
    assert proc.returncode == 0, proc.stderr[-2000:]
    loaded = [line for line in proc.stderr.splitlines()
              if line.startswith("# ") and line.rstrip().endswith("numpy/__init__.py")]
    assert loaded, proc.stderr[-2000:]
    assert os.path.dirname(numpy.__file__) in loaded[0]


def _fake_venv(root: Path, version: str) -> Path:
    (root / "bin").mkdir(parents=True)
    exe = root / "bin" / "python3"
    exe.write_text("")
    exe.chmod(0o755)
    (root / "pyvenv.cfg").write_text(f"home = /usr/bin\nversion = {version}\n")
    folder = root / "lib" / "python{}.{}".format(*sys.version_info[:2]) / "site-packages"
    folder.mkdir(parents=True)
    return folder


def test_the_venv_of_a_non_python_host_is_found(tmp_path, monkeypatch):
    import mbss_host_exit

    ours = "{}.{}.1".format(*sys.version_info[:2])
    folder = _fake_venv(tmp_path / "v", ours)
    monkeypatch.setattr(mbss_host_exit, "host_is_python", lambda: False)
    monkeypatch.setattr(sys, "prefix", sys.base_prefix)
    bin_dir = str(tmp_path / "v" / "bin")
    assert mbss_host_exit.process_venv({"PATH": f"{bin_dir}{os.pathsep}/usr/bin"}) == folder
    assert mbss_host_exit.process_venv({"VIRTUAL_ENV": str(tmp_path / "v")}) == folder
    assert mbss_host_exit.process_venv({"PATH": "/usr/bin"}) is None  # no venv first on PATH
    (tmp_path / "v" / "pyvenv.cfg").write_text("version = 2.7.18\n")  # another Python: unused
    assert mbss_host_exit.process_venv({"VIRTUAL_ENV": str(tmp_path / "v")}) is None
    monkeypatch.setattr(mbss_host_exit, "host_is_python", lambda: True)  # a Python host: its own
    assert mbss_host_exit.process_venv({"VIRTUAL_ENV": str(tmp_path / "v")}) is None


def test_the_venv_goes_ahead_of_the_base_site_packages(tmp_path, monkeypatch):
    import mbss_host_exit

    folder = _fake_venv(tmp_path / "v", "{}.{}.1".format(*sys.version_info[:2]))
    (folder / "extra.pth").write_text(str(tmp_path) + "\n")  # what a .pth adds comes along
    base = str(tmp_path / "base" / "site-packages")
    monkeypatch.setattr(sys, "path", ["/fmu/resources", "/base/lib/python3.zip", base])
    monkeypatch.setattr(mbss_host_exit, "process_venv", lambda: folder)
    assert mbss_host_exit.use_process_venv() == folder
    assert sys.path == ["/fmu/resources", "/base/lib/python3.zip", str(folder), str(tmp_path),
                        base]
    assert mbss_host_exit.use_process_venv() is None  # once


def test_in_process_slaves_print_nothing_and_bad_addresses_read_as_unknown(capfd):
    import mbss_host_log

    from harness.registry import FMU_SOURCES

    slave = FMU_SOURCES["MaglevStateFeedback"].slave_class(2)(instance_name="in-process")
    slave.p1 = slave.p2 = slave.p3 = -2.0
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    assert slave.failure and _our_lines(capfd.readouterr().err) == []  # no wrapper, no host
    assert mbss_host_log.read_memory(8, 8) is None  # unmapped: an error, not a crash
    junk = bytes(64)
    for fmi in ("fmi2", "fmi3"):  # an address that is not the wrapper's logger: unknown
        assert mbss_host_log.HostLog(fmi, id(junk), "M", "i", None).carried("logAll") is None
    log = mbss_host_log.HostLog("fmi2", id(junk), "M", "i", None)
    assert log.note("boom", 3, "logStatusError") and not log.note("boom", 3, "logStatusError")
    assert _our_lines(capfd.readouterr().err) == [
        "M (instance 'i', FMI 2): error: boom [FMI logging is off; MBSS_FMU_STDERR=0 hides "
        "these lines]"]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize(("categories", "printed"), [(["logStatusWarning"], True),
                                                     (["logStatusWarning", "logStatusError"],
                                                      False)])
def test_categories_the_host_enabled_count(version, categories, printed, fmu_dir, tmp_path,
                                           capfd, request):
    """Logging on with categories that leave errors out: the wrappers drop them, we print."""
    if _rerun_alone(request, fmu_dir):
        return
    folder = fmu_dir if version == 2 else fmu_dir / "fmi3"
    slave = Slave(folder / "MaglevPlant.fmu", tmp_path, version, logging_on=True)
    try:
        slave.fmu.setDebugLogging(True, categories)
        slave.start({"y_start": 0.001})
    finally:
        slave.free()
    out, err = capfd.readouterr()
    assert bool(_our_lines(err)) is printed
    assert ("[ERROR] exitInitializationMode: y_start" in out) is not printed
