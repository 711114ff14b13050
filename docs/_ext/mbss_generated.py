"""The site's generated parts, written into their pages when Sphinx reads them.

A page holds a marker line where generated Markdown goes:

* ``<!-- mbss:fmu-tables -->``: every FMU's variable table, from the model classes of fmu_src/
  (:func:`harness.build.markdown_tables`, the same tables ``python build_fmu.py --markdown``
  prints);
* ``<!-- mbss:bench -->``: the tables of ``mbss bench --json``: the JSON file named by
  ``$MBSS_BENCH_JSON`` (a full ``mbss bench --json > bench.json``), or else a quick bench run
  by this build (``$MBSS_BENCH_STEPS`` steps, default 2000, ``$MBSS_BENCH_REPEAT`` repeats,
  default 3; the FMUs from ``$MBSS_FMU_DIR`` or the usual folder, built when missing).

The bench report used is written beside the site, ``<output folder>/bench.json``. A bench that
fails is a warning, so ``sphinx-build -W`` fails with its message.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

from sphinx.util import logging

logger = logging.getLogger(__name__)

FMU_MARKER = "<!-- mbss:fmu-tables -->"
BENCH_MARKER = "<!-- mbss:bench -->"
#: The import names whose internal objects docstrings may name without documenting them.
OWN_PACKAGES = ("harness", "reference", "fmu_src")


def fmu_tables() -> str:
    """The Markdown tables of every FMU variable."""
    from harness.build import markdown_tables

    return markdown_tables()


def bench_json(root: Path) -> dict:
    """The bench report: ``$MBSS_BENCH_JSON``'s, or a quick ``mbss bench --json`` run now."""
    given = os.environ.get("MBSS_BENCH_JSON")
    if given:
        return json.loads(Path(given).read_text(encoding="utf-8"))
    steps = os.environ.get("MBSS_BENCH_STEPS", "2000")
    repeat = os.environ.get("MBSS_BENCH_REPEAT", "3")
    argv = [sys.executable, "-m", "harness", "bench", "--json", "--steps", steps,
            "--repeat", repeat]
    logger.info("mbss docs: running %s", " ".join(argv[1:]))
    proc = subprocess.run(argv, cwd=root, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[1:])} exited {proc.returncode}: "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout)


def _number(value, digits: str = ".2f") -> str:
    return "" if value is None else format(value, digits)


def _case_table(rows: list[dict]) -> list[str]:
    lines = ["| contender | wall us/step | CPU us/step | wall / mbss | worst diff / range "
             "| compared with |", "|---|---:|---:|---:|---:|---|"]
    for r in rows:
        name = r["contender"] + ("" if r["unit"] == "step" else f" (per {r['unit']})")
        if r["skipped"]:
            lines.append(f"| {name} | | | | | {r['skipped']} |")
            continue
        worst = f"{r['worst']:.1e} ({r['worst_signal']})" if r["compared_with"] else ""
        lines.append(f"| {name} | {_number(r['wall_us'])} | {_number(r['cpu_us'])} | "
                     f"{_number(r['ratio'])} | {worst} | {r['compared_with']} |")
    return lines


def bench_tables(report: dict) -> str:
    """The bench report as Markdown: its settings, a table per scenario, the sweep point and
    the start-up."""
    source = os.environ.get("MBSS_BENCH_JSON")
    how = ("read from the JSON file given to this build" if source else
           "run by this build of the site (a quick setting: few steps, few repeats)")
    lines = [f"Measured on {report['machine']}, {report['date']}: {report['steps']} "
             f"communication steps (h = 1 ms), median of {report['repeat']} repeats, the "
             f"contenders taking turns; {how}.", ""]
    for name, rows in report["cases"].items():
        lines += [f"### `{name}`", "", *_case_table(rows), ""]
    sp, st = report["sweep_point"], report["startup"]
    lines += ["### A sweep point and the start-up", "",
              "| what | CPU | wall |", "|---|---:|---:|",
              f"| `Session.run` of `{sp['scenario']}`, {sp['steps']} steps, instances reused "
              f"| {sp['run_ms']:.1f} ms (the loop {sp['loop_ms']:.1f} ms) | |",
              f"| a fresh `simulate()` of the same (load, instantiate, run, free) "
              f"| {sp['simulate_ms']:.1f} ms | |",
              f"| `{st['command']}` as a new process | {st['cpu_s']:.2f} s "
              f"| {st['wall_s']:.2f} s |", ""]
    return "\n".join(lines)


def _source_read(app, docname, source) -> None:
    text = source[0]
    try:
        if FMU_MARKER in text:
            text = text.replace(FMU_MARKER, fmu_tables())
        if BENCH_MARKER in text:
            # Sphinx may read a page more than once: one bench per build
            report = getattr(app, "mbss_bench_report", None) or bench_json(
                Path(app.confdir).parent)
            app.mbss_bench_report = report
            # the numbers beside the site they made: <site>/bench.json
            Path(app.outdir).mkdir(parents=True, exist_ok=True)
            (Path(app.outdir) / "bench.json").write_text(json.dumps(report, indent=2),
                                                         encoding="utf-8")
            text = text.replace(BENCH_MARKER, bench_tables(report))
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        logger.warning("mbss docs: %s: generated content not made: %s", docname, exc,
                       location=docname)
    source[0] = text


def _existing(target: str, module: str | None) -> bool:
    """Whether ``target`` (dotted, as a docstring wrote it, maybe relative to ``module``)
    names an object of mbss's own packages that exists."""
    names = target.lstrip(".~").split(".")
    for base in ([module] if module else []) + [None]:
        parts = (base.split(".") if base else []) + names
        for cut in range(len(parts), 0, -1):
            if parts[0] not in OWN_PACKAGES:
                break
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
            except ImportError:
                continue
            try:
                for attr in parts[cut:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                break
            return True
    return False


def _missing_reference(app, env, node, contnode):
    """A docstring's reference to an internal name of mbss that exists stays code text; one
    to a name that exists nowhere is left to Sphinx, which warns (and ``-W`` fails)."""
    if node.get("refdomain") != "py":
        return None
    return contnode if _existing(node["reftarget"], node.get("py:module")) else None


def setup(app):
    app.connect("source-read", _source_read)
    app.connect("missing-reference", _missing_reference)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
