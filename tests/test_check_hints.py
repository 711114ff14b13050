"""The commands the check's hints print work when pasted: each is run here through a shell, in
the folder the check ran from, for a scenario file of one's own whose path needs quoting."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli import main
from harness.scenario import load_scenario
from reference.generate import main as generate


@pytest.fixture
def here(tmp_path, monkeypatch, fmu_dir):
    """A folder holding 'my rig/my.toml' (the linear state feedback for 1 s), made the cwd."""
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir.resolve()))  # before the cwd moves
    monkeypatch.chdir(tmp_path)
    text = load_scenario("linear_state_feedback").path.read_text()
    text = re.sub(r"(?ms)^\[expect\]\n.*?(?=^\[|\Z)", "", text)  # its 50 s expectation
    (tmp_path / "my rig").mkdir()
    (tmp_path / "my rig" / "my.toml").write_text(text.replace("stop_time = 50.0",
                                                              "stop_time = 1.0"))
    return tmp_path


def paste(command: str, cwd: Path) -> subprocess.CompletedProcess:
    """``command`` run by /bin/sh in ``cwd``, with this environment's ``python`` and ``mbss``
    first on the PATH."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    return subprocess.run(command, shell=True, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)


def quoted_commands(text: str) -> list[str]:
    return re.findall(r"`([^`]+)`", text)


@pytest.mark.slow  # references generated and commands run in a shell
def test_the_overrides_hint_makes_a_matching_reference_and_checks_it(here, capsys):
    assert generate(["my rig/my.toml", "--out", "refs"]) == 0
    capsys.readouterr()
    assert main(["check", "my rig/my.toml", "--set", "controller.p1=-3",
                 "--references", "refs"]) == 1
    line = next(p for p in capsys.readouterr().out.splitlines() if "overrides:" in p)
    make, check = quoted_commands(line)
    assert make == ("python -m reference.generate 'my rig/my.toml' --set controller.p1=-3.0 "
                    "--out refs-set")
    assert check == "mbss check 'my rig/my.toml' --set controller.p1=-3.0 --references refs-set"
    assert paste(make, here).returncode == 0
    done = paste(check, here)
    assert done.returncode == 0 and "1 passed, 0 failed" in done.stdout, done.stdout
    assert (here / "refs" / "my_ref.opt").read_text().count("Overrides") == 0  # not replaced


@pytest.mark.slow  # references generated and commands run in a shell
def test_the_stale_hint_remakes_the_reference_where_it_was_read(here, capsys):
    assert generate(["my rig/my.toml", "--out", "my refs"]) == 0
    scenario = here / "my rig" / "my.toml"
    scenario.write_text(scenario.read_text().replace("p1 = -5.0", "p1 = -6.0"))
    capsys.readouterr()
    assert main(["check", "my rig/my.toml", "--references", "my refs"]) == 1
    line = next(p for p in capsys.readouterr().out.splitlines() if "stale" in p)
    [make] = quoted_commands(line)
    assert make == "python -m reference.generate 'my rig/my.toml' --out 'my refs'"
    assert paste(make, here).returncode == 0
    assert main(["check", "my rig/my.toml", "--references", "my refs"]) == 0


@pytest.mark.slow  # references generated and commands run in a shell
def test_the_missing_reference_hint_makes_one_and_checks_it(here, capsys):
    assert main(["check", "my rig/my.toml", "--references", "refs"]) == 2
    err = capsys.readouterr().err
    found = re.search(r"make one with (.+) and check with (.+)$", err.strip())
    make, check = found.groups()
    assert make == "python -m reference.generate 'my rig/my.toml' --out refs"
    assert paste(make, here).returncode == 0
    done = paste(check, here)
    assert done.returncode == 0 and "1 passed, 0 failed" in done.stdout, done.stdout
