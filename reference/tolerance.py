"""The last-bit policy: how far a value recomputed on another machine may lie from a stored one.

Stated once, here, and used by ``python -m reference.generate --check-only`` and by every test
that compares a recomputation (or a trace) with a file of the repository that numpy, scipy or
BLAS computed (docs/testing.md, "Exact and last-bit comparisons").

A stored reference was written on one machine; another machine's numpy, scipy and OpenBLAS take
other SIMD paths (FMA or not, other summation orders, other LAPACK kernels), so every operation
may round differently in its last bit.  A closed loop then carries those differences along its
trajectory: one ULP in a gain moves every later sample.  The allowance is therefore stated in
units of the last place of the signal's *range* (``np.spacing(max - min)`` of the stored
signal), per kind of computation, each measured on a machine whose last bits differ from the
writer's (docs/testing.md gives the measurement and the command) and chosen with a margin of at
least four:

``exact``
    MaglevLinearPlant's sampled references: an exact zero-order hold (expm) and matrix products,
    iterated.  Measured up to 288 ULPs of the range; allowed 2**11.
``stepwise``
    MaglevPlant's sampled references: one ``solve_ivp`` (DOP853) per hold interval, whose
    adaptive steps follow the last bits of their inputs, carried along the loop.  Measured up
    to 1.42e4 ULPs (50 s runs, and the last rows before a ball falls away or hits the face);
    allowed 2**16 (1e-11 of the range at most).
``continuous``
    The ``_ct.csv`` files: one adaptive ``solve_ivp`` over the whole horizon, whose step
    sequence differs between machines; they agree to their integration error only.  Measured up
    to 8e7 ULPs (about 1.8e-8 of the range); allowed 2**30 (2.4e-7 of the range at most).

A signal whose stored range is zero (a constant column: a set point, a ``contact`` flag that
never rises) must match exactly.  Equalities of the same arithmetic in one process (FMI 2 vs
FMI 3, Session vs simulate, a sweep point vs a single run, CSV text round trips) are not
covered here: they stay bit for bit.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "LAST_BITS_ULPS",
    "allowed",
    "deviation_ulps",
    "file_kind",
    "last_bit_problems",
    "ulp_of_range",
    "worst_ulps",
]

LAST_BITS_ULPS = {"exact": 2**11, "stepwise": 2**16, "continuous": 2**30}


def file_kind(plant: str, fname: str) -> str:
    """The kind of computation behind a stored file: ``_ct.csv`` or the plant FMU's stepper."""
    if fname.endswith("_ct.csv"):
        return "continuous"
    from .implemented import MODELS  # its models import scipy and control: on first use

    model = MODELS.get(plant)
    return "exact" if model is not None and model.linear else "stepwise"


def ulp_of_range(stored: np.ndarray) -> float:
    """One unit in the last place of the stored signal's range (0.0 for a constant signal)."""
    span = float(np.max(stored) - np.min(stored)) if len(stored) else 0.0
    return float(np.spacing(span)) if span > 0 else 0.0


def allowed(stored: np.ndarray, kind: str) -> float:
    """The largest absolute deviation from ``stored`` allowed for a value of this signal."""
    return LAST_BITS_ULPS[kind] * ulp_of_range(stored)


def deviation_ulps(stored: np.ndarray, fresh: np.ndarray) -> float:
    """The largest deviation of ``fresh`` from ``stored``, in ULPs of the stored range
    (``inf`` for any deviation of a constant signal; ``nan`` values count as a deviation)."""
    stored, fresh = np.asarray(stored, dtype=float), np.asarray(fresh, dtype=float)
    if stored.shape != fresh.shape:
        raise ValueError(f"shapes differ: stored {stored.shape}, fresh {fresh.shape}")
    diff = np.abs(stored - fresh)
    diff[np.isnan(stored) & np.isnan(fresh)] = 0.0
    if np.any(np.isnan(diff)):
        return float("inf")
    worst = float(np.max(diff)) if len(diff) else 0.0
    ulp = ulp_of_range(stored)
    if worst == 0.0:
        return 0.0
    return worst / ulp if ulp > 0 else float("inf")


def last_bit_problems(stored: np.ndarray, fresh: np.ndarray, kind: str, label: str = "",
                      signals=None) -> list[str]:
    """One line per signal (column of two structured arrays) that deviates beyond its allowance.

    ``signals`` defaults to every column but ``time``; an empty list means within the last bits.
    """
    names = signals if signals is not None else [n for n in stored.dtype.names if n != "time"]
    limit, problems = LAST_BITS_ULPS[kind], []
    for name in names:
        ulps = deviation_ulps(stored[name], fresh[name])
        if not ulps <= limit:
            dev = float(np.nanmax(np.abs(np.asarray(stored[name]) - fresh[name])))
            problems.append(f"{label}{name} deviates by {dev:.3g} = {ulps:.3g} ULPs of its range "
                            f"> {limit} ({kind})")
    return problems


def worst_ulps(stored: np.ndarray, fresh: np.ndarray, signals=None) -> float:
    """The largest :func:`deviation_ulps` over the signals (for reports)."""
    names = signals if signals is not None else [n for n in stored.dtype.names if n != "time"]
    return max((deviation_ulps(stored[n], fresh[n]) for n in names), default=0.0)
