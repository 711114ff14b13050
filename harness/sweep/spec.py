"""Sweep specs: a TOML file read as data (nothing in it is evaluated), validated, enumerated.

::

    [sweep]
    scenario = "nonlinear_state_feedback_keep_gap"   # a shipped scenario name or a .toml path
    stop_time = 5.0          # optional run settings over the scenario's: stop_time, step,
    algorithm = "jacobi"     # algorithm, and y_max (the scenario's bound, m)
    [grid]                   # full factorial, keys in the order written
    "plant.y_start" = { start = 0.04, stop = 0.10, num = 25 }   # inclusive linspace
    "controller.p1" = [-4.0, -5.0, -8.0]                        # or a list
    [grid.operating_point]   # a named group: lists of one length that vary together (one axis)
    "controller.y_op" = [0.04, 0.06]
    "controller.i_op" = [0.56, 0.84]
    [sample]                 # Monte Carlo points after the grid points, from a seeded generator
    n = 500
    seed = 1
    "plant.M" = { uniform = [0.16, 0.24] }    # or normal = [mean, std], loguniform = [lo, hi]

Varied names are ``plant.<parameter>`` or ``controller.<parameter>`` (checked against the FMUs
by :mod:`harness.sweep.validate`), or one of the run settings :data:`RUN_KEYS` (``scenario``,
``step``, ``stop_time``, ``algorithm``), which a grid may vary too. Point ``k`` of
:func:`points` is row ``k`` of the results: the grid points in row-major order of the axes as
written (the last axis varies fastest), then the sample points. A sample point sets only the
sampled parameters; everything else keeps the scenario's value (an empty cell).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..errors import (
    EmptyGridError,
    ScenarioSyntaxError,
    ScenarioTypeError,
    SweepSpecError,
    UnknownDistributionError,
    UnknownKeyError,
    UnknownParameterError,
    UnknownSweepError,
    nearest,
)
from ..limits import check_points
from ..paths import read_toml, resolve_input
from ..scenario import ALGORITHMS

__all__ = ["DISTRIBUTIONS", "ROLES", "RUN_KEYS", "STUDY_DIR", "Axis", "Distribution", "Point",
           "SweepSpec", "load_spec", "parse_spec", "points", "spec_names"]  # fmt: skip

STUDY_DIR = Path(__file__).resolve().parent / "studies"
ROLES = ("plant", "controller")
#: Run settings a grid may vary, with the value kind each takes.
RUN_KEYS = {"scenario": "string", "step": "number", "stop_time": "number", "algorithm": "string"}
#: [sweep] keys and their kinds.
SWEEP_KEYS = {"scenario": "string", "description": "string", "stop_time": "number",
              "step": "number", "algorithm": "string", "y_max": "number"}  # fmt: skip
#: Distribution name -> (number of arguments, what they are, numpy Generator method).
DISTRIBUTIONS = {
    "uniform": ("[low, high]", "uniform"),
    "normal": ("[mean, std]", "normal"),
    "loguniform": ("[low, high] (both > 0)", None),
}
_KINDS = {"number": ((int, float), "a number"), "string": ((str,), "a string"),
          "value": ((bool, int, float, str), "a boolean, number or string")}  # fmt: skip


@dataclass(frozen=True)
class Axis:
    """One grid axis: a parameter, or a named group of parameters that vary together.

    ``levels[j]`` holds the values of ``columns`` at the axis' j-th level.
    """

    name: str
    columns: tuple[str, ...]
    levels: tuple[tuple[Any, ...], ...]


@dataclass(frozen=True)
class Distribution:
    """A sampled parameter: ``kind`` of :data:`DISTRIBUTIONS` with its two arguments."""

    column: str
    kind: str
    args: tuple[float, float]


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its 0-based index and the values it sets, by column name."""

    index: int
    values: Mapping[str, Any]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec (structure only; names are checked against the FMUs later)."""

    name: str
    description: str
    scenario: str
    settings: Mapping[str, Any]  # stop_time, step, algorithm, y_max given in [sweep]
    axes: tuple[Axis, ...]
    n_samples: int
    seed: int | None
    distributions: tuple[Distribution, ...]
    digest: str  # sha256 of the spec's data (not its formatting)
    path: Path | None = None

    @property
    def columns(self) -> tuple[str, ...]:
        """Varied names: the grid's in the order written, then the sampled ones not in it."""
        grid = [c for axis in self.axes for c in axis.columns]
        return tuple(grid + [d.column for d in self.distributions if d.column not in grid])

    @property
    def n_points(self) -> int:
        """Grid points plus sample points."""
        grid = math.prod(len(a.levels) for a in self.axes) if self.axes else 0
        return grid + self.n_samples

    @property
    def title(self) -> str:
        """The first line of the description."""
        return self.description.strip().splitlines()[0] if self.description.strip() else ""


