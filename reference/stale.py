"""``python -m reference.generate --check-only``: freshly generated files against the stored ones.

A file that is not byte-identical is still up to date when every value lies within the last bits
that reference.tolerance allows for its kind of computation (another machine's rounding); the
sidecar's keys must match exactly, its computed ``range.<s>`` and ``tol.<s>`` within those bits.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from fmpy.util import read_csv

from .errors import SidecarError
from .opt import read_opt
from .tolerance import LAST_BITS_ULPS, file_kind, last_bit_problems, worst_ulps

if TYPE_CHECKING:
    from .generate import Reference

__all__ = ["check_files", "last_bits_measured"]


def check_files(files: dict[str, bytes], out_dir: Path, reference: Reference) -> list[str]:
    """Problems (empty list: up to date) comparing freshly rendered files with the stored ones."""
    problems = []
    for fname, content in files.items():
        path = out_dir / fname
        if not path.exists():
            problems.append(f"{fname}: missing")
        elif path.read_bytes() != content:
            problems += _compare(fname, path, content, reference)
    return problems


def _compare(fname: str, path: Path, content: bytes, reference: Reference) -> list[str]:
    """Comparison of files that are not byte-identical: another machine's last bits are allowed
    (reference.tolerance), anything beyond them is a problem."""
    fresh = reference.opt_fields()
    if fname.endswith(".opt"):
        try:
            stored = read_opt(path)
        except SidecarError as exc:
            return [f"{fname}: {exc}"]
        keys = [k for k in fresh if k not in ("Libraries", "signals")]
        diff = [k for k in keys if stored.get(k) != fresh[k]]
        return ([f"{fname}: {k} is {stored.get(k)!r}, expected {fresh[k]!r}" for k in diff]
                + _compare_signal_fields(fname, stored["signals"], fresh, reference))
    old, problem = _stored_csv(fname, path, reference)
    if problem:
        return [problem]
    kind = file_kind(reference.scenario.plant.fmu, fname)
    return last_bit_problems(old, _fresh_csv(fname, reference), kind, label=f"{fname}: ")


def _fresh_csv(fname: str, reference: Reference) -> np.ndarray:
    return reference.ref if fname.endswith("_ref.csv") else reference.ct


def _stored_csv(fname: str, path: Path, reference: Reference) -> tuple[np.ndarray | None, str]:
    """The stored CSV, or a problem if it does not read or its grid is not the fresh one's."""
    new = _fresh_csv(fname, reference)
    try:
        old = read_csv(path)
    except (ValueError, IndexError) as exc:  # IndexError: fewer than two lines
        return None, f"{fname}: does not read as a CSV ({exc})"
    if old.dtype.names != new.dtype.names or len(old) != len(new):
        return None, (f"{fname}: columns/rows {old.dtype.names}/{len(old)}, expected "
                      f"{new.dtype.names}/{len(new)}")
    if not np.array_equal(old["time"], new["time"]):
        return None, f"{fname}: time column differs"
    return old, ""


def _compare_signal_fields(fname: str, stored: dict, fresh: dict, reference: Reference):
    """rtol/atol exactly (they come from the scenario); range/tol within the last bits of the
    reference they were computed from (two stored values each: twice the allowance)."""
    limit = 2 * LAST_BITS_ULPS[file_kind(reference.scenario.plant.fmu, fname)]
    problems = []
    for name, want in fresh["signals"].items():
        got = stored.get(name, {})
        for key in ("rtol", "atol"):
            if got.get(key) != want[key]:
                problems.append(f"{fname}: {key}.{name} is {got.get(key)!r}, expected "
                                f"{want[key]!r}")
        for key in ("range", "tol"):
            ulp = float(np.spacing(want[key])) if want[key] else 0.0
            dev = abs(got.get(key, np.nan) - want[key])
            if not (dev == 0.0 or dev <= limit * ulp):
                problems.append(f"{fname}: {key}.{name} is {got.get(key)!r}, expected "
                                f"{want[key]!r} (within {limit} ULPs)")
    return problems


def last_bits_measured(files: dict[str, bytes], out_dir: Path, reference: Reference) -> str:
    """The worst deviation of each stored CSV from the fresh one, in ULPs of the signal's range
    (what --check-only prints: the measurement behind reference.tolerance)."""
    parts = []
    for fname in files:
        if not fname.endswith(".csv") or not (out_dir / fname).is_file():
            continue
        old, problem = _stored_csv(fname, out_dir / fname, reference)
        if not problem:
            kind = file_kind(reference.scenario.plant.fmu, fname)
            worst = worst_ulps(old, _fresh_csv(fname, reference))
            parts.append(f"{fname.rsplit('_', 1)[-1]} {worst:.3g}/{LAST_BITS_ULPS[kind]}")
    return ", ".join(parts)
