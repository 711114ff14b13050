"""The report's Studies section: each shipped study's headline, and the paper's claims judged.

A study is shown from the full results ``mbss sweep NAME`` wrote under the sweep folder
(``out/sweep/<spec name>/``) when any of its specs has them; otherwise the report runs a
coarse version of it (:func:`harness.sweep.studies.run_coarse`, at most about
:data:`COARSE_POINTS` points per spec) and says so, with the commands for the full study.
Either way one job per study (:func:`study_job`, drawing its figures into the report's
``img/studies/<key>/``) runs in the report's process pool beside the scenario jobs; the
claims table is computed afterwards from the results of all of them.
"""

from __future__ import annotations

import html
import os
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .sections import Section, linked

__all__ = ["COARSE_POINTS", "StudyJob", "StudyPlan", "StudyRun", "plan_jobs", "studies_section",
           "study_file", "study_job", "study_pages"]

#: Points per spec of a report's coarse run: about 100 co-simulations of 3-6 s in all (the
#: designs are never thinned), about 20 s of CPU time with the figures (docs/sweeps.md).
COARSE_POINTS = 4
#: A study job's cost per point, in the units of :meth:`harness.check.CheckTask.cost`
#: (communication steps, the nonlinear plant's counted twice): a 3-6 s run at 1 ms, plus its
#: share of the figures.
_POINT_COST = 10_000.0


@dataclass(frozen=True)
class StudyPlan:
    """Where the report finds the studies' full results (``sweep_dir``, what ``mbss sweep``
    writes by default: ``out/sweep``), the size of a coarse run (``max_points`` per spec), and
    which studies to show (``keys`` of :data:`harness.sweep.studies.STUDIES`; None: all)."""

    sweep_dir: Path = Path("out/sweep")
    max_points: int = COARSE_POINTS
    keys: tuple[str, ...] | None = None


@dataclass(frozen=True)
class StudyJob:
    """One study for the report's pool: from full results under ``sweep_dir`` (``coarse``
    False) or a coarse run into ``root``; figures into ``figures``."""

    key: str
    sweep_dir: Path
    root: Path
    figures: Path
    coarse: bool
    max_points: int
    fmu_dir: object = None
    fmu_paths: Mapping[str, Path] | None = None

    def cost(self) -> float:
        from ..sweep.studies import STUDIES, coarse_of

        if not self.coarse:
            return _POINT_COST  # figures only
        return _POINT_COST * sum(coarse_of(n, max_points=self.max_points).n_points
                                 for n in STUDIES[self.key].specs)


@dataclass(frozen=True)
class StudyRun:
    """What a study job returns: its section (:class:`harness.sweep.studies.StudySection`),
    where its results are, and the job's wall and CPU time [s]."""

    key: str
    section: object
    root: Path
    coarse: bool
    max_points: int
    wall: float
    cpu: float


def plan_jobs(plan: StudyPlan, out: Path, *, fmu_dir=None,
              fmu_paths: Mapping[str, Path] | None = None) -> list[StudyJob]:
    """One job per shipped study; coarse where ``plan.sweep_dir`` has none of its results."""
    from ..sweep.studies import STUDIES, load_frames

    full = load_frames(plan.sweep_dir)
    return [StudyJob(key, Path(plan.sweep_dir), out / "studies" / key,
                     out / "img" / "studies" / key,
                     coarse=not any(n in full for n in study.specs),
                     max_points=plan.max_points, fmu_dir=fmu_dir, fmu_paths=fmu_paths)
            for key, study in STUDIES.items() if plan.keys is None or key in plan.keys]


