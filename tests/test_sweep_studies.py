"""The studies' pieces: the exact ZOH loop against the linear FMUs, the outcome rules, the
recoverable range, the coarse run with its sections, figures and verdicts."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from harness.scenario import load_scenario
from harness.session import simulate
from harness.sweep import zoh
from harness.sweep.analysis import outcome, recoverable_range, suspended
from harness.sweep.claims import CLAIMS
from harness.sweep.spec import load_spec
from harness.sweep.studies import STUDIES, claim_verdicts, coarse_spec, run_coarse


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name, kind", [("linear_state_feedback", "state_feedback"),
                                        ("linear_lqr", "lqr"), ("linear_observer", "observer")])
def test_zoh_loop_matrix_reproduces_the_linear_fmus(name, kind, algorithm, fmu_dir):
    """Powers of the loop matrix give the FMU co-simulation's y, to rounding (h = 20 ms; the
    observer loop is unstable there: 1.2 s keeps the ball off the magnet face)."""
    h = 0.02
    result = simulate(load_scenario(name).with_overrides(stop_time=1.2, step=h,
                                                         algorithm=algorithm), fmu_dir=fmu_dir)
    d = zoh.design(kind, *zoh.paper_plant())
    phi = zoh.loop_matrix(d, h, algorithm)
    state = np.zeros(phi.shape[0])
    state[0] = 0.005  # 5 mm below y_op, the estimate at the operating point
    if phi.shape[0] == 6 and d.G is None:  # Jacobi: u_0 = K x_0, the "previous" state is x_0
        state[3] = 0.005
    ys = []
    for _ in range(len(result["y"])):
        ys.append(state[0])
        state = phi @ state
    np.testing.assert_allclose(0.06 + np.array(ys), result["y"], rtol=0, atol=1e-13)


def test_spectral_radius_marks_the_stability_boundary():
    d = zoh.design("state_feedback", *zoh.paper_plant())
    h_max = zoh.largest_stable_step(d, "jacobi", np.geomspace(1e-3, 0.1, 60))
    assert 0.01 < h_max < 0.05
    assert zoh.spectral_radius(d, h_max, "jacobi") < 1.0 < zoh.spectral_radius(d, 0.05, "jacobi")
    # the continuous-time loop's eigenvalues are the placed poles
    eig = np.linalg.eigvals(d.A + d.B @ d.K)
    np.testing.assert_allclose(sorted(eig.real), [-20.0, -10.0, -5.0], rtol=1e-9)


def _rows(**columns):
    base = {"status": "ok", "final_y": 0.06, "offset": 0.0, "final_v": 0.0}
    n = max(len(v) for v in columns.values())
    return pd.DataFrame({k: columns.get(k, [v] * n) for k, v in base.items()} | columns)


def test_outcome_rules():
    f = _rows(status=["ok", "ok", "ok", "ok", "contact", "ok"],
              offset=[0.0005, 0.004, 0.01, 0.01, -0.055, 0.003],
              final_y=[0.0605, 0.064, 0.07, 0.07, 0.005, 0.063],
              final_v=[0.0, -0.002, 0.0, 0.05, 0.0, 0.002],
              **{"plant.y_start": [0.065, 0.07, 0.065, 0.065, 0.065, 0.07]})
    assert list(outcome(f)) == ["recovered", "converging", "elsewhere", "moving", "contact",
                                "moving"]
    assert list(suspended(f)) == [True, True, True, False, False, True]


def test_recoverable_range_is_the_run_around_y_op():
    starts = np.round(np.arange(0.05, 0.0751, 0.005), 4)  # 50 .. 75 mm
    good = [False, True, True, True, False, True]
    f = _rows(**{"plant.y_start": starts},
              status=["ok" if g else "contact" for g in good],
              offset=[0.0 if g else -0.055 for g in good],
              final_y=[0.06 if g else 0.005 for g in good])
    assert recoverable_range(f, y_op=0.06) == (0.055, 0.065)
    f.loc[2, ["status", "offset", "final_y"]] = ["contact", -0.055, 0.005]
    lo, hi = recoverable_range(f, y_op=0.06)
    assert math.isnan(lo) and math.isnan(hi)


def test_coarse_spec_keeps_designs_and_thins_numbers():
    spec = load_spec("region_of_attraction")
    coarse = coarse_spec(spec, max_points=40)
    assert coarse.axes[0].levels == spec.axes[0].levels  # all 18 designs kept
    assert 18 <= coarse.n_points <= 40
    assert coarse.digest != spec.digest
    mc = coarse_spec(load_spec("monte_carlo_lqr"), max_points=5)
    assert mc.n_samples == 5 and mc.distributions == load_spec("monte_carlo_lqr").distributions


def test_coarse_run_sections_figures_and_verdicts(tmp_path, fmu_dir):
    from harness.sweep.engine import SweepOptions

    names = ["monte_carlo_state_feedback", "monte_carlo_lqr"]
    sections = run_coarse(tmp_path, max_points=3, specs=names,
                          options=SweepOptions(workers=0, fmu_dir=fmu_dir, progress=False))
    by_key = {s.key: s for s in sections}
    assert list(by_key) == list(STUDIES)
    mc = by_key["monte_carlo"]
    assert "coarse" in mc.source and mc.missing == ("monte_carlo_observer",)
    assert mc.figures and all(p.is_file() and p.stat().st_size > 0 for p in mc.figures)
    assert any("LQR" in what for what, _ in mc.numbers)
    assert by_key["region_of_attraction"].figures == ()
    assert "mbss sweep region_of_attraction" in by_key["region_of_attraction"].source
    rows = claim_verdicts(tmp_path)
    assert [v.key for v in rows] == [key for key, _, _ in CLAIMS]
    verdict = {v.key: v for v in rows}
    # 3 draws per design cannot decide a comparison of fractions: said so, not guessed
    assert verdict["lqr"].verdict == "not decided (coarse grid)"
    assert "Monte Carlo" in verdict["lqr"].evidence and "3 (state feedback)" in \
        verdict["lqr"].evidence
    assert verdict["oscillations"].verdict == "not evaluated"
    assert "spectral radius" in verdict["linear"].evidence


# -- bounded by physics and by the grid ---------------------------------------------------------

from harness.sweep.analysis import recoverable_ranges, span_text  # noqa: E402
from harness.sweep.claims import compare_fractions, paired_sign  # noqa: E402


def _line(starts, good, y_op):
    return _rows(**{"plant.y_start": starts, "controller.y_op": [y_op] * len(starts)},
                 status=["ok" if g else "contact" for g in good],
                 offset=[0.0 if g else 0.005 - y_op for g in good],
                 final_y=[y_op if g else 0.005 for g in good])


@pytest.mark.parametrize("y_op, side, words", [
    (0.02, "below", "away from it at least 63 mm (the grid's end)"),
    (0.10, "above", "toward the magnet at least 17 mm (the grid's end; at most 95 mm, the "
                    "magnet face)")])
def test_one_start_far_from_y_op_bounds_one_side_only(y_op, side, words):
    """The coarse operating-gap run: one start at 83 mm. At y_op = 20 mm it says nothing of
    the side toward the magnet (no grid start there), never '-63 mm'."""
    r = recoverable_ranges(_line([0.083], [True], y_op), ["controller.y_op"],
                           y_op="controller.y_op").iloc[0]
    other = "above" if side == "below" else "below"
    assert r[f"{side}_seen"] and not r[f"{other}_seen"] and r[f"open_{side}"]
    assert r["above"] >= 0 and r["below"] >= 0 and r["above_max"] <= y_op - 0.005
    text = span_text(r)
    assert words in text and "not resolved (no grid start on this side)" in text
    assert "-" not in text.replace("y_op", "")


def test_a_grid_bounds_each_side_between_two_starts():
    starts = np.round(np.arange(0.050, 0.0751, 0.003), 4)  # 50, 53, ... 74 mm
    good = [False, False, True, True, True, True, True, False, False]  # 56 .. 68 mm recover
    r = recoverable_ranges(_line(starts, good, 0.06), ["controller.y_op"],
                           y_op="controller.y_op").iloc[0]
    assert (r["above"], r["above_max"]) == pytest.approx((0.004, 0.007))
    assert (r["below"], r["below_max"]) == pytest.approx((0.008, 0.011))
    assert span_text(r) == "toward the magnet 4 to 7 mm; away from it 8 to 11 mm"
    good[4] = good[5] = False  # 62 and 65 mm fail: the first start below already
    r = recoverable_ranges(_line(starts, good, 0.06), ["controller.y_op"],
                           y_op="controller.y_op").iloc[0]
    assert span_text(r) == "toward the magnet 4 to 7 mm; away from it less than 2 mm"


def test_fractions_and_pairs_are_decided_only_when_the_data_can_tell():
    assert compare_fractions(0, 4, 1, 4) is None  # the report's coarse Monte Carlo
    assert compare_fractions(200, 200, 100, 200) == "higher"
    assert compare_fractions(100, 200, 200, 200) == "lower"
    assert compare_fractions(200, 200, 199, 200) == "equal"
    assert compare_fractions(3, 4, 1, 4) is None
    assert paired_sign([0.5] * 5) == (None, 5)  # 2 * 0.5^5 > 5 %: cannot decide
    assert paired_sign([0.5] * 6) == ("lower", 6)
    assert paired_sign([0.5, 2.0] * 10) == ("equal", 20)


# -- every figure and sentence, at full and at coarse resolution ---------------------------------

from figaudit import audited  # noqa: E402
from synthetic_studies import write_results  # noqa: E402

from harness.sweep.studies import study_sections  # noqa: E402
from harness.sweep.subcommand import studies_lines  # noqa: E402

NOT_A_NUMBER = re.compile(r"(?<![\w.])(nan|inf|n/a)(?![\w])", re.IGNORECASE)


@pytest.mark.slow  # every study figure drawn and audited
@pytest.mark.parametrize("coarse", [None, 4], ids=["full", "coarse"])
def test_every_study_figure_and_line_is_readable_and_has_numbers(tmp_path, fmu_dir, coarse):
    """What ``mbss sweep --studies`` prints and draws, from results of every shipped spec:
    each figure passes harness.paper.figcheck (no overlapping ticks, no empty panel, legends
    outside, >= 8 pt at the page's width), no line says nan, inf or n/a."""
    root = write_results(tmp_path / "sweep", coarse_points=coarse)
    with audited() as found:
        lines = studies_lines(str(root), fmu_dir=fmu_dir)
    assert found, "no figure drawn"
    assert [(name, p) for name, p in found if p] == []
    if coarse is None:  # at full resolution every study draws its figures
        names = {name for name, _ in found}
        assert {"region_of_attraction.png", "region_of_attraction_estimate.png",
                "monte_carlo.png", "sampling_period.png", "observer_poles.png",
                "operating_gap.png"} <= names
    bad = [line for line in lines if NOT_A_NUMBER.search(line)]
    assert bad == []
    text = "\n".join(lines)
    assert not re.search(r"-\d[\d.]* mm (above|below)", text)


def test_a_coarse_study_says_what_it_did_not_draw(tmp_path):
    root = write_results(tmp_path / "sweep", coarse_points=4)
    sections = {s.key: s for s in study_sections(root, keys=("region_of_attraction",
                                                             "operating_gap"))}
    roa = sections["region_of_attraction"]
    assert roa.figures == () and "Not drawn: the outcome map" in roa.text
    assert "1 start per gap" in sections["operating_gap"].text
