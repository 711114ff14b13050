"""The README stays true: its commands and its FMU tables."""

from __future__ import annotations

from pathlib import Path

from harness.build import markdown_tables

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SETUP = ("python3 -m venv .venv && .venv/bin/pip install --require-hashes -r requirements-test.txt "
         "&& .venv/bin/pip install --no-deps --no-build-isolation -e .")
TEST_COMMAND = f"{SETUP} && .venv/bin/python -m pytest"


def test_readme_opens_with_the_two_commands():
    commands = [line.strip() for line in README.splitlines()[:12] if line.startswith("    ")]
    assert len(commands) == 2
    assert commands[0].startswith(f"{SETUP} && ")
    assert commands[1] == TEST_COMMAND


def test_ci_runs_the_readme_test_command():
    assert TEST_COMMAND in (ROOT / ".ci" / "run").read_text()


def test_readme_fmu_tables_match_the_variable_tables():
    assert markdown_tables() in README


def _python_block(section: str) -> str:
    """The ```python block of the README section ``## <section>``."""
    body = README.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return body.split("```python\n", 1)[1].split("```", 1)[0]


def test_use_from_python_runs(monkeypatch, fmu_dir, capsys):
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))
    exec(compile(_python_block("Use from Python"), "README: Use from Python", "exec"), {})
    status, gain, *_ = capsys.readouterr().out.split()
    assert status == "ok" and 3895 < float(gain) < 3896  # K1 for p1 = -3 (paper matrices)


def test_use_with_plain_fmpy_runs(fmu_dir, capsys):
    code = _python_block("Use with plain fmpy").replace("dist/", f"{fmu_dir}/")
    exec(compile(code, "README: Use with plain fmpy", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("contact at t = 0.077 s, y = 0.005 m")
    assert lines[1].startswith("[logStatusWarning] contact: the ball reached the magnet face")
