"""A trace's CSV rows, each number as Python's shortest round-trip ``repr``, fast.

:func:`write_rows` writes the rows of a structured array (float64 columns, and Booleans as
``0``/``1``) below a header already written. Two implementations, the same bytes:

* Python's own formatting (``repr`` of each float, a column at a time): always there; about
  0.45 us per number, most of it the shortest round-trip digit generation;
* where pyarrow is installed, its C++ cast of float64 to text (also the shortest round-trip
  digits, and the same digits: both take the shortest string that reads back as the same
  double, the closest such where several are) and its CSV writer: about 0.85 us per row of
  six numbers once pyarrow is imported (importing it costs about 0.06 s), Python 3 us.
  Arrow lays some numbers out differently, so its text is brought to Python's by the rules of
  :data:`_FIXES` (applied only to the numbers of each class); the numbers it writes in a form
  no rule covers (1e10 <= |x| < 1e16, non-finite values) are formatted by Python.

Before its first use the pyarrow path is checked against Python on :data:`PROBES` (one
number of every layout class): an Arrow that formats differently falls back to Python, so
the bytes never depend on what is installed.
"""

from __future__ import annotations

import functools
import io
import math
import sys
from typing import IO, NamedTuple

import numpy as np

__all__ = ["ARROW_FROM", "PROBES", "arrow_rows", "python_rows", "write_rows"]

#: Below this many numbers Python formats them, unless pyarrow is imported already: importing
#: pyarrow costs about 0.06 s CPU, what Python's formatting of some 150,000 numbers costs
#: beyond Arrow's (a 50 s run at 1 ms writes 250,000).
ARROW_FROM = 150_000


class _Fix(NamedTuple):
    """Arrow's text -> Python's for the numbers with low <= |x| < high that are integral (or
    not): each rule a regular expression and its replacement, applied in turn."""

    low: float
    high: float
    integral: bool
    rules: tuple


#: Where Arrow's text differs from Python's. Integers below 1e10 lack Python's ".0"; numbers
#: with 1e-6 <= |x| < 1e-4 are positional in Arrow (``0.00001``) and in exponent form in
#: Python (``1e-05``; the "." left before the "e" of a one-digit mantissa is dropped); a
#: one-digit exponent has no leading zero in Arrow (``1e-7``, Python ``1e-07``). Numbers with
#: 1e10 <= |x| < 1e16 (exponent form in Arrow, positional in Python) and non-finite numbers
#: are formatted by Python.
_FIXES = (
    _Fix(0.0, 1e10, True, ((r"^(.*)$", r"\1.0"),)),
    _Fix(1e-5, 1e-4, False, ((r"^(-?)0\.0000([1-9])([0-9]*)$", r"\1\2.\3e-05"), (r"\.e", "e"))),
    _Fix(1e-6, 1e-5, False, ((r"^(-?)0\.00000([1-9])([0-9]*)$", r"\1\2.\3e-06"), (r"\.e", "e"))),
    _Fix(0.0, 1e-6, False, ((r"e-([1-9])$", r"e-0\1"),)),
)
#: One number of every layout class (both signs where it matters): the pyarrow path is used
#: only if it writes these as Python does.
PROBES = (0.0, -0.0, 1.0, -29.0, 123456789.0, 0.065, -0.0021998377999030224, 1.2e-4, 1e-4,
          4.1163e-05, -1e-05, 9.4e-06, 1e-06, 5.06e-07, -1.76e-09, 1e-10, 1e-300, 5e-324,
          2.2250738585072014e-308, 89119036709.02937, 4132597934724360.0, 1e16, -1.5e22,
          1.7976931348623157e308, math.inf, -math.inf, math.nan, 29.340371621621646)


def python_rows(arr: np.ndarray) -> str:
    """The rows of ``arr`` as CSV text (``\\n`` after each), by Python's ``repr``."""
    columns = [list(map(str, _plain(arr[n]).tolist())) for n in arr.dtype.names]
    body = "\n".join(map(",".join, zip(*columns)))  # formatted a column at a time
    return body + "\n" if body else ""


