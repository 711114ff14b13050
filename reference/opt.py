"""The ``<scenario>_ref.opt`` sidecar: write and read.

Format (FMI Cross-Check style: one ``Key, value`` per line, no comments)::

    StartTime, 0.0                  # s, the scenario's start_time
    StopTime, 50.0                  # s, the scenario's stop_time (the run may end earlier)
    StepSize, 0.001                 # s, communication step h
    RelTol, 1e-11                   # rtol of the solve_ivp integrations behind the files
    Algorithm, gauss-seidel         # or jacobi
    Plant, MaglevPlant
    Controller, MaglevStateFeedback
    Status, ok                      # or bound (the run ended at the first t_k with y > y_max)
                                    # or contact (the ball reached the magnet face)
    EndTime, 50.0                   # s, time of the last row
    Steps, 50000                    # communication steps done (rows on the full grid - 1)
    Stride, 10                      # stored rows: every Stride-th grid point, plus the last one
    Rows, 5001                      # rows stored in _ref.csv and _ct.csv
    Signals, y v i e                # compared columns (besides time), space separated
    rtol.y, 1e-07                   # per signal: tolerance relative to the signal's range
    atol.y, 0.0                     #   absolute part
    range.y, 0.063                  #   max - min of the stored reference
    tol.y, 6.3e-09                  #   = atol + rtol * range, what a checker compares against
    ...                             # (the four lines repeat for every signal)
    ScenarioSha256, 3f5c...         # sha256 of the scenario file's bytes: stale if it differs
    Overrides, controller.p1=-3.0   # only with --set: the parameters set over the file's
    Generator, mbss-reference 1.0
    Libraries, numpy 2.4.6 scipy 1.17.1 control 0.10.2   # informational only

(The ``# ...`` annotations above are documentation, not part of the file.)
"""

from __future__ import annotations

from os import PathLike

from .errors import SidecarError
from .schema import STATUSES

__all__ = ["SIGNAL_FIELDS", "format_opt", "format_overrides", "read_opt"]

SIGNAL_FIELDS = ("rtol", "atol", "range", "tol")
_FLOAT_KEYS = {"StartTime", "StopTime", "StepSize", "RelTol", "EndTime"}
_INT_KEYS = {"Steps", "Stride", "Rows"}
# Every key a reader may rely on (Libraries is informational and may be absent).
_REQUIRED = ("StartTime", "StopTime", "StepSize", "RelTol", "Algorithm", "Plant", "Controller",
             "Status", "EndTime", "Steps", "Stride", "Rows", "Signals", "ScenarioSha256",
             "Generator")
# How a reference run can end: the schema's statuses but the harness's own "error" and
# "interrupted" (the generator raises, or is stopped, instead).
_ENDS = tuple(status for status in STATUSES if status not in ("error", "interrupted"))


def format_opt(fields: dict) -> str:
    """Render the sidecar text from a dict shaped like the one :func:`read_opt` returns."""
    lines = []
    for key, value in fields.items():
        if key == "signals":
            continue
        if key == "Signals":
            value = " ".join(value)
        lines.append(f"{key}, {_literal(value)}")
        if key == "Signals":
            for name in fields["Signals"]:
                lines += [f"{f}.{name}, {_literal(fields['signals'][name][f])}"
                          for f in SIGNAL_FIELDS]
    return "\n".join(lines) + "\n"


def format_overrides(overrides) -> str:
    """Canonical text of parameter overrides: ``"controller.p1=-3.0 plant.M=0.22"``.

    Sorted by name; numbers as Python floats (an Integer 3 and a Real 3.0 read the same, as
    TOML's 3 and 3.0 do), booleans as ``true`` / ``false``; empty for none. The harness
    compares a run's overrides with a sidecar's ``Overrides`` in this form.
    """
    def text(value) -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        return repr(float(value)) if isinstance(value, int | float) else str(value)

    return " ".join(f"{key}={text(value)}" for key, value in sorted(overrides.items()))


def _literal(value) -> str:
    return repr(float(value)) if isinstance(value, float) else str(value)


def read_opt(path: str | PathLike) -> dict:
    """Parse a ``_ref.opt`` sidecar.

    Returns
    -------
    dict
        Top-level keys as in the file, typed: floats for the times, tolerances and RelTol, ints
        for Steps / Stride / Rows, ``Signals`` as a list of names, strings otherwise; plus
        ``signals``: ``{name: {"rtol", "atol", "range", "tol"}}`` (floats).

    Raises
    ------
    SidecarError
        (a ValueError) naming the file, and the line where there is one, when the file cannot
        be read as text, a line is not ``Key, value``, a value does not parse, a key or a
        signal's entry is missing, or the Status is not ok, bound or contact.
    """
    fields: dict = {}
    signals: dict[str, dict[str, float]] = {}
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.readlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise SidecarError(f"{path}: cannot read the sidecar: {exc}") from None
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        key, sep, value = (part.strip() for part in line.partition(","))
        if not sep or not key:
            raise SidecarError(f"{path}:{number}: expected 'Key, value', got {line.rstrip()!r}")
        try:
            _store(fields, signals, key, value)
        except ValueError as exc:
            raise SidecarError(f"{path}:{number}: {key}: {exc}") from None
    fields["signals"] = signals
    _check_complete(fields, path)
    return fields


def _check_complete(fields: dict, path) -> None:
    missing = [key for key in _REQUIRED if key not in fields]
    missing += [f"{f}.{name}" for name in fields.get("Signals", ())
                for f in SIGNAL_FIELDS if f not in fields["signals"].get(name, {})]
    if missing:
        raise SidecarError(f"{path}: missing {', '.join(missing)}; regenerate it with "
                           "python -m reference.generate")
    if fields["Status"] not in _ENDS:
        raise SidecarError(f"{path}: Status {fields['Status']!r} is not one of "
                           f"{', '.join(_ENDS)}; regenerate it with python -m reference.generate")


def _store(fields: dict, signals: dict, key: str, value: str) -> None:
    head, dot, name = key.partition(".")
    if dot and head in SIGNAL_FIELDS:
        signals.setdefault(name, {})[head] = float(value)
    elif key in _FLOAT_KEYS:
        fields[key] = float(value)
    elif key in _INT_KEYS:
        fields[key] = int(value)
    elif key == "Signals":
        fields[key] = value.split()
    else:
        fields[key] = value
