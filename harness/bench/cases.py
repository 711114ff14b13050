"""What ``mbss bench`` runs on: a scenario cut to N communication steps, its FMUs, its references.

A :class:`Case` holds one open :class:`~harness.session.Session` (the FMUs loaded once, reset
between runs), the same case on the native edition of the FMUs when it is built
(``<FMU folder>/native/<Name>.fmu``: :attr:`Case.native`, else None), and the three
references a trace is judged against (:class:`Reference`):

* ``"gauss-seidel"`` -- the scenario's stored reference, ``reference/<name>_ref.csv`` (the exact
  sampled-data loop, Gauss-Seidel: the shipped scenarios' algorithm);
* ``"jacobi"`` -- the same loop with the Jacobi exchange, computed here by the independent
  reference generator (:func:`reference.loops.simulate_sampled`; nothing of it is stored);
* ``"continuous"`` -- the continuous-time loop, ``reference/<name>_ct.csv``.

The stored references hold every tenth communication point; a trace is compared on the points
both have (:func:`worst_difference`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..check import read_reference
from ..errors import ReferenceNotFoundError
from ..fmus import fmu_path
from ..scenario import SCENARIO_DIR, Scenario, load_scenario
from ..session import Session

__all__ = ["BENCH_SCENARIOS", "SIGNALS", "Case", "Reference", "open_case", "worst_difference"]

#: The scenarios of the benchmark: the same FMUs pair up with either plant, h = 1 ms.
BENCH_SCENARIOS = ("nonlinear_state_feedback", "linear_state_feedback")
#: The signals compared with the references (the Real outputs of a state-feedback pair).
SIGNALS = ("y", "v", "i", "e")


@dataclass(frozen=True)
class Reference:
    """A reference trace on some communication points of the grid.

    Attributes
    ----------
    label : str
        What it is, for the report (e.g. ``"stored reference (gauss-seidel)"``).
    rows : ndarray of int, shape (m,)
        The indices k of the grid points t_k = t0 + k h it has.
    values : dict of str to ndarray, shape (m,)
        Each signal of :data:`SIGNALS` at those points, in its unit.
    """

    label: str
    rows: np.ndarray
    values: dict


@dataclass(eq=False)
class Case:
    """One benchmark case: the scenario cut to ``n`` steps, its FMUs and references.

    ``session`` and whatever the contenders open are closed by :meth:`close` (``stack``).
    """

    name: str
    scenario: Scenario
    fmu_dir: Path
    paths: dict  # role -> Path of the .fmu
    session: Session
    references: dict  # "gauss-seidel" / "jacobi" / "continuous" -> Reference
    stack: contextlib.ExitStack = field(default_factory=contextlib.ExitStack)
    native: Case | None = None  # the same case on the native FMUs (None: not built)
    missing: str = ""  # why there is no native case

    @property
    def n(self) -> int:
        """The number of communication steps N (the trace has N + 1 points)."""
        return self.scenario.n_steps

    @property
    def times(self) -> np.ndarray:
        """(N + 1,) the grid t_k = t0 + k h [s]."""
        s = self.scenario
        return s.start_time + np.arange(self.n + 1) * s.step

    def close(self) -> None:
        self.stack.close()


def open_case(name: str, *, steps: int, fmu_dir: Path) -> Case:
    """The case of the shipped scenario ``name`` cut to ``steps`` communication steps.

    Raises
    ------
    ReferenceNotFoundError
        The scenario has no stored reference (``_ref.csv`` or ``_ct.csv``).
    """
    base = load_scenario(name)
    scenario = base.with_overrides(stop_time=base.start_time + steps * base.step)
    paths = {role: fmu_path(getattr(scenario, role).fmu, fmu_dir=fmu_dir)
             for role in ("plant", "controller")}
    references = {"gauss-seidel": _stored(scenario, "ref", "stored reference (gauss-seidel)"),
                  "continuous": _stored(scenario, "ct", "stored continuous reference"),
                  "jacobi": _jacobi(name, steps)}
    case = Case(name, scenario, Path(fmu_dir), paths, Session(scenario, fmu_paths=_by_model(
        scenario, paths)), references)
    case.stack.callback(case.session.close)
    native = {role: Path(fmu_dir) / "native" / f"{getattr(scenario, role).fmu}.fmu"
              for role in paths}
    absent = [str(p) for p in native.values() if not p.is_file()]
    if absent:
        case.missing = (f"skipped: no native FMU {', '.join(absent)} (mbss build --edition "
                        "native)")
        return case
    case.native = Case(name, scenario, Path(fmu_dir) / "native", native, Session(
        scenario, fmu_paths=_by_model(scenario, native)), references)
    case.stack.callback(case.native.close)
    return case


def _by_model(scenario: Scenario, paths: dict) -> dict:
    return {getattr(scenario, role).fmu: path for role, path in paths.items()}


def _stored(scenario: Scenario, kind: str, label: str) -> Reference:
    """The stored reference ``kind`` ("ref" or "ct") on the points of the case's grid."""
    data = read_reference(scenario.name, kind)
    if data is None:
        raise ReferenceNotFoundError(f"{scenario.name}: no stored {kind} reference; run "
                                     f"python -m reference.generate {scenario.name}")
    rows = np.rint((data["time"] - scenario.start_time) / scenario.step).astype(int)
    keep = rows <= scenario.n_steps
    return Reference(label, rows[keep], {s: np.asarray(data[s])[keep] for s in SIGNALS})


def _jacobi(name: str, steps: int) -> Reference:
    """The Jacobi loop on the first ``steps`` steps, from the independent reference generator."""
    from ..layers import load

    with_horizon = load("generate").with_horizon
    simulate_sampled = load("loops").simulate_sampled
    load_reference_scenario = load("scenario").load_scenario

    sc = load_reference_scenario(SCENARIO_DIR / f"{name}.toml")
    sc = dataclasses.replace(with_horizon(sc, sc.start_time + steps * sc.step),
                             algorithm="jacobi")
    data = simulate_sampled(sc).data
    return Reference("Jacobi reference (computed by reference.loops)", np.arange(len(data)),
                     {s: np.asarray(data[s]) for s in SIGNALS})


def worst_difference(trace: dict, ref: Reference) -> tuple[float, str]:
    """The largest ``|trace - reference|`` relative to the reference signal's range, and where.

    ``trace`` maps each signal to its values on the whole grid (N + 1 points), or on a prefix of
    it (a run that ended early is compared on the points it has). Returns ``(worst, signal)``.
    """
    worst, where = 0.0, ""
    for signal in SIGNALS:
        values = np.asarray(trace[signal])
        rows = ref.rows[ref.rows < len(values)]
        expected = ref.values[signal][: len(rows)]
        span = float(np.ptp(expected)) if len(rows) else 0.0
        diff = np.abs(values[rows] - expected)
        err = float(np.max(diff)) / (span if span > 0 else 1.0) if len(rows) else 0.0
        if not err <= worst:  # (a NaN is worse than anything)
            worst, where = err, signal
    return worst, where
