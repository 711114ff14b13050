"""Each job in one home: one run (simulate), one merge of overrides (configure), the configured
Scenario carried with the result, and one definition of every shared CLI option."""

from __future__ import annotations

import argparse
import json
import pickle

import numpy as np
import pytest

import harness.run_notes
import harness.scenario
import harness.session
from harness.cli import build_parser, main
from harness.cli_args import SHARED, prepare
from harness.commands import COMMANDS
from harness.errors import UnknownParameterError
from harness.record import output_stem
from harness.scenario import load_scenario
from harness.session import Session, simulate

#: The subcommands that load FMUs, and the shared options each takes.
EXPECTED = {
    "run": {"set", "design", "no-expect", "fmi-version", "edition", "engine", "fmu-dir"},
    "check": {"set", "design", "no-expect", "fmi-version", "edition", "engine", "fmu-dir"},
    "sweep": {"set", "design", "fmi-version", "edition", "engine", "fmu-dir"},
    "container": {"set", "design", "edition", "fmu-dir"},
    "ssp": {"set", "design", "edition", "fmu-dir"},
    "fmu": {"fmi-version", "edition", "fmu-dir"},
    "report": {"fmu-dir"},
    "bench": {"fmu-dir"},
}
#: Each shared option on a command line, and the value it parses to (the same everywhere).
GIVEN = {
    "set": (["--set", "controller.p1=-3", "--set", "plant.M=0.22"],
            ["controller.p1=-3", "plant.M=0.22"]),
    "fmu-dir": (["--fmu-dir", "somewhere"], "somewhere"),
    "fmi-version": (["--fmi-version", "3"], 3),
    "edition": (["--edition", "native"], "native"),
    "engine": (["--engine", "python"], "python"),
    "design": (["--design", "keep_gap"], "keep_gap"),
    "no-expect": (["--no-expect"], True),
}
#: A positional argument each subcommand needs to parse.
POSITIONAL = {"run": ["linear_lqr"], "check": ["linear_lqr"], "sweep": ["a_spec"],
              "container": ["linear_lqr"], "ssp": ["linear_lqr", "-o", "x.ssp"],
              "fmu": ["MaglevPlant"], "report": [], "bench": []}