def spec_names() -> list[str]:
    """Names (file stems) of the specs shipped in harness/sweep/studies/, sorted."""
    return sorted(p.stem for p in STUDY_DIR.glob("*.toml"))


def load_spec(name_or_path: str | Path, *, max_points: int | None = None) -> SweepSpec:
    """Read and validate a spec by shipped name or by file path (``max_points``: as
    :func:`parse_spec`).

    Raises
    ------
    UnknownSweepError
        Neither a file nor a shipped spec name.
    ScenarioSyntaxError, UnknownKeyError, ScenarioTypeError, SweepSpecError (and subclasses)
        Not valid TOML, or not a valid spec.
    """
    text = str(name_or_path)
    path = resolve_input(text, STUDY_DIR, "sweep spec", UnknownSweepError)
    if path is None:
        known = spec_names()
        raise UnknownSweepError(f"{text}: unknown sweep{nearest(text, known)} "
                                f"(shipped: {', '.join(known)}; or give a SPEC.toml path)")
    try:  # not a regular file, too large, not UTF-8, nested too deeply: harness.paths
        data = read_toml(path, "sweep spec")
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioSyntaxError(f"{path}: TOML syntax error: {exc}") from None
    return parse_spec(data, name=path.stem, path=path, max_points=max_points)


def parse_spec(data: Mapping[str, Any], *, name: str = "sweep", path: Path | None = None,
               max_points: int | None = None) -> SweepSpec:
    """Validate the spec's data (a dict as TOML gives it) into a :class:`SweepSpec`.

    A ``{start, stop, num}`` range of more levels than the points allowed (``max_points``,
    default :func:`harness.limits.check_points`'s) is refused before its levels are made; the
    grid's product and the samples are checked by :func:`harness.sweep.validate.check_sweep`.
    """
    where = str(path) if path is not None else f"sweep {name!r}"
    _known_keys(data, ("sweep", "grid", "sample"), "", where)
    sweep = _table(data.get("sweep"), "sweep", where, required=True)
    _known_keys(sweep, SWEEP_KEYS, "sweep.", where)
    for key, kind in SWEEP_KEYS.items():
        if key in sweep:
            _kind(sweep[key], kind, f"sweep.{key}", where)
    if "scenario" not in sweep:
        raise SweepSpecError(f"sweep.scenario: missing required key in {where}")
    if "algorithm" in sweep:
        _algorithm(sweep["algorithm"], "sweep.algorithm", where)
    axes = _axes(data, where, max_points)
    n, seed, dists = _sample(data.get("sample"), where)
    if not axes and n == 0:
        raise EmptyGridError(f"{where}: no points: expected a [grid] or a [sample] with n > 0")
    settings = {k: sweep[k] for k in ("stop_time", "step", "algorithm", "y_max") if k in sweep}
    return SweepSpec(name=name, description=sweep.get("description", ""),
                     scenario=sweep["scenario"], settings=settings, axes=tuple(axes),
                     n_samples=n, seed=seed, distributions=tuple(dists),
                     digest=_digest(data), path=path)  # fmt: skip


