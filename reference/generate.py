"""Independent reference generator for the mbss scenarios.

Usage (one command, deterministic; run from the repository root)::

    python -m reference.generate --all             # every harness/scenarios/*.toml
    python -m reference.generate NAME [NAME ...]   # scenario stems (or paths to .toml files)
    python -m reference.generate --all --check-only   # recompute, compare, write nothing;
                                                      # exit status 1 if anything is stale
                                  # (beyond another machine's last bits: reference.tolerance;
                                  # each file's worst deviation is printed in ULPs of a range)
    python -m reference.generate my.toml --out DIR    # a scenario of one's own, into DIR
    python -m reference.generate NAME --set controller.p1=-3 --out DIR
                                   # parameters set over the file's (recorded as Overrides;
                                   # check a run with the same --set against it:
                                   # mbss check NAME --set controller.p1=-3 --references DIR)

A second implementation of harness/CONTRACT.md that imports neither ``fmu_src`` nor ``harness``
(the scenario files are read directly), so that a wrong equation in an FMU cannot agree with
itself. For each scenario it writes

``<name>_ref.csv``
    the sampled-data loop of the contract ("Sampled-data semantics of the harness"):
    :func:`reference.loops.simulate_sampled`, the plants stepped by :mod:`reference.models`;
``<name>_ct.csv``
    the continuous-time loop (the paper's Simulink semantics) at the same time points:
    :func:`reference.loops.simulate_continuous`;
``<name>_ref.opt``
    the sidecar: the run, the tolerances per signal, the scenario file's hash (format:
    :mod:`reference.opt`).

The CSV columns are the harness's trace columns (``contact`` only when the ball reaches the
magnet face), written by ``fmpy.util.write_csv`` with shortest repr-exact floats. Every run is
computed on the full grid; every ``Stride``-th row is stored (t0 and the last row always), so
that each file stays below 1 MB.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import control
import numpy as np
import scipy
from fmpy.util import write_csv

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .atomic import atomic_output
from .errors import ReferenceGeneratorError
from .loops import CT_RTOL, simulate_continuous, simulate_sampled
from .models import INTERVAL_RTOL
from .opt import format_opt, format_overrides
from .scenario import Scenario, load_scenario, parse_scenario
from .schema import OUTCOME_STATUS
from .stale import check_files, last_bits_measured

__all__ = [
    "GENERATOR_VERSION",
    "Reference",
    "build_reference",
    "check_files",
    "evaluate_expect",
    "main",
    "render_files",
    "with_horizon",
    "write_files",
]

GENERATOR_VERSION = "mbss-reference 1.1"
SIZE_LIMIT = 1_000_000  # bytes, per file
SIZE_BUDGET = 500_000  # bytes; the stride is chosen so that each CSV stays below this
STRIDES = (1, 2, 4, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000)

_ABOVE = Path(__file__).resolve().parents[1]
#: The shipped scenarios: harness/scenarios/ of the clone this file is in (also under the
#: editable install), else, installed as mbss/reference/, mbss/scenarios/.
SCENARIO_DIR = next((d for d in (_ABOVE / "harness" / "scenarios", _ABOVE / "scenarios")
                     if d.is_dir()), _ABOVE / "harness" / "scenarios")
OUT_DIR = Path(__file__).resolve().parent


def stored_indices(n_rows: int, stride: int) -> np.ndarray:
    """Every stride-th row of ``n_rows``, always including the first and the last."""
    idx = np.arange(0, n_rows, stride)
    return idx if idx[-1] == n_rows - 1 else np.append(idx, n_rows - 1)


def choose_stride(data: np.ndarray, budget: int = SIZE_BUDGET) -> int:
    """Smallest stride in STRIDES whose CSV (as write_csv formats it) stays below ``budget``.

    Both files are estimated from ``data`` (the sampled run); the ct file has values of the same
    kind, and SIZE_LIMIT is checked again on the rendered files before anything is written.
    """
    names = data.dtype.names
    header = len(",".join(f'"{n}"' for n in names)) + 1
    row_len = np.array([sum(len(str(r[n])) for n in names) + len(names) for r in data])
    for stride in STRIDES:
        if header + int(row_len[stored_indices(len(data), stride)].sum()) <= budget:
            return stride
    return STRIDES[-1]


@dataclass(frozen=True)
class Reference:
    """Everything generated for one scenario (stored rows only)."""

    scenario: Scenario
    ref: np.ndarray
    ct: np.ndarray
    status: str
    steps: int  # communication steps done on the full grid
    stride: int
    overrides: str = ""  # --set over the scenario file, canonical text (empty: none)

    @property
    def signals(self) -> tuple[str, ...]:
        """The stored columns besides time."""
        return self.ref.dtype.names[1:]

    def opt_fields(self) -> dict:
        sc, ref = self.scenario, self.ref
        signals = {}
        for name in self.signals:
            rtol, atol = sc.check[name]
            span = float(np.max(ref[name]) - np.min(ref[name]))
            signals[name] = {"rtol": rtol, "atol": atol, "range": span, "tol": atol + rtol * span}
        overrides = {"Overrides": self.overrides} if self.overrides else {}
        return {
            "StartTime": sc.start_time, "StopTime": sc.stop_time, "StepSize": sc.step,
            "RelTol": min(INTERVAL_RTOL, CT_RTOL), "Algorithm": sc.algorithm,
            "Plant": sc.plant.fmu, "Controller": sc.controller.fmu, "Status": self.status,
            "EndTime": float(ref["time"][-1]), "Steps": self.steps, "Stride": self.stride,
            "Rows": len(ref), "Signals": list(self.signals), "signals": signals,
            "ScenarioSha256": sc.sha256, **overrides, "Generator": GENERATOR_VERSION,
            "Libraries": f"numpy {np.__version__} scipy {scipy.__version__} "
                         f"control {control.__version__}",
        }


def build_reference(sc: Scenario, *, stride: int | None = None) -> Reference:
    """Simulate the sampled loop on the full grid, pick the stored rows, solve the ct loop there.

    The ``contact`` column is kept only when the ball reaches the magnet face in either run.
    """
    run = simulate_sampled(sc)
    stride = choose_stride(run.data) if stride is None else stride
    ref = run.data[stored_indices(len(run.data), stride)]
    ct = simulate_continuous(sc, ref["time"])
    if not (np.any(ref["contact"]) or np.any(ct["contact"])):
        names = [n for n in ref.dtype.names if n != "contact"]
        ref, ct = _columns(ref, names), _columns(ct, names)
    return Reference(sc, ref, ct, run.status, len(run.data) - 1, stride)


def _columns(data: np.ndarray, names: list[str]) -> np.ndarray:
    out = np.empty(len(data), dtype=[(n, np.float64) for n in names])
    for n in names:
        out[n] = data[n]
    return out


def with_horizon(sc: Scenario, stop_time: float) -> Scenario:
    """The same scenario ending at ``stop_time`` (same grid; for tests and quick looks)."""
    return replace(sc, stop_time=stop_time, n_steps=round((stop_time - sc.start_time) / sc.step))


def _csv_bytes(data: np.ndarray) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "out.csv"
        write_csv(path, data)
        return path.read_bytes()


def render_files(reference: Reference) -> dict[str, bytes]:
    """File name -> content of the three files of one scenario."""
    name = reference.scenario.name
    return {
        f"{name}_ref.csv": _csv_bytes(reference.ref),
        f"{name}_ct.csv": _csv_bytes(reference.ct),
        f"{name}_ref.opt": format_opt(reference.opt_fields()).encode("utf-8"),
    }


def write_files(files: dict[str, bytes], out_dir: Path) -> None:
    """Write each file atomically; the set replaces the stored files only once all are written."""
    for fname, content in files.items():
        if len(content) >= SIZE_LIMIT:
            raise ReferenceGeneratorError(f"{fname}: {len(content)} bytes >= {SIZE_LIMIT}")
    with contextlib.ExitStack() as staged:  # on leaving, every file is moved into place
        for fname, content in files.items():
            # 0644: mkstemp creates 0600, and these are ordinary repository files
            staged.enter_context(atomic_output(out_dir / fname, mode=0o644)).write_bytes(content)


def evaluate_expect(reference: Reference) -> list[str]:
    """Problems of the scenario's [expect] table measured on the reference (empty: as expected)."""
    exp, ref = reference.scenario.expect, reference.ref
    if not exp:
        return []
    end, wanted = float(ref["time"][-1]), OUTCOME_STATUS[exp["outcome"]]
    if exp["outcome"] != "settles":
        if reference.status != wanted or end > exp["by"]:
            return [f"expect {exp['outcome']} by {exp['by']}: status {reference.status} at "
                    f"t = {end}"]
        return []
    signal, value, atol = exp["signal"], exp["value"], exp["atol"]
    final = float(ref[signal][-1])
    if reference.status != wanted or not abs(final - value) <= atol:
        return [f"expect settles {signal} = {value} +- {atol}: reference status "
                f"{reference.status}, final {signal} = {final!r} at t = {end}"]
    return []


