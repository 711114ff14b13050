"""The reproduction report: static HTML pages with their images (``mbss report``).

``write_report(out_dir)`` runs every shipped scenario through the harness, checks each against its
independent reference, and writes ``out_dir/index.html`` (the verdicts, and links to every
page: :mod:`harness.paper.site`) and the pages of

* the paper's printed numbers beside their live recomputation (:func:`harness.paper.paper_table`),
  the rows that the rest of the page cites by name;
* the paper's Figs. 8-19 regenerated from the co-simulation
  (:mod:`harness.paper.response_figures`), each with what it shows and what it means (the
  measured outcome and its reason);
* every scenario in one line (status, check, declared outcome, designed gains, wall time, its
  TOML text), the per-signal check folded away;
* the gap between the sampled-data co-simulation and the continuous design;
* the studies (``studies``, :mod:`harness.paper.study_page`): each shipped study's headline
  figures and numbers, from full ``mbss sweep`` results or a coarse run of its own, and the
  paper's qualitative claims judged from them;
* any further sections a caller passes (``extra_sections``);
* how the page was made: mbss version and commit, date, machine, wall and CPU time.

The scenarios (and the paper table, and each study) are jobs of a process pool on every core
(:func:`harness.parallel.run_parallel`); each job runs, checks and draws one scenario, and
``progress`` hears one line per job as it finishes. Stopped by SIGINT or SIGTERM (within
:func:`harness.interrupt.stop_on_signals`), the jobs end at their next communication point, no
page is written (an earlier report's stay whole) and :attr:`Report.unfinished` says so.
"""

from __future__ import annotations

import datetime
import html
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..check import (
    CheckedRun,
    CheckTask,
    ScenarioCheck,
    check_one,
    check_tasks,
    read_reference,
)
from ..check import progress_line as check_progress
from ..interrupt import stop_requested
from ..paths import output_dir
from ..result import SimulationResult, atomic_output
from ..scenario import PAPER_SCENARIOS, load_scenario
from ..summary import summarize
from .response_figures import paper_figures
from .sections import (
    ScenarioEntry,
    Section,
    gaps,
    numbers_section,
    scenario_figures,
)
from .site import site_pages
from .study_page import (
    StudyJob,
    StudyPlan,
    StudyRun,
    plan_jobs,
    studies_section,
    study_job,
    study_pages,
)

__all__ = ["PAPER_FIGURES", "PAPER_ROWS", "Report", "ReportRun", "write_report"]

#: scenario -> the paper's figure number of its output response (the state response is the
#: next number): state feedback 8-11, observer 12-15, LQR 16-19, linear before nonlinear.
PAPER_FIGURES = dict(zip(PAPER_SCENARIOS, (8, 12, 16, 10, 14, 18), strict=True))
#: scenario -> the row of the numbers table (``mbss paper``) about its outcome.
PAPER_ROWS = {"nonlinear_state_feedback": "nl_state_feedback",
              "nonlinear_observer": "nl_observer", "nonlinear_lqr": "nl_lqr"}
#: What every job needs beyond :data:`harness.parallel.PRELOAD`, imported once by the fork
#: server instead of once per worker: this module, scipy for the checks (fmpy's
#: ``validate_signal``) and for the LQR FMUs' design.
_PRELOAD = (__name__, "scipy.interpolate", "scipy.ndimage", "scipy.linalg")
#: The paper table's job costs about as much as a 50 s linear run (see CheckTask.cost).
_PAPER_COST = 50_000.0


@dataclass(frozen=True)
class ReportRun:
    """What a job did for one scenario: the run, its check, its paper figures (file names in
    ``img/``), whether it drew the check overlay, the sampled-vs-continuous gaps of its
    references (:func:`harness.paper.sections.gaps`), and the job's wall and CPU time [s]."""

    result: SimulationResult
    check: ScenarioCheck
    figures: tuple[str, ...]
    overlay: bool
    gaps: dict
    wall: float
    cpu: float


