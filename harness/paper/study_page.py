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

from harness.paper.sections import Section, linked

__all__ = ["COARSE_POINTS", "StudyJob", "StudyPlan", "StudyRun", "plan_jobs", "studies_section",
           "study_job"]

#: Points per spec of a report's coarse run: about 100 co-simulations of 3-6 s in all (the
#: designs are never thinned), about 20 s of CPU time with the figures (README, "Studies").
COARSE_POINTS = 4
#: A study job's cost per point, in the units of :meth:`harness.check.CheckTask.cost`
#: (communication steps, the nonlinear plant's counted twice): a 3-6 s run at 1 ms, plus its
#: share of the figures.
_POINT_COST = 10_000.0
#: A study's table of headline numbers is shown open up to this many rows, else folded away.
_OPEN_NUMBERS = 12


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
        from harness.sweep.studies import STUDIES, coarse_of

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
    from harness.sweep.studies import STUDIES, load_frames

    full = load_frames(plan.sweep_dir)
    return [StudyJob(key, Path(plan.sweep_dir), out / "studies" / key,
                     out / "img" / "studies" / key,
                     coarse=not any(n in full for n in study.specs),
                     max_points=plan.max_points, fmu_dir=fmu_dir, fmu_paths=fmu_paths)
            for key, study in STUDIES.items() if plan.keys is None or key in plan.keys]


def study_job(job: StudyJob) -> StudyRun:
    """Run one study job (in a worker process): its coarse sweeps if needed, its figures."""
    from harness.sweep.engine import SweepOptions
    from harness.sweep.studies import STUDIES, run_coarse, study_sections

    wall, cpu = time.perf_counter(), time.process_time()
    if job.coarse:
        shutil.rmtree(job.root, ignore_errors=True)  # a report's coarse run is always fresh
        options = SweepOptions(workers=0, progress=False, fmu_dir=job.fmu_dir,
                               fmu_paths=job.fmu_paths)
        sections = run_coarse(job.root, max_points=job.max_points, options=options,
                              specs=STUDIES[job.key].specs, figures_dir=job.figures,
                              keys=(job.key,))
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
    """The Studies section: one part per study, then the claims table."""
    from harness.sweep.claims import verdicts
    from harness.sweep.studies import STUDIES, load_frames

    frames = {}
    for run in runs:
        frames.update(load_frames(run.root, STUDIES[run.key].specs))
    claims = verdicts(frames)
    coarse = [r for r in runs if r.coarse]
    intro = (
        "<p><b>What it shows.</b> How far each design can be trusted beyond the paper's six "
        "runs: thousands of co-simulations over initial offsets, parameter errors, sampling "
        "periods, observer poles and operating gaps (<code>mbss sweep --list</code>), each "
        "study with its headline figures and numbers, and below them the paper's qualitative "
        "claims judged from these results.</p><p><b>Which data.</b> "
        + (f"{len(coarse)} of {len(runs)} studies are from a <b>coarse run</b> this report made "
           f"itself (at most about {plan.max_points} points per spec, not the full grids): "
           "their shapes are indicative and their numbers at grid resolution. Each says the "
           "command for its full study; <code>mbss report</code> shows the full results it "
           f"finds under <code>{html.escape(str(plan.sweep_dir))}</code> (option "
           "<code>--sweep-dir DIR</code>)." if coarse else
           "every study from the full results of <code>mbss sweep</code> under "
           f"<code>{html.escape(str(plan.sweep_dir))}</code>.")
        + "</p>")
    parts = [_study_html(run, out) for run in runs]
    toc = tuple((f"study-{r.key}", r.section.title) for r in runs) + (
        ("claims", "The paper's qualitative claims"),)
    note = (" The verdicts rest on coarse runs where the studies above say so: read them as "
            "provisional until the full studies are run." if coarse else "")
    return Section("studies", "Studies", intro + "".join(parts) + claims_html(claims, note),
                   toc)


def _study_html(run: StudyRun, out: Path) -> str:
    s = run.section
    if run.coarse:
        full = "; ".join(f"<code>mbss sweep {n}</code>" for n in _specs(run.key))
        where = (f"<b>Coarse run</b> made by this report (at most about {run.max_points} points "
                 f"per spec). The full study: {full}, then <code>mbss report</code>.")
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
    fold = "" if len(s.numbers) > _OPEN_NUMBERS else " open"
    numbers = (f'<details class="nums"{fold}><summary>{len(s.numbers)} headline numbers'
               f"</summary><table><tr><th>what</th><th>value</th></tr>{rows}</table></details>"
               if rows else "<p>No results to show.</p>")
    return (f'<h3 id="study-{run.key}">{html.escape(s.title)}</h3><p class="src">{where}</p>'
            f"<p>{linked(s.text, ())}</p>{_table_html(s.table)}{figures}{numbers}")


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
            "<b>supported</b>, <b>partly supported</b>, <b>not supported</b>, or "
            "<b>not evaluated</b> where the results it needs are missing. The evidence "
            f"states the numbers and thresholds the verdict rests on.{note}</p>"
            '<table class="claims"><tr><th>where</th><th>claim</th><th>verdict</th>'
            f"<th>evidence</th></tr>{rows}</table>")


def _specs(key: str) -> tuple[str, ...]:
    from harness.sweep.studies import STUDIES

    return STUDIES[key].specs
