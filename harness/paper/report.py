"""The reproduction report: one static HTML page with its images.

``write_report(out_dir)`` runs every shipped scenario through the harness, checks each against its
independent reference, and writes ``out_dir/index.html`` with

* the paper's printed numbers beside their live recomputation (:func:`harness.paper.paper_table`);
* the paper's Figs. 8-19 regenerated from the co-simulation (output and state responses of the
  three controllers on the linear and the nonlinear plant), with the continuous-time response of
  the same loop (the paper's Simulink semantics) overlaid;
* every scenario's check result, with an overlay figure (trace, reference, error);
* the gap between the sampled-data co-simulation and the continuous design, per signal.
"""

from __future__ import annotations

import datetime
import html
import platform
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.check import CheckedRun, read_reference, run_and_check
from harness.paper.render import format_cell
from harness.paper.table import paper_table
from harness.plot import png_figure
from harness.result import SIGNAL_UNITS, SimulationResult, atomic_output
from harness.scenario import PAPER_SCENARIOS

__all__ = ["PAPER_FIGURES", "Report", "write_report"]

#: scenario -> the paper's figure number of its output response (the state response is the
#: next number): state feedback 8-11, observer 12-15, LQR 16-19, linear before nonlinear.
PAPER_FIGURES = dict(zip(PAPER_SCENARIOS, (8, 12, 16, 10, 14, 18), strict=True))


@dataclass(frozen=True)
class Report:
    """The written page and the checks behind it."""

    path: Path
    runs: tuple[CheckedRun, ...]

    @property
    def passed(self) -> bool:
        return all(run.check.passed for run in self.runs)


def write_report(out_dir: str | Path, *, fmu_dir=None, fmu_paths=None,
                 names: list[str] | None = None) -> Report:
    """Run, check and render ``out_dir/index.html`` (images in ``out_dir/img``)."""
    from harness.scenario import scenario_names

    out = Path(out_dir)
    (out / "img").mkdir(parents=True, exist_ok=True)
    runs = run_and_check(names or scenario_names(), fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                         figures_dir=out / "img")
    entries = {run.scenario.name: run for run in runs}
    sections = [
        _section_numbers(paper_table()),
        _section_figures(entries, out),
        _section_checks(entries),
        _section_gap(entries),
    ]
    page = _page(sections)
    path = out / "index.html"
    with atomic_output(path) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return Report(path, tuple(runs))


# -- figures -----------------------------------------------------------------------------------

