"""The band check of :mod:`harness.check`: a tube around the reference, split at its steps.

The tube is the FMI Cross-Check band of ``fmpy.util.validate_signal`` (the method behind
``fmpy.util.validate_result``) with its parameters: ``dx`` = 20 of ``num`` = 1000 samples of the
run wide (a window of +-0.95 % of the run's duration about each instant, centred where fmpy's
is one sample off centre) and ``dy`` = 10 % of the
signal's range high above and below the reference's extremes in that window.  Two things are
done differently, and both only narrow the tube where fmpy's was wrong:

* the window's extremes are taken over the reference's own stored rows, not over the reference
  resampled on ``num`` points by linear interpolation: a feature narrower than the resampling
  step (the 10 ms voltage dip after a set-point step in a 15 s run) is not lost, so the tube
  always holds the reference itself, and a trace equal to the reference never fails;
* the window stops at the reference's discontinuities (:func:`breakpoints`): the instants of the
  scenario's ``[inputs]`` steps, where the controller's voltage enters or leaves its supply
  limit, and every step of the reference itself (a change between two stored rows larger than
  the tube's half-height, e.g. the contact flag, a voltage jump).  The value on one side of a
  step is never tolerated on the other side.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["BAND_DX", "BAND_DY", "BAND_NUM", "Band", "Outlier", "band", "breakpoints",
           "first_and_worst", "half_height", "reference_steps", "saturation_edges"]

#: fmpy.util.validate_signal's defaults: samples of the run, window width in samples, height.
BAND_NUM, BAND_DX, BAND_DY = 1000, 20, 0.1

#: Slack on a step time against a stored row's time, relative to the step h (as harness.inputs).
GRID_SLACK = 1e-9


@dataclass(frozen=True)
class Band:
    """Lower and upper limits of the tube at each stored row of the reference."""

    low: np.ndarray
    high: np.ndarray


@dataclass(frozen=True)
class Outlier:
    """One row where the trace left what a check allows: the time [s], the trace's and the
    reference's values, and the interval the check allowed there."""

    time: float
    value: float
    ref: float
    low: float
    high: float

    def describe(self) -> str:
        return (f"t = {self.time:.10g} s: trace {self.value:.10g}, reference {self.ref:.10g} "
                f"(trace - reference {self.value - self.ref:.3g}), allowed [{self.low:.10g}, "
                f"{self.high:.10g}]")


def half_height(y_ref: np.ndarray) -> float:
    """The tube's half-height: ``dy`` of the reference's range (fmpy's rule for a flat signal:
    ``dy`` of its value, 0.5 for a signal that is zero throughout)."""
    lo, hi = float(np.min(y_ref)), float(np.max(y_ref))
    if lo == hi:
        return 0.5 if lo == 0 else abs(lo) * BAND_DY
    return (hi - lo) * BAND_DY


def reference_steps(t: np.ndarray, columns: Iterable[np.ndarray]) -> list[float]:
    """Times of the rows at which some reference signal changed, since the stored row before,
    by more than the tube's half-height (the row's time: the step is between that row and the
    one before)."""
    found: set[float] = set()
    for y in columns:
        y = np.asarray(y, float)
        if len(y) < 2:
            continue
        jumps = np.flatnonzero(np.abs(np.diff(y)) > half_height(y)) + 1
        found.update(float(t[i]) for i in jumps)
    return sorted(found)


def saturation_edges(t: np.ndarray, e: np.ndarray, limits: tuple[float, float]) -> list[float]:
    """Times of the rows at which the voltage ``e`` reached or left one of its supply
    ``limits`` (a clipped voltage equals its limit exactly)."""
    at_limit = (e == limits[0]) | (e == limits[1])
    return [float(t[i]) for i in np.flatnonzero(np.diff(at_limit.astype(np.int8))) + 1]


