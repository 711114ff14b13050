"""mbss check / paper / report in-process: output, exit codes, bad usage."""

from __future__ import annotations

import json
import re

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


@pytest.mark.slow
def test_report_command_writes_the_page_and_exits_on_its_checks(fmus_env, tmp_path, capsys):
    assert main(["report", "-o", str(tmp_path)]) == 0
    assert f"wrote {tmp_path / 'index.html'}" in capsys.readouterr().out
    from harness.scenario import scenario_names

    n = len(scenario_names())
    assert f"{n} of {n} scenarios pass" in (tmp_path / "index.html").read_text()


# -- bad input: a typed error, exit code 2 and one line on stderr ------------------------------

def one_error_line(capsys) -> str:
    """The single stderr line of a failed command, without its ``mbss: error: `` prefix."""
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("mbss: error: "), err
    return err.removeprefix("mbss: error: ").strip()


def broken_references(tmp_path, monkeypatch, name: str, kind: str, edit) -> None:
    """Point harness.check at a copy of the references in which ``<name>_<kind>`` is edited."""
    import harness.check

    for path in harness.check.REFERENCE_DIR.glob(f"{name}_*"):
        (tmp_path / path.name).write_bytes(path.read_bytes())
    target = tmp_path / f"{name}_{kind}"
    target.write_text(edit(target.read_text()))
    monkeypatch.setattr(harness.check, "REFERENCE_DIR", tmp_path)


def test_check_without_a_reference_is_exit_2(fmus_env, tmp_path, capsys):
    from harness.scenario import load_scenario

    orphan = tmp_path / "orphan.toml"  # a valid scenario that has no reference files
    orphan.write_bytes(load_scenario("linear_lqr").path.read_bytes())
    assert main(["check", str(orphan), "-o", str(tmp_path / "figs")]) == 2
    # a file of one's own: its reference is made with --out and read with --references
    assert re.match(r"orphan: no reference in .*reference \(expected orphan_ref\.csv and "
                    r"orphan_ref\.opt\); make one with python -m reference\.generate "
                    r".*orphan\.toml --out DIR and check with mbss check .*orphan\.toml "
                    r"--references DIR$", one_error_line(capsys))
    assert not (tmp_path / "figs").exists()  # nothing was simulated


@pytest.mark.parametrize("kind, edit, pattern", [
    ("ref.opt", lambda t: t.replace("Signals, ", "Signals "),
     r".*linear_lqr_ref\.opt:\d+: expected 'Key, value', got 'Signals y v i e'$"),
    ("ref.opt", lambda t: t.replace("Status, ok", "Status, completed"),
     r".*linear_lqr_ref\.opt: Status 'completed' is not one of ok, bound, contact; regenerate"),
    ("ref.csv", lambda t: t[: len(t) // 2],
     r".*linear_lqr_ref\.csv: not a reference CSV \(could not convert string to float"),
    ("ref.csv", lambda t: t.replace('"e"', '"u"', 1),
     r".*linear_lqr_ref\.csv: expected the columns time, y, v, i, e and 5001 rows of its "
     r"sidecar, got time, y, v, i, u and 5001 rows"),
], ids=["opt_bad_line", "opt_old_status", "csv_cut", "csv_renamed_column"])
def test_check_with_a_broken_reference_is_exit_2(fmus_env, tmp_path, monkeypatch, capsys,
                                                 kind, edit, pattern):
    broken_references(tmp_path, monkeypatch, "linear_lqr", kind, edit)
    assert main(["check", "linear_lqr", "-o", str(tmp_path / "figs")]) == 2
    assert re.match(pattern, one_error_line(capsys))


def test_check_unknown_scenario_is_one_line(fmus_env, capsys):
    assert main(["check", "--all", "linear_lqr"]) == 2
    assert one_error_line(capsys) == "mbss check: name scenarios or give --all (not both)"
    assert main(["check", "nonexistent"]) == 2
    assert one_error_line(capsys).startswith("nonexistent: unknown scenario (known: linear_lqr")


def test_run_into_an_unwritable_place_is_exit_2(fmus_env, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    assert main(["run", "linear_lqr", "--stop", "0.01", "-o", str(blocker / "out")]) == 2
    # refused before the run (harness/paths.py), not after it when the trace is written
    assert one_error_line(capsys) == f"-o {blocker / 'out'}: {blocker} is a file; expected a folder"
