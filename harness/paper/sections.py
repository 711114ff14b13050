"""The report's sections as HTML: each says what it shows and what it means.

Pure functions of data already computed (the paper rows, the checked runs, the references), so
the page can be rendered, and tested, without running anything. :mod:`harness.paper.report`
puts them together.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..plot import parameter_text
from ..scenario import Scenario
from ..summary import Summary
from .render import format_cell

__all__ = ["ScenarioEntry", "Section", "gap_section", "gaps", "linked", "numbers_section",
           "scenario_figures", "scenarios_section", "sections_html", "status_text"]

#: The verdict words of the numbers table and what each means.
VERDICT_MEANINGS = (
    ("match", "the printed value is the recomputed one, to the digits printed"),
    ("rounding", "within one unit of the last printed digit"),
    ("typo", "a sign flip or a power of ten away from the recomputed value"),
    ("dropped scale factor", "the printed value times a power of ten is the recomputed one"),
    ("not an equilibrium", "the claim needs an equilibrium that the model does not have"),
    ("not printed", "the paper gives no number; the recomputation is shown for reference"),
)


class Section(NamedTuple):
    """One ``<h2>`` section: its anchor, title and body (HTML); ``parts`` are ``(anchor,
    title)`` of its sub-sections, listed under it in the table of contents."""

    anchor: str
    title: str
    body: str
    parts: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class ScenarioEntry:
    """What the page shows of one scenario: its run, check, summary and files."""

    scenario: Scenario
    run: object  # harness.paper.report.ReportRun
    summary: Summary
    toml: str  # link to the scenario's TOML text, relative to the page

    @property
    def name(self) -> str:
        return self.scenario.name


def linked(text: str, rows: Sequence[str]) -> str:
    """``text`` escaped, every ``row NAME`` / ``rows A and B`` of a paper row linked to it,
    and ```code``` set as code."""

    def link(match: re.Match) -> str:
        names = re.split(r"(, | and )", match.group(2))
        return match.group(1) + "".join(
            f'<a href="#row-{n}">{n}</a>' if n in rows else n for n in names)

    text = re.sub(r"(\brows? )(\w+(?:(?:, | and )\w+)*)", link, html.escape(text, quote=False))
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", text)


def status_text(entry: ScenarioEntry) -> str:
    """How the run ended, in words: ``"status contact at t = 2.651 s (the ball reached the
    magnet face)"``."""
    r = entry.run.result
    if r.status == "ok":
        why = "ran to the stop time"
    elif r.status == "contact":
        why = "the ball reached the magnet face"
    elif r.status == "bound":
        why = f"y exceeded y_max = {entry.scenario.bounds.y_max:g} m"
    else:
        why = r.message
    return f"status {r.status} at t = {r.end_time:g} s ({why})"


def numbers_section(rows) -> Section:
    head = ("<tr><th>#</th><th>artefact</th><th>where</th><th>printed</th>"
            "<th>from the printed eq. (20)</th><th>exact linearisation</th><th>verdict</th>"
            "<th>note</th></tr>")
    body = []
    for k, row in enumerate(rows, start=1):
        cells = [str(k), row.name, row.where, format_cell(row.printed_text),
                 format_cell(row.from_printed), format_cell(row.exact), row.verdict, row.note]
        body.append(f'<tr id="row-{row.name}">'
                    + "".join(f"<td>{html.escape(str(c))}</td>" for c in cells) + "</tr>")
    meanings = "".join(f"<li><b>{w}</b>: {m}</li>" for w, m in VERDICT_MEANINGS)
    text = (
        "<p><b>What it shows.</b> Every number the paper prints, as printed (transcribed in the "
        "package file <code>harness/paper/paper_printed.toml</code>), beside two live "
        "recomputations made when this page was: from the paper's own printed matrices of "
        "eq. (20), and from the exact linearisation of eq. (9) at the printed operating point. "
        "The same rows are printed by <code>mbss paper</code>; other parts of this page cite "
        'them by their artefact name (e.g. row <a href="#row-nl_lqr">nl_lqr</a>).</p>'
        "<p><b>What it means.</b> The verdict compares the printed value with the "
        f"recomputation it was made from:</p><ul>{meanings}</ul>")
    return Section("numbers", "The paper's printed numbers, recomputed",
                   f"{text}<table>{head}{''.join(body)}</table>")


