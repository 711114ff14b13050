"""The README stays true: its commands and its FMU tables."""

from __future__ import annotations

from pathlib import Path

from harness.build import markdown_tables

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
TEST_COMMAND = ("python3 -m venv .venv && .venv/bin/pip install -e '.[test]' "
                "&& .venv/bin/python -m pytest")


def test_readme_opens_with_the_two_commands():
    commands = [line.strip() for line in README.splitlines()[:12] if line.startswith("    ")]
    assert len(commands) == 2
    assert commands[0].startswith("python3 -m venv .venv && .venv/bin/pip install -e '.[test]'")
    assert commands[1] == TEST_COMMAND


def test_ci_runs_the_readme_test_command():
    assert TEST_COMMAND in (ROOT / ".ci" / "run").read_text()


def test_readme_fmu_tables_match_the_variable_tables():
    assert markdown_tables() in README