def _scenario_paths(names: list[str], scenario_dir: Path) -> list[Path]:
    if not names:
        paths = sorted(scenario_dir.glob("*.toml"))
        if not paths:
            raise ReferenceGeneratorError(f"{scenario_dir}: no scenario files (*.toml)")
        return paths
    paths = [Path(n) if n.endswith(".toml") else scenario_dir / f"{n}.toml" for n in names]
    for p in paths:
        if not p.exists():
            raise ReferenceGeneratorError(f"scenario {p.stem!r}: file {p} does not exist")
    return paths


def parse_sets(texts: list[str]) -> dict[str, object]:
    """``["controller.p1=-3"]`` -> ``{"controller.p1": -3}``: each value read as a TOML value
    (a number, ``true``/``false``, or else the text), as the scenario file would hold it."""
    sets = {}
    for text in texts:
        key, sep, value = text.partition("=")
        role, dot, name = key.strip().partition(".")
        if not sep or not dot or role not in ("plant", "controller") or not name.strip():
            raise ReferenceGeneratorError(f"--set {text}: expected plant.NAME=VALUE or "
                                          "controller.NAME=VALUE, e.g. controller.p1=-3")
        try:
            sets[f"{role}.{name.strip()}"] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            sets[f"{role}.{name.strip()}"] = value.strip()  # the scenario check names it
    return sets