def arrow_rows(arr: np.ndarray, out: IO[bytes]) -> None:
    """Write the rows of ``arr`` to the binary file ``out``, by pyarrow (same text as
    :func:`python_rows`; pyarrow must be importable)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    table = pa.Table.from_arrays([_arrow_column(_plain(arr[n])) for n in arr.dtype.names],
                                 names=list(arr.dtype.names))
    options = pcsv.WriteOptions(include_header=False, quoting_style="none")
    pcsv.write_csv(table, out, write_options=options)


def write_rows(arr: np.ndarray, out: IO[bytes]) -> None:
    """Write the rows of ``arr`` (1-D structured, float64 and Boolean columns) to ``out``.

    By pyarrow where it is installed and formats :data:`PROBES` as Python does, for a trace of
    at least :data:`ARROW_FROM` numbers or when pyarrow is imported already; else by
    :func:`python_rows`.
    """
    if _use_arrow(arr):
        arrow_rows(arr, out)
    else:
        out.write(python_rows(arr).encode("ascii"))


def _use_arrow(arr: np.ndarray) -> bool:
    columns = arr.dtype.names
    worth_it = len(arr) * len(columns) >= ARROW_FROM or "pyarrow" in sys.modules
    return (worth_it and len(arr) > 0 and _arrow_agrees()
            and all(arr.dtype[n] in (np.float64, np.bool_) for n in columns))


def _plain(column: np.ndarray) -> np.ndarray:
    """A Boolean column as int8 (written 0/1, which ``fmpy.util.read_csv`` reads as numbers)."""
    return column.astype(np.int8) if column.dtype == np.bool_ else column


def _arrow_column(x: np.ndarray):
    """(n,) float64 -> an Arrow array of the text of each number as Python writes it; int8
    as it is (Arrow writes it as Python does)."""
    import pyarrow as pa
    import pyarrow.compute as pc

    if x.dtype != np.float64:
        return _arrow(x, pa.int8())
    text = pc.cast(_arrow(x, pa.float64()), pa.string())
    ax = np.abs(x)
    with np.errstate(invalid="ignore"):  # (inf, nan: not integral)
        integral = x == np.trunc(x)
    for fix in _FIXES:
        mask = (ax >= fix.low) & (ax < fix.high) & (integral == fix.integral)
        if mask.any():
            part = pc.filter(text, _arrow(mask, pa.bool_()))
            for pattern, replacement in fix.rules:
                part = pc.replace_substring_regex(part, pattern, replacement)
            text = pc.replace_with_mask(text, _arrow(mask, pa.bool_()), part)
    python = ((ax >= 1e10) & (ax < 1e16)) | ~np.isfinite(x)
    if python.any():
        text = pc.replace_with_mask(text, _arrow(python, pa.bool_()),
                                    _arrow_text(list(map(repr, x[python].tolist()))))
    return text


def _arrow(values: np.ndarray, arrow_type):
    """A numpy array as an Arrow array of ``arrow_type``, from its buffer (``pyarrow.array``
    would import pandas, 0.2 s, to ask whether this is one of its types)."""
    import pyarrow as pa

    n = len(values)
    if values.dtype == np.bool_:  # Arrow's Booleans are bits
        values = np.packbits(values, bitorder="little")
    return pa.Array.from_buffers(arrow_type, n, [None, pa.py_buffer(np.ascontiguousarray(values))])


def _arrow_text(strings: list[str]):
    """ASCII strings as an Arrow string array, from their bytes and offsets."""
    import pyarrow as pa

    offsets = np.zeros(len(strings) + 1, dtype=np.int32)
    np.cumsum(list(map(len, strings)), out=offsets[1:])
    data = "".join(strings).encode("ascii")
    return pa.Array.from_buffers(pa.string(), len(strings),
                                 [None, pa.py_buffer(offsets), pa.py_buffer(data)])


@functools.lru_cache(maxsize=1)
def _arrow_agrees() -> bool:
    """True if pyarrow is importable and writes :data:`PROBES` as Python does."""
    try:
        import pyarrow  # noqa: F401  (only whether it is there)
    except ImportError:
        return False
    probe = np.array(list(zip(PROBES, PROBES[::-1])), dtype=[("a", "f8"), ("b", "f8")])
    buffer = io.BytesIO()
    try:
        arrow_rows(probe, buffer)
    except Exception:  # noqa: BLE001  (an Arrow without these functions: Python's path)
        return False
    return buffer.getvalue() == python_rows(probe).encode("ascii")
