"""One scenario schema (reference/scenario_schema.toml), read by both scenario readers.

harness.scenario and reference.scenario must accept every shipped scenario with the same
meaning, and reject the same bad files with the same words; reference/ must stay independent
(no import from harness/ or fmu_src/).
"""

from __future__ import annotations

import ast
import math
import subprocess
import sys
from pathlib import Path

import pytest

import harness.scenario as hs
import reference.scenario as rs
from harness.errors import (
    ScenarioSyntaxError,
    ScenarioTypeError,
    ScenarioValueError,
    UnknownKeyError,
)
from harness.result import STATUSES
from reference import schema
from reference.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
BASE = (hs.SCENARIO_DIR / "linear_lqr.toml").read_text()


def edited(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def both(path: Path):
    """The scenario as the harness and as the reference generator read it."""
    return hs.load_scenario(path), rs.load_scenario(path)


# -- every shipped scenario, read the same way -------------------------------------------------

@pytest.mark.parametrize("name", hs.scenario_names())
def test_both_readers_read_a_shipped_scenario_alike(name):
    h, r = both(hs.SCENARIO_DIR / f"{name}.toml")
    assert (h.name, h.description) == (r.name, r.description)
    assert (h.start_time, h.stop_time, h.step, h.n_steps, h.algorithm) == (
        r.start_time, r.stop_time, r.step, r.n_steps, r.algorithm)
    assert (h.plant.fmu, h.controller.fmu) == (r.plant.fmu, r.controller.fmu)
    assert (math.inf if h.bounds.y_max is None else h.bounds.y_max) == r.y_max
    e = h.expect
    assert {k: v for k, v in vars(e).items() if v is not None} == r.expect
    for signal, pair in r.check.items():
        assert h.check.tolerance(signal) == pair, signal


GOOD_VARIANTS = {
    "no_check_table": edited("[check]\nrtol = 1e-09\natol = 0.0", ""),
    "no_check_nonlinear": edited("[check]\nrtol = 1e-09\natol = 0.0", "").replace(
        'fmu = "MaglevLinearPlant"', 'fmu = "MaglevPlant"').replace(
        "y_op = 0.06\ni_op = 0.8\ne_op = 8.0\npaper_matrices = true\n\n[controller]",
        "\n[controller]"),
    "signal_table": BASE + "\n[check.e]\nrtol = 1e-6\n\n[check.y]\natol = 1e-12\n",
    "no_start_time_no_algorithm": edited("start_time = 0.0\n", "").replace(
        'algorithm = "gauss-seidel"\n', ""),
    "unbounded_limit": BASE + "\n[bounds]\ny_max = inf\n",
    "fmi_version_3": "fmi_version = 3\n" + BASE,
}


@pytest.mark.parametrize("case", list(GOOD_VARIANTS))
def test_both_readers_accept_the_same_variants_alike(tmp_path, case):
    path = tmp_path / f"{case}.toml"
    path.write_text(GOOD_VARIANTS[case])
    h, r = both(path)
    for signal, pair in r.check.items():
        assert h.check.tolerance(signal) == pair, signal
    assert (h.start_time, h.algorithm) == (r.start_time, r.algorithm)
    assert h.fmi_version == r.fmi_version == (3 if case == "fmi_version_3" else 2)


def test_default_rtol_is_by_plant():
    # the references' sidecars were generated with these; test_check pins the sidecars
    assert schema.default_rtol("MaglevLinearPlant") == 1e-9
    assert schema.default_rtol("MaglevPlant") == 1e-7
    assert schema.default_rtol("SomeOtherPlant") == 1e-9


# -- bad files: the same verdict, the same words -----------------------------------------------

BAD = {
    "unknown_top_key": (edited("stop_time", "stop_tme = 1.0\nstop_time"), UnknownKeyError,
                        r"^stop_tme: unknown key in .* \(the top level\); did you mean"),
    "unknown_nested_key": (BASE + "\n[bounds]\ny_mx = 1.0\n", UnknownKeyError,
                           r"^bounds\.y_mx: unknown key in .* \(table \[bounds\]\)"),
    "unknown_signal_table_key": (BASE + "\n[check.y]\nrtl = 1e-9\n", UnknownKeyError,
                                 r"^check\.y\.rtl: unknown key .*\(table \[check\.y\]\)"),
    "signal_table_not_a_table": (edited("atol = 0.0\n", "atol = 0.0\ny = 1e-9\n"),
                                 ScenarioTypeError, r"^check\.y: expected a table in .*got float"),
    "wrong_type": (edited("step = 0.001", 'step = "1 ms"'), ScenarioTypeError,
                   r"^step: expected a number in .*, got str '1 ms'$"),
    "bool_for_number": (edited("stop_time = 50.0", "stop_time = true"), ScenarioTypeError,
                        r"^stop_time: expected a number in .*, got bool True$"),
    "parameters_not_a_table": (edited("[plant.parameters]\n", "parameters = 1\n[plant.p]\n"),
                               ScenarioTypeError, r"^plant\.parameters: expected a table"),
    "nan_step": (edited("step = 0.001", "step = nan"), ScenarioValueError,
                 r"^step: expected a finite number in .*, got nan$"),
    "nan_bound": (BASE + "\n[bounds]\ny_max = nan\n", ScenarioValueError,
                  r"^bounds\.y_max: expected a number or inf \(not nan\)"),
    "negative_rtol": (edited("rtol = 1e-09", "rtol = -1e-09"), ScenarioValueError,
                      r"^check\.rtol: expected a finite number >= 0 in .*, got -1e-09$"),
    "negative_step": (edited("step = 0.001", "step = -0.001"), ScenarioValueError,
                      r"^step: expected a positive number in .*, got -0\.001$"),
    "stop_before_start": (edited("start_time = 0.0", "start_time = 60.0"), ScenarioValueError,
                          r"^stop_time: expected a time after start_time = 60\.0"),
    "grid_not_whole": (edited("step = 0.001", "step = 0.0007"), ScenarioValueError,
                       r"^step: expected \(stop_time - start_time\) to be a whole number"),
    "unknown_algorithm": (edited('"gauss-seidel"', '"jacobii"'), ScenarioValueError,
                          r"^algorithm: expected one of gauss-seidel, jacobi in .*, got "
                          r"'jacobii'; did you mean 'jacobi'\?$"),
    "unknown_fmi_version": ("fmi_version = 1\n" + BASE, ScenarioValueError,
                            r"^fmi_version: expected one of 2, 3 in .*, got 1$"),
    "fmi_version_not_an_integer": ('fmi_version = "3"\n' + BASE, ScenarioTypeError,
                                   r"^fmi_version: expected an integer in .*, got str '3'$"),
    "missing_description": (BASE[BASE.index("start_time"):], ScenarioValueError,
                            r"^description: missing required key in "),
    "missing_fmu": (edited('fmu = "MaglevLQR"\n', ""), ScenarioValueError,
                    r"^controller\.fmu: missing required key in .* \(table \[controller\]\)$"),
    "missing_outcome": (edited('outcome = "settles"\n', ""), ScenarioValueError,
                        r"^expect\.outcome: missing required key"),
    "unknown_outcome": (edited('"settles"', '"settle"'), ScenarioValueError,
                        r"^expect\.outcome: expected one of settles, crosses_bound, contact"),
    "settles_without_value": (edited("value = 0.06\n", ""), ScenarioValueError,
                              r"^expect\.value: required for outcome = 'settles' in "),
    "bound_without_y_max": (edited('"settles"', '"crosses_bound"').replace(
                            "atol = 1e-06\n", "atol = 1e-06\nby = 1.0\n"),
                            ScenarioValueError,
                            r"^expect\.outcome: 'crosses_bound' needs bounds\.y_max in "),
}


@pytest.mark.parametrize("case", list(BAD))
def test_both_readers_reject_a_bad_file_with_the_same_message(tmp_path, case):
    text, exc, pattern = BAD[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    with pytest.raises(exc, match=pattern) as harness_error:
        hs.load_scenario(path)
    with pytest.raises(ScenarioError) as reference_error:
        rs.load_scenario(path)
    assert str(reference_error.value) == f"scenario {case!r}: {harness_error.value}"


def test_both_readers_reject_a_toml_syntax_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text(edited("stop_time = 50.0", "stop_time = = 50.0"))
    with pytest.raises(ScenarioSyntaxError, match=r"broken\.toml:\d+: TOML syntax error"):
        hs.load_scenario(path)
    with pytest.raises(ScenarioError, match=r"broken\.toml: not a valid TOML file"):
        rs.load_scenario(path)


def test_overrides_are_checked_by_the_same_rules():
    scenario = hs.load_scenario("linear_lqr")
    with pytest.raises(ScenarioValueError, match=r"^step: expected \(stop_time - start_time\)"):
        scenario.with_overrides(step=0.0007)
    with pytest.raises(ScenarioValueError, match=r"^algorithm: expected one of gauss-seidel"):
        scenario.with_overrides(algorithm="sideways")


# -- one status vocabulary ---------------------------------------------------------------------

def test_one_status_vocabulary():
    from reference.opt import read_opt

    assert STATUSES == schema.STATUSES == ("ok", "bound", "contact", "error", "interrupted")
    assert set(schema.OUTCOME_STATUS) == set(schema.OUTCOMES)
    assert set(schema.OUTCOME_STATUS.values()) <= set(STATUSES)
    stored = {read_opt(p)["Status"] for p in (ROOT / "reference").glob("*_ref.opt")}
    assert stored == {"ok", "bound", "contact"}


def test_the_contract_names_every_key_of_the_schema():
    contract = (ROOT / "harness" / "CONTRACT.md").read_text()
    section = contract[contract.index("## Scenario files"):contract.index("## Sampled-data")]
    for key, spec in schema.SCHEMA["keys"].items():
        assert key in section, key
        for sub in spec if isinstance(spec, dict) else ():
            assert sub == "*" or sub in section, f"{key}.{sub}"
    assert "[check.<signal>]" in section and "scenario_schema.toml" in section


# -- reference/ stays independent --------------------------------------------------------------

def imported_modules(path: Path) -> set[str]:
    """Top-level names of the modules a Python file imports (absolute or relative)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add("." * node.level + (node.module or "").split(".")[0])
    return names


@pytest.mark.parametrize("path", sorted((ROOT / "reference").glob("*.py")), ids=lambda p: p.name)
def test_reference_imports_nothing_from_harness_or_fmu_src(path):
    names = imported_modules(path)
    assert not names & {"harness", "fmu_src", "build_fmu"}, names
    assert not any(n.startswith("..") for n in names), names  # nothing above reference/


@pytest.mark.slow
def test_reference_loads_without_harness_or_fmu_src():
    code = ("import sys, reference.generate, reference.schema, reference.atomic; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('harness', 'fmu_src', 'build_fmu')); print(bad); sys.exit(bool(bad))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
