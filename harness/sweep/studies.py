"""The shipped studies: their specs, headline figures and numbers, verdicts, a coarse run.

A study is one or more shipped specs (harness/sweep/studies/*.toml) whose results folders sit
side by side under one root, ``ROOT/<spec name>/results.csv`` (what ``mbss sweep NAME`` writes
by default under ``out/sweep``). For a report:

* :func:`study_sections` reads those folders and returns one :class:`StudySection` per study
  (title, text, figure paths, headline numbers, and where the numbers came from);
* :func:`claim_verdicts` returns the paper's qualitative claims, each judged from the results
  (:mod:`harness.sweep.claims`);
* :func:`run_coarse` runs a thinned version of every spec (a few points per axis, or the
  study's own :attr:`Study.coarse`) within a small budget, for a report that has no full
  results; its sections say so.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from . import headlines, servo_study
from .coarse import coarse_spec
from .spec import SweepSpec, load_spec
from .store import RESULTS, read_results

__all__ = ["STUDIES", "Study", "StudySection", "claim_verdicts", "coarse_of", "coarse_spec",
           "load_frames", "run_coarse", "study_sections"]  # fmt: skip


@dataclass(frozen=True)
class Study:
    """A shipped study: its specs and the function drawing its headline.

    ``headline(frames, folder)`` returns ``(text, figures, numbers)`` and optionally a
    ``table`` (rows of strings, the header first); with ``uses_fmus`` it also takes
    ``fmu_dir``/``fmu_paths`` (it runs a scenario of its own). ``coarse(spec, max_points=)``
    makes a spec's coarse version (default :func:`coarse_spec`).
    """

    key: str
    title: str
    specs: tuple[str, ...]
    headline: Callable
    uses_fmus: bool = False
    coarse: Callable | None = None


@dataclass(frozen=True)
class StudySection:
    """What a report shows of one study.

    ``numbers`` are ``(what, value)`` strings; ``source`` says which results they come from
    (a full ``mbss sweep`` run or a coarse one, and the folders); ``missing`` lists the specs
    without results (then ``figures``/``numbers`` cover the others, or are empty).
    """

    key: str
    title: str
    text: str
    figures: tuple[Path, ...]
    numbers: tuple[tuple[str, str], ...]
    source: str
    missing: tuple[str, ...] = ()
    table: tuple[tuple[str, ...], ...] = ()


STUDIES: dict[str, Study] = {s.key: s for s in (
    Study("region_of_attraction", "Region of attraction",
          ("region_of_attraction", "region_of_attraction_estimate"), headlines.roa_headline),
    Study("monte_carlo", "Monte Carlo robustness", headlines.MONTE_CARLO,
          headlines.monte_carlo_headline),
    Study("sampling_period", "Sampling period", ("sampling_period",),
          headlines.sampling_headline),
    Study("observer_poles", "Observer poles", ("observer_poles",), headlines.observer_headline),
    Study("operating_gap", "Operating gap", ("operating_gap", "operating_gap_robustness"),
          headlines.gap_headline),
    Study("servo", "Servo controller against the paper's designs",
          (servo_study.ERRORS, servo_study.MONTE_CARLO), servo_study.servo_headline,
          uses_fmus=True, coarse=servo_study.coarse_version),
)}


def load_frames(results_root: str | Path, names: Sequence[str] | None = None) -> dict:
    """``{spec name: DataFrame}`` of every ``ROOT/<name>/results.csv`` that has rows."""
    root = Path(results_root)
    names = names or [n for s in STUDIES.values() for n in s.specs]
    frames = {n: read_results(root / n) for n in names if (root / n / RESULTS).is_file()}
    return {n: f for n, f in frames.items() if len(f)}


def study_sections(results_root: str | Path, *, figures_dir: str | Path | None = None,
                   source: str | None = None, keys: Sequence[str] | None = None,
                   fmu_dir=None, fmu_paths=None) -> list[StudySection]:
    """One section per study of :data:`STUDIES`, from the results under ``results_root``.

    Parameters
    ----------
    results_root : path
        Folder holding ``<spec name>/results.csv`` (``mbss sweep NAME -o ROOT/NAME``).
    figures_dir : path, optional
        Where the PNGs go (default ``results_root/figures``).
    source : str, optional
        How the results were made, for the sections' ``source`` (default: a full
        ``mbss sweep`` run).
    keys : sequence of str, optional
        Only these studies (keys of :data:`STUDIES`), in this order (default: every one).
    fmu_dir, fmu_paths : optional
        The FMUs of a study that runs a scenario of its own (:attr:`Study.uses_fmus`), as
        :class:`harness.session.Session` takes them.
    """
    root = Path(results_root)
    folder = Path(figures_dir) if figures_dir is not None else root / "figures"
    frames = load_frames(root)
    sections = []
    for study in (STUDIES[k] for k in (keys or STUDIES)):
        have = {n: frames[n] for n in study.specs if n in frames}
        missing = tuple(n for n in study.specs if n not in frames)
        how = source or "results of `mbss sweep` (full resolution)"
        if not have:
            sections.append(StudySection(study.key, study.title, "", (), (),
                                         f"no results under {root}: run "
                                         + "; ".join(f"`mbss sweep {n}`" for n in missing),
                                         missing))
            continue
        fmus = {"fmu_dir": fmu_dir, "fmu_paths": fmu_paths} if study.uses_fmus else {}
        text, figs, numbers, *table = study.headline(have, folder, **fmus)
        sections.append(StudySection(study.key, study.title, text, tuple(figs),
                                     tuple(numbers), f"{how}, read from {root}", missing,
                                     tuple(table[0]) if table else ()))
    return sections


def claim_verdicts(results_root: str | Path) -> list:
    """The paper's qualitative claims judged from the results (:func:`claims.verdicts`)."""
    from .claims import verdicts

    return verdicts(load_frames(results_root))


