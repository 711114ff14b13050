"""Limits checked before work starts (harness/limits.py): a refusal in one line naming the
number, the limit and how to raise it; nothing run, nothing written."""

from __future__ import annotations

import re

import pytest
from fmpy.util import read_csv

from harness.cli import main
from harness.errors import LimitError
from harness.limits import MAX_POINTS, MAX_ROWS, check_points, check_rows, limit
from harness.sweep.spec import parse_spec

BASE = {"sweep": {"scenario": "linear_state_feedback", "stop_time": 0.05}}


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("stop, rows", [("2e5", "200,000,001"), ("1e12", "1,000,000,000,000,001")])
def test_a_run_of_too_many_rows_is_refused_before_it_starts(stop, rows, tmp_path, fmu_dir,
                                                            capsys):
    out = tmp_path / "o"
    code = main(["run", "linear_state_feedback", "--stop", stop, "-o", str(out),
                 "--fmu-dir", str(fmu_dir)])
    line = _one_line(capsys)
    assert code == 2
    assert f"{rows} rows" in line and f"limit of {MAX_ROWS:,} rows" in line
    assert "MBSS_MAX_ROWS=N" in line and re.search(r" [0-9.e+]+ [GT]B of memory", line)
    assert not out.exists()


def test_the_row_limit_follows_its_environment_variable(tmp_path, fmu_dir, capsys, monkeypatch):
    argv = ["run", "linear_state_feedback", "--stop", "0.01", "-o", str(tmp_path / "o"),
            "--fmu-dir", str(fmu_dir)]
    monkeypatch.setenv("MBSS_MAX_ROWS", "10")  # 0.01 s at 1 ms is 11 rows
    assert main(argv) == 2
    assert "11 rows" in _one_line(capsys)
    monkeypatch.setenv("MBSS_MAX_ROWS", "11")
    assert main(argv) in (0, 1)  # it runs (its [expect] is about 50 s, not met at 0.01 s)
    capsys.readouterr()
    (trace,) = (tmp_path / "o").glob("*.csv")
    assert len(read_csv(trace)) == 11
    for bad in ["0", "-5", "many", "1.5"]:
        monkeypatch.setenv("MBSS_MAX_ROWS", bad)
        assert main(argv) == 2
        assert f"MBSS_MAX_ROWS={bad!r}: expected a whole number > 0" in _one_line(capsys)


def test_check_rows_and_points_accept_the_limit_itself():
    check_rows("x", stop_time=1, start_time=0, step=1e-3, n_rows=MAX_ROWS, n_columns=5)
    with pytest.raises(LimitError, match=r"^x: 5,000,001 rows"):
        check_rows("x", stop_time=1, start_time=0, step=1e-3, n_rows=MAX_ROWS + 1, n_columns=5)
    check_points("s", MAX_POINTS, n_columns=3)
    with pytest.raises(LimitError, match=r"^s: 1,000,001 points exceed the limit of 1,000,000"):
        check_points("s", MAX_POINTS + 1, n_columns=3)
    assert limit("MBSS_NO_SUCH_LIMIT_SET", 7) == 7


@pytest.mark.parametrize("grid, sample, points", [
    # a product of three ranges: refused without making its billion points
    ({"plant.y_start": {"start": 0.05, "stop": 0.07, "num": 1000},
      "controller.p1": {"start": -8, "stop": -3, "num": 1000},
      "controller.p2": {"start": -12, "stop": -9, "num": 1000}}, None, "1,000,000,000"),
    ({"plant.y_start": [0.06, 0.061]}, {"n": 2_000_000, "seed": 1,
                                        "plant.M": {"uniform": [0.19, 0.21]}}, "2,000,002"),
])
def test_a_sweep_of_too_many_points_is_refused_before_it_starts(grid, sample, points, tmp_path,
                                                                fmu_dir, capsys):
    spec = tmp_path / "big.toml"
    text = '[sweep]\nscenario = "linear_state_feedback"\nstop_time = 0.05\n[grid]\n'
    for key, value in grid.items():
        rhs = (value if isinstance(value, list) else
               "{ " + ", ".join(f"{k} = {v}" for k, v in value.items()) + " }")
        text += f'"{key}" = {rhs}\n'
    if sample:
        text += (f'[sample]\nn = {sample["n"]}\nseed = 1\n'
                 '"plant.M" = { uniform = [0.19, 0.21] }\n')
    spec.write_text(text)
    out = tmp_path / "o"
    code = main(["sweep", str(spec), "-o", str(out), "--workers", "0", "--fmu-dir", str(fmu_dir)])
    line = _one_line(capsys)
    assert code == 2 and f"{points} points exceed the limit of 1,000,000 points" in line, line
    assert "--max-points N or MBSS_MAX_POINTS=N" in line
    assert not out.exists()


def test_a_range_of_more_levels_than_allowed_is_refused_while_parsing():
    data = BASE | {"grid": {"plant.y_start": {"start": 0.05, "stop": 0.07, "num": 10**12}}}
    with pytest.raises(LimitError, match=r"grid\.plant\.y_start\.num: 1,000,000,000,000 points"):
        parse_spec(data, name="huge")
    small = BASE | {"grid": {"plant.y_start": {"start": 0.05, "stop": 0.07, "num": 5}}}
    with pytest.raises(LimitError, match=r"5 points exceed the limit of 4 points"):
        parse_spec(small, name="small", max_points=4)
    assert parse_spec(small, name="small", max_points=5).n_points == 5


def test_max_points_option(tmp_path, fmu_dir, capsys):
    spec = tmp_path / "three.toml"
    spec.write_text('[sweep]\nscenario = "linear_state_feedback"\nstop_time = 0.01\n'
                    '[grid]\n"plant.y_start" = [0.059, 0.06, 0.061]\n')
    argv = ["sweep", str(spec), "-o", str(tmp_path / "o"), "--workers", "0",
            "--fmu-dir", str(fmu_dir)]
    assert main(argv + ["--max-points", "2"]) == 2
    assert "3 points exceed the limit of 2 points" in _one_line(capsys)
    assert not (tmp_path / "o").exists()
    assert main(argv + ["--max-points", "3"]) == 0
    capsys.readouterr()
    for bad in ["0", "-1", "x"]:
        assert main(argv + ["--max-points", bad]) == 2
        assert "--max-points" in _one_line(capsys)
