"""The stored references of the scenarios (``<name>_ref.csv``, ``_ct.csv``, ``_ref.opt``):
where they are and how they are read, with the hint that remakes a missing or bad one."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .check_text import regenerate
from .errors import ReferenceFormatError, ReferenceNotFoundError
from .layers import REFERENCE_DIR, SidecarError, read_opt

__all__ = ["REFERENCE_DIR", "StoredReference", "load_reference", "read_reference",
           "reference_paths"]


@dataclass(frozen=True)
class StoredReference:
    """A scenario's reference as stored: its ``_ref.opt`` fields and its ``_ref.csv`` rows
    (a structured array, ``time`` first, then the sidecar's ``Signals``)."""

    name: str
    opt: dict
    ref: np.ndarray


def reference_paths(scenario: str, ref_dir: Path | None = None) -> dict[str, Path]:
    """``{"ref", "ct", "opt"}`` paths of a scenario's reference files (default folder:
    :data:`REFERENCE_DIR`)."""
    ref_dir = REFERENCE_DIR if ref_dir is None else Path(ref_dir)
    return {"ref": ref_dir / f"{scenario}_ref.csv", "ct": ref_dir / f"{scenario}_ct.csv",
            "opt": ref_dir / f"{scenario}_ref.opt"}


def read_reference(name: str, kind: str, ref_dir: Path | None = None, *,
                   source: Path | str | None = None):
    """The stored reference ``kind`` ("ref" or "ct") of a scenario, or None if there is none.

    Raises
    ------
    ReferenceFormatError
        The file exists but is not a CSV that ``fmpy.util.read_csv`` reads.
    """
    from fmpy.util import read_csv

    path = reference_paths(name, ref_dir)[kind]
    if not path.is_file():
        return None
    try:
        return read_csv(str(path))
    except (OSError, ValueError, IndexError) as exc:  # IndexError: fewer than two lines
        raise ReferenceFormatError(f"{path}: not a reference CSV ({exc}); run "
                                   f"{regenerate(name, ref_dir, source)}") from None


def load_reference(name: str, ref_dir: Path | None = None, *,
                   source: Path | str | None = None) -> StoredReference:
    """Read a scenario's ``_ref.opt`` and ``_ref.csv`` and check that they match each other
    (``source``: the scenario's file, named by the hints of the errors).

    Raises
    ------
    ReferenceNotFoundError
        Either file is missing.
    ReferenceFormatError
        Either file does not read, or the CSV's columns or rows are not the sidecar's.
    """

    paths = reference_paths(name, ref_dir)
    missing = [p for p in (paths["ref"], paths["opt"]) if not p.is_file()]
    if missing:
        raise ReferenceNotFoundError(f"{name}: no reference file {missing[0]}; run "
                                     f"{regenerate(name, ref_dir, source)}")
    try:
        opt = read_opt(paths["opt"])
    except SidecarError as exc:
        raise ReferenceFormatError(str(exc)) from None  # the sidecar's own words
    ref = read_reference(name, "ref", ref_dir, source=source)
    columns = ("time", *opt["Signals"])
    if ref.dtype.names != columns or len(ref) != opt["Rows"]:
        raise ReferenceFormatError(
            f"{paths['ref']}: expected the columns {', '.join(columns)} and {opt['Rows']} rows "
            f"of its sidecar, got {', '.join(ref.dtype.names)} and {len(ref)} rows; run "
            f"{regenerate(name, ref_dir, source)}")
    return StoredReference(name, opt, ref)