# ---------------------------------------------------------------------------------------------
# Coarse versions


def coarse_of(name: str, *, max_points: int) -> SweepSpec:
    """The coarse version of shipped spec ``name``: its study's :attr:`Study.coarse`, else
    :func:`coarse_spec`."""
    study = next((s for s in STUDIES.values() if name in s.specs), None)
    thin = study.coarse if study is not None and study.coarse is not None else coarse_spec
    return thin(load_spec(name), max_points=max_points)


def run_coarse(out_root: str | Path, *, max_points: int = 8, options=None,
               specs: Sequence[str] | None = None, figures_dir: str | Path | None = None,
               keys: Sequence[str] | None = None) -> list[StudySection]:
    """Run every shipped spec (or ``specs``) thinned by :func:`coarse_spec` into
    ``out_root/<name>``.

    Returns :func:`study_sections` of those results (``figures_dir``, ``keys``), marked as
    coarse. ``options`` is a
    :class:`harness.sweep.engine.SweepOptions` (default: in this process, no Dask; a coarse
    run is too small to pay for starting a cluster). About 100 points in all with the default
    ``max_points`` (the designs of the region-of-attraction specs are never thinned).
    Stopped by SIGINT or SIGTERM (:mod:`harness.interrupt`), it returns ``[]``.
    """
    from ..interrupt import REQUESTED
    from .engine import SweepOptions, run_sweep

    options = options or SweepOptions(workers=0, progress=False)
    root = Path(out_root)
    names = specs or [n for s in STUDIES.values() for n in s.specs]
    for name in names:
        coarse = coarse_of(name, max_points=max_points)
        run_sweep(coarse, root / name, options=dataclasses.replace(options, resume=True))
    if REQUESTED[0]:  # SIGINT/SIGTERM stopped the sweeps: no section is made of a part
        return []
    return study_sections(root, figures_dir=figures_dir, keys=keys,
                          fmu_dir=options.fmu_dir, fmu_paths=options.fmu_paths,
                          source=f"a coarse run (at most about {max_points} points per "
                                 f"spec, `harness.sweep.studies.run_coarse`)")
