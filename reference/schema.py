"""The scenario schema (``reference/scenario_schema.toml``) and the checks it implies.

:func:`problems` validates a scenario document (the table :mod:`tomllib` returns) against the
schema and returns what is wrong as data (:class:`Problem`, never a bare boolean). Both scenario
readers, :mod:`harness.scenario` and :mod:`reference.scenario`, call it and raise their own typed
exception (of the first problem's kind) with the text of :func:`message`, so they accept and
reject the same files with the same words.

The module is in reference/ because reference/ is the lowest layer: the harness imports it, and
it imports nothing from harness/ or fmu_src/ (the reference generator stays independent of both).
"""

from __future__ import annotations

import difflib
import fnmatch
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "ALGORITHMS",
    "FMI_VERSIONS",
    "FMU_EDITIONS",
    "OUTCOMES",
    "OUTCOME_STATUS",
    "SCHEMA",
    "STATUSES",
    "Problem",
    "check_tolerances",
    "default",
    "default_rtol",
    "message",
    "problems",
    "run_setting_problems",
]

SCHEMA: dict = tomllib.loads(
    resources.files(__package__).joinpath("scenario_schema.toml").read_text(encoding="utf-8")
)
ALGORITHMS: tuple[str, ...] = tuple(SCHEMA["choices"]["algorithm"])
OUTCOMES: tuple[str, ...] = tuple(SCHEMA["choices"]["expect.outcome"])
#: The FMI versions a scenario may run its FMUs under (``fmi_version``).
FMI_VERSIONS: tuple[int, ...] = tuple(SCHEMA["choices"]["fmi_version"])
#: The editions of the FMUs a scenario may run (``edition``): pythonfmu's or the native (C) one.
FMU_EDITIONS: tuple[str, ...] = tuple(SCHEMA["choices"]["edition"])
#: How a run ends: ``ok``, ``bound``, ``contact`` (legitimate ends) and ``error`` (a failure).
STATUSES: tuple[str, ...] = tuple(SCHEMA["statuses"])
#: The status each expected outcome requires, e.g. ``crosses_bound`` -> ``bound``.
OUTCOME_STATUS: dict[str, str] = dict(SCHEMA["outcome_status"])

# TOML type names of the Python values tomllib returns (exact types: bool is not an integer).
_TOML_TYPES = {bool: "boolean", int: "integer", float: "float", str: "string", list: "array"}


def _is_steps(value) -> bool:
    """``[[t, v], ...]``: at least one pair of finite numbers, times strictly increasing."""
    pairs = [p for p in value if isinstance(p, list) and len(p) == 2
             and all(type(x) in (int, float) and math.isfinite(x) for x in p)]
    return (len(pairs) == len(value) > 0
            and all(a[0] < b[0] for a, b in zip(pairs, pairs[1:])))



_RANGES = {
    "finite": math.isfinite,
    "not_nan": lambda x: not math.isnan(x),
    "nonnegative": lambda x: math.isfinite(x) and x >= 0,
    "steps": _is_steps,
}
_REQUIRED = tuple(path.rpartition(".") for path in SCHEMA["required"]["keys"])


@dataclass(frozen=True)
class Problem:
    """One way a scenario breaks the schema.

    Attributes
    ----------
    kind : str
        ``"missing"`` (a required key), ``"unknown"`` (a key the schema does not know),
        ``"type"`` (a value of the wrong type) or ``"value"`` (the right type, a wrong value).
    key : str
        Dotted path of the offending key, e.g. ``"expect.outcome"``.
    text, tail : str
        What is wrong (``"expected a number"``) and what follows the location
        (``", got str '1 ms'"``); see :meth:`message`.
    """

    kind: str
    key: str
    text: str
    tail: str = ""

    def message(self, where: str) -> str:
        """``"<key>: <text> in <where><tail>"``; ``where`` names the scenario (file or name)."""
        return f"{self.key}: {self.text} in {where}{self.tail}"


def message(found: list[Problem], where: str) -> str:
    """One message for the problems :func:`problems` returned: each one's, joined by ``"; "``
    (several only for a table's unknown and missing keys, which are reported together)."""
    return "; ".join(problem.message(where) for problem in found)


def default(path: str):
    """The value the schema gives an omitted optional key (dotted ``path``)."""
    return SCHEMA["defaults"][path]


def default_rtol(plant_fmu: str) -> float:
    """The ``[check]`` rtol of a scenario that gives none, by plant FMU (``"*"``: any other)."""
    rtols = SCHEMA["defaults"]["check_rtol"]
    return rtols.get(plant_fmu, rtols["*"])


def problems(data: Mapping) -> list[Problem]:
    """Problems of a scenario document, in file order; empty if it follows the schema.

    The structure comes first (required and unknown keys, value kinds, choices); a document with
    a structural problem is not checked further. Then the run settings
    (:func:`run_setting_problems`) and what the expected outcome needs (``[outcome_needs]``).
    """
    found = _table_problems(data, SCHEMA["keys"], prefix="")
    if found:
        return found
    settings = {k: data.get(k, SCHEMA["defaults"].get(k))
                for k in ("start_time", "stop_time", "step", "algorithm", "fmi_version",
                          "edition")}
    return run_setting_problems(**settings) or _outcome_problems(data)


