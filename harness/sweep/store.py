"""The results folder of a sweep: rows streamed to CSV as points finish, resumable.

``DIR/sweep.json`` (written atomically before any point runs) names the spec and its digest;
``DIR/results.csv`` gets one line per finished point, appended in batches of complete lines,
each batch flushed and fsynced, so a sweep killed at any moment leaves a readable file whose
only damage can be a last line without its newline (dropped on resume). At the end the file is
rewritten (atomically) in point order, and ``DIR/results.parquet`` written if pyarrow is there.

Cells: floats in their shortest round-trip form (``repr``: ``float(cell)`` gives the value back
exactly), ``nan``/``inf`` as Python spells them, an empty cell for a parameter the point did
not vary, messages on one line.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from ..errors import OutputError, SweepResultsMismatchError
from ..result import STATUSES, atomic_output
from .metrics import METRICS

__all__ = ["MANIFEST", "RESULTS", "ResultsStore", "format_cell", "read_results"]

RESULTS = "results.csv"
_METRIC_SET = frozenset(METRICS)
MANIFEST = "sweep.json"


def format_cell(value) -> str:
    """One CSV cell: ``repr`` for floats (exact round trip), ``""`` for a missing value."""
    if value is None:
        return ""
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return " ".join(str(value).split())


class ResultsStore:
    """Rows of one sweep in ``folder``; :meth:`open` it, :meth:`append` rows, :meth:`finish`.

    Parameters
    ----------
    folder : path
        The results folder (created).
    columns : sequence of str
        The CSV header: ``point``, the varied parameters, the metrics.
    manifest : mapping
        What identifies the sweep (``name``, ``digest``, ``points``); stored as sweep.json.
    """

    def __init__(self, folder, columns: Sequence[str], manifest: Mapping) -> None:
        self.folder = Path(folder)
        self.columns = list(columns)
        self.manifest = dict(manifest)
        self.done: dict[int, list[str]] = {}  # point -> its cells, as on disk
        self.dropped: list[str] = []  # rows of a resumed results.csv not reused, and why
        self._file = None

    @property
    def csv_path(self) -> Path:
        return self.folder / RESULTS

    def open(self, *, resume: bool, points: Sequence | None = None) -> int:
        """Refuse a folder of another spec; with ``resume`` keep its rows. Returns rows kept.

        With ``points`` (the sweep's :class:`~harness.sweep.spec.Point` list), a kept row must
        be one of them: its index in range, its parameter cells the point's own, its metric
        cells well-formed; any other row is dropped, and :attr:`dropped` says why.

        Raises
        ------
        SweepResultsMismatchError
            The folder holds results of a different spec (or an unreadable header).
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        self._check_manifest()
        with atomic_output(self.folder / MANIFEST) as tmp:  # before any row: claims the folder
            tmp.write_text(json.dumps(self.manifest, indent=2) + "\n")
        if resume and self.csv_path.is_file():
            self._load_complete_lines(points)
        else:
            self.done = {}
            self._write_all([])
        self._file = self.csv_path.open("a", encoding="utf-8", newline="")
        return len(self.done)

    def append(self, rows: Iterable[Mapping]) -> None:
        """Write complete lines for ``rows`` (dicts by column), flush and fsync them.

        Raises :class:`OutputError` when the disk is full (or the file cannot be written for
        another reason of the place): the rows written before are kept, a partial line is cut
        off by ``--resume``, which goes on from there.
        """
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        cells = {int(row["point"]): [format_cell(row.get(c)) for c in self.columns]
                 for row in rows}
        writer.writerows(cells.values())
        try:
            self._file.write(buf.getvalue())
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            self._abandon()
            raise OutputError(
                f"{self.csv_path}: cannot write there ({exc.strerror or exc}); the "
                f"{len(self.done)} rows written before this batch are kept (the rows of it that "
                "reached the disk whole are reused too): make room, then run the same command "
                "with --resume") from None
        self.done.update(cells)

    def _abandon(self) -> None:
        """Close the file after a failed write without writing its buffer again."""
        file, self._file = self._file, None
        with contextlib.suppress(OSError):
            file.close()

    def finish(self) -> list[Path]:
        """Close; rewrite results.csv in point order; write results.parquet if possible."""
        self.close()
        rows = [self.done[k] for k in sorted(self.done)]
        self._write_all(rows)
        written = [self.csv_path]
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            return written
        frame = read_results(self.folder)
        parquet = self.folder / "results.parquet"
        with atomic_output(parquet) as tmp:
            frame.to_parquet(tmp, index=False)
        return written + [parquet]

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def _check_manifest(self) -> None:
        path = self.folder / MANIFEST
        if not path.is_file():
            if self.csv_path.is_file():
                raise SweepResultsMismatchError(
                    f"{self.folder}: holds a {RESULTS} without {MANIFEST}; expected an empty "
                    f"folder or one of sweep {self.manifest['name']!r} (use another -o DIR)")
            return
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = {}
        if old.get("digest") != self.manifest["digest"]:
            _refuse_other_overrides(self.folder, old, self.manifest)
            raise SweepResultsMismatchError(
                f"{self.folder}: holds results of a different sweep spec "
                f"({old.get('name', '?')}, digest {str(old.get('digest', '?'))[:12]}); "
                f"expected {self.manifest['name']} (digest {self.manifest['digest'][:12]}): "
                f"use another -o DIR or remove that one")

    def _load_complete_lines(self, points: Sequence | None) -> None:
        """Keep the rows of complete lines that pass :func:`row_problem`; cut a partial last
        line off the file."""
        data = self.csv_path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):
            with self.csv_path.open("r+b") as f:
                f.truncate(end)
        try:
            lines = data[:end].decode("utf-8").splitlines()
        except UnicodeDecodeError as exc:
            raise SweepResultsMismatchError(
                f"{self.csv_path}: not UTF-8 text ({exc.reason} at byte {exc.start}); expected "
                "the results of this sweep: use another -o DIR or remove that one") from None
        reader = csv.reader(lines)
        header = next(reader, None)
        if header != self.columns:
            raise SweepResultsMismatchError(
                f"{self.csv_path}: header {header} is not this sweep's; expected {self.columns}")
        self.done, self.dropped = {}, []
        for line, cells in enumerate(reader, start=2):
            why = row_problem(cells, self.columns, points)
            if why is None and int(cells[0]) in self.done:
                why = f"point {cells[0]} again (its first row is kept)"
            if why is None:
                self.done[int(cells[0])] = cells
            else:
                self.dropped.append(f"{RESULTS} line {line}: {why}")

    def _write_all(self, rows: list[list[str]]) -> None:
        with atomic_output(self.csv_path) as tmp, tmp.open("w", encoding="utf-8",
                                                            newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(self.columns)
            writer.writerows(rows)
            f.flush()
            os.fsync(f.fileno())


_TEXT_METRICS = ("status", "message")


def row_problem(cells: Sequence[str], columns: Sequence[str],
                points: Sequence | None) -> str | None:
    """Why a row of a results.csv cannot be reused (``None``: it can).

    ``points``: the sweep's points (index -> values); without them only the row's form is
    checked. Parameter cells must be the point's own, as :func:`format_cell` writes them."""
    if len(cells) != len(columns):
        return f"{len(cells)} cells, expected {len(columns)}"
    text = cells[0]
    if not (text.isascii() and text.isdigit()):
        return f"point {text!r} is not a whole number >= 0"
    index = int(text)
    if points is not None:
        if index >= len(points):
            return f"point {index} is not one of this sweep's (0 to {len(points) - 1})"
        point = points[index]
        for column, cell in zip(columns[1:], cells[1:]):
            if column in _METRIC_SET:
                break
            want = format_cell(point.values.get(column))
            if cell != want:
                return f"point {index}: {column} = {cell!r}, the sweep's is {want!r}"
    status = cells[columns.index("status")]
    if status not in STATUSES:
        return f"point {index}: status {status!r} is not one of {', '.join(STATUSES)}"
    for column, cell in zip(columns, cells):
        if column in _METRIC_SET and column not in _TEXT_METRICS and cell:
            try:
                float(cell)
            except ValueError:
                return f"point {index}: {column} = {cell!r} is not a number"
    return None


def _refuse_other_overrides(folder: Path, old: Mapping, new: Mapping) -> None:
    """Raise if the two manifests differ in their base overrides (``mbss sweep --set``)."""
    before, now = old.get("overrides") or {}, new.get("overrides") or {}
    if before != now:
        def text(o: Mapping) -> str:
            return " ".join(f"--set {k}={v}" for k, v in sorted(o.items())) or "no --set"

        raise SweepResultsMismatchError(
            f"{folder}: holds results made with {text(before)}; expected {text(now)}: "
            f"use another -o DIR or the same --set")


def read_results(folder):
    """``DIR/results.csv`` as a pandas DataFrame, floats parsed exactly (round trip).

    ``folder`` may also be the CSV file itself. Empty parameter cells are NaN.
    """
    import pandas as pd

    path = Path(folder)
    if path.is_dir():
        path = path / RESULTS
    # pandas 3 parses floats exactly by default (and deprecates the option that pandas 2 needs)
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    frame = pd.read_csv(path, dtype={"message": str}, **exact)
    frame["message"] = frame["message"].fillna("")
    return frame