def _subparser(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sub.choices[name]


def _shared_actions(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    flags = {f"--{name}": name for name in SHARED}
    return {flags[s]: a for a in parser._actions for s in a.option_strings if s in flags}


def test_every_shared_option_has_one_definition_in_the_table():
    assert set(GIVEN) == set(SHARED)
    for name, command in COMMANDS.items():
        assert set(command.options) <= set(SHARED), name
    assert {name: set(COMMANDS[name].options) for name in EXPECTED} == EXPECTED


@pytest.mark.parametrize("command", sorted(EXPECTED))
def test_each_subcommand_takes_its_shared_options_with_the_same_meaning(command):
    parser, reference = _subparser(command), _subparser("run")
    actions, ref_actions = _shared_actions(parser), _shared_actions(reference)
    assert set(actions) == EXPECTED[command]
    for option in EXPECTED[command]:
        mine, theirs = actions[option], ref_actions.get(option) or _shared_actions(
            _subparser("sweep"))[option]
        # one definition: the same destination, type, choices, default and help text
        for attr in ("dest", "type", "choices", "default", "help", "metavar", "nargs"):
            assert getattr(mine, attr) == getattr(theirs, attr), (command, option, attr)
        argv, value = GIVEN[option]
        args = build_parser().parse_args([command, *POSITIONAL[command], *argv])
        assert getattr(args, mine.dest) == value, (command, option)


def test_build_keeps_its_own_fmi_version_and_edition():
    # mbss build chooses what to build (2|3|both, python|native|all): another meaning, not shared
    assert COMMANDS["build"].options == ()
    args = build_parser().parse_args(["build", "--fmi-version", "both"])
    assert args.fmi_version == "both"


def test_prepare_loads_once_types_by_the_fmi_version_and_makes_the_design(fmu_dir,
                                                                         monkeypatch):
    reads = _count(monkeypatch, harness.scenario, "_build")
    args = build_parser().parse_args(["run", "nonlinear_state_feedback", "--set",
                                      "plant.M=0.25", "--design", "keep_gap",
                                      "--fmi-version", "3", "--fmu-dir", str(fmu_dir)])
    prep = prepare(args, args.scenario, build=False)
    assert reads() == 1
    assert prep.scenario.fmi_version == 3 and prep.scenario.changes == {"fmi_version": 3}
    assert prep.overrides["plant.M"] == 0.25 and prep.overrides["controller.M"] == 0.25
    assert prep.overrides["controller.paper_matrices"] is False


def _count(monkeypatch, module, name):
    """Wrap ``module.name`` so its calls are counted; returns the count's reader."""
    calls, real = [], getattr(module, name)

    def counted(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return lambda: len(calls)


@pytest.mark.parametrize(("scenario", "argv", "changed"), [
    ("linear_lqr", ["--set", "controller.Q1=4"], {"controller.Q1": 4.0}),
    ("DESIGNED", ["--set", "plant.M=0.21"], {"plant.M": 0.21}),  # a [design] table
    ("nonlinear_state_feedback", ["--set", "plant.M=0.21", "--design", "keep_gap"],
     {"plant.M": 0.21, "controller.M": 0.21, "controller.paper_matrices": False}),
])
def test_mbss_run_loads_once_merges_once_and_computes_its_changes_once(
        fmu_dir, tmp_path, monkeypatch, capsys, scenario, argv, changed):
    if scenario == "DESIGNED":
        scenario = str(_designed(tmp_path / "in"))
    reads = _count(monkeypatch, harness.scenario, "_build")
    changes = _count(monkeypatch, harness.scenario, "run_changes")
    merges = [_count(monkeypatch, module, "configure") for module in (harness.session,
                                                                      harness.run_notes)]
    code = main(["run", scenario, "--stop", "0.05", "-o", str(tmp_path), "--fmu-dir",
                 str(fmu_dir), "--no-expect", *argv])
    assert code == 0, capsys.readouterr().err
    assert (reads(), sum(m() for m in merges), changes()) == (1, 1, 1)
    (sidecar,) = tmp_path.glob("*.json")
    record = json.loads(sidecar.read_text())
    # the stem and the sidecar read the one configured scenario
    assert sidecar.stem == output_stem(record["scenario"]["name"], record["changes"])
    assert record["changes"]["stop_time"] == 0.05
    assert changed.items() <= record["changes"].items()
    for key, value in record["overrides"].items():
        role, _, name = key.partition(".")
        assert record["parameters"][role][name] == value, key


def test_simulate_returns_the_configured_scenario_bit_for_bit_with_session(fmu_dir):
    base = load_scenario("linear_state_feedback")
    result = simulate(base, {"controller.p1": -3.0}, fmu_dir=fmu_dir, stop_time=0.2)
    ran = result.configured
    assert ran.origin is base and ran.stop_time == 0.2 and ran.n_steps == 200
    assert ran.controller.parameters["p1"] == -3.0 and base.controller.parameters["p1"] == -5.0
    assert ran.overrides == {"controller.p1": -3.0}
    assert ran.changes == {"stop_time": 0.2, "controller.p1": -3.0}
    with Session(base, fmu_dir=fmu_dir) as session:
        again = session.run({"controller.p1": -3.0}, stop_time=0.2)
    assert again.configured == ran
    assert again.array.tobytes() == result.array.tobytes()
    # the configured scenario is a scenario: run as it is, it gives the same trace
    rerun = simulate(ran, fmu_dir=fmu_dir)
    assert rerun.array.tobytes() == result.array.tobytes()
    assert rerun.configured.changes == ran.changes
    # a result crosses a process pool with its scenario
    assert pickle.loads(pickle.dumps(result)).configured == ran


def _designed(folder):
    """A scenario file of one's own with a [design] table (the controller's operating point
    and model left to the design)."""
    folder.mkdir()
    path = folder / "designed.toml"
    path.write_text('description = "a [design] table"\nstop_time = 1.0\nstep = 0.001\n'
                    '[plant]\nfmu = "MaglevPlant"\n[plant.parameters]\ny_start = 0.062\n'
                    '[controller]\nfmu = "MaglevStateFeedback"\n'
                    '[design]\noperating_point = "keep_gap"\n')
    return path


def test_a_design_is_made_once_and_kept_in_the_configured_tables(fmu_dir, tmp_path):
    base = load_scenario(_designed(tmp_path / "in"))
    assert base.design is not None
    result = simulate(base, fmu_dir=fmu_dir, stop_time=0.05)
    ran = result.configured
    assert ran.design is None and ran.origin.design == base.design
    assert ran.controller.parameters["paper_matrices"] is False
    assert ran.changes == {"stop_time": 0.05}  # a design is the file's own, not a change
    rerun = simulate(ran, fmu_dir=fmu_dir)
    assert np.array_equal(rerun.array, result.array)


def test_simulate_names_the_file_table_of_a_bad_parameter(fmu_dir, tmp_path):
    text = load_scenario("linear_lqr").path.read_text().replace("[controller.parameters]",
                                                                "[controller.parameters]\nQ9 = 1")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(UnknownParameterError,
                       match=r"Q9: .*\(in \[controller\.parameters\] of .*bad\.toml\)"):
        simulate(load_scenario(path), fmu_dir=fmu_dir)


def test_the_python_api_page_runs(fmu_dir, tmp_path, monkeypatch, capsys):
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "api.md").read_text()
    blocks = [part.split("```", 1)[0] for part in page.split("```python\n")[1:]]
    assert len(blocks) == 3
    monkeypatch.setenv("MBSS_FMU_DIR", str(Path(fmu_dir).resolve()))
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        exec(compile(block, "docs/api.md", "exec"), {})  # noqa: S102 - the page's own snippets
    printed = capsys.readouterr().out
    assert printed.startswith("ok 2001 ")
    assert len(list((tmp_path / "out").glob("linear_lqr-*.json"))) == 1


def test_fmu_describes_the_fmi_version_and_edition_asked_for(fmu_dir, capsys):
    fmu_dir = fmu_dir.resolve()
    for argv, folder in (([], fmu_dir), (["--fmi-version", "3"], fmu_dir / "fmi3"),
                         (["--edition", "native"], fmu_dir / "native")):
        assert main(["fmu", "MaglevPlant", "--fmu-dir", str(fmu_dir), *argv]) == 0
        lines = capsys.readouterr().out.splitlines()
        assert f"file: {folder / 'MaglevPlant.fmu'}" in lines, (argv, lines[:3])


def test_ssp_packs_the_edition_asked_for(fmu_dir, tmp_path):
    import zipfile

    out = tmp_path / "lqr.ssp"
    assert main(["ssp", "linear_lqr", "-o", str(out), "--edition", "native",
                 "--fmu-dir", str(fmu_dir)]) == 0
    with zipfile.ZipFile(out) as z:
        packed = z.read("resources/MaglevLQR.fmu")
    assert packed == (fmu_dir / "native" / "MaglevLQR.fmu").read_bytes()


def test_sweep_runs_the_fmi_version_asked_for(fmu_dir, tmp_path, monkeypatch, capsys):
    versions = []

    class Recording(Session):
        def __init__(self, scenario, **kwargs):
            versions.append(scenario.fmi_version)
            super().__init__(scenario, **kwargs)

    monkeypatch.setattr(harness.session, "Session", Recording)
    spec = tmp_path / "two.toml"
    spec.write_text('[sweep]\nscenario = "linear_lqr"\nstop_time = 0.1\n'
                    '[grid]\n"plant.y_start" = [0.058, 0.064]\n')
    rows = {}
    for version in ("2", "3"):
        out = tmp_path / f"fmi{version}"
        assert main(["sweep", str(spec), "--workers", "0", "-o", str(out), "--fmi-version",
                     version, "--fmu-dir", str(fmu_dir), "--set", "controller.Q1=4"]) == 0
        rows[version] = [line.split(",")[:10] for line in
                         (out / "results.csv").read_text().splitlines()]
    capsys.readouterr()
    assert sorted(set(versions)) == [2, 3]
    assert rows["2"] == rows["3"]  # the FMI 3.0 editions: the same trace, the same metrics
