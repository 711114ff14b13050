"""Check co-simulation traces against the independent references in ``reference/``.

Every signal of the reference is compared two ways, at the reference's stored points:

* **tight**: ``max |trace - reference| <= atol + rtol * range`` with the scenario's ``[check]``
  tolerances, which the ``<scenario>_ref.opt`` sidecar repeats;
* **band**: the FMI Cross-Check band method over the reference's own rows, split at every
  discontinuity of the reference or of its inputs (:mod:`harness.band`): zero outliers.

docs/checking.md says what each check allows and lets through, and how a FAIL is worded. A
missing signal, a trace shorter or longer than the reference, another time grid or end status,
or a stale reference is a named failure, never skipped; a missing or unreadable reference is an
error (:class:`~harness.errors.ReferenceNotFoundError`, ``ReferenceFormatError``), raised before
anything is simulated.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .band import Outlier, band, breakpoints, first_and_worst
from .check_plot import plot_overlay
from .check_text import (
    OVERRIDES_DIR,
    check_command,
    format_table,
    generate_command,
    pair_of_commands,
    regenerate,
    scenario_argument,
)
from .errors import ReferenceNotFoundError
from .layers import format_overrides
from .reference_files import (
    REFERENCE_DIR,
    StoredReference,
    load_reference,
    read_reference,
    reference_paths,
)
from .registry import declared
from .result import SimulationResult
from .scenario import Scenario

__all__ = ["REFERENCE_DIR", "CheckedRun", "ScenarioCheck", "SignalCheck", "StoredReference",
           "check_result", "format_table", "load_reference", "plot_overlay", "read_reference",
           "reference_paths", "run_and_check"]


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
    #: rows over the tight tolerance, and the first and the worst of them (None: none)
    tight_outliers: int = 0
    tight_first: Outlier | None = None
    tight_worst: Outlier | None = None
    band_first: Outlier | None = None
    band_worst: Outlier | None = None

    @property
    def failures(self) -> list[str]:
        """One line per check the signal failed: where, the values, and what was allowed."""
        lines = []
        for what, count, first, worst in (
                (f"tight (tolerance {self.tol:.3g})", self.tight_outliers, self.tight_first,
                 self.tight_worst),
                ("band", self.band_outliers, self.band_first, self.band_worst)):
            if count:
                lines.append(f"{self.signal}: {what}: {count} row(s) outside, first at "
                             f"{first.describe()}; worst at {worst.describe()}")
        return lines


@dataclass
class ScenarioCheck:
    """All signals of one scenario, and the problems that are not one signal's."""

    scenario: str
    signals: list[SignalCheck] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.problems and bool(self.signals) and all(s.passed for s in self.signals)


def check_result(result: SimulationResult, *, scenario: Scenario | None = None,
                 stored: StoredReference | None = None, ref_dir: Path | None = None,
                 rtol: float | None = None,
                 overrides: Mapping[str, object] | None = None) -> ScenarioCheck:
    """Compare ``result`` with its scenario's stored reference.

    Parameters
    ----------
    result : SimulationResult
        The trace; its ``scenario`` names the reference.
    scenario : Scenario, optional
        The scenario it ran: its file must be the one the reference was generated from (else the
        reference is stale) and its ``[check]`` tolerances are applied (else the sidecar's).
    stored : StoredReference, optional
        The reference, if already read by :func:`load_reference` (else read from ``ref_dir``).
    rtol : float, optional
        Overrides the relative tolerance of every signal (for studies).
    overrides : mapping, optional
        The parameters the run set over the scenario file's (``{"controller.p1": -3.0}``):
        the reference must have been generated with the same ones (its sidecar's
        ``Overrides``), else the check fails naming both.

    Raises
    ------
    ReferenceNotFoundError, ReferenceFormatError
        As :func:`load_reference`.
    """
    stored = load_reference(result.scenario, ref_dir) if stored is None else stored
    opt, check = stored.opt, ScenarioCheck(result.scenario)
    _check_provenance(check, opt, result, scenario, ref_dir, overrides or {})
    _check_overrides(check, opt, overrides or {},
                     scenario_argument(result.scenario, scenario and scenario.path))
    rows = _matching_rows(check, result, stored.ref, opt)
    if rows is None:
        return check
    rows, shared = rows
    ref = stored.ref[shared]
    present = [name for name in opt["Signals"] if name in result.names]
    for name in opt["Signals"]:
        if name not in present:
            check.problems.append(f"{name}: signal missing from the trace "
                                  f"(trace has {', '.join(result.names)})")
    breaks = breakpoints(ref["time"], ref, opt["Signals"],
                         inputs=None if scenario is None else scenario.inputs,
                         limits=_voltage_limits(scenario, overrides or {}))
    for name in present:
        tol = _tolerance(name, opt["signals"][name], scenario, rtol)
        check.signals.append(_compare_signal(name, result.array[rows], ref, tol, breaks,
                                             opt["StepSize"]))
    return check


