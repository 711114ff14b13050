"""Running ``mbss bench``: the contenders in turn, medians, the sweep point and the start-up.

:func:`run_bench` opens each case (:func:`harness.bench.cases.open_case`), then repeats: every
contender of every case once, in a fixed order, so that the machine's load (shared cores, a
build running next door) falls on all of them alike; the median of the repeats is reported,
per communication step (or per call for the empty get/set floor), as wall time and as this
process's CPU time. A contender whose package is not installed is skipped with a line saying
so; the first repeat's trace is compared with the contender's reference.
"""

from __future__ import annotations

import gc
import importlib.util
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from datetime import date
from pathlib import Path

from .cases import BENCH_SCENARIOS, Case, open_case, worst_difference
from .contenders import Contender, harness_contenders, native_contenders
from .external import external_contenders

__all__ = ["BenchReport", "Row", "contenders", "machine", "measure_session", "measure_startup",
           "run_bench", "skip_reason"]


@dataclass
class Row:
    """One contender on one case: median times [us per unit], ratio to mbss, accuracy."""

    contender: str
    unit: str = "step"
    wall_us: float | None = None
    cpu_us: float | None = None
    ratio: float | None = None  # wall time / that of "mbss gauss-seidel" on the same case
    worst: float | None = None  # max |trace - reference| / range of the reference signal
    worst_signal: str = ""
    compared_with: str = ""
    skipped: str = ""  # why there are no numbers (a package not installed, a failure)


@dataclass
class BenchReport:
    """Everything ``mbss bench`` prints (and ``--json`` writes)."""

    steps: int
    repeat: int
    machine: str
    date: str
    cases: dict = field(default_factory=dict)  # scenario -> list of Row
    sweep_point: dict = field(default_factory=dict)
    startup: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        out = asdict(self)
        out["cases"] = {name: [asdict(r) for r in rows] for name, rows in self.cases.items()}
        return out


def contenders() -> list[Contender]:
    """Every contender, in the order of the report."""
    external = external_contenders()
    engines = [c for c in external if c.name.startswith(("libcosim", "Ecos"))]
    return harness_contenders() + external + native_contenders(engines)


def machine() -> str:
    """One line: CPU model (from /proc/cpuinfo on Linux), cores, OS and Python."""
    cpuinfo = Path("/proc/cpuinfo")
    found = re.search(r"^model name\s*:\s*(.+)$", cpuinfo.read_text(encoding="utf-8"),
                      flags=re.MULTILINE) if cpuinfo.is_file() else None
    model = found.group(1).strip() if found else platform.processor() or platform.machine()
    return (f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}")


def skip_reason(contender: Contender) -> str:
    """Why the contender cannot run here ("skipped: ..."), or "" if its packages import."""
    for module in contender.requires:
        if importlib.util.find_spec(module) is None:
            return f"skipped: {module} is not installed"
        try:
            importlib.import_module(module)
        except (ImportError, OSError) as exc:  # e.g. ecospy without its native libtbb
            return f"skipped: {module} is installed but does not import ({exc})"
    return ""


def _timed(contender: Contender, case: Case) -> tuple[float, float, dict | None]:
    """One repeat: (wall s, CPU s, trace) of the job's run (prepare and trace untimed)."""
    job = contender.prepare(case.native if contender.native else case)
    try:
        gc.collect()
        gc.disable()  # as timeit does: a collection would land on whoever runs then
        try:
            w0, c0 = time.perf_counter(), time.process_time()
            job.run()
            w1, c1 = time.perf_counter(), time.process_time()
        finally:
            gc.enable()
        return (w1 - w0) / job.units, (c1 - c0) / job.units, job.trace()
    finally:
        job.close()


def _measure(case: Case, todo: list[Contender], repeat: int) -> list[Row]:
    """Every contender of ``todo`` ``repeat`` times in turn; the rows, ratio not yet set."""
    rows = {c.name: Row(c.name, c.unit, skipped=skip_reason(c) or (
        case.missing if c.native and case.native is None else "")) for c in todo}
    times = {c.name: [] for c in todo}
    for _ in range(repeat):
        for c in todo:
            row = rows[c.name]
            if row.skipped:
                continue
            try:
                wall, cpu, trace = _timed(c, case)
            except (ImportError, OSError, RuntimeError, ValueError) as exc:
                row.skipped = f"failed: {type(exc).__name__}: {exc}"
                continue
            times[c.name].append((wall, cpu))
            if trace is not None and c.reference is not None and not row.compared_with:
                ref = case.references[c.reference]
                row.worst, row.worst_signal = worst_difference(trace, ref)
                row.compared_with = ref.label
    for c in todo:
        if times[c.name] and not rows[c.name].skipped:
            rows[c.name].wall_us = statistics.median(w for w, _ in times[c.name]) * 1e6
            rows[c.name].cpu_us = statistics.median(c_ for _, c_ in times[c.name]) * 1e6
    return list(rows.values())


