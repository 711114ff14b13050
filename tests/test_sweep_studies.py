"""The studies' pieces: the exact ZOH loop against the linear FMUs, the outcome rules, the
recoverable range, the coarse run with its sections, figures and verdicts."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from harness.master import simulate
from harness.scenario import load_scenario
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
    assert verdict["lqr"].verdict in ("supported", "partly supported", "not supported")
    assert "Monte Carlo" in verdict["lqr"].evidence
    assert verdict["oscillations"].verdict == "not evaluated"
    assert "spectral radius" in verdict["linear"].evidence
