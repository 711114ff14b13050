"""The HTML reproduction report."""

from __future__ import annotations

import re

from harness.paper.report import write_report


def test_report_has_numbers_figures_checks_and_gap(built_fmus, tmp_path):
    report = write_report(tmp_path / "report", fmu_paths=built_fmus,
                          names=["linear_state_feedback", "nonlinear_lqr"])
    path, page = report.path, report.path.read_text()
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