def run_setting_problems(*, start_time: float, stop_time: float, step: float,
                         algorithm: str, fmi_version: int = 2,
                         edition: str = "python") -> list[Problem]:
    """Problems of a run's settings (times in s): a known algorithm, FMI version and edition,
    and a grid t_k = t0 + k h with h > 0 that ends exactly at stop_time > start_time."""
    if algorithm not in ALGORITHMS:
        return [_choice_problem("algorithm", algorithm, ALGORITHMS)]
    if edition not in FMU_EDITIONS:
        return [_choice_problem("edition", edition, FMU_EDITIONS)]
    if type(fmi_version) is not int or fmi_version not in FMI_VERSIONS:  # bool is no version
        return [_choice_problem("fmi_version", fmi_version, FMI_VERSIONS)]
    for key, value in (("start_time", start_time), ("stop_time", stop_time), ("step", step)):
        if not math.isfinite(value):
            return [Problem("value", key, "expected a finite number", f", got {value!r}")]
    if not step > 0:
        return [Problem("value", "step", "expected a positive number", f", got {step!r}")]
    if not stop_time > start_time:
        return [Problem("value", "stop_time", f"expected a time after start_time = "
                        f"{start_time!r}", f", got {stop_time!r}")]
    steps = (stop_time - start_time) / step
    if not math.isfinite(steps):  # a subnormal step: (stop - t0) / step overflows
        return [Problem("value", "step", "expected a step that gives a finite number of steps",
                        f", got {step!r} ({steps!r} steps)")]
    if round(steps) < 1:  # stop_time within 1e-9 of start_time: no step at all
        return [Problem("value", "stop_time", f"expected at least one step of {step!r} s "
                        f"after start_time = {start_time!r}", f", got {stop_time!r}")]
    # The grid must end exactly at stop_time: (stop - t0) must be a whole number of steps.
    if abs(round(steps) * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        return [Problem("value", "step", "expected (stop_time - start_time) to be a whole "
                        "number of steps", f", got {steps!r} steps")]
    return []


def check_tolerances(check: Mapping, plant_fmu: str) -> tuple[tuple[float, float],
                                                                dict[str, tuple[float, float]]]:
    """The reference-check tolerances of a validated ``[check]`` table.

    Returns
    -------
    (rtol, atol), per_signal
        The pair for every signal (rtol relative to the signal's range, default by plant FMU
        from ``[defaults.check_rtol]``; atol in the signal's unit) and ``{signal: (rtol,
        atol)}`` for each ``[check.<signal>]`` table, whose omitted entries are the table's.
    """
    rtol = float(check.get("rtol", default_rtol(plant_fmu)))
    atol = float(check.get("atol", default("check.atol")))
    per_signal = {name: (float(t.get("rtol", rtol)), float(t.get("atol", atol)))
                  for name, t in check.items() if isinstance(t, Mapping)}
    return (rtol, atol), per_signal


def _table_problems(data: Mapping, spec: Mapping, *, prefix: str) -> list[Problem]:
    """A table's problems: its missing required keys with all its unknown keys (an unknown key
    is often a misspelt missing one: ``stop = 10`` for ``stop_time``), else, in file order,
    the first unknown key (with the others) or the first value problem."""
    table = prefix.rstrip(".")
    where = f"table [{table}]" if table else "the top level"
    # "*" in a required path stands for any key ("inputs.*.steps")
    missing = [key for parent, _, key in _REQUIRED
               if fnmatch.fnmatchcase(table, parent) and key not in data]
    unknown = [Problem("unknown", f"{prefix}{key}", "unknown key",
                       f" ({where}){_nearest(key, missing) or _nearest(key, spec)}; "
                       f"expected one of: {', '.join(spec)}")
               for key in data if spec.get(key, spec.get("*")) is None]
    if missing:
        return unknown + [Problem("missing", f"{prefix}{key}", "missing required key",
                                  f" ({where})" if table else "") for key in missing]
    for key, value in data.items():
        kind = spec.get(key, spec.get("*"))
        found = unknown if kind is None else _value_problems(f"{prefix}{key}", value, kind)
        if found:
            return found
    return []


def _value_problems(key: str, value, kind: str | Mapping) -> list[Problem]:
    got = f", got {type(value).__name__} {value!r}"
    if isinstance(kind, Mapping):
        if not isinstance(value, Mapping):
            return [Problem("type", key, "expected a table", got)]
        return _table_problems(value, kind, prefix=f"{key}.")
    spec = SCHEMA["kinds"][kind]
    if _TOML_TYPES.get(type(value)) not in spec["types"]:
        return [Problem("type", key, f"expected {spec['expected']}", got)]
    admits = _RANGES.get(spec.get("range", ""))
    if admits is not None and not admits(value):
        return [Problem("value", key, f"expected {SCHEMA['ranges'][spec['range']]}",
                        f", got {value!r}")]
    choices = SCHEMA["choices"].get(key)
    if choices is not None and value not in choices:
        return [_choice_problem(key, value, choices)]
    return []


def _outcome_problems(data: Mapping) -> list[Problem]:
    if "expect" not in data:
        return []
    outcome = data["expect"]["outcome"]
    for path in SCHEMA["outcome_needs"][outcome]:
        table, _, key = path.partition(".")
        if key not in data.get(table, {}):
            if table == "expect":
                return [Problem("value", path, f"required for outcome = {outcome!r}")]
            return [Problem("value", "expect.outcome", f"{outcome!r} needs {path}")]
    return []


def _choice_problem(key: str, value, choices) -> Problem:
    words = [str(c) for c in choices]  # fmi_version's choices are integers
    return Problem("value", key, f"expected one of {', '.join(words)}",
                   f", got {value!r}{_nearest(str(value), words)}")


def _nearest(name: str, candidates) -> str:
    match = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{match[0]}'?" if match else ""
