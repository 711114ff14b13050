"""A scenario of one's own: its reference generated into a folder of one's choice, and checked
against it (passes; fails when the reference, the file or the overrides do not match)."""

from __future__ import annotations

import re

import pytest

from harness.cli import main
from harness.scenario import load_scenario
from reference.generate import main as generate
from reference.opt import read_opt


@pytest.fixture
def mine(tmp_path):
    """my.toml: the linear state feedback for 1 s (a fast reference), outside the package."""
    text = load_scenario("linear_state_feedback").path.read_text()
    text = text.replace("stop_time = 50.0", "stop_time = 1.0").replace("atol = 1e-06", "atol = 1")
    path = tmp_path / "my.toml"
    path.write_text(text)
    return path


@pytest.fixture
def fmus_env(monkeypatch, fmu_dir):
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))


def test_a_user_scenario_is_generated_and_checked(fmus_env, mine, tmp_path, capsys):
    refs = tmp_path / "refs"
    assert generate([str(mine), "--out", str(refs)]) == 0
    assert sorted(p.name for p in refs.iterdir()) == ["my_ct.csv", "my_ref.csv", "my_ref.opt"]
    assert "Overrides" not in read_opt(refs / "my_ref.opt")
    capsys.readouterr()
    assert main(["check", str(mine), "--references", str(refs)]) == 0
    out = capsys.readouterr().out
    assert "1 passed, 0 failed" in out


def test_a_wrong_reference_fails(fmus_env, mine, tmp_path, capsys):
    refs = tmp_path / "refs"
    assert generate([str(mine), "--out", str(refs)]) == 0
    csv = refs / "my_ref.csv"
    lines = csv.read_text().splitlines()
    cells = lines[500].split(",")
    cells[1] = repr(float(cells[1]) + 1e-7)  # y at one point, 1e-7 m off (tolerance ~1e-11)
    lines[500] = ",".join(cells)
    csv.write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert main(["check", str(mine), "--references", str(refs)]) == 1
    out = capsys.readouterr().out
    failing = [line.split()[1] for line in out.splitlines() if line.endswith("FAIL")]
    assert failing == ["y"], out


def test_a_changed_scenario_file_makes_its_reference_stale(fmus_env, mine, tmp_path, capsys):
    refs = tmp_path / "refs"
    assert generate([str(mine), "--out", str(refs)]) == 0
    mine.write_text(mine.read_text().replace("p1 = -5.0", "p1 = -6.0"))
    capsys.readouterr()
    assert main(["check", str(mine), "--references", str(refs)]) == 1
    assert "my: the reference is stale" in capsys.readouterr().out


def test_no_reference_in_the_folder_is_exit_2_and_says_how_to_make_one(fmus_env, mine,
                                                                       tmp_path, capsys):
    assert main(["check", str(mine), "--references", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert re.match(r"mbss: error: my: no reference in (\S+)none \(expected my_ref\.csv and "
                    r"my_ref\.opt\); make one with python -m reference\.generate \S+my\.toml "
                    r"--out \1none and check with mbss check \S+my\.toml --references \1none$",
                    err)
    assert main(["check", str(mine)]) == 2  # the package's folder has none for a file of one's own
    assert "python -m reference.generate" in capsys.readouterr().err


def test_overrides_need_a_reference_with_the_same_ones(fmus_env, mine, tmp_path, capsys):
    refs = tmp_path / "refs"
    assert generate([str(mine), "--set", "controller.p1=-3", "--out", str(refs)]) == 0
    assert read_opt(refs / "my_ref.opt")["Overrides"] == "controller.p1=-3.0"
    capsys.readouterr()
    assert main(["check", str(mine), "--set", "controller.p1=-3", "--references",
                 str(refs)]) == 0
    capsys.readouterr()
    assert main(["check", str(mine), "--references", str(refs)]) == 1
    assert ("overrides: the run set none, the reference was generated with controller.p1=-3.0"
            in capsys.readouterr().out)
    assert main(["check", str(mine), "--set", "controller.p1=-4", "--references",
                 str(refs)]) == 1
    out = capsys.readouterr().out
    assert "overrides: the run set controller.p1=-4.0" in out and "FAIL" in out


def test_generate_with_set_needs_an_output_folder(capsys):
    assert generate(["linear_lqr", "--set", "controller.Q1=4"]) == 2
    assert "--set: give --out DIR" in capsys.readouterr().err
    assert generate(["linear_lqr", "--set", "Q1=4", "--out", "x"]) == 2