def study_job(job: StudyJob) -> StudyRun:
    """Run one study job (in a worker process): its coarse sweeps if needed, its figures."""
    from ..sweep.engine import SweepOptions
    from ..sweep.studies import STUDIES, run_coarse, study_sections

    wall, cpu = time.perf_counter(), time.process_time()
    if job.coarse:
        shutil.rmtree(job.root, ignore_errors=True)  # a report's coarse run is always fresh
        options = SweepOptions(workers=0, progress=False, fmu_dir=job.fmu_dir,
                               fmu_paths=job.fmu_paths)
        sections = run_coarse(job.root, max_points=job.max_points, options=options,
                              specs=STUDIES[job.key].specs, figures_dir=job.figures,
                              keys=(job.key,))
        if not sections:  # stopped by SIGINT/SIGTERM (harness.interrupt)
            from ..parallel import NOT_RUN

            return NOT_RUN
        root = job.root
    else:
        sections = study_sections(job.sweep_dir, figures_dir=job.figures, keys=(job.key,),
                                  fmu_dir=job.fmu_dir, fmu_paths=job.fmu_paths)
        root = job.sweep_dir
    return StudyRun(job.key, sections[0], root, job.coarse, job.max_points,
                    time.perf_counter() - wall, time.process_time() - cpu)


# ---------------------------------------------------------------------------------------------
# The page


def studies_section(runs: Sequence[StudyRun], out: Path, plan: StudyPlan) -> Section:
    """The Studies section of the index: what the studies are, one line per study linking its
    own page (:func:`study_pages`), then the claims table."""
    from ..sweep.claims import verdicts
    from ..sweep.studies import STUDIES, load_frames

    frames = {}
    for run in runs:
        frames.update(load_frames(run.root, STUDIES[run.key].specs))
    claims = verdicts(frames)
    coarse = [r for r in runs if r.coarse]
    intro = (
        "<p><b>What it shows.</b> How far each design can be trusted beyond the paper's six "
        "runs: thousands of co-simulations over initial offsets, parameter errors, sampling "
        "periods, observer poles and operating gaps (<code>mbss sweep --list</code>), each "
        "study on its own page with its figures, numbers and results files, and below them "
        "the paper's qualitative claims judged from these results.</p><p><b>Which data.</b> "
        + (f"{len(coarse)} of {len(runs)} studies are from a <b>coarse run</b> this report made "
           f"itself (at most about {plan.max_points} points per spec, not the full grids): "
           "they show only what so few points resolve, each says the command for its full "
           "study and what it costs; <code>mbss report</code> shows the full results it finds "
           f"under <code>{html.escape(str(plan.sweep_dir))}</code> (option "
           "<code>--sweep-dir DIR</code>)." if coarse else
           "every study from the full results of <code>mbss sweep</code> under "
           f"<code>{html.escape(str(plan.sweep_dir))}</code>.")
        + "</p>")
    lines = "".join(f'<li id="study-{r.key}"><a href="{study_file(r.key)}">'
                    f"{html.escape(r.section.title)}</a>: "
                    + ("coarse run" if r.coarse else "full results")
                    + f"; figures: {len(r.section.figures)}, headline numbers: "
                    f"{len(r.section.numbers)}</li>"
                    for r in runs)
    toc = tuple((f"study-{r.key}", r.section.title) for r in runs) + (
        ("claims", "The paper's qualitative claims"),)
    note = (" The verdicts rest on coarse runs where the studies say so." if coarse else "")
    return Section("studies", "Studies", intro + f"<ul>{lines}</ul>" + claims_html(claims, note),
                   toc)


def study_file(key: str) -> str:
    """The page of study ``key``, beside ``index.html``."""
    return f"study-{key}.html"


def study_pages(runs: Sequence[StudyRun], out: Path) -> dict[str, tuple[str, str]]:
    """``{file name: (title, body HTML)}``: one page per study, its results CSVs copied under
    ``out/studies/<key>/<spec>/results.csv`` and linked."""
    return {study_file(r.key): (r.section.title, _study_html(r, out)) for r in runs}


def _csv_links(run: StudyRun, out: Path) -> str:
    """Links to each spec's results.csv (copied beside the page when the results are not)."""
    from ..sweep.store import RESULTS

    links = []
    for name in _specs(run.key):
        source = Path(run.root) / name / RESULTS
        if not source.is_file():
            continue
        target = out / "studies" / run.key / name / RESULTS
        if source.resolve() != target.resolve():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
        rel = os.path.relpath(target, out)
        links.append(f'<a href="{html.escape(rel)}">{html.escape(name)}/results.csv</a>')
    return f'<p class="src">Results: {", ".join(links)}.</p>' if links else ""


