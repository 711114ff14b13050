"""The Dask cluster a sweep runs on: a local one bound to this machine, or a checked address.

A local cluster listens on 127.0.0.1 only: its scheduler, its workers and, when asked for with
``dashboard=True``, its dashboard. Nothing of a user's sweep is reachable from another machine
unless the user points ``--scheduler`` at a cluster of their own (which then has its own
security settings: Dask's TLS options, ``distributed.comm.tls.*``, or a ``tls://`` address).

An address given with ``--scheduler`` is probed (:func:`probe_scheduler`, called by
:func:`harness.sweep.engine.run_sweep` before the results folder is made and before a
:class:`distributed.Client` is made): a Dask server speaks first (it writes its handshake as
soon as a connection is accepted), so a listener that stays silent or is not Dask (an HTTP
server, say) is refused after ``timeout`` seconds with a message, instead of the Client's
endless wait.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import struct
from urllib.parse import urlsplit

from ..errors import SchedulerError

__all__ = ["LOOPBACK", "PROBE_TIMEOUT", "SCHEMES", "local_cluster", "probe_scheduler"]

LOOPBACK = "127.0.0.1"
#: Seconds a ``--scheduler`` address has to accept a connection and say its first word.
PROBE_TIMEOUT = 20.0
#: The longest ``--scheduler-timeout`` [s].
MAX_TIMEOUT = 86400.0
#: The address schemes of Dask's network transports (``tcp`` first: the one probed here).
SCHEMES = ("tcp", "tls", "ws", "wss")
_HEADER = 24  # a Dask TCP message: total length, frame count, first frame length (uint64 each)


def probe_scheduler(address: str, *, timeout: float | None = None) -> None:
    """Raise :class:`SchedulerError` unless a Dask server answers at ``address`` in time.

    Only ``tcp://`` addresses (and bare ``HOST:PORT``) are probed byte by byte; ``tls://`` and
    other schemes are left to the Client (their handshake is the transport's).
    """
    timeout = PROBE_TIMEOUT if timeout is None else timeout
    if not 0 < timeout <= MAX_TIMEOUT:  # a socket's timeout must fit the platform's time_t
        raise SchedulerError(f"--scheduler-timeout {timeout:g}: expected at most "
                             f"{MAX_TIMEOUT:g} s (a day)")
    try:
        parts = urlsplit(address if "://" in address else f"tcp://{address}")
    except ValueError as exc:  # an unclosed IPv6 bracket
        raise SchedulerError(f"--scheduler {address}: {exc}; expected tcp://HOST:PORT") from None
    if parts.scheme not in SCHEMES:
        raise SchedulerError(f"--scheduler {address}: unknown scheme {parts.scheme!r}; "
                             f"expected tcp://HOST:PORT (or {', '.join(SCHEMES[1:])})")
    try:
        host, port = parts.hostname, parts.port
    except ValueError as exc:
        raise SchedulerError(f"--scheduler {address}: {exc}; expected tcp://HOST:PORT") from None
    if not host or port is None:
        raise SchedulerError(f"--scheduler {address}: expected {parts.scheme}://HOST:PORT")
    if parts.scheme != "tcp":
        return  # their handshake is the transport's: the Client's connection says the rest
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            sock.settimeout(timeout)
            head = _read(sock, _HEADER)
    except TimeoutError:
        raise SchedulerError(f"--scheduler {address}: no Dask scheduler answered within "
                             f"{timeout:g} s (the other side accepted the connection but said "
                             "nothing a Dask server says)") from None
    except OSError as exc:
        raise SchedulerError(f"--scheduler {address}: cannot connect ({exc.strerror or exc})"
                             ) from None
    total, frames, first = struct.unpack("<QQQ", head)
    if not (0 < frames < 64 and 0 < first <= total < 1 << 20):
        raise SchedulerError(f"--scheduler {address}: the server there does not speak Dask's "
                             "protocol (is it a Dask scheduler?)")


def _read(sock: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data.ljust(n, b"\0")


@contextlib.contextmanager
def local_cluster(n_workers: int, *, dashboard: bool = False, log=None):
    """A LocalCluster of ``n_workers`` single-threaded processes on 127.0.0.1, and its Client.

    ``dashboard``: also serve the dashboard (``log`` is told its link); without it the
    scheduler's HTTP server (which Dask always starts, for ``/health``) serves no dashboard.
    Either way on 127.0.0.1, on a free port.
    """
    import dask
    from distributed import Client, LocalCluster

    from ..fmu_archive import temp_root
    from ..interrupt import worker_stops_on_signals

    # the workers inherit it: what they extract, and Dask's scratch space, go with it
    scratch = os.path.join(temp_root(), "dask")
    with dask.config.set({"temporary-directory": scratch}), \
            LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                         host=LOOPBACK, dashboard_address=f"{LOOPBACK}:0",
                         scheduler_kwargs={"dashboard": dashboard}, local_directory=scratch,
                         silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        # a Ctrl-C reaches the workers too: their runs stop as the sweep's (harness.interrupt)
        client.run(worker_stops_on_signals, watch=False)
        if dashboard and log is not None:
            log(f"dashboard: {cluster.dashboard_link}")
        yield client
