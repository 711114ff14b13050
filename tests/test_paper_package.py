"""harness.paper as a package: its data ships with it, its model agrees with the reference's,
every bad transcription is a typed error naming what is wrong, and every figure is made one way
(headless, atomic)."""

from __future__ import annotations

import copy
import types
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from harness import paper
from harness.cli import main
from harness.errors import ConfigurationError, PaperDataError, PaperRecomputationError, UsageError
from harness.paper import model, nonlinear_loops, settling_claims, table
from harness.plot import png_figure

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PRINTED = paper.load_printed()


def edited(edit) -> dict:
    """A deep copy of the shipped transcription, changed by ``edit(copy)``."""
    printed = copy.deepcopy(PRINTED)
    edit(printed)
    return printed


def artefact(printed: dict, name: str) -> dict:
    return next(a for a in printed["artefact"] if a["name"] == name)


# --- the data ships with the package --------------------------------------------------------


def test_transcription_is_package_data_of_harness_paper():
    res = resources.files("harness.paper").joinpath("paper_printed.toml")
    assert res.is_file()
    config = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["tool"]["setuptools"]
    assert "mbss.paper" in config["packages"]  # an install gets the modules (as mbss.paper)
    assert "paper_printed.toml" in config["package-data"]["mbss.paper"]  # and the data


# --- the model is the reference's -------------------------------------------------------------


def test_plant_rhs_is_the_reference_equation():
    from reference.models import maglev_rhs

    plant = model.Plant.from_printed(PRINTED["parameters"])
    f = maglev_rhs(vars(plant))
    for x, e in (([0.06, 0.0, 0.8], 8.0), ([0.1232, -0.3, 1.7], 3.0), ([2.0, 1.0, -0.5], -4.0)):
        x = np.array(x)
        np.testing.assert_allclose(model.plant_rhs(x, e, plant), f(0.0, x, e), rtol=1e-15)


# --- bad transcriptions: typed errors, messages lead with what is wrong -----------------------

DATA_CASES = {
    "unknown artefact": (
        lambda p: p["artefact"].append({"name": "eq99", "where": "eq. (99)", "printed": "1"}),
        r"^artefact 'eq99': no recomputation is defined for it; expected one of x0, ",
    ),
    "missing table": (lambda p: p.pop("design"), r"^\[design\]: missing table$"),
    "missing key": (lambda p: p["parameters"].pop("L"), r"^\[parameters\]: missing key 'L'$"),
    "missing design key": (lambda p: p["design"].pop("Q"), r"^\[design\]: missing key 'Q'$"),
    "parameter not a number": (
        lambda p: p["parameters"].update(M="0.2"),
        r"^\[parameters\] M: expected a number, got '0\.2'$",
    ),
    "artefact without where": (
        lambda p: p["artefact"][3].pop("where"),
        r"^\[\[artefact\]\] number 4: expected a table with name and where$",
    ),
    "base artefact missing": (
        lambda p: p.update(artefact=[a for a in p["artefact"] if a["name"] != "B"]),
        r"^artefact 'B': missing; the recomputation starts from it$",
    ),
    "printed matrix of the wrong shape": (
        lambda p: artefact(p, "A")["printed"].pop(),
        r"^artefact 'A': 6 entries printed; expected shape \(3, 3\)$",
    ),
    "printed value not a number": (
        lambda p: artefact(p, "K")["printed"].__setitem__(1, "24x.6"),
        r"^artefact 'K': printed value '24x\.6' is not a number$",
    ),
    "printed value not a string": (
        lambda p: artefact(p, "Kc")["printed"].__setitem__(0, -1355.5),
        r"^artefact 'Kc': printed value -1355\.5: expected a string, as printed$",
    ),
    "printed shape differs from the computed one": (
        lambda p: artefact(p, "Tc")["printed"].pop(),
        r"^artefact 'Tc': printed has 6 entries, computed has 9; expected the same shape$",
    ),
    "symbolic entry that is not arithmetic": (
        lambda p: artefact(p, "B_eq19")["printed"].__setitem__(2, "__import__('os')"),
        r"^artefact 'B_eq19': printed expression: unsupported element Call\(",
    ),
    "symbolic entry that does not parse": (
        lambda p: artefact(p, "B_eq19")["printed"].__setitem__(2, "x10 /"),
        r"^artefact 'B_eq19': printed expression 'x10 /': not an expression$",
    ),
    "claim without printed value": (
        lambda p: artefact(p, "nl_lqr").pop("printed"),
        r"^artefact 'nl_lqr': missing key 'printed' \(the claim\)$",
    ),
}