def _with_ratios(rows: list[Row]) -> list[Row]:
    base = next((r.wall_us for r in rows if r.contender == "mbss gauss-seidel"), None)
    for r in rows:
        if base and r.wall_us is not None and r.unit == "step":
            r.ratio = r.wall_us / base
    return rows


def run_bench(*, steps: int = 20_000, repeat: int = 5, fmu_dir: Path,
              log=None) -> BenchReport:
    """Measure every contender on :data:`BENCH_SCENARIOS`, the sweep point and the start-up.

    ``log(line)`` is told what is running (the bench takes a while).
    """
    log = log or (lambda line: None)
    report = BenchReport(steps, repeat, machine(), date.today().isoformat())
    for name in BENCH_SCENARIOS:
        log(f"mbss bench: {name}, {steps} steps x {repeat} repeats")
        case = open_case(name, steps=steps, fmu_dir=fmu_dir)
        try:
            report.cases[name] = _with_ratios(_measure(case, contenders(), repeat))
        finally:
            case.close()
    log("mbss bench: a sweep point with instance reuse")
    report.sweep_point = measure_session(stop_time=min(steps, 5000) * 1e-3, repeat=repeat,
                                         fmu_dir=fmu_dir)
    log("mbss bench: start-up")
    report.startup = measure_startup(repeat=repeat, fmu_dir=fmu_dir)
    return report


def measure_session(scenario_name: str = "nonlinear_state_feedback_keep_gap", *,
                    stop_time: float = 5.0, fmu_dir=None, repeat: int = 3) -> dict:
    """What one point of a sweep costs: CPU milliseconds per run up to ``stop_time``, median
    of ``repeat``, in one open session against a fresh :func:`harness.session.simulate`.

    Returns a dict of ``simulate_ms`` (a fresh simulate(): read, load, instantiate, run, free),
    ``run_ms`` (:meth:`harness.session.Session.run`: reset, initialise, run, result),
    ``loop_ms`` (the stepping loop alone), ``overhead_ms`` (``run_ms - loop_ms``: what a point
    costs above its steps), ``steps`` and ``scenario``.
    """
    from ..fmus import resolve_fmu_dir
    from ..loop import run_loop
    from ..scenario import load_scenario
    from ..session import Session, simulate

    scenario = load_scenario(scenario_name).with_overrides(stop_time=stop_time)
    folder, jacobi = resolve_fmu_dir(fmu_dir), scenario.algorithm == "jacobi"
    jobs = {"run": lambda s: s.run(), "loop": lambda s: run_loop(s.prepare(), jacobi=jacobi),
            "simulate": lambda s: simulate(scenario, fmu_dir=folder)}
    cpu = {name: [] for name in jobs}
    with Session(scenario, fmu_dir=folder) as session:
        session.run()  # the first run of a session: no reset before it
        for _ in range(repeat):
            for name, job in jobs.items():
                t0 = time.process_time()
                job(session)
                cpu[name].append(time.process_time() - t0)
    ms = {f"{k}_ms": statistics.median(v) * 1e3 for k, v in cpu.items()}
    return {**ms, "overhead_ms": ms["run_ms"] - ms["loop_ms"], "steps": scenario.n_steps,
            "scenario": scenario_name}


def measure_startup(*, repeat: int, fmu_dir: Path, scenario: str = "linear_state_feedback",
                    stop: float = 0.001) -> dict:
    """``mbss run SCENARIO --stop STOP`` as a new process: median wall and CPU seconds.

    Run in an empty folder (its outputs go to ``out/`` there) with the bench's FMUs.
    """
    argv = [sys.executable, "-c", "import sys; from harness.cli import main; sys.exit(main())",
            "run", scenario, "--stop", str(stop), "--fmu-dir", str(fmu_dir)]
    wall, cpu = [], []
    with tempfile.TemporaryDirectory() as cwd, tempfile.TemporaryFile() as err:
        for _ in range(repeat):
            t0 = time.perf_counter()
            proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=err)
            _, status, usage = os.wait4(proc.pid, 0)  # the child's own CPU time, too
            wall.append(time.perf_counter() - t0)
            cpu.append(usage.ru_utime + usage.ru_stime)
            proc.returncode = code = os.waitstatus_to_exitcode(status)
            if code not in (0, 1):  # 1: a 1 ms run does not meet the scenario's expectation
                err.seek(0)
                raise RuntimeError(f"mbss {' '.join(argv[3:])}: exit {code}: "
                                   f"{err.read().decode(errors='replace').strip()}")
    return {"command": f"mbss run {scenario} --stop {stop:g}",
            "wall_s": statistics.median(wall), "cpu_s": statistics.median(cpu)}
