"""The report as a reader meets it: pages that link each other, figures that can be read,
sentences with numbers in them, from the coarse studies a report runs by itself."""

from __future__ import annotations

import html
import re
from pathlib import Path

import pytest
from figaudit import audited

from harness.paper.report import write_report
from harness.paper.study_page import StudyPlan
from harness.sweep.claims import UNDECIDED
from harness.sweep.spec import load_spec
from harness.sweep.studies import STUDIES

pytestmark = pytest.mark.slow  # a whole coarse report


NAMES = ["linear_lqr", "nonlinear_observer", "nonlinear_lqr_keep_gap", "servo_keep_gap"]
NOT_A_NUMBER = re.compile(r"(?<![\w.])(nan|inf|n/a)(?![\w])", re.IGNORECASE)


@pytest.fixture(scope="module")
def coarse_report(built_fmus, tmp_path_factory):
    """A report of four scenarios and every study from its own coarse run, made in this
    process (workers=1) so that every figure it draws is audited."""
    base = tmp_path_factory.mktemp("pages")
    with audited() as found:
        report = write_report(base / "r", fmu_paths=built_fmus, names=NAMES, workers=1,
                              studies=StudyPlan(sweep_dir=base / "no-sweep"))
    return report, found


def _text(page: str) -> str:
    """The page's words: tags and the folded TOML text removed, entities decoded."""
    page = re.sub(r"<(style|script)[^>]*>.*?</\1>", " ", page, flags=re.S)
    return html.unescape(re.sub(r"<[^>]+>", " ", page))


def test_every_figure_of_the_report_is_readable(coarse_report):
    """Each PNG (Figs. 8-19 and every study's) passes harness.paper.figcheck at the page's
    width: text >= 8 pt as shown, no overlapping tick labels, no empty axes, no legend over a
    panel."""
    report, found = coarse_report
    names = [name for name, _ in found]
    assert any(n.startswith("fig16_") for n in names) and "sampling_period.png" in names
    assert [(name, problems) for name, problems in found if problems] == []
    shown = {Path(src).name for page in report.pages
             for src in re.findall(r'<img src="([^"]+)"', page.read_text())}
    assert shown <= set(names)  # every figure on a page was audited


def test_no_sentence_of_any_page_says_nan_inf_or_na(coarse_report):
    report, _ = coarse_report
    assert len(report.pages) >= 2 + len(STUDIES)
    for page in report.pages:
        for sentence in re.split(r"(?<=[.;:])\s+", _text(page.read_text())):
            assert not NOT_A_NUMBER.search(sentence), (page.name, sentence.strip()[:200])


def test_every_internal_link_of_every_page_resolves(coarse_report):
    """Every href and src is relative, names a file in the output folder, and its #anchor an
    id of that page."""
    report, _ = coarse_report
    out = report.path.parent
    ids = {p.name: set(re.findall(r'\bid="([^"]+)"', p.read_text())) for p in report.pages}
    followed = 0
    for page in report.pages:
        for link in re.findall(r'(?:href|src)="([^"]+)"', page.read_text()):
            assert not re.match(r"[a-z]+:|/", link), (page.name, link)
            target, _, anchor = html.unescape(link).partition("#")
            target = target or page.name
            assert (out / target).is_file(), (page.name, link)
            if anchor:
                assert anchor in ids[target], (page.name, link)
            followed += 1
    assert followed > 50


def test_the_index_has_the_verdicts_and_a_link_to_every_page(coarse_report):
    report, _ = coarse_report
    index = report.path.read_text()
    for page in report.pages:
        if page.name != "index.html":
            assert f'href="{page.name}"' in index, page.name
    assert f"{len(NAMES)} of {len(NAMES)} scenarios pass" in index
    for group in ("paper", "operating_points", "servo"):
        assert (report.path.parent / f"scenarios-{group}.html").is_file()
    claims = index.split('<table class="claims">')[1].split("</table>")[0]
    verdicts = re.findall(r'<td class="v">([^<]+)</td>', claims)
    assert len(verdicts) == 4
    # the coarse studies cannot decide the comparisons of fractions and ranges: said so
    by_key = dict(re.findall(r'<tr id="claim-(\w+)">.*?<td class="v">([^<]+)</td>', claims))
    assert by_key["lqr"] == by_key["smallest"] == UNDECIDED


def test_each_study_page_links_its_results_and_says_what_the_full_study_costs(coarse_report):
    report, _ = coarse_report
    out = report.path.parent
    for key, study in STUDIES.items():
        page = (out / f"study-{key}.html").read_text()
        for name in study.specs:
            link = f"studies/{key}/{name}/results.csv"
            assert f'href="{link}"' in page and (out / link).stat().st_size > 100
        cost = re.search(r"\((\d+) points, about ([\d.e+]+) worker minutes at the ([\d.e+-]+) s "
                         r"per point this coarse run took\)", page)
        assert cost, key
        assert int(cost[1]) == sum(load_spec(n).n_points for n in study.specs)


def test_no_recoverable_range_is_negative_or_past_the_magnet(coarse_report):
    """The issue's '-63 mm (-315 % of y_op)': a range is never negative, the side toward the
    magnet never longer than y_op - y_min."""
    report, _ = coarse_report
    out = report.path.parent
    for key in ("region_of_attraction", "operating_gap", "observer_poles"):
        text = _text((out / f"study-{key}.html").read_text())
        assert not re.search(r"-\d[\d.]*\s*mm", text.replace("y_op = ", "")), key
    index = _text(report.path.read_text())
    assert not re.search(r"-\d[\d.]* mm \(-\d+% of y_op\)", index)


def test_the_figure_rules_have_teeth():
    """Each rule of harness.paper.figcheck catches the fault it names (the issue's figures:
    log ticks '3x10^0 4x10^0' overlapping, 7 pt legends over the data, an empty panel, a
    legend wider than its figure)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from harness.paper.figcheck import figure_problems

    fig = Figure(figsize=(12, 4))
    FigureCanvasAgg(fig)
    log, _, empty = fig.subplots(1, 3)
    log.plot([2.5, 40], [55, 99], label="data")
    log.set(xscale="log", yscale="log", title="log")
    log.legend(fontsize=7)
    empty.set_title("empty")
    fig.axes[1].plot([0, 1], [0, 1])
    labels = [f"a very long legend label, number {k} of six, {'wide ' * 4}" for k in range(6)]
    fig.legend([Line2D([], [], label=label) for label in labels], labels, ncols=6,
               loc="lower center")
    problems = "\n".join(figure_problems(fig, dpi=90))
    assert "text 'data' is 6.5 pt as shown (< 8 pt)" in problems
    assert "axes 'log': x tick labels" in problems and "overlap" in problems
    assert "axes 'empty' is empty" in problems
    assert "a legend lies over the plotting area of axes 'log'" in problems
    assert "is cut off at the figure's edge" in problems
