"""``mbss bench`` runs end to end (a smoke test: it times nothing that is asserted).

One short run (200 steps, one repeat) through the CLI, as text and as JSON: every contender
gives numbers (or is skipped because its package is missing), the contenders that reproduce a
reference agree with it, and the report names the machine, the sweep point and the start-up.
"""

from __future__ import annotations

import json

import pytest

from harness.bench.cases import BENCH_SCENARIOS
from harness.bench.contenders import Contender
from harness.bench.measure import contenders, skip_reason
from harness.cli import main

pytestmark = pytest.mark.slow  # benchmarks of every contender: .ci/run runs them

# Sampled-data contenders reproduce their reference to rounding; the continuous ones (RK45 at
# rtol 1e-8) to about that rtol.
AGREEMENT = {"gauss-seidel": 1e-11, "jacobi": 1e-11, "continuous": 1e-6}


@pytest.fixture(scope="module")
def report(fmu_dir, tmp_path_factory):
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["bench", "--json", "--steps", "200", "--repeat", "1",
                     "--fmu-dir", str(fmu_dir)])
    assert code == 0
    return json.loads(out.getvalue())


def test_every_contender_of_both_scenarios_is_reported(report):
    assert list(report["cases"]) == list(BENCH_SCENARIOS)
    names = [c.name for c in contenders()]
    for rows in report["cases"].values():
        assert [r["contender"] for r in rows] == names
        for r in rows:
            if r["skipped"]:
                assert r["skipped"].startswith("skipped: "), r  # not installed; never a failure
            else:
                assert r["wall_us"] > 0 and r["cpu_us"] > 0, r


@pytest.mark.parametrize("scenario", BENCH_SCENARIOS)
def test_the_traces_agree_with_their_references(report, scenario):
    by_name = {c.name: c for c in contenders()}
    for r in report["cases"][scenario]:
        reference = by_name[r["contender"]].reference
        if r["skipped"] or reference is None:
            continue
        assert r["worst"] <= AGREEMENT[reference], r
        assert r["compared_with"] and r["worst_signal"] in ("y", "v", "i", "e"), r


def test_ratios_are_to_the_harness(report):
    rows = report["cases"]["linear_state_feedback"]
    assert rows[0]["contender"] == "mbss gauss-seidel" and rows[0]["ratio"] == 1.0
    naive = next(r for r in rows if r["contender"].startswith("naive"))
    assert naive["ratio"] == pytest.approx(naive["wall_us"] / rows[0]["wall_us"])


def test_the_sweep_point_and_the_start_up_are_measured(report):
    assert report["steps"] == 200 and report["repeat"] == 1 and report["machine"]
    point = report["sweep_point"]
    assert point["steps"] == 200 and point["run_ms"] > 0 and point["simulate_ms"] > 0
    startup = report["startup"]
    assert startup["command"] == "mbss run linear_state_feedback --stop 0.001"
    assert startup["wall_s"] > 0 and startup["cpu_s"] > 0


def test_text_report(fmu_dir, capsys):
    assert main(["bench", "--steps", "20", "--repeat", "1", "--fmu-dir", str(fmu_dir)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("mbss bench: 20 communication steps (h = 1 ms), median of 1")
    for name in BENCH_SCENARIOS:
        assert f"\n{name} " in text
    assert "mbss gauss-seidel" in text and "start-up (mbss run" in text


@pytest.mark.parametrize("argv, match", [
    (["--steps", "0"], "--steps: '0': expected a positive whole number"),
    (["--repeat", "x"], "--repeat: 'x': expected a positive whole number"),
])
def test_bad_options_are_usage_errors(argv, match, capsys):
    assert main(["bench", *argv]) == 2
    assert match in capsys.readouterr().err


def test_a_contender_whose_package_is_missing_is_skipped_with_a_line():
    absent = Contender("x", None, prepare=None, requires=("numpy", "no_such_engine_here"))
    assert skip_reason(absent) == "skipped: no_such_engine_here is not installed"
    assert skip_reason(Contender("y", None, prepare=None, requires=("numpy",))) == ""