@dataclass(frozen=True)
class Report:
    """The written page, the checks behind it, and what making it cost [s] (CPU: this process
    and every job)."""

    path: Path
    runs: tuple[CheckedRun, ...]
    wall_time: float = 0.0
    cpu_time: float = 0.0
    studies: tuple[StudyRun, ...] = ()
    pages: tuple[Path, ...] = ()
    #: what a report stopped by SIGINT or SIGTERM did (no page written), "" when complete
    unfinished: str = ""

    @property
    def passed(self) -> bool:
        return all(run.check.passed for run in self.runs)


@dataclass(frozen=True)
class _ScenarioJob:
    task: CheckTask
    img: Path

    def cost(self) -> float:
        return self.task.cost()


@dataclass(frozen=True)
class _PaperJob:
    def cost(self) -> float:
        return _PAPER_COST


def _job(job):
    """One job, in a worker process: the paper table, or one scenario run, checked and drawn."""
    wall, cpu = time.perf_counter(), time.process_time()
    if isinstance(job, _PaperJob):
        from .table import paper_table

        return paper_table(), time.perf_counter() - wall, time.process_time() - cpu
    if isinstance(job, StudyJob):
        return study_job(job)
    result, check = check_one(job.task)
    ct = read_reference(result.scenario, "ct", job.task.ref_dir)
    figures = ()
    number = PAPER_FIGURES.get(result.scenario)
    if number is not None and len(result.array) and result.status != "interrupted":
        figures = tuple(p.name for p in paper_figures(result, job.img, number, ct=ct))
    found = gaps(job.task.stored.ref, ct)
    return ReportRun(result, check, figures, job.task.figures_dir is not None, found,
                     time.perf_counter() - wall, time.process_time() - cpu)


def write_report(out_dir: str | Path, *, fmu_dir=None, fmu_paths=None,
                 names: Sequence[str] | None = None, workers: int | None = None,
                 progress: Callable[[str], None] | None = None, overlays: bool = False,
                 extra_sections: Sequence[tuple[str, str]] = (),
                 studies: StudyPlan | None = None) -> Report:
    """Run, check and render ``out_dir/index.html`` (images in ``out_dir/img``, the scenario
    files' text in ``out_dir/scenarios``).

    ``workers`` processes (default: every core) run the jobs; ``progress`` gets one line per
    job. ``overlays``: also draw each scenario's check overlay (trace, reference, difference),
    linked from its line. ``studies``: also the Studies section (full results under
    ``studies.sweep_dir``, else a coarse run into ``out_dir/studies``, as jobs of the same
    pool). ``extra_sections`` are ``(title, html)`` pairs shown after the gap (and studies)
    section.
    """
    from ..parallel import run_parallel, start_workers
    from ..scenario import scenario_names

    wall, cpu = time.perf_counter(), time.process_time()
    output_dir(out_dir, "-o")  # a file there: refused before any scenario runs
    if workers is None or workers > 1:  # the workers' imports, while the jobs are prepared
        start_workers(_PRELOAD)
    out = Path(out_dir)
    names = list(names or scenario_names())
    tasks = check_tasks(names, fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                        figures_dir=out / "img" if overlays else None)
    study_jobs = [] if studies is None else plan_jobs(studies, out, fmu_dir=fmu_dir,
                                                      fmu_paths=fmu_paths)
    jobs = [_PaperJob(), *(_ScenarioJob(task, out / "img") for task in tasks), *study_jobs]
    done = []

    def tell(index: int, outcome) -> None:
        done.append(index)
        if progress is not None:
            progress(_progress(len(done), len(jobs), outcome))

    rows, *runs = run_parallel(_job, jobs, workers=workers, cost=lambda j: j.cost(), on_done=tell,
                               meanwhile=_import_verdicts if studies is not None else None)
    if stop_requested():  # SIGINT/SIGTERM: the jobs stopped; no page is made of a part of them
        return _unfinished(out, [rows, *runs], wall, cpu)
    runs, study_runs = runs[:len(tasks)], tuple(runs[len(tasks):])
    entries = [_entry(load_scenario(name), run, out) for name, run in zip(names, runs)]
    job_cpu = rows[2] + sum(run.cpu for run in runs) + sum(r.cpu for r in study_runs)
    pages = _write_pages(out, rows[0], entries, study_runs, studies, extra_sections,
                         _made(len(jobs), workers, wall, cpu, job_cpu))
    checked = tuple(CheckedRun(e.scenario, e.run.result, e.run.check) for e in entries)
    return Report(out / "index.html", checked, time.perf_counter() - wall,
                  time.process_time() - cpu + job_cpu, study_runs,
                  tuple(out / name for name in pages))


