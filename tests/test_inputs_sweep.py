"""The sweep engine runs a scenario's [inputs] as the scenario gives them (the points vary
parameters and run settings; the signals come with the scenario, on each point's own grid)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from harness.scenario import FMUSpec, load_scenario
from harness.session import simulate
from harness.sweep.engine import SweepOptions, run_sweep
from harness.sweep.spec import parse_spec
from harness.sweep.store import read_results

SCENARIO = "servo_force_step"
SPEC = {"sweep": {"scenario": SCENARIO, "stop_time": 3.0},
        "grid": {"plant.M": [0.2, 0.22], "step": [0.001, 0.002]}}


@pytest.mark.slow
def test_a_sweep_of_a_scenario_with_inputs_gives_the_single_runs(tmp_path, fmu_dir):
    outcome = run_sweep(parse_spec(SPEC, name="servo_inputs"), tmp_path,
                        options=SweepOptions(workers=1, fmu_dir=fmu_dir, progress=False))
    assert outcome.statuses == {"ok": 4}
    rows = read_results(tmp_path)
    base = load_scenario(SCENARIO)
    for row in rows.to_dict("records"):
        params = dict(base.plant.parameters, M=float(row["plant.M"]))
        single = dataclasses.replace(base, plant=FMUSpec(base.plant.fmu, params)).with_overrides(
            stop_time=3.0, step=float(row["step"]))
        alone = simulate(single, fmu_dir=fmu_dir)
        assert math.isclose(float(row["final_y"]), alone.final("y"), rel_tol=0, abs_tol=0)
        assert float(row["final_y"]) != 0.06  # the force (from t = 2 s) is in the trace
