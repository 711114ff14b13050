"""The clauses of the FMI 3.0 standard an edition may deviate from, each on a short call
sequence, for both FMI 3.0 editions (tests/fmi3_driver.py: DEVIATIONS). A known deviation is
``xfail(strict=True)`` naming its cause: its fix makes the test pass, and so fail, until the
entry is removed from DEVIATIONS (and the fuzz then holds the edition to the clause too).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from tests.fmi3_driver import (
    DEVIATIONS,
    EDITIONS,
    ERROR,
    FATAL,
    OK,
    Driver,
    driver,
    edition_paths,
    started,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fmi3_paths(built_fmus, tmp_path_factory):
    return edition_paths(built_fmus, tmp_path_factory)


def _ok_after_an_error(d: Driver) -> None:
    started(d)
    inputs = d.names(kind="Float64", causality=("input",))
    for fn, args in ((d.slave.setFloat64, (d.vr(inputs[0]), [math.nan])),
                     (d.slave.getFloat64, ([999],)), (d.slave.enterInitializationMode, ())):
        status, errors, _ = d.call(fn, *args)
        assert (status, len(errors)) == (ERROR, 1), (fn.__name__, status, errors)
        d.call(d.slave.reset)
        started(d)


def _refused_step_is_discard(d: Driver) -> None:
    assert d.instantiate(True)
    status, errors, _ = d.call(d.slave.doStep, 0.0, 1e-3, True)
    assert status == ERROR and any("fmi3DoStep" in m for m in errors), (status, errors)


def _log_with_logging_off(d: Driver) -> None:
    assert d.instantiate(False)
    status, _, _ = d.call(d.slave.doStep, 0.0, 1e-3, True)
    assert status != OK and d.messages == []


def _time_before_the_first_step(d: Driver) -> None:
    started(d, 0.5)
    assert d.slave.getFloat64(d.vr("time")) == [0.5]


def _time_not_in_the_fmu_state(d: Driver) -> None:
    started(d, 0.0)
    state = d.slave.getFMUState()
    try:
        d.call(d.slave.doStep, 0.0, 1e-3, True)
        d.call(d.slave.setFMUState, state)
        assert d.slave.getFloat64(d.vr("time")) == [0.0]
    finally:
        d.slave.freeFMUState(state)


def _start_time_unchecked(d: Driver) -> None:
    assert d.instantiate(True)
    status, errors, _ = d.call(d.slave.enterInitializationMode, None, math.nan)
    assert status == ERROR and any("startTime" in m for m in errors), (status, errors)


def _event_mode_accepted(d: Driver) -> None:
    assert not d.instantiate(True, event_mode=True)
    assert any("eventModeUsed" in m for s, m in d.messages if s == ERROR), d.messages


_EVENT_MODE = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
md = read_model_description(sys.argv[1])
s = FMU3Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), instanceName="event",
              modelIdentifier=md.coSimulation.modelIdentifier)
try:
    s.instantiate(loggingOn=False, eventModeUsed=True)
except Exception:
    print("refused at instantiation")
    sys.exit(0)
s.enterInitializationMode(startTime=0.0)
s.exitInitializationMode()
try:
    s.updateDiscreteStates()
    print("status 0")
except FMICallException as exc:
    print(f"status {exc.status}")
"""


def _update_discrete_states_fatal(d: Driver) -> None:
    """In a process of its own: after fmi3Fatal no call may follow (not even a free), and
    pythonfmu3's interpreter is shared by every FMU of the process, so one Fatal here once
    crashed a later test."""
    proc = subprocess.run([sys.executable, "-c", _EVENT_MODE, str(d.path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split("\n")[-2] != f"status {FATAL}", proc.stdout  # refused, or not fatal


CLAUSES = {"ok after an error": _ok_after_an_error,
           "refused step is discard": _refused_step_is_discard,
           "log with logging off": _log_with_logging_off,
           "time before the first step": _time_before_the_first_step,
           "time not in the FMU state": _time_not_in_the_fmu_state,
           "start time unchecked": _start_time_unchecked,
           "event mode accepted": _event_mode_accepted,
           "update discrete states fatal": _update_discrete_states_fatal}
assert all(set(d) <= set(CLAUSES) for d in DEVIATIONS.values())


def _cases():
    for edition in EDITIONS:
        for clause in CLAUSES:
            cause = DEVIATIONS[edition].get(clause)
            marks = [pytest.mark.xfail(strict=True, reason=cause)] if cause else []
            yield pytest.param(edition, clause, marks=marks, id=f"{edition}-{clause}")


@pytest.mark.parametrize(("edition", "clause"), list(_cases()))
def test_the_standard(fmi3_paths, edition, clause):
    """Each clause of :data:`CLAUSES` on a short sequence; a known deviation is xfail(strict)."""
    d = driver(fmi3_paths, edition, "MaglevServoController")
    try:
        CLAUSES[clause](d)
    finally:
        d.free()