def _cost(run: StudyRun) -> str:
    """What the full study costs, estimated from the coarse run's own points: their mean
    ``wall_s`` (the time a point took in its worker) times the full study's points, in minutes
    of one worker (divide by the workers of ``mbss sweep``, one per core by default)."""
    from ..sweep.spec import load_spec
    from ..sweep.store import RESULTS, read_results

    walls, points = [], 0
    for name in _specs(run.key):
        points += load_spec(name).n_points
        if (Path(run.root) / name / RESULTS).is_file():
            walls += list(read_results(Path(run.root) / name)["wall_s"])
    if not walls:
        return f"{points} points"
    per = sum(walls) / len(walls)
    minutes = points * per / 60
    return (f"{points} points, about {minutes:.3g} worker minutes at the {per:.2g} s per point "
            "this coarse run took")


def _study_html(run: StudyRun, out: Path) -> str:
    s = run.section
    if run.coarse:
        full = "; ".join(f"<code>mbss sweep {n}</code>" for n in _specs(run.key))
        where = (f"<b>Coarse run</b> made by this report (at most about {run.max_points} points "
                 f"per spec), showing only what it resolves. The full study is one command per "
                 f"spec away: {full} ({_cost(run)}), then <code>mbss report</code>.")
    else:
        where = f"Full results of <code>mbss sweep</code> ({html.escape(str(run.root))})."
        if s.missing:
            where += " Not run yet: " + "; ".join(f"<code>mbss sweep {n}</code>"
                                                  for n in s.missing) + "."
    figures = "".join(f'<img src="{html.escape(os.path.relpath(f, out))}" alt="{s.title}">'
                      for f in s.figures)
    figures = f'<div class="figs">{figures}</div>' if figures else ""
    rows = "".join(f"<tr><td>{html.escape(w)}</td><td>{html.escape(v)}</td></tr>"
                   for w, v in s.numbers)
    numbers = (f'<h3>{len(s.numbers)} headline numbers</h3><table><tr><th>what</th>'
               f"<th>value</th></tr>{rows}</table>" if rows else "<p>No results to show.</p>")
    return (f'<p><a href="index.html#studies">Back to the report</a></p>'
            f'<h2 id="study-{run.key}">{html.escape(s.title)}</h2><p class="src">{where}</p>'
            f"{_csv_links(run, out)}<p>{linked(s.text, ())}</p>{_table_html(s.table)}"
            f"{figures}{numbers}")


def _table_html(table: Sequence[Sequence[str]]) -> str:
    """A study's own table (:attr:`harness.sweep.studies.StudySection.table`), header first."""
    if not table:
        return ""
    head, *rows = table
    cells = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                    for row in rows)
    return ('<table class="study"><tr>' + "".join(f"<th>{html.escape(c)}</th>" for c in head)
            + f"</tr>{cells}</table>")


def claims_html(claims, note: str = "") -> str:
    """The claims table: where the paper says it, the claim, the verdict, the evidence;
    ``note`` (HTML) ends its explanation."""
    rows = "".join(
        f'<tr id="claim-{c.key}"><td>{html.escape(c.where)}</td><td>"{html.escape(c.claim)}"'
        f'</td><td class="v">{html.escape(c.verdict)}</td><td>{html.escape(c.evidence)}</td>'
        "</tr>" for c in claims)
    return ('<h3 id="claims">The paper\'s qualitative claims</h3><p><b>What it shows.</b> '
            "Each qualitative claim of the paper, judged from the studies above: "
            "<b>supported</b>, <b>partly supported</b>, <b>not supported</b>, "
            "<b>not evaluated</b> where the results it needs are missing, or <b>not decided "
            "(coarse grid)</b> where they are there but cannot tell (overlapping 95 % "
            "intervals, a range no grid start bounds, too few pairs for a sign test). The "
            "evidence "
            f"states the numbers and thresholds the verdict rests on.{note}</p>"
            '<table class="claims"><tr><th>where</th><th>claim</th><th>verdict</th>'
            f"<th>evidence</th></tr>{rows}</table>")


def _specs(key: str) -> tuple[str, ...]:
    from ..sweep.studies import STUDIES

    return STUDIES[key].specs