def points(spec: SweepSpec) -> list[Point]:
    """Every point of the sweep in spec order (see the module docstring)."""
    out = []
    if spec.axes:
        for combo in itertools.product(*(axis.levels for axis in spec.axes)):
            values = {}
            for axis, level in zip(spec.axes, combo):
                values.update(zip(axis.columns, level))
            out.append(Point(len(out), values))
    if spec.n_samples:
        rng = np.random.default_rng(spec.seed)
        drawn = [(d.column, _draw(rng, d, spec.n_samples)) for d in spec.distributions]
        for k in range(spec.n_samples):
            out.append(Point(len(out), {column: float(v[k]) for column, v in drawn}))
    return out


# ---------------------------------------------------------------------------------------------
# Validation helpers


def _known_keys(table: Mapping, known, prefix: str, where: str) -> None:
    for key in table:
        if key not in known:
            place = f"table [{prefix.rstrip('.')}]" if prefix else "the top level"
            raise UnknownKeyError(f"{prefix}{key}: unknown key in {where} ({place})"
                                  f"{nearest(key, known)}; expected one of: {', '.join(known)}")


def _table(value, key: str, where: str, *, required: bool = False) -> Mapping:
    if value is None and not required:
        return {}
    if not isinstance(value, dict):
        got = "nothing" if value is None else f"{type(value).__name__} {value!r}"
        raise ScenarioTypeError(f"{key}: expected a table [{key}] in {where}, got {got}")
    return value


def _kind(value, kind: str, key: str, where: str) -> None:
    types, wording = _KINDS[kind]
    if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
        raise ScenarioTypeError(
            f"{key}: expected {wording} in {where}, got {type(value).__name__} {value!r}"
        )


def _algorithm(value: str, key: str, where: str) -> None:
    if value not in ALGORITHMS:
        raise SweepSpecError(f"{key}: expected one of {', '.join(ALGORITHMS)} in {where}, "
                             f"got {value!r}{nearest(value, ALGORITHMS)}")


def _column(key: str, where: str) -> None:
    """A varied name must be a run setting or ``plant.<name>`` / ``controller.<name>``."""
    if key in RUN_KEYS:
        return
    role, dot, name = key.partition(".")
    if role not in ROLES or not dot or not name:
        raise UnknownParameterError(
            f"{key}: unknown role or name in {where}{nearest(role, ROLES)}; expected "
            f"'plant.<parameter>', 'controller.<parameter>' or one of: {', '.join(RUN_KEYS)}"
        )


def _axes(data: Mapping, where: str, most: int | None) -> list[Axis]:
    if "grid" not in data:
        return []
    grid = _table(data["grid"], "grid", where)
    if not grid:
        raise EmptyGridError(f"grid: empty table [grid] in {where}: expected at least one axis")
    axes = []
    for key, value in grid.items():
        if isinstance(value, dict) and not _is_linspace(value):
            axes.append(_group(key, value, where, most))
        else:
            levels = _levels(key, value, where, most=most)
            axes.append(Axis(key, (key,), tuple((v,) for v in levels)))
    return axes


def _group(name: str, table: Mapping, where: str, most: int | None) -> Axis:
    if not table:
        raise EmptyGridError(f"grid.{name}: empty group in {where}: expected parameter lists")
    columns = tuple(table)
    lists = [_levels(f"{c}", table[c], where, group=name, most=most) for c in columns]
    lengths = {len(v) for v in lists}
    if len(lengths) != 1:
        sizes = ", ".join(f"{c}: {len(v)}" for c, v in zip(columns, lists))
        raise SweepSpecError(f"grid.{name}: the lists of a group vary together and need one "
                             f"length in {where}, got {sizes}")
    return Axis(name, columns, tuple(zip(*lists)))


def _is_linspace(value: Mapping) -> bool:
    return set(value) <= {"start", "stop", "num"} and "start" in value


