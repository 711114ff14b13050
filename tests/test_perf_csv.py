"""The CSV writer is exact and fast both ways: every written float reads back as the same double.

:func:`harness.result.write_csv` formats by pyarrow where it is installed (and formats the
probe numbers as Python does), else by Python's ``repr``. Both must give the same bytes, and
``fmpy.util.read_csv`` must read every number back bit for bit (``-0.0`` included), over the
written files of several scenarios and over random doubles (subnormals, ``-0.0``, the extremes,
non-finite values).
"""

from __future__ import annotations

import importlib.util
import io
import math
import struct

import numpy as np
import pytest
from fmpy.util import read_csv

from harness import csvtext
from harness.result import SimulationResult, write_csv

hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies
SETTINGS = hypothesis.settings(max_examples=300, derandomize=True, database=None, deadline=None,
                               suppress_health_check=list(hypothesis.HealthCheck))
#: numbers of every layout class and the boundaries between them
EDGES = [0.0, -0.0, 5e-324, -5e-324, 1e-300, 2.2250738585072014e-308, 2.225073858507201e-308,
         1e-10, 9.999999999999999e-07, 1e-06, 9.999999999999999e-06, 1e-05,
         9.999999999999999e-05, 1e-4, 1.0, -1.0, 9999999999.0, 9999999999.5, 1e10,
         9999999999999998.0, 1e16, 1.7976931348623157e308, -1.7976931348623157e308, 0.1, 50.0]
#: scenarios whose written files are checked: a complete linear and nonlinear run, one ending
#: on its bound, one in contact (a true row), a servo run
SCENARIOS = ["linear_state_feedback", "nonlinear_state_feedback", "nonlinear_lqr",
             "nonlinear_observer_nominal_08", "servo_setpoint_steps"]
HAVE_ARROW = importlib.util.find_spec("pyarrow") is not None
needs_arrow = pytest.mark.skipif(not HAVE_ARROW, reason="pyarrow is not installed")


def _bits(values) -> list[int]:
    return [struct.unpack("<q", struct.pack("<d", float(v)))[0] for v in values]


def _trace(a, b) -> SimulationResult:
    arr = np.zeros(len(a), dtype=[("time", "f8"), ("x", "f8"), ("contact", "?"), ("z", "f8")])
    arr["time"], arr["x"], arr["z"] = np.arange(len(a)) * 1e-3, a, b
    arr["contact"] = np.asarray(a) > 0
    return SimulationResult(arr, "ok", "", "t", "gauss-seidel", 1e-3)


def _assert_reads_back(result: SimulationResult, path) -> None:
    trace = read_csv(path)
    assert trace.dtype.names == result.names
    for name in result.names:
        written, read = result[name].astype(float), trace[name]
        assert len(read) == len(written), name
        finite = np.isfinite(written)
        assert _bits(read[finite]) == _bits(written[finite]), name  # -0.0 too
        assert np.array_equal(np.isnan(read), np.isnan(written)), name
        assert np.array_equal(read[np.isinf(written)], written[np.isinf(written)]), name


def _both_ways(arr: np.ndarray) -> tuple[bytes, bytes]:
    buffer = io.BytesIO()
    csvtext.arrow_rows(arr, buffer)
    return buffer.getvalue(), csvtext.python_rows(arr).encode("ascii")


@pytest.mark.parametrize("name", SCENARIOS)
def test_written_files_of_scenarios_read_back_exactly(name, harness_run, tmp_path):
    result = harness_run(name)
    path = write_csv(result, tmp_path / f"{name}.csv")
    _assert_reads_back(result, path)
    header = path.read_bytes().split(b"\n", 1)[0]
    assert header == ",".join(f'"{n}"' for n in result.names).encode()


@needs_arrow
@pytest.mark.parametrize("name", SCENARIOS)
def test_both_writers_give_the_same_bytes_for_scenarios(name, harness_run):
    arrow, python = _both_ways(harness_run(name).array)
    assert arrow == python


@hypothesis.given(values=st.lists(st.floats(allow_subnormal=True) | st.sampled_from(EDGES),
                                  min_size=1, max_size=40), data=st.data())
@SETTINGS
@pytest.mark.slow
def test_random_doubles_read_back_exactly_and_both_writers_agree(values, data, tmp_path_factory):
    other = data.draw(st.lists(st.floats(), min_size=len(values), max_size=len(values)))
    result = _trace(values, other)
    path = write_csv(result, tmp_path_factory.mktemp("csv") / "t.csv")
    _assert_reads_back(result, path)
    if HAVE_ARROW:
        arrow, python = _both_ways(result.array)
        assert arrow == python


@needs_arrow
def test_an_installed_pyarrow_is_used():
    """The installed pyarrow formats the probes as Python does, so traces are written by it."""
    assert csvtext._arrow_agrees()
    assert csvtext._use_arrow(_trace([0.5] * 50_000, [1e-5] * 50_000).array)


def test_edges_are_python_repr():
    text = csvtext.python_rows(_trace(EDGES, EDGES[::-1]).array).splitlines()
    assert [line.split(",")[1] for line in text] == [repr(v) for v in EDGES]


@needs_arrow
def test_random_bit_patterns_agree_in_bulk():
    """200,000 doubles of random bits and 10**k for every exponent: every layout class."""
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64, 200_000, dtype=np.uint64, endpoint=False).view(np.float64)
    powers = 10.0 ** np.arange(-323, 309)
    values = np.concatenate([bits, powers, -powers, np.arange(-100.0, 100.0), EDGES])
    arr = np.zeros(len(values), dtype=[("a", "f8")])
    arr["a"] = values
    arrow, python = _both_ways(arr)
    assert arrow == python


def test_without_pyarrow_python_formats(monkeypatch, harness_run, tmp_path):
    """The fallback (pyarrow absent, or formatting differently) writes the same file."""
    result = harness_run("nonlinear_observer_nominal_08")
    fast = write_csv(result, tmp_path / "fast.csv").read_bytes()
    monkeypatch.setattr(csvtext, "_arrow_agrees", lambda: False)
    slow = write_csv(result, tmp_path / "slow.csv").read_bytes()
    assert slow == fast and slow.endswith(b"\n")


def test_an_arrow_that_formats_differently_is_not_used(monkeypatch):
    csvtext._arrow_agrees.cache_clear()
    pytest.importorskip("pyarrow")
    monkeypatch.setattr(csvtext, "_FIXES", csvtext._FIXES[1:])  # no ".0" fix: 1.0 -> "1"
    try:
        assert csvtext._arrow_agrees() is False
    finally:
        csvtext._arrow_agrees.cache_clear()


def test_an_empty_trace_is_the_header_alone(tmp_path):
    result = _trace([], [])
    assert write_csv(result, tmp_path / "e.csv").read_text() == '"time","x","contact","z"\n'
    assert math.isnan(result.end_time)