def _unfinished(out: Path, outcomes: list, wall: float, cpu: float) -> Report:
    """The :class:`Report` of a report stopped by a signal: which jobs finished, and that no
    page was written (the pages of an earlier report, if any, are as they were)."""
    done = sum(o is not None and not _cut_short(o) for o in outcomes)
    index = out / "index.html"
    kept = f"{index} as it was" if index.is_file() else f"no {index}"
    figures = f"; the figures of the finished jobs are in {out / 'img'}" if done else ""
    return Report(index, (), time.perf_counter() - wall, time.process_time() - cpu,
                  unfinished=f"{done} of {len(outcomes)} jobs finished; no page written "
                             f"({kept}){figures}")


def _cut_short(outcome) -> bool:
    return isinstance(outcome, ReportRun) and outcome.result.status == "interrupted"


def _write_pages(out: Path, rows, entries, study_runs, studies, extra_sections,
                 made: str) -> list[str]:
    """Every page of the report (:func:`harness.paper.site.site_pages`) into ``out``; their
    file names."""
    section = studies_section(study_runs, out, studies) if studies is not None else None
    pages = site_pages(_intro(made), rows, entries, _figures(entries, rows),
                       numbers_section(rows), section,
                       study_pages(study_runs, out) if studies else {},
                       [Section(f"extra-{k}", title, body)
                        for k, (title, body) in enumerate(extra_sections, start=1)])
    for name, (title, body) in pages.items():
        with atomic_output(out / name) as tmp:
            tmp.write_text(_page(title, body), encoding="utf-8")
    return list(pages)


def _import_verdicts() -> None:
    """The Studies section's imports (pandas, scipy: about 1 s), made while the jobs run."""
    from ..sweep import claims  # noqa: F401


def _progress(done: int, total: int, outcome) -> str:
    if isinstance(outcome, ReportRun):
        return check_progress(done, total, outcome.result, outcome.check)
    if isinstance(outcome, StudyRun):
        how = "coarse run" if outcome.coarse else "full results"
        return (f"[{done:>{len(str(total))}}/{total}] study {outcome.key}: {how} "
                f"({outcome.wall:.1f} s)")
    return f"[{done:>{len(str(total))}}/{total}] the paper's numbers: {len(outcome[0])} rows " \
           f"recomputed ({outcome[1]:.1f} s)"


def _entry(scenario, run: ReportRun, out: Path) -> ScenarioEntry:
    """The page's view of one scenario; its TOML text is copied beside the page."""
    link = f"scenarios/{scenario.name}.toml.txt"  # .txt: browsers show it instead of saving it
    with atomic_output(out / link) as tmp:
        tmp.write_bytes(Path(scenario.path).read_bytes())
    return ScenarioEntry(scenario, run, summarize(run.result, scenario), link)


def _figures(entries: list[ScenarioEntry], rows) -> Section:
    """Figs. 8-19 of the scenarios that drew them (an empty body: none did)."""
    row_names = [row.name for row in rows]
    by_name = {e.name: e for e in entries}
    drawn = [(name, number) for name, number in sorted(PAPER_FIGURES.items(),
                                                         key=lambda item: item[1])
             if name in by_name and by_name[name].run.figures]
    figures = [scenario_figures(by_name[name], number, by_name[name].run.figures, row_names,
                                PAPER_ROWS.get(name)) for name, number in drawn]
    intro = ("<p><b>What it shows.</b> The output response y(t) (Figs. 8, 10, ...) and the "
             "states with the coil voltage (Figs. 9, 11, ...) of the paper's six runs: each "
             "controller on the linearised and on the nonlinear plant, the ball starting 5 mm "
             "below the operating point.</p>")
    parts = tuple((f"fig-{name}", f"Figs. {number}-{number + 1}: {name}")
                  for name, number in drawn)
    return Section("figures", "Figs. 8-19 regenerated",
                   intro + "".join(figures) if figures else "", parts)


