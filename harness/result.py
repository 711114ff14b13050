"""The one result type of the harness, and its CSV writer.

:class:`SimulationResult` holds a numpy structured array in fmpy's style (``time`` first,
one column per FMU output, named after the FMU variable) plus a little metadata. The CSV
writer (:func:`write_csv`), the plotter (:mod:`harness.plot`), the summary
(:mod:`harness.summary`) and the checks (:mod:`harness.check`) all take this one type.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import FMURefusedError, OutputError
from .layers import atomic, schema

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["SIGNAL_UNITS", "STATUSES", "SimulationResult", "atomic_output", "write_csv"]

#: ``ok``: ran to the stop time. ``bound`` / ``contact``: ended on a physical bound
#: (a legitimate end, see harness/CONTRACT.md). ``error``: an FMU error, discard or
#: non-finite value. The scenario schema's words, which the references' sidecars use too.
STATUSES = schema.STATUSES
#: Units of the recorded signals (the FMU variables of the same name).
SIGNAL_UNITS = {"y": "m", "v": "m/s", "i": "A", "e": "V", "y_hat": "m", "v_hat": "m/s",
                "i_hat": "A"}


@dataclass(frozen=True)
class SimulationResult:
    """A co-simulation trace and how it ended.

    Attributes
    ----------
    array : numpy structured array, shape (n_rows,)
        ``time`` [s] first, then every output of the plant and of the controller
        (``y`` [m], ``v`` [m/s], ``i`` [A], ``contact`` (bool), ``e`` [V], and for the
        observer ``y_hat``, ``v_hat``, ``i_hat``). Row k is the communication point
        t_k = t0 + k h; ``n_rows = N + 1`` for a complete run, fewer for bound/contact/error.
    status : str
        One of :data:`STATUSES`.
    message : str
        Why the run ended (empty for ``ok``); for an error it names the FMU, the time and the
        FMU's logged message.
    scenario, algorithm : str
        Scenario name and the master algorithm (``gauss-seidel`` or ``jacobi``).
    step : float
        Communication step h [s].
    start_time, stop_time : float
        Requested interval [s].
    parameters : mapping
        Controller values read back after initialisation (operating point ``y_op``,
        ``i_op``, ``e_op`` and calculated parameters such as ``K1``), by name.
    log : tuple of str
        Messages the FMUs logged, as ``"[STATUS] <FMU>: message"``.
    wall_time : float
        Seconds spent in instantiation, initialisation and the stepping loop.
    engine : str
        The stepping loop that ran: ``"python"`` (:mod:`harness.loop`) or ``"compiled"``
        (:mod:`harness.cloop`); the same trace either way.
    configured : Scenario or None
        What ran: the scenario with the run's overrides and settings applied
        (:func:`harness.overrides.configure`; ``configured.changes`` what they changed over
        its file); None for a result not made by a :class:`~harness.session.Session`.
    refused : str
        Set when the run failed at initialisation (status ``error``, no row): one line saying
        which FMU refused the configuration (a parameter, a start value, a design) and why.
        That is a configuration error (:meth:`raise_if_refused`; the command line exits 2),
        not a run that failed on its way (exit 1). Empty otherwise.
    """

    array: np.ndarray
    status: str
    message: str
    scenario: str
    algorithm: str
    step: float
    start_time: float = 0.0
    stop_time: float = 0.0
    parameters: Mapping[str, float] = field(default_factory=dict)
    log: tuple[str, ...] = ()
    wall_time: float = 0.0
    engine: str = "python"
    configured: Scenario | None = field(default=None, repr=False, compare=False)
    refused: str = ""

    @property
    def ok(self) -> bool:
        """True if the run did not fail (status ``ok``, ``bound`` or ``contact``)."""
        return self.status != "error"

    def raise_if_refused(self) -> None:
        """Raise :class:`~harness.errors.FMURefusedError` (a configuration error) if an FMU
        refused the configuration at initialisation (its ``refused`` line); its message is the
        run's: the FMU, its role and what it logged (the parameter and the reason)."""
        if self.refused:
            raise FMURefusedError(f"{self.scenario}: {self.refused}")

    @property
    def complete(self) -> bool:
        """True if the run reached its stop time."""
        return self.status == "ok"

    @property
    def names(self) -> tuple[str, ...]:
        """Column names, ``time`` first."""
        return self.array.dtype.names

    @property
    def end_time(self) -> float:
        """Time of the last row [s] (nan if there is none)."""
        return float(self.array["time"][-1]) if len(self.array) else float("nan")

    def __getitem__(self, name: str) -> np.ndarray:
        """The column ``name`` (a view into :attr:`array`)."""
        return self.array[name]

    def final(self, name: str) -> float:
        """Value of column ``name`` in the last row."""
        return float(self.array[name][-1])


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it onto ``path``.

    The final file appears complete or not at all; on an exception the temporary file is
    removed (:func:`reference.atomic.atomic_output`, the one implementation).

    Raises
    ------
    OutputError
        The folder or the temporary file cannot be created there, or writing it failed for a
        reason of the place (:data:`harness.paths.WRITE_ERRNOS`: a full disk, a quota, a
        read-only file system, ...): the temporary file is removed, ``path`` is untouched.
    """
    from .paths import WRITE_ERRNOS

    with contextlib.ExitStack() as stack:
        try:
            tmp = stack.enter_context(atomic.atomic_output(path))
        except OSError as exc:
            blocker = next((p for p in Path(path).parents if p.exists() and not p.is_dir()),
                           None)  # a file where a folder should be
            why = f"{blocker} is a file, not a folder" if blocker else exc.strerror or exc
            raise OutputError(f"{path}: cannot write there ({why})") from None
        try:
            yield tmp
        except OSError as exc:
            if exc.errno not in WRITE_ERRNOS:
                raise
            raise OutputError(f"{path}: cannot write there ({exc.strerror or exc}); nothing "
                              "of it was written (the partial file removed)") from None


def write_csv(result: SimulationResult, path: str | Path) -> Path:
    """Write the trace as CSV (fmpy.util.write_csv format, readable by fmpy.util.read_csv).

    Boolean columns (``contact``) are written as 0/1, because ``read_csv`` parses every
    cell as a float. The file is written atomically.

    The same bytes as ``fmpy.util.write_csv`` (a quoted header, each value as ``str`` of its
    numpy scalar, which for float64 is Python's shortest round-trip ``repr``), by
    :func:`harness.csvtext.write_rows` (pyarrow's C++ formatter where it is installed).
    """
    from .csvtext import write_rows

    arr = result.array
    with atomic_output(path) as tmp, open(tmp, "wb") as csv:
        csv.write((",".join(f'"{n}"' for n in arr.dtype.names) + "\n").encode("ascii"))
        write_rows(arr, csv)
    return Path(path)