def load_with_overrides(path: Path, overrides: dict[str, object]) -> Scenario:
    """The scenario of ``path`` with ``overrides`` written into its parameter tables (the
    file's sha256 is kept: the reference still belongs to that file)."""
    if not overrides:
        return load_scenario(path)
    raw = path.read_bytes()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ReferenceGeneratorError(f"{path}: not a valid TOML file: {exc}") from None
    for key, value in overrides.items():
        role, _, name = key.partition(".")
        data.setdefault(role, {}).setdefault("parameters", {})[name] = value
    return parse_scenario(data, name=path.stem, sha256=hashlib.sha256(raw).hexdigest(),
                          source=str(path))


def _run_one(path: Path, out_dir: Path, check_only: bool,
             overrides: dict[str, object] | None = None) -> bool:
    """Generate (or check) one scenario, print one line; True if fine."""
    t_start = time.perf_counter()
    reference = build_reference(load_with_overrides(path, overrides or {}))
    reference = replace(reference, overrides=format_overrides(overrides or {}))
    files = render_files(reference)
    wall = time.perf_counter() - t_start
    sizes = " ".join(f"{f.split('_')[-1]}={len(c) / 1e3:.0f}kB" for f, c in files.items())
    ref, ct = reference.ref, reference.ct
    print(f"{path.stem}: {len(ref)} rows (stride {reference.stride}, {reference.status} at "
          f"t={ref['time'][-1]:g}), {wall:.1f} s, {sizes}, final y ref={float(ref['y'][-1])!r} "
          f"ct={float(ct['y'][-1])!r}")
    for problem in evaluate_expect(reference):
        print(f"  NOTE {path.stem}: {problem}")
    if check_only:
        problems = check_files(files, out_dir, reference)
        for problem in problems:
            print(f"  STALE {problem}")
        measured = last_bits_measured(files, out_dir, reference)
        print(f"  {path.stem}: {'STALE' if problems else 'up to date'} (last bits, worst ULPs of "
              f"a signal's range / allowed: {measured})")
        return not problems
    write_files(files, out_dir)
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reference.generate",
                                     description=__doc__.split("\n\n")[0])
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--all", action="store_true", help="every scenario (default)")
    which.add_argument("names", nargs="*", default=[], metavar="NAME",
                       help="scenario stems or .toml paths")
    parser.add_argument("--check-only", action="store_true",
                        help="recompute and compare with the stored files; write nothing")
    parser.add_argument("--scenario-dir", type=Path, default=SCENARIO_DIR)
    parser.add_argument("--out", "--out-dir", dest="out_dir", type=Path, default=OUT_DIR,
                        metavar="DIR", help="where the files go (default: the package's "
                        "reference folder, for the shipped scenarios)")
    parser.add_argument("--set", action="append", default=[], metavar="ROLE.NAME=VALUE",
                        help="set a parameter over the scenario file's (needs --out)")
    args = parser.parse_args(argv)
    try:
        paths = _scenario_paths(args.names, args.scenario_dir)
        overrides = parse_sets(args.set)
        if overrides and args.out_dir.resolve() == OUT_DIR.resolve():
            raise ReferenceGeneratorError("--set: give --out DIR; the package's references are "
                                          "those of the scenario files as they are")
    except ReferenceGeneratorError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    ok = True
    for path in paths:
        try:
            ok &= _run_one(path, args.out_dir, args.check_only, overrides)
        except ReferenceGeneratorError as exc:
            print(f"error: {path.stem}: {exc}", file=sys.stderr)
            ok = False
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