def scenario_figures(entry: ScenarioEntry, number: int, images: Sequence[str],
                     rows: Sequence[str], row: str | None) -> str:
    """Figs. ``number``-``number + 1`` of one scenario with what they show and mean."""
    r = entry.run.result
    see = f' See row <a href="#row-{row}">{row}</a> of the numbers table.' if row else ""
    measured = status_text(entry)
    if entry.summary.settling_time is not None:
        measured += f"; 2 % settling time of y {entry.summary.settling_time:g} s"
    shows = (f"The co-simulation (h = {r.step:g} s, {r.algorithm}: the exact sampled-data loop) "
             "with the continuous-time loop of the same design dashed (the paper's Simulink "
             "semantics); the whole run on the left, the first seconds on the right.")
    imgs = "".join(f'<img src="img/{html.escape(name)}" alt="{html.escape(name)}">'
                   for name in images)
    return (f'<h3 id="fig-{entry.name}">Figs. {number}-{number + 1}: {entry.name}</h3>'
            f"<p><b>What it shows.</b> {shows} Parameters in force: "
            f"{html.escape(parameter_text(r))}.</p>"
            f"<p><b>What it means.</b> {linked(entry.scenario.description, rows)} "
            f"<b>Measured here:</b> {html.escape(measured)}.{see}</p>{imgs}")


def scenarios_section(entries: Sequence[ScenarioEntry]) -> Section:
    """One line per scenario (status, verdict, designed gains, its TOML), the per-signal detail
    folded away."""
    passed = sum(e.run.check.passed for e in entries)
    columns = ("", "scenario", "ended", "check", "declared outcome", "designed gains (read back)",
               "run", "file")
    heading = "".join(f"<span>{c}</span>" for c in columns)
    lines = f'<div class="cols">{heading}</div>' + "".join(_scenario_line(e) for e in entries)
    text = (
        "<p><b>What it shows.</b> Every shipped scenario, run by the harness on the built FMUs "
        "and compared, signal by signal, with its independent reference (computed by "
        "<code>python -m reference.generate</code> without the FMU sources: exact zero-order "
        "hold for the linear plant, <code>solve_ivp</code> at rtol 1e-11 for the nonlinear "
        "one). Each line: how the run ended, the check (PASS: every signal within "
        "<code>atol + rtol &times; range</code> of the reference, the scenario's tolerances, "
        "and zero outliers of the FMI Cross-Check band method), whether the scenario's declared "
        "outcome was met, the gains the controller FMU designed (read back from it), the wall "
        "time of the run and its TOML file. Open a line for the per-signal errors.</p>"
        f"<p><b>What it means.</b> {passed} of {len(entries)} scenarios pass: "
        + ("the FMUs and the master compute the sampled-data loop their contract describes."
           if passed == len(entries) else "the failing ones are marked FAIL; open them.")
        + "</p>")
    return Section("scenarios", "Every scenario against its independent reference",
                   f'{text}<div class="runs">{lines}</div>')


def _scenario_line(e: ScenarioEntry) -> str:
    r, check = e.run.result, e.run.check
    verdict = "PASS" if check.passed else "FAIL"
    met = {None: "no expectation", True: "outcome as declared",
           False: "outcome NOT as declared"}[e.summary.expectation_met]
    gains = parameter_text(r, labels=("K", "G")) or "-"
    head = (f'<span class="n">{html.escape(e.name)}</span>'
            f'<span class="s">{r.status} at {r.end_time:g} s</span>'
            f'<span class="{verdict}">{verdict}</span><span class="m">{met}</span>'
            f'<span class="g">{html.escape(gains)}</span>'
            f'<span class="w">{r.wall_time:.1f} s</span>'
            f'<a href="{html.escape(e.toml)}">TOML</a>')
    rows = "".join(
        f"<tr><td>{s.signal}</td><td>{s.max_abs:.3e}</td><td>{s.max_rel:.3e}</td>"
        f"<td>{s.tol:.2e}</td><td>{s.band_outliers}</td>{_verdict_cell(s.passed)}</tr>"
        for s in check.signals)
    problems = "".join(f'<li class="FAIL">{html.escape(p)}</li>' for p in check.problems)
    overlay = (f' <a href="img/{html.escape(e.name)}_check.png">Overlay figure</a> (trace, '
               "reference, difference)." if e.run.overlay else "")
    return (f'<details id="run-{e.name}"><summary>{head}</summary>'
            f"<p>{html.escape(e.scenario.title)} It ended with {html.escape(status_text(e))}."
            f"{overlay} The run took {r.wall_time:.2f} s wall "
            f"time; its job (run, check, figures) {e.run.wall:.1f} s wall, {e.run.cpu:.1f} s "
            "CPU.</p>"
            "<table><tr><th>signal</th><th>max abs error</th><th>max rel error (of range)</th>"
            f"<th>tolerance</th><th>band outliers</th><th>result</th></tr>{rows}</table>"
            f"<ul>{problems}</ul></details>")