def _voltage_limits(scenario: Scenario | None,
                    overrides: Mapping[str, object]) -> tuple[float, float] | None:
    """The controller's supply limits (e_min, e_max) when it limits its voltage, else None
    (the FMUs' defaults: no limit; 0 and 24 V when limited)."""
    if scenario is None:
        return None
    params = dict(scenario.controller.parameters)
    params.update({k.partition(".")[2]: v for k, v in overrides.items()
                   if k.startswith("controller.")})
    if not params.get("limit_voltage", False):
        return None
    return float(params.get("e_min", 0.0)), float(params.get("e_max", 24.0))


def _tolerance(name: str, stored: dict, scenario: Scenario | None, rtol: float | None) -> dict:
    """The signal's ``{"range", "tol"}``: the scenario's (rtol, atol) times the stored range."""
    own = stored["rtol"], stored["atol"]
    s_rtol, s_atol = own if scenario is None else scenario.check.tolerance(name)
    s_rtol = s_rtol if rtol is None else rtol
    return {"range": stored["range"], "tol": s_atol + s_rtol * stored["range"]}


def _check_provenance(check, opt, result, scenario, ref_dir, overrides) -> None:
    if opt["Algorithm"] != result.algorithm:
        check.problems.append(f"algorithm: trace ran {result.algorithm}, the reference is "
                              f"{opt['Algorithm']}")
    if scenario is not None:
        _check_scenario_file(check, opt, scenario, ref_dir, overrides)
    if result.status != opt["Status"]:
        check.problems.append(f"status: trace ended '{result.status}' ({result.message}), the "
                              f"reference ended '{opt['Status']}'")


def _check_overrides(check, opt, overrides: Mapping[str, object], target: str) -> None:
    """The run and the reference must set the same parameters over the scenario file."""
    run, ref = format_overrides(overrides), opt.get("Overrides", "")
    if run != ref:
        check.problems.append(
            f"overrides: the run set {run or 'none'}, the reference was generated with "
            f"{ref or 'none'}; make a matching one and check against it: "
            f"{pair_of_commands(target, out=OVERRIDES_DIR, overrides=overrides)}")


def _check_scenario_file(check, opt, scenario: Scenario, ref_dir, overrides) -> None:
    """The reference must come from this very file, and know every ``[check.<signal>]``."""
    name = check.scenario
    if scenario.path is not None and Path(scenario.path).is_file():
        digest = hashlib.sha256(Path(scenario.path).read_bytes()).hexdigest()
        if digest != opt["ScenarioSha256"]:
            check.problems.append(f"{name}: the reference is stale (the scenario file changed "
                                  f"since it was generated); run "
                                  f"{regenerate(name, ref_dir, scenario.path, overrides)}")
    for signal in sorted(set(scenario.check.signals) - set(opt["Signals"])):
        check.problems.append(f"check.{signal}: the reference has no signal {signal!r} "
                              f"(it has {', '.join(opt['Signals'])})")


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


def _compare_signal(name, trace, ref, tol, breaks, h) -> SignalCheck:
    """The tight check and the band check of one signal (:mod:`harness.band`)."""
    t = np.asarray(ref["time"], float)
    y, y_ref = np.asarray(trace[name], float), np.asarray(ref[name], float)
    with np.errstate(invalid="ignore"):
        err = np.abs(y - y_ref)
    max_abs = float(np.max(err)) if len(err) else float("nan")
    rng = tol["range"]
    max_rel = max_abs / rng if rng > 0 else (0.0 if max_abs == 0 else float("inf"))
    # the tight check: |y - y_ref| <= tol at every row (a non-finite value never is)
    n_tight, tight_first, tight_worst = first_and_worst(
        t, y, y_ref, y_ref - tol["tol"], y_ref + tol["tol"], beyond=err - tol["tol"])
    tube = band(t, y_ref, breaks, h)
    n_band, band_first, band_worst = first_and_worst(t, y, y_ref, tube.low, tube.high)
    return SignalCheck(name, max_abs, max_rel, tol["tol"], n_band, n_tight == 0 and n_band == 0,
                       n_tight, tight_first, tight_worst, band_first, band_worst)


@dataclass(frozen=True)
class CheckedRun:
    """One scenario run and its check against the reference."""

    scenario: Scenario
    result: SimulationResult
    check: ScenarioCheck


@dataclass(frozen=True)
class CheckTask:
    """One scenario to run and check (what a worker process needs; it pickles).

    ``scenario`` is a shipped name or a path; ``stored`` its reference, already read;
    ``figures_dir`` where its overlay goes (None: no figure); ``overrides`` as for
    :func:`check_result`; ``fmi_version`` (2 or 3) and ``edition`` ("python", "native")
    replace the scenario's (None keeps it).
    """

    scenario: str
    stored: StoredReference
    fmu_dir: Path | None = None
    fmu_paths: Mapping[str, Path] | None = None
    figures_dir: Path | None = None
    ref_dir: Path | None = None
    overrides: Mapping[str, object] | None = None
    fmi_version: int | None = None
    edition: str | None = None
    engine: str | None = None  # the stepping loop (harness.cloop.ENGINES; None: the default)

    def cost(self) -> float:
        """Rough run time: communication steps times the plant's declared ``STEP_COST``."""
        return self.stored.opt["Steps"] * declared(self.stored.opt["Plant"], "plant")["STEP_COST"]


