"""Check co-simulation traces against the independent references in ``reference/``.

Every signal of the reference is compared two ways, at the reference's stored points:

* **tight**: ``max |trace - reference| <= atol + rtol * range`` with the per-signal tolerances of
  the ``<scenario>_ref.opt`` sidecar (at most 1e-9 of the range for linear pairs, 1e-7 for
  nonlinear pairs);
* **band**: the FMI Cross-Check band method of ``fmpy.util`` (``validate_signal``, the method
  behind ``validate_result``): zero outliers.

A missing signal, a trace that ends before the reference (or after it), a time grid that does not
match the reference's, a different end status, or a stale reference (the scenario file changed
since it was generated) is a named failure, never skipped.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.result import SIGNAL_UNITS, SimulationResult
from harness.scenario import Scenario

__all__ = ["REFERENCE_DIR", "CheckedRun", "ScenarioCheck", "SignalCheck", "check_result",
           "format_table", "plot_overlay", "read_reference", "reference_paths", "run_and_check"]


REFERENCE_DIR = Path(__file__).resolve().parents[1] / "reference"
_END_STATUS = {"completed": "ok", "bound": "bound", "contact": "contact"}


@dataclass(frozen=True)
class SignalCheck:
    """One signal's comparison. Errors in the signal's unit; ``max_rel`` is relative to the
    reference's range."""

    signal: str
    max_abs: float
    max_rel: float
    tol: float
    band_outliers: int
    passed: bool


@dataclass
class ScenarioCheck:
    """All signals of one scenario, and the problems that are not one signal's."""

    scenario: str
    signals: list[SignalCheck] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.problems and bool(self.signals) and all(s.passed for s in self.signals)


def reference_paths(scenario: str, ref_dir: Path = REFERENCE_DIR) -> dict[str, Path]:
    """``{"ref", "ct", "opt"}`` paths of a scenario's reference files."""
    return {"ref": ref_dir / f"{scenario}_ref.csv", "ct": ref_dir / f"{scenario}_ct.csv",
            "opt": ref_dir / f"{scenario}_ref.opt"}


def read_reference(name: str, kind: str, ref_dir: Path = REFERENCE_DIR):
    """The stored reference ``kind`` ("ref" or "ct") of a scenario, or None if there is none."""
    from fmpy.util import read_csv

    path = reference_paths(name, ref_dir)[kind]
    return read_csv(str(path)) if path.is_file() else None


def check_result(result: SimulationResult, *, ref_dir: Path = REFERENCE_DIR,
                 scenario_file: Path | None = None, rtol: float | None = None) -> ScenarioCheck:
    """Compare ``result`` with ``reference/<scenario>_ref.csv`` under its sidecar's tolerances.

    ``rtol`` overrides the sidecar's relative tolerance for every signal (for studies).
    """

    from reference.opt import read_opt

    check = ScenarioCheck(result.scenario)
    paths = reference_paths(result.scenario, ref_dir)
    missing = [str(p) for p in (paths["ref"], paths["opt"]) if not p.is_file()]
    if missing:
        check.problems.append(f"{result.scenario}: no reference file {missing[0]}; "
                              "run python -m reference.generate")
        return check
    opt, ref = read_opt(paths["opt"]), read_reference(result.scenario, "ref", ref_dir)
    _check_provenance(check, opt, result, scenario_file)
    rows = _matching_rows(check, result, ref, opt)
    if rows is None:
        return check
    rows, shared = rows
    ref = ref[shared]
    for name in opt["Signals"]:
        if name not in result.names:
            check.problems.append(f"{name}: signal missing from the trace "
                                  f"(trace has {', '.join(result.names)})")
            continue
        tol = opt["signals"][name]
        if rtol is not None:
            tol = {**tol, "tol": tol["atol"] + rtol * tol["range"]}
        check.signals.append(_compare_signal(name, result.array[rows], ref, tol))
    return check


def _check_provenance(check, opt, result, scenario_file) -> None:
    if opt["Algorithm"] != result.algorithm:
        check.problems.append(f"algorithm: trace ran {result.algorithm}, the reference is "
                              f"{opt['Algorithm']}")
    if scenario_file is not None and Path(scenario_file).is_file():
        digest = hashlib.sha256(Path(scenario_file).read_bytes()).hexdigest()
        if digest != opt["ScenarioSha256"]:
            check.problems.append(f"{result.scenario}: the reference is stale (the scenario "
                                  "file changed since it was generated); run "
                                  f"python -m reference.generate {result.scenario}")
    expected = _END_STATUS.get(opt["Status"], opt["Status"])
    if result.status != expected:
        check.problems.append(f"status: trace ended '{result.status}' ({result.message}), the "
                              f"reference ended '{expected}'")


