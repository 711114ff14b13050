"""Ctrl-C (SIGINT) or SIGTERM during `mbss run` loses nothing: the run stops at the next
communication point, the FMUs are freed as after any run, the trace so far and its sidecar
(status ``interrupted`` at time t) are written, and the exit status is 128 + the signal.

The signals are sent at seeded instants; each interrupted trace is compared, row for row, with
a run of the same scenario stopped at the same time."""

from __future__ import annotations

import dataclasses
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from harness.interrupt import REQUESTED, STOP_FLAG, exit_code, interrupted, stop_on_signals

ROOT = Path(__file__).resolve().parents[1]
TRIES = 6
SCENARIO = "nonlinear_state_feedback"


def _run(args, fmu_dir, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "harness", "run", SCENARIO, *args,
                             "--fmu-dir", str(fmu_dir)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, **kw)


def _wait_started(proc: subprocess.Popen, timeout: float = 120) -> None:
    """Until the run is stepping: the process has used 1.5 s of CPU (its start-up takes
    about 0.5 s), so the signal lands in the loop, not in the imports."""
    deadline = time.monotonic() + timeout
    stat = Path(f"/proc/{proc.pid}/stat")
    while time.monotonic() < deadline and proc.poll() is None:
        fields = stat.read_text().rsplit(")", 1)[1].split()
        if int(fields[11]) + int(fields[12]) > 150:  # utime + stime, clock ticks (1.5 s)
            return
        time.sleep(0.05)
    raise AssertionError("the run did not start in time")


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_mbss_run_keeps_the_trace_so_far(signum, tmp_path, fmu_dir):
    rng = random.Random(20261218 + signum)
    codes = []
    for k in range(TRIES // 2):
        out = tmp_path / f"run{k}"
        proc = _run(["--stop", "2000", "-o", str(out)], fmu_dir)
        try:
            _wait_started(proc)
            time.sleep(rng.uniform(0.0, 2.0))
            proc.send_signal(signum)
            stdout, stderr = proc.communicate(timeout=60)  # it stops within a second or two
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        codes.append(proc.returncode)
        assert proc.returncode == exit_code(signum), stderr.decode()[-2000:]
        name = signal.Signals(signum).name
        assert f"interrupted by {name} at t = " in stderr.decode()
        (csv_path,) = out.glob("*.csv")
        (json_path,) = out.glob("*.json")
        record = json.loads(json_path.read_text())["result"]
        trace = read_csv(csv_path)
        assert record["status"] == "interrupted" and record["rows"] == len(trace) > 1
        assert record["message"].startswith(f"interrupted by {name} at t = ")
        assert trace["time"][-1] == record["end_time"] < 2000
        # the rows are those of a run stopped there: nothing half-computed, nothing lost
        whole = tmp_path / f"whole{k}"
        again = _run(["--stop", repr(record["end_time"]), "-o", str(whole)], fmu_dir)
        again.communicate(timeout=300)
        (whole_csv,) = whole.glob("*.csv")
        expected = read_csv(whole_csv)
        for column in trace.dtype.names:
            np.testing.assert_array_equal(trace[column], expected[column], err_msg=column)
    print(f"\n[reliability] interrupt: {len(codes)} x {signal.Signals(signum).name} during "
          f"mbss run: exit codes {sorted(set(codes))}, every trace so far written and equal to "
          "a run stopped at its last row")


def test_a_second_signal_raises_at_once_and_the_handlers_are_restored():
    before = signal.getsignal(signal.SIGINT)
    with stop_on_signals():
        signal.raise_signal(signal.SIGINT)
        assert REQUESTED[0] == signal.SIGINT
        with pytest.raises(KeyboardInterrupt, match="SIGINT again"):
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before
    with stop_on_signals():
        assert REQUESTED[0] == 0  # a new block starts with no request


def test_after_a_block_the_request_is_cleared_and_still_told():
    """A run outside a block, later in the same process (a notebook), is not stopped by a
    signal that came in an earlier one; the caller still reads which signal came."""
    with stop_on_signals():
        signal.raise_signal(signal.SIGTERM)
        assert STOP_FLAG.value == signal.SIGTERM  # the compiled loop's flag too
    assert (REQUESTED[0], STOP_FLAG.value, interrupted()) == (0, 0, signal.SIGTERM)
    with stop_on_signals():
        assert interrupted() == 0


@pytest.fixture(scope="module")
def native_pair(tmp_path_factory):
    from cloop_native import build_native_pair

    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) here to build the tiny native FMUs")
    return build_native_pair(tmp_path_factory.mktemp("native"))


def _native_scenario(stop_time: float):
    from harness.scenario import FMUSpec, load_scenario

    base = load_scenario("nonlinear_state_feedback")
    return dataclasses.replace(base, plant=FMUSpec("CloopPlant", {}),
                               controller=FMUSpec("CloopController", {}), stop_time=stop_time)


def test_the_compiled_loop_stops_where_the_python_loop_does(native_pair):
    """A stop asked for before the loop: both engines keep row 0 alone, the same message."""
    from harness.session import Session

    with Session(_native_scenario(1.0), fmu_paths=native_pair) as session, stop_on_signals():
        signal.raise_signal(signal.SIGINT)
        a = session.run(engine="python")
        b = session.run(engine="compiled")
    assert (a.status, a.message, len(a.array)) == (b.status, b.message, len(b.array))
    assert (b.status, len(b.array)) == ("interrupted", 1)
    assert a.array.tobytes() == b.array.tobytes()


def test_a_signal_reaches_the_compiled_loop_while_it_runs_without_the_gil(native_pair):
    """The C loop holds no GIL on native FMUs, so no Python handler can run until it returns;
    the wakeup watcher sets its stop flag at once: the run ends long before its stop time."""
    from harness.session import Session

    scenario = _native_scenario(4999.0)  # about 5 million steps: seconds of C
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    with Session(scenario, fmu_paths=native_pair) as session, stop_on_signals():
        assert session.engine == "compiled"
        timer.start()
        result = session.run()
    timer.join()
    assert interrupted() == signal.SIGINT
    assert result.status == "interrupted" and 1 < len(result.array) < scenario.n_steps + 1
    assert result.message == f"interrupted by SIGINT at t = {result.end_time:.9g} s"