def paper_figures(result: SimulationResult, out_dir: Path, number: int) -> tuple[Path, Path]:
    """Fig. ``number`` (output response y(t)) and ``number + 1`` (state responses).

    The co-simulation's trace with the continuous-time loop of the same scenario dashed; PNGs
    ``fig<number>_<scenario>_output.png`` and ``fig<number + 1>_<scenario>_states.png``.
    """
    ct = read_reference(result.scenario, "ct")
    first = out_dir / f"fig{number:02d}_{result.scenario}_output.png"
    with png_figure(first, figsize=(7, 3.2), dpi=90, layout="tight") as fig:
        ax = fig.subplots()
        ax.plot(result["time"], result["y"], label=f"co-simulation (h = {result.step:g} s)")
        if ct is not None:
            ax.plot(ct["time"], ct["y"], "--", lw=1, label="continuous loop")
        ax.set(xlabel="time [s]", ylabel="y [m]",
               title=f"Fig. {number}: output response, {result.scenario}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    second = out_dir / f"fig{number + 1:02d}_{result.scenario}_states.png"
    with png_figure(second, figsize=(7, 7), dpi=90, layout="tight") as fig:
        axes = fig.subplots(4, 1, sharex=True)
        for ax, name in zip(axes, ("y", "v", "i", "e")):
            _state_panel(ax, result, ct, name)
        axes[0].set_title(f"Fig. {number + 1}: state responses, {result.scenario}")
        axes[-1].set_xlabel("time [s]")
    return first, second


def _state_panel(ax, result: SimulationResult, ct, name: str) -> None:
    """One signal, its observer estimate dotted and its continuous-time value dashed."""
    t = result["time"]
    ax.plot(t, result[name], label=name)
    hat = f"{name}_hat"
    if hat in result.names:
        ax.plot(t, result[hat], ":", label=hat)
    if ct is not None and name in ct.dtype.names:
        ax.plot(ct["time"], ct[name], "--", lw=1, label=f"{name} (continuous)")
    ax.set_ylabel(f"{name} [{SIGNAL_UNITS[name]}]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")


# -- sections ----------------------------------------------------------------------------------

def _section_numbers(rows) -> str:
    head = "<tr><th>#</th><th>artefact</th><th>where</th><th>printed</th>" \
           "<th>from the printed eq. (20)</th><th>exact linearisation</th><th>verdict</th>" \
           "<th>note</th></tr>"
    body = []
    for k, row in enumerate(rows, start=1):
        cells = [str(k), row.name, row.where, format_cell(row.printed_text),
                 format_cell(row.from_printed), format_cell(row.exact), row.verdict, row.note]
        body.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    return ("<h2>1. The paper's printed numbers, recomputed</h2>"
            "<p>Printed values are data (<code>harness/paper/paper_printed.toml</code>); every "
            "other column is computed when this page is made (<code>harness/paper/</code>).</p>"
            f"<table>{head}{''.join(body)}</table>")


def _section_figures(entries, out: Path) -> str:
    parts = ["<h2>2. Figs. 8-19 regenerated</h2><p>Co-simulation at h = 1 ms (Gauss-Seidel, "
             "the exact sampled-data loop) with the continuous-time loop dashed.</p>"]
    for name, number in sorted(PAPER_FIGURES.items(), key=lambda item: item[1]):
        if name not in entries:
            continue
        entry = entries[name]
        a, b = paper_figures(entry.result, out / "img", number)
        parts.append(f"<h3>Figs. {number}-{number + 1}: {html.escape(name)}</h3>"
                     f"<p>{html.escape(entry.scenario.description)}</p><p>{_status(entry.result)}</p>"
                     f'<img src="img/{a.name}"> <img src="img/{b.name}">')
    return "".join(parts)


def _status(result: SimulationResult) -> str:
    text = (f"status {result.status}, final y = {result.final('y'):.6g} m at "
            f"t = {result.end_time:g} s")
    return html.escape(text + (f" ({result.message})" if result.message else ""))


def _section_checks(entries) -> str:
    head = "<tr><th>scenario</th><th>signal</th><th>max abs error</th><th>max rel error " \
           "(of range)</th><th>tolerance</th><th>band outliers</th><th>result</th></tr>"
    rows = []
    for name, entry in entries.items():
        link = f'<a href="img/{name}_check.png">{html.escape(name)}</a>'
        for s in entry.check.signals:
            verdict = "PASS" if s.passed else "FAIL"
            rows.append(f"<tr><td>{link}</td><td>{s.signal}</td><td>{s.max_abs:.3e}</td>"
                        f"<td>{s.max_rel:.3e}</td><td>{s.tol:.2e}</td>"
                        f"<td>{s.band_outliers}</td><td class='{verdict}'>{verdict}</td></tr>")
        for p in entry.check.problems:
            rows.append(f"<tr><td>{link}</td><td>-</td><td colspan=4>{html.escape(p)}</td>"
                        "<td class='FAIL'>FAIL</td></tr>")
    passed = sum(e.check.passed for e in entries.values())
    return ("<h2>3. Every scenario against its independent reference</h2>"
            f"<p>{passed} of {len(entries)} scenarios pass. The references "
            "(<code>reference/*_ref.csv</code>) are computed by <code>python -m "
            "reference.generate</code>, which never imports the FMU sources.</p>"
            f"<table>{head}{''.join(rows)}</table>")


def _section_gap(entries) -> str:
    head = "<tr><th>scenario</th><th>signal</th><th>max |sampled - continuous|</th>" \
           "<th>relative to range</th></tr>"
    rows = []
    for name in entries:
        ref, ct = read_reference(name, "ref"), read_reference(name, "ct")
        if ref is None or ct is None:
            continue
        n = min(len(ref), len(ct))
        for signal in ref.dtype.names[1:]:
            if signal not in ct.dtype.names:
                continue
            gap = float(np.max(np.abs(ref[signal][:n] - ct[signal][:n])))
            rng = float(np.ptp(ref[signal][:n])) or 1.0
            rows.append(f"<tr><td>{html.escape(name)}</td><td>{signal}</td><td>{gap:.3e}</td>"
                        f"<td>{gap / rng:.3e}</td></tr>")
    return ("<h2>4. Sampled-data co-simulation vs the continuous design</h2><p>The "
            "co-simulation holds the voltage over each 1 ms step; the paper's Simulink models "
            "are continuous loops. The gap, from the two references:</p>"
            f"<table>{head}{''.join(rows)}</table>")


def _page(sections) -> str:
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    style = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
             "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;"
             "padding:2px 6px;vertical-align:top}img{max-width:49%}.PASS{color:green}"
             ".FAIL{color:#b00;font-weight:bold}")
    intro = ("<h1>mbss: reproduction of <i>Design, Modelling, and Control of Magnetic Ball "
             "Suspension System</i></h1><p>Generated by <code>mbss report</code> on "
             f"{stamp} (Python {platform.python_version()}). Conventions and the FMU "
             "interfaces: see README.md. The paper's operating point (0.06 m, 0.8 A, 8 V) is "
             "not an equilibrium of its model; the nonlinear runs show what follows.</p>")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>mbss report</title>"
            f"<style>{style}</style></head><body>{intro}{''.join(sections)}</body></html>")
