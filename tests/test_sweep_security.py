"""What a sweep exposes: nothing listens beyond 127.0.0.1; a --scheduler that is not Dask is
refused after a stated timeout, in one line, instead of a wait without end.

Every process and server a test starts is stopped by it."""

from __future__ import annotations

import contextlib
import ipaddress
import socket
import subprocess
import sys
import threading
import time

import psutil
import pytest

from harness.cli import main
from harness.errors import SchedulerError
from harness.sweep import cluster
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.spec import parse_spec

SPEC = {"sweep": {"scenario": "linear_state_feedback", "stop_time": 0.05},
        "grid": {"plant.y_start": [0.058, 0.06, 0.062, 0.064]}}


def _listening(pids: set[int]) -> list[tuple[int, str, int]]:
    """(pid, address, port) of every listening TCP socket of the processes ``pids``."""
    found = []
    for pid in pids:
        with contextlib.suppress(psutil.Error):
            for c in psutil.Process(pid).net_connections(kind="tcp"):
                if c.status == psutil.CONN_LISTEN:
                    found.append((pid, c.laddr.ip, c.laddr.port))
    return found


def _tree() -> set[int]:
    me = psutil.Process()
    return {me.pid, *(p.pid for p in me.children(recursive=True))}


@pytest.mark.slow  # a local Dask cluster watched while it runs
@pytest.mark.parametrize("dashboard", [False, True])
def test_a_local_sweep_listens_on_loopback_only(tmp_path, fmu_dir, dashboard, capsys):
    def slow(job, batch):  # pickled by value: keeps the cluster up while it is looked at
        import time

        from harness.sweep.engine import run_batch

        time.sleep(1.5)
        return run_batch(job, batch)

    seen: list[tuple[int, str, int]] = []
    done = threading.Event()

    def watch():
        while not done.is_set():
            seen.extend(_listening(_tree()))
            time.sleep(0.2)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        outcome = run_sweep(parse_spec(SPEC, name="loopback"), tmp_path / "o", task=slow,
                            options=SweepOptions(workers=1, fmu_dir=fmu_dir, progress=False,
                                                 dashboard=dashboard))
    finally:
        done.set()
        watcher.join()
    assert outcome.statuses == {"ok": 4}
    ports = {(ip, port) for _, ip, port in seen}
    assert len(ports) >= 3, f"the cluster's sockets were not seen: {ports}"  # scheduler, worker
    exposed = sorted(p for p in ports if not ipaddress.ip_address(p[0]).is_loopback)
    assert exposed == [], f"listening beyond the loopback: {exposed}"
    err = capsys.readouterr().err
    assert ("dashboard: http://127.0.0.1:" in err) is dashboard


@contextlib.contextmanager
def _server(kind: str):
    """A listener on 127.0.0.1 that is not Dask: an HTTP server, one that never speaks, or one
    that speaks first but another protocol."""
    if kind == "http":
        port = _free_port()
        proc = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind",
                                 "127.0.0.1"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            _wait_listening(port)
            yield f"tcp://127.0.0.1:{port}"
        finally:
            proc.kill()
            proc.wait()
        return
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen(4)
        if kind == "banner":  # speaks first, but not Dask (as an SSH server does)
            threading.Thread(target=_greet, args=(sock,), daemon=True).start()
        yield f"tcp://127.0.0.1:{sock.getsockname()[1]}"


def _greet(sock: socket.socket) -> None:
    with contextlib.suppress(OSError):
        conn, _ = sock.accept()
        with conn:
            conn.sendall(b"SSH-2.0-OpenSSH_9.2p1 Debian-2\r\n" * 4)
            time.sleep(2)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(port: int) -> None:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 1):
            return
        time.sleep(0.05)
    raise AssertionError(f"the test server on port {port} did not start")


@pytest.mark.parametrize("kind, words", [("http", "no Dask scheduler answered within 1 s"),
                                         ("silent", "no Dask scheduler answered within 1 s"),
                                         ("banner", "does not speak Dask's protocol")])
def test_a_scheduler_that_is_not_dask_is_refused_after_the_timeout(kind, words):
    with _server(kind) as address:
        t0 = time.monotonic()
        with pytest.raises(SchedulerError, match=rf"^--scheduler {address}: .*{words}"):
            cluster.probe_scheduler(address, timeout=1.0)
        assert time.monotonic() - t0 < 30  # refused, not hung (the bound is generous)


@pytest.mark.parametrize("address, words", [
    ("tcp://127.0.0.1:{closed}", "cannot connect"),
    ("tcp://127.0.0.1:notaport", "expected tcp://HOST:PORT"),
    ("tcp://:8786", "expected tcp://HOST:PORT"),
    ("127.0.0.1", "expected tcp://HOST:PORT"),
])
def test_a_closed_port_or_a_malformed_address_is_one_line_and_writes_nothing(
        address, words, capsys, tmp_path, fmu_dir):
    address = address.format(closed=_free_port())  # nothing listens there any more
    out = tmp_path / "o"
    code = main(["sweep", "sampling_period", "--scheduler", address, "--scheduler-timeout", "2",
                 "-o", str(out), "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and words in err[0], err
    assert err[0].startswith(f"mbss: error: --scheduler {address}")
    assert not out.exists()  # refused before the results folder is made


def test_the_scheduler_timeout_option_is_checked(capsys):
    for bad in ["0", "-1", "inf", "soon"]:
        code = main(["sweep", "sampling_period", "--scheduler", "tcp://127.0.0.1:1",
                     "--scheduler-timeout", bad])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "--scheduler-timeout" in err[0], (bad, err)
