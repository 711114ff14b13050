"""docs/own-rig.md stays true: every command in it runs, in order, in a fresh folder."""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest

from harness.cli import main as mbss
from reference.generate import main as generate

pytestmark = pytest.mark.slow  # every command of the page, in order


ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "own-rig.md").read_text()


def _blocks(kind: str) -> list[str]:
    return [part.split("```", 1)[0] for part in DOC.split(f"```{kind}\n")[1:]]


def _commands() -> list[list[str]]:
    return [shlex.split(line) for block in _blocks("console") for line in block.splitlines()
            if line.strip()]


def test_the_page_has_its_commands_and_the_rig_file():
    words = [c[:2] for c in _commands()]
    assert ["mbss", "run"] in words and ["mbss", "check"] in words
    assert ["python", "-m"] in words
    assert "[design]" in _blocks("toml")[0]


def test_every_command_of_the_page_runs(fmu_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MBSS_FMU_DIR", str(Path(fmu_dir).resolve()))  # it may be relative
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my_rig.toml").write_text(_blocks("toml")[0])
    outputs = []
    for argv in _commands():
        if argv[0] == "mbss":
            code = mbss(argv[1:])
        else:
            assert argv[:3] == ["python", "-m", "reference.generate"], argv
            code = generate(argv[3:])
        out = capsys.readouterr().out
        outputs.append(out)
        assert code == 0, f"{shlex.join(argv)} exited {code}:\n{out}"
    lost, designed, rig_run, _, rig_check = outputs
    # what the page says each command shows
    assert "design:         on the analytic Jacobian of M = 0.2 kg, K = 0.01" in lost
    assert "M = 0.2 vs 0.25 kg, K = 0.01 vs 0.008" in lost
    assert "residual acceleration g - K i^2/(M y^2) = 3.528 m/s^2" in lost
    assert "|e| beyond physical sanity" in lost and "y beyond physical sanity" in lost
    assert "not applied (--no-expect); it would be NOT met" in lost
    assert "i_op = 1.05 A, e_op = 10.5 V" in designed and "expectation:    met" in designed
    assert "warning" not in designed
    assert list(tmp_path.glob("out/nonlinear_lqr_keep_gap-*.png"))
    assert "([design] operating_point = keep_gap)" in rig_run and "warning" not in rig_run
    assert "1 passed, 0 failed" in rig_check and "expectation my_rig: met" in rig_check


@pytest.mark.parametrize("number", ["1.05 A", "10.5 V", "3.53 m/s^2"])
def test_the_numbers_of_the_page_are_the_formulas(number):
    M, K, R, g, y = 0.25, 0.008, 10.0, 9.8, 0.06
    i = y * (M * g / K) ** 0.5
    # the nominal design's point (0.06 m, 0.84 A) on this plant: g - K i^2 / (M y^2)
    computed = {"1.05 A": i, "10.5 V": R * i, "3.53 m/s^2": g - K * 0.84 ** 2 / (M * y ** 2)}
    assert number in DOC
    assert f"{computed[number]:.3g}" == number.split()[0]
