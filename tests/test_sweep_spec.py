"""Sweep specs: points in spec order, seeded samples, and every bad spec rejected by name
(typed exception; through the CLI exit 2, one stderr line, before any point runs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.cli import main
from harness.errors import (
    EmptyGridError,
    ScenarioSyntaxError,
    ScenarioTypeError,
    ScenarioValueError,
    SweepSpecError,
    UnknownDistributionError,
    UnknownKeyError,
    UnknownParameterError,
    UnknownScenarioError,
    UnknownSweepError,
)
from harness.sweep.spec import load_spec, parse_spec, points, spec_names
from harness.sweep.validate import check_sweep

SCENARIO = "nonlinear_state_feedback_keep_gap"


def spec_data(**tables):
    data = {"sweep": {"scenario": SCENARIO, "stop_time": 0.5}}
    data.update(tables)
    return data


def test_grid_points_row_major_with_groups_then_samples():
    data = spec_data(grid={
        "plant.y_start": {"start": 0.05, "stop": 0.07, "num": 3},
        "op": {"controller.y_op": [0.05, 0.06], "controller.e_op": [7.0, 8.4]},
        "controller.p1": [-4.0, -5.0],
    }, sample={"n": 2, "seed": 7, "plant.M": {"uniform": [0.16, 0.24]}})
    spec = parse_spec(data)
    pts = points(spec)
    assert spec.columns == ("plant.y_start", "controller.y_op", "controller.e_op",
                            "controller.p1", "plant.M")
    assert len(pts) == spec.n_points == 3 * 2 * 2 + 2
    assert [p.index for p in pts] == list(range(14))
    ys = np.linspace(0.05, 0.07, 3)
    expected = [(y, op, e, p1) for y in ys for op, e in ((0.05, 7.0), (0.06, 8.4))
                for p1 in (-4.0, -5.0)]
    got = [tuple(p.values[c] for c in spec.columns[:4]) for p in pts[:12]]
    assert got == expected  # the last axis varies fastest; a group is one axis
    draws = np.random.default_rng(7).uniform(0.16, 0.24, size=2)
    assert [p.values for p in pts[12:]] == [{"plant.M": float(d)} for d in draws]


def test_sample_reproducible_and_seeded():
    def sampled(seed):
        data = spec_data(sample={"n": 5, "seed": seed, "plant.M": {"normal": [0.2, 0.01]},
                                 "plant.R": {"loguniform": [8.0, 12.0]}})
        return [p.values for p in points(parse_spec(data))]

    first, again, other = sampled(3), sampled(3), sampled(4)
    assert first == again
    assert first != other
    assert all(8.0 <= v["plant.R"] <= 12.0 for v in first)


def test_values_as_applied_ints_become_floats(fmu_dir):
    data = spec_data(grid={"controller.p1": [-4, -5], "controller.paper_matrices": [True]})
    checked = check_sweep(parse_spec(data), fmu_dir=fmu_dir)
    values = [p.values for p in checked.points]
    assert values == [{"controller.p1": -4.0, "controller.paper_matrices": True},
                      {"controller.p1": -5.0, "controller.paper_matrices": True}]
    assert all(isinstance(v["controller.p1"], float) for v in values)


def test_shipped_specs_are_valid(fmu_dir):
    names = spec_names()
    assert {"region_of_attraction", "monte_carlo_lqr", "sampling_period",
            "observer_poles"} <= set(names)
    for name in names:
        checked = check_sweep(load_spec(name), fmu_dir=fmu_dir)
        assert len(checked.points) == checked.spec.n_points > 0


# ------------------------------------------------------------------------------------------
# Bad specs: (spec data, exception, message pattern)

BAD = {
    "unknown_role": (spec_data(grid={"plnt.M": [0.2]}), UnknownParameterError,
                     r"plnt\.M: unknown role.*did you mean 'plant'"),
    "unknown_variable": (spec_data(grid={"plant.y_strat": [0.06]}), UnknownParameterError,
                         r"plant\.y_strat: 'y_strat' is not a settable "
                         r"parameter.*did you mean 'y_start'"),
    "output_not_parameter": (spec_data(grid={"controller.e": [1.0]}), UnknownParameterError,
                             r"controller\.e: 'e' is not a settable parameter"),
    "wrong_type": (spec_data(grid={"controller.p1": ["fast"]}), ScenarioTypeError,
                   r"controller\.p1: expected a Real value"),
    "bool_for_real": (spec_data(grid={"plant.M": [True]}), ScenarioTypeError,
                      r"plant\.M: expected a Real value"),
    "empty_grid": (spec_data(grid={}), EmptyGridError, r"grid: empty table"),
    "empty_list": (spec_data(grid={"plant.M": []}), EmptyGridError, r"grid\.plant\.M: an empty"),
    "zero_num": (spec_data(grid={"plant.M": {"start": 0.1, "stop": 0.2, "num": 0}}),
                 EmptyGridError, r"grid\.plant\.M: an empty list"),
    "negative_n": (spec_data(sample={"n": -1, "seed": 1, "plant.M": {"uniform": [0.1, 0.2]}}),
                   SweepSpecError, r"sample\.n: expected an integer >= 0"),
    "unknown_distribution": (
        spec_data(sample={"n": 3, "seed": 1, "plant.M": {"gaussian": [0.2, 0.01]}}),
        UnknownDistributionError, r"sample\.plant\.M\.gaussian: unknown distribution"),
    "bad_uniform": (spec_data(sample={"n": 3, "seed": 1, "plant.M": {"uniform": [0.3, 0.2]}}),
                    SweepSpecError, r"sample\.plant\.M\.uniform: expected \[low, high\]"),
    "no_seed": (spec_data(sample={"n": 3, "plant.M": {"uniform": [0.1, 0.2]}}), SweepSpecError,
                r"sample\.seed: missing.*reproducible"),
    "group_lengths": (spec_data(grid={"op": {"controller.y_op": [0.05, 0.06],
                                             "controller.e_op": [7.0]}}),
                      SweepSpecError, r"grid\.op: .*one length.*controller\.y_op: 2"),
    "no_points": (spec_data(), EmptyGridError, r"no points"),
    "unknown_key": (spec_data(grid={"plant.M": [0.2]}, grids={}), UnknownKeyError,
                    r"grids: unknown key.*did you mean 'grid'"),
    "unknown_algorithm": (spec_data(grid={"algorithm": ["jacoby"]}), SweepSpecError,
                          r"grid\.algorithm: expected one of.*did you mean 'jacobi'"),
    "unknown_scenario": ({"sweep": {"scenario": "no_such"}, "grid": {"plant.M": [0.2]}},
                         UnknownScenarioError, r"no_such: unknown scenario"),
    "step_not_dividing": (spec_data(grid={"step": [0.003]}), ScenarioValueError,
                          r"step: expected \(stop_time - start_time\) to be a whole number"),
    "distribution_of_bool": (spec_data(sample={"n": 1, "seed": 1, "controller.paper_matrices":
                                               {"uniform": [0.0, 1.0]}}),
                             ScenarioTypeError, r"controller\.paper_matrices: a distribution"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_spec_raises(case, fmu_dir):
    data, exc, pattern = BAD[case]
    with pytest.raises(exc, match=pattern):
        check_sweep(parse_spec(data), fmu_dir=fmu_dir)


def _toml(data) -> str:
    lines = []

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f'"{k}" = {value(x)}' for k, x in v.items()) + " }"
        return f'"{v}"' if isinstance(v, str) else repr(v)

    for table, body in data.items():
        lines.append(f"[{table}]")
        lines += [f'"{k}" = {value(v)}' for k, v in body.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("case", ["unknown_variable", "wrong_type", "empty_list", "negative_n",
                                  "unknown_distribution", "unknown_role"])
def test_bad_spec_cli_exit_2_one_line_nothing_run(case, tmp_path, fmu_dir, capsys):
    path = tmp_path / f"{case}.toml"
    path.write_text(_toml(BAD[case][0]))
    out = tmp_path / "out"
    code = main(["sweep", str(path), "-o", str(out), "--workers", "0", "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("mbss: error: "), err
    assert not out.exists()  # rejected before the results folder, before any point


def test_cli_unknown_sweep_and_syntax(tmp_path, capsys):
    assert main(["sweep", "region_of_atraction"]) == 2
    assert "did you mean 'region_of_attraction'" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep\n")
    with pytest.raises(ScenarioSyntaxError, match="bad.toml: TOML syntax error"):
        load_spec(bad)
    with pytest.raises(UnknownSweepError, match="no such sweep spec file"):
        load_spec(tmp_path / "missing.toml")


def test_cli_list(capsys):
    assert main(["sweep", "--list"]) == 0
    out = capsys.readouterr().out
    for name in spec_names():
        assert name in out
    assert "3690 points" in out