def breakpoints(t: np.ndarray, ref: np.ndarray, signals: Iterable[str], *,
                inputs: Mapping[str, Iterable] | None = None,
                limits: tuple[float, float] | None = None) -> list[float]:
    """Every instant the tube is split at: the step times of ``inputs`` (the scenario's
    ``[inputs]``, ``{"role.input": ((t, value), ...)}``) inside the run, the edges of the
    voltage's saturation (``limits``: the controller's (e_min, e_max) when it limits), and
    the steps of the reference's ``signals`` (:func:`reference_steps`).  A step time outside
    the run splits nothing (every row is on one side of it)."""
    signals = list(signals)
    found = set(reference_steps(t, (ref[s] for s in signals)))
    for steps in (inputs or {}).values():
        found.update(float(ts) for ts, _ in steps)
    if limits is not None and "e" in signals:
        found.update(saturation_edges(t, np.asarray(ref["e"], float), limits))
    return sorted(found)


def band(t: np.ndarray, y_ref: np.ndarray, breaks: Iterable[float], h: float) -> Band:
    """The tube around ``y_ref`` (stored rows at times ``t``), split at ``breaks``: a row at or
    after a break time (within :data:`GRID_SLACK` of the step ``h``) is on the break's far side.
    """
    t, y_ref = np.asarray(t, float), np.asarray(y_ref, float)
    n = len(t)
    # fmpy's window of dx samples spans dx - 1 steps of its resampled grid (i - 10 .. i + 9)
    half = 0.5 * (BAND_DX - 1) * (t[-1] - t[0]) / (BAND_NUM - 1) if n > 1 else 0.0
    segment = np.searchsorted(np.asarray(sorted(breaks), float), t + GRID_SLACK * h,
                              side="right")
    seg_start = np.searchsorted(segment, segment, side="left")
    seg_end = np.searchsorted(segment, segment, side="right")
    left = np.maximum(np.searchsorted(t, t - half - GRID_SLACK * h, side="left"), seg_start)
    right = np.minimum(np.searchsorted(t, t + half + GRID_SLACK * h, side="right"), seg_end)
    w = half_height(y_ref)
    return Band(_window(y_ref, left, right, np.minimum) - w,
                _window(y_ref, left, right, np.maximum) + w)


def _window(y: np.ndarray, left: np.ndarray, right: np.ndarray, ufunc) -> np.ndarray:
    """``ufunc`` (np.minimum or np.maximum) of ``y[left[i]:right[i]]`` for every i (a sparse
    table: O(n log n); every window holds at least its own row)."""
    table = [y]
    while (1 << len(table)) <= len(y):
        prev, width = table[-1], 1 << (len(table) - 1)
        table.append(ufunc(prev[:-width], prev[width:]))
    length = right - left
    level = np.floor(np.log2(length)).astype(int)
    out = np.empty(len(y))
    for k in np.unique(level):
        rows = np.flatnonzero(level == k)
        lo, hi = left[rows], right[rows] - (1 << k)
        out[rows] = ufunc(table[k][lo], table[k][hi])
    return out


def first_and_worst(t, y, y_ref, low, high, beyond=None):
    """``(count, first, worst)``: how many rows of ``y`` lie outside [low, high] (a
    non-finite value always does), and the first and the worst of them as :class:`Outlier`
    (the worst: farthest outside, a non-finite value first; None when there is none).
    ``beyond``: how far outside each row is, if the caller measures it its own way (> 0:
    outside); by default ``max(low - y, y - high)``."""
    y = np.asarray(y, float)
    if beyond is None:
        with np.errstate(invalid="ignore"):
            beyond = np.maximum(low - y, y - high)
    beyond = np.where(np.isfinite(y) & ~np.isnan(beyond), beyond, np.inf)
    out = np.flatnonzero(beyond > 0)
    if len(out) == 0:
        return 0, None, None

    def at(i: int) -> Outlier:
        return Outlier(float(t[i]), float(y[i]), float(y_ref[i]), float(low[i]),
                       float(high[i]))

    return len(out), at(int(out[0])), at(int(out[np.argmax(beyond[out])]))