def _verdict_cell(passed: bool) -> str:
    word = "PASS" if passed else "FAIL"
    return f'<td class="{word}">{word}</td>'


def gaps(ref: np.ndarray, ct: np.ndarray | None) -> dict[str, tuple[float, float]]:
    """``{signal: (max |sampled - continuous|, that relative to the sampled range)}`` of two
    references of one scenario (on the rows both have); empty without a continuous one."""
    if ct is None:
        return {}
    n = min(len(ref), len(ct))
    found = {}
    for s in ref.dtype.names[1:]:
        if s in ct.dtype.names and s != "contact":
            gap = float(np.max(np.abs(ref[s][:n] - ct[s][:n])))
            found[s] = (gap, gap / (float(np.ptp(ref[s][:n])) or 1.0))
    return found


def gap_section(entries: Sequence[ScenarioEntry]) -> Section:
    """Sampled-data loop vs continuous loop, from the two references of each scenario."""
    lines = []
    for e in entries:
        if not e.run.gaps:
            continue
        head = ", ".join(f"{s}: {rel:.2g}" for s, (_, rel) in e.run.gaps.items()
                         if s in ("y", "e"))
        cells = "".join(f"<tr><td>{s}</td><td>{a:.3e}</td><td>{rel:.3e}</td></tr>"
                        for s, (a, rel) in e.run.gaps.items())
        lines.append(f'<details class="gap"><summary><span class="n">{html.escape(e.name)}'
                     f"</span><span>largest gap relative to the range: {head}</span></summary>"
                     "<table><tr><th>signal</th><th>max |sampled - continuous|</th>"
                     f"<th>relative to range</th></tr>{cells}</table></details>")
    text = (
        "<p><b>What it shows.</b> The largest difference between the sampled-data loop (the "
        "co-simulation: the voltage held over each communication step) and the continuous loop "
        "(the paper's Simulink models) of the same design, from the two references, relative to "
        "each signal's range. Open a line for every signal.</p>"
        f"<p><b>What it means.</b> {_gap_meaning(entries)}</p>")
    return Section("gap", "Sampled-data co-simulation vs the continuous design",
                   text + "".join(lines))


def _gap_meaning(entries: Sequence[ScenarioEntry]) -> str:
    """What the gaps of y say, in numbers: small where the loop settles, large where not."""
    y_gap = {e.name: e.run.gaps["y"][1] for e in entries if "y" in e.run.gaps}
    settled = [y_gap[e.name] for e in entries if e.name in y_gap and e.run.result.complete]
    parts = []
    if settled:
        spread = (f"{min(settled):.2g} to {max(settled):.2g}" if len(settled) > 1
                  else f"{settled[0]:.2g}")
        parts.append(f"Where the loop settles, holding the voltage for one step moves y by "
                     f"{spread} of its range: the sampled loop is a close approximation of the "
                     "continuous design.")
    apart = [f"{html.escape(name)} ({gap:.2g})" for name, gap in y_gap.items() if gap > 0.1]
    if apart:
        parts.append("Where the loop is unstable the two part ways, by a tenth of the range or "
                     f"more: {', '.join(apart)}; the time such a run ends (e.g. at the magnet "
                     "face) depends on the step, see its figures.")
    return " ".join(parts) or "No scenario has both references."


def sections_html(sections: Sequence[Section]) -> str:
    """The table of contents and every section."""
    def entry(anchor: str, title: str, parts=()) -> str:
        sub = "".join(entry(*part) for part in parts)
        return (f'<li><a href="#{anchor}">{html.escape(title, quote=False)}</a>'
                + (f"<ul>{sub}</ul>" if sub else "") + "</li>")

    toc = "".join(entry(s.anchor, s.title, s.parts) for s in sections)
    return f"<nav><h2>Contents</h2><ol>{toc}</ol></nav>" + "".join(
        f'<h2 id="{s.anchor}">{html.escape(s.title, quote=False)}</h2>{s.body}' for s in sections)
