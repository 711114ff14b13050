"""Last-bit robustness of every comparison with a stored file that numpy, scipy or BLAS computed.

The stored references are moved by seeded amounts up to a quarter of their allowance (what
another writer's last bits look like: the allowance of reference.tolerance is four times the
worst difference measured between two machines), and every comparison made with them must still
pass: the generator's rerun, ``--check-only``, ``mbss check``'s trace check and the scenarios'
expectations.  A change of 1e-12 relative must still fail where the allowance is below it.

The reference-side tests run again in a subprocess with ``NPY_DISABLE_CPU_FEATURES`` set to the
SIMD groups numpy dispatches to on this CPU, so that the recomputation takes other kernels than
the ones that wrote the files (test_numpy_dispatch_does_not_change_the_verdicts).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv, write_csv

from reference import read_opt
from reference.generate import evaluate_expect, main, with_horizon
from reference.loops import simulate_sampled
from reference.opt import format_opt
from reference.scenario import load_scenario
from reference.tolerance import LAST_BITS_ULPS, allowed, file_kind, last_bit_problems, ulp_of_range

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_DIR = ROOT / "harness" / "scenarios"
REFERENCE_DIR = ROOT / "reference"
SCENARIOS = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
# the four scenarios whose first rows the generator's rerun test compares (rows of _ref.csv)
RERUN = {"linear_state_feedback": 300, "linear_observer": 300, "nonlinear_state_feedback": 200,
         "nonlinear_observer_nominal_08": 30}
# --check-only recomputes whole files: the quick ones, both kinds of sampled reference
CHECK_ONLY = ["nonlinear_observer_nominal_08", "nonlinear_observer_keep_voltage",
              "nonlinear_state_feedback_keep_gap_saturation_lost", "linear_state_feedback"]
SUBPROCESS = "MBSS_LAST_BITS_SUBPROCESS"
SEED = 20260418


def nudge(values: np.ndarray, kind: str, rng: np.random.Generator) -> np.ndarray:
    """Each value moved by a seeded whole number of ULPs of the signal's range, up to a quarter
    of the kind's allowance, both directions (a constant signal is not computed: unchanged)."""
    ulp = ulp_of_range(values)
    if ulp == 0.0:
        return values.copy()
    k = rng.integers(-LAST_BITS_ULPS[kind] // 4, LAST_BITS_ULPS[kind] // 4 + 1, len(values))
    moved = values + k * ulp
    # where the value's own grid is coarser than the range's, stay within the quarter
    over = np.abs(moved - values) > LAST_BITS_ULPS[kind] // 4 * ulp
    moved[over] = np.nextafter(moved[over], values[over])
    return moved


def nudged_copy(name: str, dest: Path, seed: int = SEED) -> Path:
    """The three stored files of ``name`` in ``dest``, every computed value nudged."""
    rng = np.random.default_rng([seed, SCENARIOS.index(name)])
    opt = read_opt(REFERENCE_DIR / f"{name}_ref.opt")
    for suffix in ("_ref.csv", "_ct.csv"):
        data = read_csv(REFERENCE_DIR / f"{name}{suffix}")
        kind = file_kind(opt["Plant"], suffix)
        for column in data.dtype.names[1:]:  # time = t0 + k h is exact on every machine
            data[column] = nudge(data[column], kind, rng)
        write_csv(dest / f"{name}{suffix}", data)
    kind = file_kind(opt["Plant"], "_ref.csv")
    for fields in opt["signals"].values():
        for key in ("range", "tol"):
            fields[key] = float(nudge(np.array([0.0, fields[key]]), kind, rng)[1])
    (dest / f"{name}_ref.opt").write_text(format_opt(opt))
    return dest


def rerun_problems(name: str, ref_dir: Path = REFERENCE_DIR) -> list[str]:
    """The generator's rerun on a shorter horizon against the stored first rows, at the policy."""
    opt = read_opt(ref_dir / f"{name}_ref.opt")
    stored = read_csv(ref_dir / f"{name}_ref.csv")
    rows = min(RERUN[name], len(stored))
    sc = with_horizon(load_scenario(SCENARIO_DIR / f"{name}.toml"), float(stored["time"][rows - 1]))
    run = simulate_sampled(sc).data[:: opt["Stride"]][:rows]
    if not np.array_equal(run["time"], stored["time"][:rows]):
        return ["time differs"]
    return last_bit_problems(stored[:rows], run, file_kind(opt["Plant"], "_ref.csv"))


def edited(name: str, dest: Path, signal: str, factor: float) -> tuple[Path, float]:
    """A copy of the stored files with one value of ``signal`` in the rerun's rows scaled by
    ``factor`` (the largest in magnitude); returns the folder and the value's change in ULPs."""
    for suffix in ("_ref.csv", "_ct.csv", "_ref.opt"):
        shutil.copy(REFERENCE_DIR / f"{name}{suffix}", dest / f"{name}{suffix}")
    data = read_csv(dest / f"{name}_ref.csv")
    rows = min(RERUN[name], len(data))
    row = int(np.argmax(np.abs(data[signal][:rows])))
    before = float(data[signal][row])
    data[signal][row] = before * factor
    write_csv(dest / f"{name}_ref.csv", data)
    return dest, abs(float(data[signal][row]) - before) / ulp_of_range(data[signal])


# -- the policy itself ------------------------------------------------------------------------

def test_the_allowance_is_whole_ulps_of_the_range_and_zero_for_a_constant():
    y = np.array([0.06, 0.065, 0.0625])
    assert allowed(y, "exact") == LAST_BITS_ULPS["exact"] * np.spacing(0.065 - 0.06)
    assert allowed(np.full(3, 0.06), "stepwise") == 0.0
    stored = np.array([(0.0, 1.0), (1.0, 1.0)], dtype=[("time", float), ("y", float)])
    moved = np.array([(0.0, 1.0), (1.0, np.nextafter(1.0, 2.0))], dtype=stored.dtype)
    assert last_bit_problems(stored, stored, "exact") == []
    # a constant column tolerates no change at all, in any kind
    assert last_bit_problems(stored, moved, "continuous")[0].startswith("y deviates by 2.22e-16")


def test_kinds_follow_the_computation_behind_the_file():
    assert file_kind("MaglevLinearPlant", "x_ref.csv") == "exact"
    assert file_kind("MaglevPlant", "x_ref.csv") == "stepwise"
    assert file_kind("MaglevLinearPlant", "x_ct.csv") == "continuous"
    assert LAST_BITS_ULPS["exact"] < LAST_BITS_ULPS["stepwise"] < LAST_BITS_ULPS["continuous"]


def test_the_nudges_move_every_computed_value_within_a_quarter_of_the_allowance(tmp_path):
    name = "linear_state_feedback"
    nudged_copy(name, tmp_path)
    stored, moved = (read_csv(d / f"{name}_ref.csv") for d in (REFERENCE_DIR, tmp_path))
    for column in ("y", "v", "i", "e"):
        delta = np.abs(moved[column] - stored[column]) / ulp_of_range(stored[column])
        assert np.count_nonzero(delta) > 0.9 * len(delta) and delta.max() <= 2048 // 4 + 1e-9
        assert np.any(moved[column] > stored[column]) and np.any(moved[column] < stored[column])
    assert np.array_equal(moved["time"], stored["time"])


# -- comparisons with nudged files still pass ---------------------------------------------------

@pytest.mark.parametrize("name", RERUN)
def test_rerun_passes_against_nudged_references(tmp_path, name):
    assert rerun_problems(name, nudged_copy(name, tmp_path)) == []


@pytest.mark.parametrize("name", CHECK_ONLY)
def test_check_only_says_up_to_date_for_nudged_references(tmp_path, capsys, name):
    assert main(["--check-only", "--out-dir", str(nudged_copy(name, tmp_path)), name]) == 0
    assert f"{name}: up to date" in capsys.readouterr().out


@pytest.mark.parametrize("name", SCENARIOS)
def test_expectations_and_sidecar_tolerances_hold_on_nudged_references(tmp_path, name):
    from reference.generate import Reference

    nudged_copy(name, tmp_path)
    opt = read_opt(tmp_path / f"{name}_ref.opt")
    ref = read_csv(tmp_path / f"{name}_ref.csv")
    sc = load_scenario(SCENARIO_DIR / f"{name}.toml")
    reference = Reference(sc, ref, ref, opt["Status"], opt["Steps"], opt["Stride"])
    assert evaluate_expect(reference) == []
    for tol in opt["signals"].values():  # as tests/test_check.py reads the stored sidecar
        assert tol["tol"] == pytest.approx(tol["atol"] + tol["rtol"] * tol["range"])


@pytest.mark.fmus
@pytest.mark.parametrize("name", SCENARIOS)
def test_trace_check_passes_against_nudged_references(tmp_path, harness_run, name):
    from harness.check import check_result, format_table
    from harness.scenario import load_scenario as load_harness_scenario

    check = check_result(harness_run(name), scenario=load_harness_scenario(name),
                         ref_dir=nudged_copy(name, tmp_path))
    assert check.passed, format_table([check])


# -- and a real change still fails ----------------------------------------------------------------

@pytest.mark.parametrize("factor", [1 + 1e-12, 1 - 1e-12])
@pytest.mark.parametrize("name, signal", [("linear_state_feedback", "y"),
                                          ("linear_state_feedback", "i"),
                                          ("linear_observer", "y"), ("linear_observer", "i_hat")])
def test_a_1e12_relative_edit_fails_the_rerun(tmp_path, name, signal, factor):
    folder, ulps = edited(name, tmp_path, signal, factor)
    assert ulps > LAST_BITS_ULPS["exact"]  # the edit is above the allowance ...
    problems = rerun_problems(name, folder)
    assert any(p.startswith(f"{signal} deviates") for p in problems), problems  # ... and seen


@pytest.mark.parametrize("factor", [1 + 1e-11, 1 - 1e-11])
@pytest.mark.parametrize("name", ["nonlinear_state_feedback", "nonlinear_observer_nominal_08"])
def test_an_edit_above_the_stepwise_allowance_fails_the_rerun(tmp_path, name, factor):
    """The solve_ivp references allow 2**16 ULPs of the range (their machines differ by 1.4e4):
    a 1e-12 edit of y is below that there; 1e-11 is above it, and is seen."""
    folder, ulps = edited(name, tmp_path, "y", factor)
    assert ulps > LAST_BITS_ULPS["stepwise"]
    assert any(p.startswith("y deviates") for p in rerun_problems(name, folder))


@pytest.mark.parametrize("factor", [1 + 1e-12, 1 - 1e-12])
def test_a_1e12_relative_edit_makes_check_only_say_stale(tmp_path, capsys, factor):
    text = (SCENARIO_DIR / "linear_state_feedback.toml").read_text()
    (tmp_path / "short.toml").write_text(text.replace("stop_time = 50.0", "stop_time = 3.0"))
    assert "stop_time = 3.0" in (tmp_path / "short.toml").read_text()
    assert main(["--out-dir", str(tmp_path), str(tmp_path / "short.toml")]) == 0
    data = read_csv(tmp_path / "short_ref.csv")
    data["y"][len(data) // 2] *= factor
    write_csv(tmp_path / "short_ref.csv", data)
    capsys.readouterr()
    assert main(["--check-only", "--out-dir", str(tmp_path), str(tmp_path / "short.toml")]) == 1
    assert "STALE short_ref.csv: y deviates by" in capsys.readouterr().out


# -- the same verdicts on numpy's other kernels ---------------------------------------------------

def cpu_dispatch_groups() -> list[str]:
    """The SIMD groups numpy dispatches to on this CPU, above its build's baseline."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as umath
    return [f for f in getattr(umath, "__cpu_dispatch__", ()) if umath.__cpu_features__.get(f)]


@pytest.mark.skipif(not os.environ.get(SUBPROCESS), reason="runs in the dispatch subprocess")
def test_the_subprocess_runs_without_the_dispatched_kernels():
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:
        from numpy.core import _multiarray_umath as umath
    disabled = os.environ["NPY_DISABLE_CPU_FEATURES"].split()
    assert disabled and not any(umath.__cpu_features__.get(f) for f in disabled)


@pytest.mark.skipif(bool(os.environ.get(SUBPROCESS)), reason="this is the subprocess")
@pytest.mark.slow
def test_numpy_dispatch_does_not_change_the_verdicts():
    groups = cpu_dispatch_groups()
    if not groups:
        pytest.skip("numpy dispatches to no SIMD group above its baseline on this CPU")
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(groups), SUBPROCESS: "1"}
    generator = ROOT / "tests" / "test_reference_generator.py"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-m", "not fmus", __file__, f"{generator}::test_rerun_on_a_shorter_"
                           "horizon_reproduces_the_stored_rows", f"{generator}::test_check_only_"
                           "reports_up_to_date_and_stale"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout and "failed" not in proc.stdout
