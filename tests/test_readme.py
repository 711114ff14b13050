"""The README stays true: its two commands, its size, its pointers; the snippets of the pages
the README's reference sections moved to (docs/harness.md) still run."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
HARNESS_PAGE = (ROOT / "docs" / "harness.md").read_text()


def setup(lock: str) -> str:
    return (f"python3 -m venv .venv && .venv/bin/pip install --require-hashes -r {lock} "
            "&& .venv/bin/pip install --no-deps --no-build-isolation -e .")


TEST_COMMAND = f"{setup('requirements-test.txt')} && .venv/bin/python -m pytest"
MAIN_COMMAND = (f"{setup('requirements.txt')} && .venv/bin/python build_fmu.py "
                "&& .venv/bin/mbss report -o out/report")


def test_readme_opens_with_the_two_commands():
    commands = [line.strip() for line in README.splitlines()[:16] if line.startswith("    ")]
    assert commands == [MAIN_COMMAND, TEST_COMMAND]


def test_ci_runs_the_readme_test_command():
    assert TEST_COMMAND in (ROOT / ".ci" / "run").read_text()


def test_readme_is_a_door_not_a_notebook():
    assert len(README.splitlines()) <= 250
    assert "| variable | causality |" not in README  # the FMU tables are the site's, generated
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b", README)  # no dated measurements


def test_readme_links_point_at_files_and_sections_that_exist():
    for target in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", README):
        assert (ROOT / target).is_file(), target
    contract = (ROOT / "harness" / "CONTRACT.md").read_text()
    for section in re.findall(r'CONTRACT\.md\)?,\s*"([^"]+)"', README):
        assert f"# {section}\n" in contract, f"CONTRACT.md has no section {section!r}"


def _python_block(page: str, section: str) -> str:
    """The ```python block of the section ``## <section>`` of a page."""
    body = page.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return body.split("```python\n", 1)[1].split("```", 1)[0]


def test_use_from_python_runs(monkeypatch, fmu_dir, capsys):
    monkeypatch.setenv("MBSS_FMU_DIR", str(fmu_dir))
    code = _python_block(HARNESS_PAGE, "Use from Python")
    exec(compile(code, "docs/harness.md: Use from Python", "exec"), {})
    status, gain, *_ = capsys.readouterr().out.split()
    assert status == "ok" and 3895 < float(gain) < 3896  # K1 for p1 = -3 (paper matrices)


def test_use_with_plain_fmpy_runs(fmu_dir, capsys):
    code = _python_block(HARNESS_PAGE, "Use with plain fmpy").replace("dist/", f"{fmu_dir}/")
    exec(compile(code, "docs/harness.md: Use with plain fmpy", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("contact at t = 0.077 s, y = 0.005 m")
    assert lines[1].startswith("[logStatusWarning] contact: the ball reached the magnet face")
