"""What a run ran: its output names and its JSON sidecar (``<stem>.json`` beside ``<stem>.csv``).

* :func:`output_stem` -- the file stem of a run's outputs: the scenario's name, with a short hash
  of what the run changed (:attr:`harness.scenario.Scenario.changes`: overrides, settings)
  when it changed anything, so that runs with different settings do not overwrite each other;
* :func:`run_record` -- the sidecar's content: the scenario (name, file, sha256), the run's
  settings and overrides, every effective parameter of both FMUs, the calculated parameters
  read back from the FMUs after initialisation, the FMUs' GUIDs, the result's status and the
  mbss version; :func:`write_record` writes it atomically;
* :func:`version_text` -- the mbss version, with ``git describe`` when running from a clone.

Non-finite numbers (``e_min = -inf``) are written as the strings ``"inf"``, ``"-inf"``,
``"nan"``: JSON has no literal for them.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import subprocess
from collections.abc import Mapping
from pathlib import Path

from .describe import FMUDescription
from .fmus import clone_root, package_version
from .result import SimulationResult, atomic_output
from .wiring import ROLES

__all__ = ["SETTINGS", "calculated_parameters", "effective_parameters", "output_stem",
           "run_record", "version_text", "write_record"]

#: The run settings the sidecar records, as SimulationResult attributes.
SETTINGS = ("algorithm", "start_time", "stop_time", "step")


@functools.lru_cache(maxsize=1)
def version_text() -> str:
    """``"mbss 0.1.0"``, or ``"mbss 0.1.0 (git v0.1-3-gabc1234-dirty)"`` in a clone."""
    text = f"mbss {package_version()}"
    root = clone_root()
    if root is None or not (root / ".git").exists():
        return text
    try:
        proc = subprocess.run(["git", "describe", "--always", "--dirty", "--tags"], cwd=root,
                              capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return text  # no git here: the version alone
    return f"{text} (git {proc.stdout.strip()})"


def output_stem(scenario: str, changes: Mapping[str, object], *, name: str | None = None) -> str:
    """``name`` if given; else ``scenario``, plus ``-<8 hex digits>`` when ``changes`` is not
    empty (a hash of them: the same changes give the same name, other changes another)."""
    if name:
        return name
    if not changes:
        return scenario
    canonical = json.dumps({k: _plain(v) for k, v in changes.items()}, sort_keys=True)
    return f"{scenario}-{hashlib.sha256(canonical.encode()).hexdigest()[:8]}"


def calculated_parameters(result: SimulationResult,
                          fmus: Mapping[str, FMUDescription]) -> dict[str, dict[str, float]]:
    """``{role: {name: value}}`` of every calculated parameter, as read back from the FMU after
    initialisation (the designed gains K1..K3, G1..G3); empty for a role whose read failed."""
    read = result.parameters
    return {role: {v.name: read[role][v.name] for v in fmus[role].by_causality(
                "calculatedParameter") if v.name in read.get(role, {})}
            for role in ROLES}


def effective_parameters(result: SimulationResult,
                         fmus: Mapping[str, FMUDescription]) -> dict[str, dict[str, object]]:
    """``{role: {name: value}}`` of every parameter of both FMUs in force during the run.

    Real values as read back from the FMU; the others (Booleans such as ``paper_matrices``)
    as the configured scenario sets them (its file, the overrides, its ``[design]``), else the
    FMU's default.
    """
    ran = result.configured
    params = {}
    for role in ROLES:
        read, given = result.parameters.get(role, {}), getattr(ran, role).parameters
        params[role] = {
            v.name: read.get(v.name, given.get(v.name, _start(v.type, v.start)))
            for v in fmus[role].by_causality("parameter")
        }
    return params


def run_record(result: SimulationResult, *, fmus: Mapping[str, FMUDescription],
               files: Mapping[str, Path]) -> dict:
    """The sidecar of one run (see the module notes), read from ``result`` and the scenario
    that ran (``result.configured``); ``files`` names its output files."""
    ran = result.configured
    return _plain({
        "mbss": version_text(),
        "scenario": {"name": ran.name, "file": str(ran.path) if ran.path else None,
                     "sha256": _sha256(ran.path)},
        "settings": {key: getattr(result, key) for key in SETTINGS},
        "overrides": dict(ran.overrides),
        "changes": ran.changes,
        "parameters": effective_parameters(result, fmus),
        "calculated_parameters": calculated_parameters(result, fmus),
        "fmus": {role: {"model": fmus[role].name, "guid": fmus[role].guid,
                        "file": str(fmus[role].path)} for role in ROLES},
        "result": {"status": result.status, "message": result.message,
                   "end_time": result.end_time, "rows": len(result.array),
                   "wall_time": result.wall_time, "engine": result.engine},
        "files": {kind: Path(path).name for kind, path in files.items()},
        "fmi_version": ran.fmi_version,
        "edition": ran.edition,
    })


def write_record(record: Mapping, path: str | Path) -> Path:
    """Write ``record`` as indented JSON, atomically."""
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(record, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return Path(path)


def _sha256(path: Path | None) -> str | None:
    if path is None or not Path(path).is_file():
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _start(fmi_type: str, start: str) -> object:
    """A model description's start value as the Python value of its type."""
    if fmi_type == "Boolean":
        return start.lower() in ("true", "1")
    if fmi_type in ("Real", "Integer") and start:
        return float(start) if fmi_type == "Real" else int(start)
    return start or None


def _plain(value):
    """JSON-ready: mappings and sequences recursively, non-finite floats as strings."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value