def _machine() -> str:
    """``"host (Linux 6.1, x86_64, <cpu model>, 2 cores)"``."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            model = next((line.split(":", 1)[1].strip() for line in f
                          if line.startswith("model name")), model)
    except OSError:
        pass  # not Linux: platform's name for the processor
    return (f"{platform.node()} ({platform.system()} {platform.release()}, "
            f"{platform.machine()}, {model}, {os.cpu_count()} cores)")


def _made(jobs: int, workers: int | None, wall: float, cpu: float, job_cpu: float) -> str:
    """The page's provenance line."""
    from ..parallel import default_workers
    from ..record import version_text

    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    used = min(jobs, workers or default_workers())
    return (f"Made by <code>mbss report</code> ({html.escape(version_text())}, Python "
            f"{platform.python_version()}) on {stamp}, on {html.escape(_machine())}: {jobs} jobs "
            f"on {used} worker processes in {time.perf_counter() - wall:.1f} s wall time, "
            f"{time.process_time() - cpu + job_cpu:.1f} s CPU time.")


_STYLE = (
    "body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em;line-height:1.4}"
    "table{border-collapse:collapse;font-size:12px;margin:.5em 0}td,th{border:1px solid #ccc;"
    "padding:2px 6px;vertical-align:top}img{display:block;max-width:100%;margin:.5em 0}"
    ".PASS{color:green;font-weight:bold}.FAIL{color:#b00;font-weight:bold}"
    "nav ul{font-size:13px}details{border-bottom:1px solid #eee;padding:2px 0}"
    # one line per scenario: a grid of columns, with its own open/closed marker
    "summary,.cols{font-size:13px;display:grid;gap:.4em;align-items:baseline;"
    "grid-template-columns:1em 28.5em 9em 3em 10em 1fr 3.5em 3em}summary{cursor:pointer}"
    ".cols{font-weight:bold;border-bottom:1px solid #ccc}"
    "details.gap summary{grid-template-columns:1em 28.5em 1fr}"
    "summary::-webkit-details-marker{display:none}summary::before{content:'\\25B8'}"
    "details[open]>summary::before{content:'\\25BE'}"
    "summary .n{font-family:monospace;font-size:12px;overflow-wrap:anywhere}"
    "summary .g{font-size:11px}summary .w{text-align:right}.made{color:#555;font-size:13px}"
    # the studies: their numbers folded as a plain line, the verdicts in bold
    "details.nums summary{display:block}.src{font-size:13px;color:#333}"
    # one figure per line at its natural size (<= 1068 px: harness.paper.figcheck)
    ".figs img{max-width:100%;width:auto}"
    "table.claims td.v{font-weight:bold;white-space:nowrap}"
)


def _intro(made: str) -> str:
    """The index's heading, provenance line and what the report is."""
    return ("<h1>mbss: reproduction of <i>Design, Modelling, and Control of Magnetic Ball "
             "Suspension System</i></h1>"
             f'<p class="made">{made}</p>'
             "<p>The magnetic ball suspension system of the paper as FMI 2.0 co-simulation FMUs "
             "(a nonlinear plant, the linearised plant and three controllers), co-simulated by "
             "the mbss harness and compared with independent references. State x = (y, v, i): "
             "the gap between magnet and ball [m], positive downward, the ball's velocity [m/s] "
             "and the coil current [A]; input: the coil voltage e [V]. The paper's operating "
             "point (0.06 m, 0.8 A, 8 V) is not an equilibrium of its own model (row "
             '<a href="#row-x0_is_equilibrium">x0_is_equilibrium</a>); the nonlinear runs show '
             "what follows.</p>")


def _page(title: str, body: str) -> str:
    """One page of the report: ``title`` and ``body`` (HTML) with the report's style."""
    return ('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>'
            f"{html.escape(title)}</title><style>{_STYLE}</style></head><body>{body}"
            "</body></html>")