@pytest.mark.parametrize("case", DATA_CASES)
def test_bad_transcription_is_a_paper_data_error(case):
    edit, pattern = DATA_CASES[case]
    with pytest.raises(PaperDataError, match=pattern) as info:
        paper.paper_table(edited(edit))
    assert isinstance(info.value, ConfigurationError) and isinstance(info.value, ValueError)


RECOMPUTATION_CASES = {
    "uncontrollable printed B": (
        lambda p: artefact(p, "B").update(printed=["0", "0", "0"]),
        r"^\[design\] state_feedback_poles: pole placement at \[-5\.0, -10\.0, -20\.0\] failed",
    ),
    "R = 0": (
        lambda p: p["design"].update(R=0.0),
        r"^\[design\] Q, R: lqr failed: ",
    ),
}


@pytest.mark.parametrize("case", RECOMPUTATION_CASES)
def test_failed_design_is_a_recomputation_error(case):
    edit, pattern = RECOMPUTATION_CASES[case]
    with pytest.raises(PaperRecomputationError, match=pattern) as info:
        paper.paper_table(edited(edit))
    assert isinstance(info.value, ConfigurationError) and isinstance(info.value, RuntimeError)


def test_failed_integration_names_the_claim(monkeypatch):
    def failing(*args, **kwargs):
        return types.SimpleNamespace(status=-1, message="Required step size is less than spacing")

    monkeypatch.setattr(nonlinear_loops, "solve_ivp", failing)
    with pytest.raises(PaperRecomputationError,
                       match=r"^artefact 'nl_state_feedback': run_continuous: "
                             r"solve_ivp failed: Required step size"):
        paper.paper_table()


def test_unknown_claim_kind_is_refused():
    with pytest.raises(PaperDataError, match=r"^claim kind 'pid': expected one of state_feedback"):
        settling_claims.claim_row("pid")


def test_unknown_format_is_a_usage_error():
    with pytest.raises(UsageError, match=r"^fmt must be one of 'markdown', 'json'; got 'html'$"):
        paper.render([], "html")


def test_cli_turns_a_bad_transcription_into_exit_2_and_one_line(monkeypatch, capsys):
    broken = edited(lambda p: p["parameters"].pop("g"))
    monkeypatch.setattr(table, "load_printed", lambda: broken)
    assert main(["paper"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == "mbss: error: [parameters]: missing key 'g'\n"


# --- one way to make a figure -----------------------------------------------------------------


def test_png_figure_writes_a_png_atomically(tmp_path):
    path = tmp_path / "sub" / "fig.png"
    with png_figure(path, figsize=(2, 1), dpi=50) as fig:
        fig.subplots().plot([0, 1], [1, 0])
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in path.parent.iterdir()] == ["fig.png"]  # no temporary file left


def test_png_figure_writes_nothing_when_the_drawing_fails(tmp_path):
    path = tmp_path / "fig.png"
    with pytest.raises(ZeroDivisionError), png_figure(path, figsize=(2, 1), dpi=50) as fig:
        fig.subplots().plot([0, 1], [1, 1 / 0])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_every_figure_of_the_report_and_the_check_is_made_by_png_figure(monkeypatch, harness_run,
                                                                         tmp_path):
    import harness.drawing
    import harness.plot
    from harness.check import plot_overlay
    from harness.paper.response_figures import paper_figures

    made = []
    real = harness.drawing.png_figure

    def counted(path, **kwargs):
        made.append(Path(path).name)
        return real(path, **kwargs)

    monkeypatch.setattr(harness.drawing, "png_figure", counted)  # its home (the check overlay)
    monkeypatch.setattr(harness.plot, "png_figure", counted)
    monkeypatch.setattr("harness.paper.response_figures.png_figure", counted)
    result = harness_run("linear_lqr")
    plot_overlay(result, tmp_path / "overlay.png")
    paper_figures(result, tmp_path, 16)
    harness.plot.plot_result(result, tmp_path / "run.png")
    assert made == ["overlay.png", "fig16_linear_lqr_output.png", "fig17_linear_lqr_states.png",
                    "run.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(made)
