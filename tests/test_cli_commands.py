"""mbss check / paper / report in-process: output, exit codes, bad usage."""

from __future__ import annotations

import json

import pytest

from harness.cli import main


@pytest.fixture
def fmus_env(monkeypatch, fmu_dir):
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))


def test_check_prints_the_table_and_writes_overlays(fmus_env, tmp_path, capsys):
    code = main(["check", "linear_state_feedback", "-o", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "linear_state_feedback" in out and "PASS" in out and "FAIL" not in out
    assert out.splitlines()[-2] == "1 passed, 0 failed"
    assert (tmp_path / "linear_state_feedback_check.png").stat().st_size > 1000


def test_check_needs_names_or_all(fmus_env, capsys):
    assert main(["check"]) == 2
    assert "name scenarios or give --all" in capsys.readouterr().err


def test_check_unknown_scenario_is_a_usage_error(fmus_env, capsys):
    assert main(["check", "linear_state_fedback"]) == 2
    err = capsys.readouterr().err
    assert "linear_state_fedback: unknown scenario" in err and "linear_state_feedback" in err


@pytest.mark.parametrize("fmt", ["markdown", "json"])
def test_paper_formats(capsys, fmt):
    assert main(["paper", "--format", fmt]) == 0
    out = capsys.readouterr().out
    if fmt == "json":
        rows = json.loads(out)
        assert {r["verdict"] for r in rows} >= {"typo", "dropped scale factor", "match"}
    else:
        assert any("| verdict |" in line for line in out.splitlines()[:5])
        assert "dropped scale factor" in out


def test_paper_bad_format_is_a_usage_error(capsys):
    assert main(["paper", "--format", "xml"]) == 2
    assert "invalid choice: 'xml'" in capsys.readouterr().err


def test_ssp_writes_a_package_libcosim_loads(fmus_env, tmp_path, capsys):
    from libcosimpy.CosimExecution import CosimExecution

    target = tmp_path / "linear_lqr.ssp"
    assert main(["ssp", "linear_lqr", "-o", str(target)]) == 0
    assert f"wrote {target}" in capsys.readouterr().out
    ex = CosimExecution.from_ssp_file(ssp_path=str(target), step_size=1_000_000)
    assert ex.simulate_until(target_time=10_000_000)


def test_ssp_all_writes_the_six_paper_scenarios(fmus_env, tmp_path, capsys):
    assert main(["ssp", "--all", "-o", str(tmp_path)]) == 0
    assert len(sorted(tmp_path.glob("*.ssp"))) == 6


@pytest.mark.parametrize("argv, match", [
    (["ssp", "-o", "x.ssp"], "name one scenario"),
    (["ssp", "linear_lqr", "-o", "x.zip"], "ending in .ssp"),
    (["ssp", "nope", "-o", "x.ssp"], "nope: unknown scenario"),
])
def test_ssp_bad_usage(fmus_env, capsys, argv, match):
    assert main(argv) == 2
    assert match in capsys.readouterr().err


def test_report_command_writes_the_page_and_exits_on_its_checks(fmus_env, tmp_path, capsys):
    assert main(["report", "-o", str(tmp_path)]) == 0
    assert f"wrote {tmp_path / 'index.html'}" in capsys.readouterr().out
    from harness.scenario import scenario_names

    n = len(scenario_names())
    assert f"{n} of {n} scenarios pass" in (tmp_path / "index.html").read_text()
