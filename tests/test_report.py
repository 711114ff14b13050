"""The HTML reproduction report."""

from __future__ import annotations

import re

import numpy as np

from harness.paper.report import write_report


def _pages(report) -> str:
    """Every page of the report, one after the other."""
    return "".join(p.read_text() for p in report.pages)


def test_report_has_numbers_figures_checks_and_gap(built_fmus, tmp_path):
    report = write_report(tmp_path / "report", fmu_paths=built_fmus,
                          names=["linear_state_feedback", "nonlinear_lqr"])
    path, page = report.path, _pages(report)
    assert report.passed and len(report.runs) == 2
    for heading in ("The paper's printed numbers", "Figs. 8-19 regenerated",
                    "independent reference", "continuous design"):
        assert heading in page
    for verdict in ("typo", "dropped scale factor", "not an equilibrium", "rounding", "match"):
        assert f"<td>{verdict}</td>" in page
    images = re.findall(r'(?:src|href)="(img/[^"]+)"', page)
    assert "img/fig08_linear_state_feedback_output.png" in images
    assert "img/fig19_nonlinear_lqr_states.png" in images
    for image in images:
        assert (path.parent / image).stat().st_size > 1000, image
    assert "2 of 2 scenarios pass" in page
    assert "status bound" in page  # nonlinear LQR drifts away: its honest outcome


# -- a page a reader can follow ------------------------------------------------------------------

import hashlib  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from harness.check import REFERENCE_DIR, run_and_check  # noqa: E402
from harness.scenario import load_scenario  # noqa: E402
from reference.opt import read_opt  # noqa: E402

pytestmark = pytest.mark.slow  # report pages (full runs) and a screenshot: .ci/run runs them

ROOT = Path(__file__).resolve().parents[1]
#: The folders the package ships (pyproject's packages); the page may name files in them only.
SHIPPED = ("harness", "reference", "fmu_src")
NAMES = ["nonlinear_observer", "linear_observer"]


@pytest.fixture(scope="module")
def observer_report(built_fmus, tmp_path_factory):
    lines = []
    report = write_report(tmp_path_factory.mktemp("report") / "r", fmu_paths=built_fmus,
                          names=NAMES, workers=2, progress=lines.append)
    return report, _pages(report), lines


def test_report_has_contents_and_every_section_says_what_it_shows_and_means(observer_report):
    report, page, _ = observer_report
    index = report.path.read_text()
    listed = index.split('id="pages"')[1].split("</ol>")[0]
    pages = re.findall(r'<li><a href="([\w-]+\.html)">', listed)
    assert pages == ["numbers.html", "figures.html", "scenarios-paper.html"]
    assert [p.name for p in report.pages] == ["index.html", *pages]
    figures = (report.path.parent / "figures.html").read_text()
    toc = figures.split("<nav>")[1].split("</nav>")[0]
    anchors = re.findall(r'<li><a href="#([\w-]+)">', toc)
    assert anchors == ["figures", "fig-linear_observer", "fig-nonlinear_observer"]
    for anchor in anchors:
        assert f'id="{anchor}"' in figures
    for anchor in ("numbers", "figures", "scenarios", "gap"):
        section = page.split(f'<h2 id="{anchor}">')[1].split("<h2 ")[0]
        assert "<b>What it shows.</b>" in section and "<b>What it means.</b>" in section, anchor


def test_one_line_per_scenario_with_its_gains_and_toml(observer_report):
    report, page, _ = observer_report
    for name in NAMES:
        line = re.search(rf'<details id="run-{name}"><summary>(.*?)</summary>', page)[1]
        assert "PASS" in line and re.search(r"(ok|contact|bound) at [\d.]+ s<", line)
        link = re.search(r'<a href="(scenarios/[\w.]+)">TOML</a>', line)[1]
        copied = report.path.parent / link
        assert copied.read_bytes() == load_scenario(name).path.read_bytes()
    line = re.search(r'<details id="run-linear_observer"><summary>(.*?)</summary>', page)[1]
    assert "K = (4268.07, 242.601, -281.667)" in line and "G = (-33.8, -605.73" in line
    # the per-signal detail is folded into the line's <details>, not a table of its own
    detail = page.split('<details id="run-linear_observer">')[1].split("</details>")[0]
    signals = read_opt(REFERENCE_DIR / "linear_observer_ref.opt")["Signals"]
    assert [row.split("</td>")[0] for row in detail.split("<tr><td>")[1:]] == signals


def test_the_observer_runs_contact_is_explained(observer_report):
    _, page, _ = observer_report
    figures = page.split('<h3 id="fig-nonlinear_observer">')[1].split("<h3 ")[0]
    assert "status contact at t = 2.651 s (the ball reached the magnet face)" in figures
    assert "region of attraction" in figures  # the reason, from the scenario
    assert '<a href="numbers.html#row-nl_observer">nl_observer</a>' in figures
    assert 'id="row-nl_observer"' in page


def test_the_page_names_no_file_the_package_does_not_ship(observer_report):
    report, page, _ = observer_report
    assert "ERRATA" not in page and "README" not in page
    for link in re.findall(r'(?:src|href)="([^"#][^"]*)"', page):
        assert (report.path.parent / link.partition("#")[0]).is_file(), link
    for code in re.findall(r"<code>([^<]+)</code>", page):
        if "/" in code:
            assert code.split("/")[0] in SHIPPED and (ROOT / code).is_file(), code


def test_the_report_says_how_it_was_made(observer_report):
    report, page, lines = observer_report
    made = re.search(r'<p class="made">(.*?)</p>', report.path.read_text())[1]
    assert re.search(r"mbss \S+", made) and re.search(r"on \d{4}-\d\d-\d\d \d\d:\d\d UTC", made)
    assert "cores)" in made and re.search(r"in \d+\.\d s wall time, \d+\.\d s CPU time", made)
    for name in NAMES:  # the wall time of each run
        assert re.search(rf'id="run-{name}">.*?The run took \d+\.\d\d s wall time', page)
    # one progress line per job: the paper table and each scenario
    assert len(lines) == 1 + len(NAMES)
    assert any(re.match(r"\[\d/3\] nonlinear_observer: contact at t = 2\.651 s, check PASS",
                        line) for line in lines), lines


def test_parallel_jobs_give_the_same_check_numbers(observer_report, built_fmus):
    report, _, _ = observer_report
    alone = run_and_check(NAMES, fmu_paths=built_fmus, workers=1)
    for mine, theirs in zip(report.runs, alone, strict=True):
        assert mine.check == theirs.check
        assert hashlib.sha256(mine.result.array.tobytes()).hexdigest() == \
            hashlib.sha256(theirs.result.array.tobytes()).hexdigest()


def _chromium() -> str | None:
    return next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)


@pytest.mark.skipif(_chromium() is None, reason="no chromium installed (apt-get install chromium)")
def test_the_page_renders_in_headless_chromium(observer_report, tmp_path):
    from PIL import Image

    report, _, _ = observer_report
    shot = tmp_path / "page.png"
    proc = subprocess.run(
        [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--hide-scrollbars",
         "--window-size=1280,2400", f"--screenshot={shot}", report.path.as_uri()],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    image = Image.open(shot).convert("L")
    assert image.size == (1280, 2400)
    pixels = np.asarray(image)
    # text, tables and figures: far from a blank page
    assert (pixels < 128).mean() > 0.01 and pixels.std() > 20
