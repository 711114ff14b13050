"""The report's Studies section: full results of a real (tiny) sweep when the sweep folder has
them, a coarse run of the report's own otherwise, said so; the claims table; --no-studies."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.paper.report import Report, write_report
from harness.paper.study_page import COARSE_POINTS, StudyPlan
from harness.sweep.claims import CLAIMS
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.spec import load_spec
from harness.sweep.studies import coarse_spec

pytestmark = pytest.mark.slow  # report with coarse studies, a screenshot: .ci/run runs them

VERDICTS = ("supported", "partly supported", "not supported", "not evaluated",
            "not decided (coarse grid)")


@pytest.fixture(scope="module")
def studies_report(built_fmus, tmp_path_factory):
    """A report of one scenario and two studies: observer poles from a tiny real sweep in the
    sweep folder, Monte Carlo (no results there) from the report's coarse run."""
    base = tmp_path_factory.mktemp("studies")
    sweep_dir = base / "sweep"
    tiny = coarse_spec(load_spec("observer_poles"), max_points=2)
    run_sweep(tiny, sweep_dir / "observer_poles",
              options=SweepOptions(workers=0, fmu_paths=built_fmus, progress=False))
    plan = StudyPlan(sweep_dir=sweep_dir, max_points=2, keys=("observer_poles", "monte_carlo"))
    lines = []
    report = write_report(base / "r", fmu_paths=built_fmus, names=["linear_lqr"], workers=2,
                          studies=plan, progress=lines.append)
    return report, report.path.read_text(), lines, sweep_dir


def _part(page: str, key: str, report=None) -> str:
    """Study ``key``'s own page."""
    del page
    return (report.path.parent / f"study-{key}.html").read_text()


def test_a_study_with_results_in_the_sweep_folder_shows_them(studies_report):
    report, page, _, sweep_dir = studies_report
    part = _part(page, "observer_poles", report)
    assert "Full results of <code>mbss sweep</code>" in part and str(sweep_dir) in part
    assert "coarse" not in part.lower()
    images = re.findall(r'src="([^"]+)"', part)
    assert images == ["img/studies/observer_poles/observer_poles.png"]
    assert (report.path.parent / images[0]).stat().st_size > 1000
    assert re.search(r"<td>observer poles \|q\| = [^<]+</td><td>recovers", part)
    assert 'href="studies/observer_poles/observer_poles/results.csv"' in part
    run = {r.key: r for r in report.studies}["observer_poles"]
    assert not run.coarse and run.root == sweep_dir


def test_a_study_without_results_is_a_coarse_run_that_says_so(studies_report):
    report, page, lines, _ = studies_report
    part = _part(page, "monte_carlo", report)
    assert "<b>Coarse run</b> made by this report (at most about 2 points per spec)" in part
    assert "The full study is one command per spec away" in part
    for name in ("monte_carlo_state_feedback", "monte_carlo_lqr", "monte_carlo_observer"):
        assert f"<code>mbss sweep {name}</code>" in part
        assert (report.path.parent / "studies" / "monte_carlo" / name / "results.csv").is_file()
    # two draws per design: a histogram only for a design with a suspended draw, or none
    assert re.findall(r'src="([^"]+)"', part) in ([], ["img/studies/monte_carlo/monte_carlo.png"])
    assert "1 of 2 studies are from a <b>coarse run</b>" in page
    assert "The verdicts rest on coarse runs where the studies say so" in page
    assert any(re.match(r"\[\d/4\] study monte_carlo: coarse run", line) for line in lines)
    assert any(re.match(r"\[\d/4\] study observer_poles: full results", line) for line in lines)


def test_the_claims_table_has_a_verdict_per_claim(studies_report):
    _, page, _, _ = studies_report
    table = page.split('<table class="claims">')[1].split("</table>")[0]
    for key, where, claim in CLAIMS:
        row = re.search(rf'<tr id="claim-{key}"><td>{where}</td><td>"([^<]*)"</td>'
                        r'<td class="v">([^<]+)</td><td>([^<]+)</td></tr>', table)
        assert row and row[2] in VERDICTS and row[3], key
        assert row[1] == claim.replace("'", "&#x27;")
    # the LQR claim needs the Monte Carlo results, which the coarse run made
    lqr = re.search(r'id="claim-lqr">.*?class="v">([^<]+)<', table)[1]
    assert lqr != "not evaluated"
    toc = page.split("<nav>")[1].split("</nav>")[0]
    for anchor in ("studies", "study-observer_poles", "study-monte_carlo", "claims"):
        assert f'href="#{anchor}"' in toc


def test_without_studies_the_section_is_left_out(built_fmus, tmp_path):
    page = write_report(tmp_path / "r", fmu_paths=built_fmus,
                        names=["linear_lqr"]).path.read_text()
    assert 'id="studies"' not in page and 'id="claims"' not in page


def test_cli_report_studies_options(monkeypatch, tmp_path, capsys):
    """--no-studies passes no plan; by default the plan reads out/sweep; --sweep-dir DIR."""
    seen = []

    def fake(out_dir, **kwargs):
        seen.append(kwargs["studies"])
        return Report(Path(out_dir) / "index.html", ())

    monkeypatch.setattr("harness.paper.report.write_report", fake)
    monkeypatch.setattr("harness.commands.fmu_folder", lambda args, names: None)
    out = str(tmp_path / "r")
    assert main(["report", "-o", out]) == 0
    assert main(["report", "-o", out, "--sweep-dir", str(tmp_path / "s")]) == 0
    assert main(["report", "-o", out, "--no-studies"]) == 0
    assert seen == [StudyPlan(Path("out/sweep"), COARSE_POINTS),
                    StudyPlan(tmp_path / "s", COARSE_POINTS), None]


def _chromium() -> str | None:
    return next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)


@pytest.mark.skipif(_chromium() is None, reason="no chromium installed (apt-get install chromium)")
def test_the_page_with_studies_renders_in_headless_chromium(studies_report, tmp_path):
    from PIL import Image

    report = studies_report[0]
    shot = tmp_path / "page.png"
    proc = subprocess.run(
        [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--hide-scrollbars",
         "--window-size=1280,2400", f"--screenshot={shot}",
         report.path.as_uri()],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    pixels = np.asarray(Image.open(shot).convert("L"))
    assert pixels.shape == (2400, 1280)
    assert (pixels < 128).mean() > 0.01 and pixels.std() > 20