def _levels(key: str, value, where: str, *, group: str | None = None,
            most: int | None = None) -> list:
    full = f"grid.{group}.{key}" if group else f"grid.{key}"
    _column(key, where)
    if isinstance(value, dict):
        values = _linspace(full, value, where, most)
    elif isinstance(value, list):
        values = list(value)
    else:
        raise ScenarioTypeError(f"{full}: expected a list or {{start, stop, num}} in {where}, "
                                f"got {type(value).__name__} {value!r}")
    if not values:
        raise EmptyGridError(f"{full}: an empty list gives no point in {where}")
    kind = RUN_KEYS.get(key, "value")
    for v in values:
        _kind(v, kind, full, where)
    if key == "algorithm":
        for v in values:
            _algorithm(v, full, where)
    return values


def _linspace(full: str, table: Mapping, where: str, most: int | None) -> list[float]:
    for k in ("start", "stop", "num"):
        if k not in table:
            raise SweepSpecError(f"{full}.{k}: missing in {where} (a range is start, stop, num)")
    for k in ("start", "stop"):
        _kind(table[k], "number", f"{full}.{k}", where)
        if not math.isfinite(table[k]):
            raise SweepSpecError(f"{full}.{k}: expected a finite number in {where}, "
                                 f"got {table[k]!r}")
    num = table["num"]
    if isinstance(num, bool) or not isinstance(num, int):
        raise ScenarioTypeError(f"{full}.num: expected an integer in {where}, got {num!r}")
    if num < 0:
        raise SweepSpecError(f"{full}.num: expected a count >= 0 in {where}, got {num}")
    check_points(f"{where}: {full}.num", num, n_columns=1, most=most)
    return [float(v) for v in np.linspace(table["start"], table["stop"], num)]


def _sample(value, where: str) -> tuple[int, int | None, list[Distribution]]:
    if value is None:
        return 0, None, []
    table = _table(value, "sample", where)
    n, seed = table.get("n"), table.get("seed")
    for key, v in (("n", n), ("seed", seed)):
        if v is None:
            raise SweepSpecError(f"sample.{key}: missing required key in {where}"
                                 + (" (a sample must be reproducible)" if key == "seed" else ""))
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioTypeError(f"sample.{key}: expected an integer in {where}, got {v!r}")
    if n < 0 or seed < 0:
        bad = "n" if n < 0 else "seed"
        raise SweepSpecError(f"sample.{bad}: expected an integer >= 0 in {where}, "
                             f"got {table[bad]}")
    dists = [_distribution(k, v, where) for k, v in table.items() if k not in ("n", "seed")]
    if n and not dists:
        raise EmptyGridError(f"sample: n = {n} but no sampled parameter in {where}")
    return n, seed, dists


def _distribution(key: str, value, where: str) -> Distribution:
    _column(key, where)
    if key in RUN_KEYS:
        raise SweepSpecError(f"sample.{key}: run settings can only be gridded in {where}")
    if not isinstance(value, dict) or len(value) != 1:
        raise ScenarioTypeError(f"sample.{key}: expected one {{distribution = [a, b]}} in "
                                f"{where}, got {value!r}")
    (kind, args), = value.items()
    if kind not in DISTRIBUTIONS:
        raise UnknownDistributionError(f"sample.{key}.{kind}: unknown distribution in {where}"
                                       f"{nearest(kind, DISTRIBUTIONS)}; expected one of: "
                                       f"{', '.join(DISTRIBUTIONS)}")
    wording = DISTRIBUTIONS[kind][0]
    ok = isinstance(args, list) and len(args) == 2 and all(
        isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
        for a in args)
    a, b = (args if ok else (0, 0))
    if not ok or {"uniform": a < b, "normal": b >= 0, "loguniform": 0 < a < b}[kind] is False:
        raise SweepSpecError(f"sample.{key}.{kind}: expected {wording} in {where}, got {args!r}")
    return Distribution(key, kind, (float(a), float(b)))


def _draw(rng: np.random.Generator, d: Distribution, n: int) -> np.ndarray:
    a, b = d.args
    if d.kind == "loguniform":
        return np.exp(rng.uniform(math.log(a), math.log(b), size=n))
    return getattr(rng, DISTRIBUTIONS[d.kind][1])(a, b, size=n)


def _digest(data: Mapping) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()