def check_one(task: CheckTask) -> tuple[SimulationResult, ScenarioCheck]:
    """Run one scenario and check it (and draw its overlay); for :func:`run_and_check`."""
    from .scenario import load_scenario
    from .session import simulate

    scenario = load_scenario(task.scenario).with_overrides(fmi_version=task.fmi_version,
                                                           edition=task.edition)
    result = simulate(scenario, task.overrides, fmu_dir=task.fmu_dir,
                         fmu_paths=task.fmu_paths, engine=task.engine)
    check = check_result(result, scenario=scenario, stored=task.stored, ref_dir=task.ref_dir,
                         overrides=task.overrides)
    if task.figures_dir is not None and result.status != "interrupted":  # (seconds lost)
        plot_overlay(result, Path(task.figures_dir) / f"{scenario.name}_check.png",
                     ref_dir=task.ref_dir)
    return result, check


def check_tasks(names, *, ref_dir: Path | None = None, **options) -> list[CheckTask]:
    """A :class:`CheckTask` per scenario; every scenario and reference is read here, so a bad
    name or a missing or broken reference fails before anything is simulated. ``options``
    are the other fields of :class:`CheckTask`."""
    from .scenario import load_scenario

    scenarios = [load_scenario(name) for name in names]
    ref_dir = REFERENCE_DIR if ref_dir is None else Path(ref_dir)  # as seen here, for workers
    return [CheckTask(str(name), _stored(s, ref_dir), ref_dir=ref_dir, **options)
            for name, s in zip(names, scenarios, strict=True)]


def _stored(scenario: Scenario, ref_dir: Path) -> StoredReference:
    """The scenario's reference; for a file of one's own, the error says how to make one (in
    the folder given, else in a new one, DIR)."""
    name = scenario.name
    target = scenario_argument(name, scenario.path)
    try:
        return load_reference(name, ref_dir, source=scenario.path)
    except ReferenceNotFoundError:
        if target == name:
            raise
        out = "DIR" if ref_dir.resolve() == REFERENCE_DIR.resolve() else ref_dir
        raise ReferenceNotFoundError(
            f"{name}: no reference in {ref_dir} (expected {name}_ref.csv and {name}_ref.opt); "
            f"make one with {generate_command(target, out=out)} and check with "
            f"{check_command(target, references=out)}") from None


def run_and_check(names, *, fmu_dir=None, fmu_paths=None, figures_dir=None, ref_dir=None,
                  overrides=None, workers: int | None = 1,
                  progress: Callable[[str], None] | None = None,
                  fmi_version: int | None = None, edition: str | None = None,
                  engine: str | None = None) -> list[CheckedRun]:
    """Simulate each scenario, check it, and (with ``figures_dir``) write
    ``<figures_dir>/<name>_check.png`` overlays; returns the :class:`CheckedRun` list.

    ``ref_dir`` is where the references are (default: the package's); ``overrides`` apply to
    every scenario (:func:`check_result`); ``fmi_version`` (2 or 3) and ``edition`` replace
    every scenario's (the references are the same). ``workers`` processes run the scenarios
    (:func:`harness.parallel.run_parallel`; None: every core); ``progress`` gets one line per
    scenario as it finishes. Every scenario and its reference are read before the first
    simulation, so a bad name or a missing or broken reference fails at once (the typed errors
    of :func:`~harness.scenario.load_scenario` and :func:`load_reference`). Stopped by a
    signal, only those run.
    """
    from .parallel import run_parallel
    from .scenario import load_scenario

    tasks = check_tasks(names, ref_dir=ref_dir, fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                        figures_dir=figures_dir, overrides=overrides, fmi_version=fmi_version,
                        edition=edition)
    tasks = [replace(task, engine=engine) for task in tasks]  # --engine
    done = []

    def tell(index: int, outcome) -> None:
        done.append(index)
        if progress is not None:
            progress(progress_line(len(done), len(tasks), *outcome))

    outcomes = run_parallel(check_one, tasks, workers=workers, cost=CheckTask.cost,
                            on_done=tell)  # None: not finished, a signal asked to stop
    return [CheckedRun(load_scenario(task.scenario), *outcome)
            for task, outcome in zip(tasks, outcomes, strict=True) if outcome is not None]


def progress_line(done: int, total: int, result: SimulationResult, check: ScenarioCheck) -> str:
    """``"[ 3/16] nonlinear_lqr: bound at t = 4.104 s, check PASS (1.9 s)"``."""
    width = len(str(total))
    return (f"[{done:>{width}}/{total}] {result.scenario}: {result.status} at "
            f"t = {result.end_time:g} s, check {'PASS' if check.passed else 'FAIL'} "
            f"({result.wall_time:.1f} s)")