def _matching_rows(check, result, ref, opt):
    """``(trace rows, reference rows)`` at the reference's stored times that both have.

    A trace that ends earlier or later than the reference is a named problem, but the points
    they share are still compared (so the table shows how far apart they were).  Returns None
    (with a named problem) when the grids do not match or nothing overlaps.
    """
    t0, h = opt["StartTime"], opt["StepSize"]
    if abs(result.step - h) > 1e-15 * max(1.0, h) or abs(result.start_time - t0) > 1e-15:
        check.problems.append(f"grid: trace has t0 = {result.start_time}, h = {result.step}; "
                              f"the reference t0 = {t0}, h = {h}")
        return None
    t_ref = ref["time"]
    k = np.rint((t_ref - t0) / h).astype(int)
    n = len(result.array)
    if n != k[-1] + 1:
        check.problems.append(f"time: trace ends at t = {result.end_time:g} s, the reference "
                              f"at t = {t_ref[-1]:g} s")
    shared = np.flatnonzero(k < n)
    if len(shared) == 0:
        return None
    k = k[shared]
    t_res = result.array["time"][k]
    worst = np.max(np.abs(t_res - t_ref[shared]))
    if worst > 1e-12 * max(1.0, abs(t_ref[-1])):
        bad = int(np.argmax(np.abs(t_res - t_ref[shared])))
        check.problems.append(f"grid: trace time {t_res[bad]!r} s does not match the reference "
                              f"time {t_ref[shared][bad]!r} s (row {k[bad]})")
        return None
    return k, shared


def _compare_signal(name, trace, ref, tol) -> SignalCheck:
    from fmpy.util import validate_signal

    y, y_ref = np.asarray(trace[name], float), np.asarray(ref[name], float)
    err = np.abs(y - y_ref)
    max_abs = float(np.max(err)) if len(err) else float("nan")
    rng = tol["range"]
    max_rel = max_abs / rng if rng > 0 else (0.0 if max_abs == 0 else float("inf"))
    t = np.asarray(trace["time"], float)
    _, _, _, outliers = validate_signal(t=t.copy(), y=y, t_ref=t.copy(), y_ref=y_ref)
    n_out = int(np.sum(outliers))
    finite = bool(np.all(np.isfinite(y)))
    return SignalCheck(name, max_abs, max_rel, tol["tol"], n_out,
                       finite and max_abs <= tol["tol"] and n_out == 0)


@dataclass(frozen=True)
class CheckedRun:
    """One scenario run and its check against the reference."""

    scenario: Scenario
    result: SimulationResult
    check: ScenarioCheck


def run_and_check(names, *, fmu_dir=None, fmu_paths=None, figures_dir=None):
    """Simulate each scenario, check it, and (with ``figures_dir``) write
    ``<figures_dir>/<name>_check.png`` overlays; returns the :class:`CheckedRun` list."""
    from harness.master import simulate
    from harness.scenario import load_scenario

    runs = []
    for name in names:
        scenario = load_scenario(name)
        result = simulate(scenario, fmu_dir=fmu_dir, fmu_paths=fmu_paths)
        runs.append(CheckedRun(scenario, result, check_result(result,
                                                              scenario_file=scenario.path)))
        if figures_dir is not None:
            plot_overlay(result, Path(figures_dir) / f"{name}_check.png")
    return runs


def plot_overlay(result: SimulationResult, path: Path) -> Path | None:
    """Trace, reference and their difference for every signal of the reference."""
    from harness.plot import png_figure

    ref = read_reference(result.scenario, "ref")
    if ref is None:
        return None
    signals = [n for n in ref.dtype.names[1:] if n in result.names]
    t0, h = result.start_time, result.step
    k = np.rint((ref["time"] - t0) / h).astype(int)
    keep = k < len(result.array)
    with png_figure(path, figsize=(10, 1.9 * len(signals)), dpi=80, layout="tight") as fig:
        axes = fig.subplots(len(signals), 2, squeeze=False)
        for row, name in enumerate(signals):
            trace = result[name][k[keep]]
            left, right = axes[row]
            left.plot(ref["time"][keep], trace, label="trace")
            left.plot(ref["time"], ref[name], "--", lw=1, label="reference")
            left.set_ylabel(f"{name} [{SIGNAL_UNITS.get(name, '')}]")
            right.plot(ref["time"][keep], trace - ref[name][keep], lw=0.8)
            right.set_ylabel(f"error [{SIGNAL_UNITS.get(name, '')}]")
            for ax in (left, right):
                ax.grid(True, alpha=0.3)
        axes[0][0].legend(fontsize=7)
        axes[0][0].set_title(f"{result.scenario}: trace vs reference")
        axes[0][1].set_title("trace - reference")
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
    return path


def format_table(checks: list[ScenarioCheck]) -> str:
    """A plain-text table: scenario, signal, max abs error, max rel error, outliers, verdict."""
    w = max([len("scenario")] + [len(c.scenario) for c in checks])
    head = (f"{'scenario':<{w}} {'signal':<7} {'max abs err':>12} {'max rel err':>12} "
            f"{'tol (abs)':>10} {'outliers':>8}  result")
    lines = [head, "-" * len(head)]
    for c in checks:
        for s in c.signals:
            lines.append(f"{c.scenario:<{w}} {s.signal:<7} {s.max_abs:>12.3e} {s.max_rel:>12.3e} "
                         f"{s.tol:>10.2e} {s.band_outliers:>8d}  "
                         f"{'PASS' if s.passed else 'FAIL'}")
        for p in c.problems:
            lines.append(f"{c.scenario:<{w}} {'-':<7} {'':>12} {'':>12} {'':>10} {'':>8}  "
                         f"FAIL: {p}")
    n_pass = sum(c.passed for c in checks)
    lines.append(f"{n_pass} passed, {len(checks) - n_pass} failed")
    return "\n".join(lines)
