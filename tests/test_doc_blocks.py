"""Every code block of the README and of docs/*.md that is a command or a snippet runs, or says
why not.

A block is one of:

* data or output (```` ```toml ````, ```` ```text ````, ...): not run; a line
  ``<!-- file: NAME -->`` before it writes it to NAME for the page's later blocks;
* a Python snippet (```` ```python ````) or commands (```` ```console ````, or an indented
  block): run, in the order of the page, in one fresh folder per page, with the built FMUs
  (``$MBSS_FMU_DIR``; ``dist/`` in a block is that folder) and this environment's ``bin`` first
  on ``PATH``; every one must succeed;
* marked before it with ``<!-- not run: REASON -->`` or ``<!-- run by tests/FILE.py -->`` (a
  test that reads the page and runs the block with its own assertions).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

markdown_it = pytest.importorskip("markdown_it", reason="markdown-it-py: the docs extra")

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DATA = {"toml", "text", "ini", "json", "xml", "c", "csv"}
COMMANDS = {"", "console", "bash", "sh", "shell"}
MARKER = re.compile(r"^<!--\s*(not run(?=:)|run by(?=\s)|file(?=:)):?\s*(.*?)\s*-->$", re.DOTALL)
TIMEOUT = 600  # s for one block; the slowest (the README's report) takes well under a minute


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # 1-based, of the block's first line in the page
    lang: str  # "" for an indented block
    text: str
    marker: tuple[str, str] | None  # ("not run" | "run by" | "file", the rest)

    def __str__(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line} ({self.lang or 'indented'})"


def blocks(page: Path) -> list[Block]:
    """The page's code blocks (MyST directives such as ```` ```{toctree} ```` left out), each
    with the marker comment just before it, if any (list and quote openings between them do
    not count)."""
    tokens = markdown_it.MarkdownIt("commonmark").parse(page.read_text(encoding="utf-8"))
    found = []
    for k, token in enumerate(tokens):
        if token.type not in ("fence", "code_block") or token.info.startswith("{"):
            continue
        j = k - 1
        while j >= 0 and tokens[j].type.endswith("_open"):
            j -= 1
        hit = (MARKER.match(tokens[j].content.strip())
               if j >= 0 and tokens[j].type == "html_block" else None)
        found.append(Block(page, token.map[0] + 1, token.info.strip(), token.content,
                           (hit.group(1), hit.group(2)) if hit else None))
    return found


def runnable(block: Block) -> bool:
    return block.marker is None and block.lang not in DATA


def test_every_block_is_run_or_says_why_not():
    problems = []
    for block in (b for page in PAGES for b in blocks(page)):
        kind, rest = block.marker or ("", "")
        if block.lang not in DATA | COMMANDS | {"python"}:
            problems.append(f"{block}: unknown language; expected one of python, console, "
                            f"{', '.join(sorted(DATA))} or an indented block")
        elif kind == "not run" and not rest:
            problems.append(f"{block}: 'not run' without a reason")
        elif kind == "file" and block.lang not in DATA:
            problems.append(f"{block}: 'file:' on a block that is not data")
        elif kind == "run by":
            test = ROOT / rest
            if not (test.is_file() and rest.startswith("tests/")):
                problems.append(f"{block}: run by {rest}: no such test")
            elif block.page.name not in test.read_text(encoding="utf-8"):
                problems.append(f"{block}: {rest} does not read {block.page.name}")
    assert not problems, "\n".join(problems)


def test_the_pages_have_blocks_that_run():
    """The mechanism has teeth: the README and the host pages keep blocks that are run."""
    for name in ("README.md", "hosts.md", "container.md"):
        page = next(p for p in PAGES if p.name == name)
        assert any(runnable(b) for b in blocks(page)), name


def _environment(fmu_dir: Path) -> dict[str, str]:
    env = dict(os.environ, MBSS_FMU_DIR=str(fmu_dir), MPLBACKEND="Agg")
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


def run_block(block: Block, folder: Path, fmu_dir: Path) -> None:
    """Run a snippet or a block of commands in ``folder``; fail naming the block and what it
    printed."""
    text = block.text.replace("dist/", f"{fmu_dir}/")
    if block.lang == "python":
        argv = [sys.executable, "-c", text]
    else:
        argv = ["bash", "-c", f"set -euo pipefail\n{text}"]
    proc = subprocess.run(argv, cwd=folder, env=_environment(fmu_dir), capture_output=True,
                          text=True, timeout=TIMEOUT, check=False)
    assert proc.returncode == 0, (f"{block} exited {proc.returncode}:\n{block.text}\n"
                                  f"stdout: {proc.stdout[-2000:]}\nstderr: {proc.stderr[-3000:]}")


RUN_PAGES = [p for p in PAGES if any(runnable(b) for b in blocks(p))]


@pytest.mark.slow  # the README's tour runs a check, a report without studies and a sweep
@pytest.mark.parametrize("page", RUN_PAGES, ids=[p.name for p in RUN_PAGES])
def test_the_blocks_of_a_page_run(page, fmu_dir, tmp_path):
    fmu_dir = Path(fmu_dir).resolve()
    for block in blocks(page):
        if block.marker and block.marker[0] == "file":
            (tmp_path / block.marker[1]).write_text(block.text, encoding="utf-8")
        elif runnable(block):
            run_block(block, tmp_path, fmu_dir)


def test_markers_are_read_as_written(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("Text.\n\n    mbss list\n\n<!-- not run: a reason -->\n\n    mbss build\n\n"
                    "<!-- file: a.toml -->\n\n```toml\nx = 1\n```\n\n"
                    "* item\n\n  <!-- run by tests/test_readme.py -->\n\n  ```python\n"
                    "  print(1)\n  ```\n\n<!-- not a marker -->\n\n```python\nprint(2)\n```\n")
    found = [(b.lang, b.marker, runnable(b)) for b in blocks(page)]
    assert found == [("", None, True), ("", ("not run", "a reason"), False),
                     ("toml", ("file", "a.toml"), False),
                     ("python", ("run by", "tests/test_readme.py"), False),
                     ("python", None, True)]
