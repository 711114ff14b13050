"""The process pool's start-up hooks: the fork server started early, work done meanwhile.

No timing is asserted: what is checked is that the results and their order do not change, that
``meanwhile`` runs once in this process while the jobs are out, and that the report's processes
import python-control only for the paper table.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from harness.parallel import run_parallel, start_workers


def _pid_and_square(x: int) -> tuple[int, int]:
    return os.getpid(), x * x


@pytest.mark.parametrize("workers", [1, 2])
def test_meanwhile_runs_once_here_and_the_results_keep_their_order(workers):
    start_workers(["json"])
    calls, done = [], []
    out = run_parallel(_pid_and_square, list(range(6)), workers=workers, cost=lambda x: x,
                       on_done=lambda k, r: done.append(k),
                       meanwhile=lambda: calls.append(os.getpid()))
    assert [square for _, square in out] == [x * x for x in range(6)]
    assert calls == [os.getpid()] and sorted(done) == list(range(6))
    assert ({pid for pid, _ in out} == {os.getpid()}) == (workers == 1)


def test_the_report_module_does_not_import_python_control():
    code = ("import sys, harness.paper.report, harness.paper.render; "
            "print('control' in sys.modules, 'scipy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]


def test_the_paper_package_still_exports_its_names():
    import harness.paper as paper
    from harness.paper.nonlinear_loops import Y_MIN
    from harness.paper.rows import PaperRow
    from harness.paper.table import paper_table

    assert (paper.Y_MIN, paper.PaperRow, paper.paper_table) == (Y_MIN, PaperRow, paper_table)
    assert set(paper.__all__) <= set(dir(paper)) | set(paper._LAZY)
    with pytest.raises(AttributeError, match="no_such_name"):
        paper.no_such_name  # noqa: B018


def test_a_long_temporary_folder_gets_spawned_workers_not_an_af_unix_error(monkeypatch, tmp_path):
    """The fork server's socket lives under TMPDIR; past the AF_UNIX limit the pool spawns."""
    import tempfile

    from harness import parallel

    long = tmp_path / ("d" * 100)
    long.mkdir()
    monkeypatch.setenv("MBSS_TEMP_ROOT", str(tmp_path))  # the process's own root left alone
    monkeypatch.setattr(tempfile, "tempdir", str(long))
    assert not parallel._short_temp_dir()
    assert parallel._context().get_start_method() == "spawn"
    monkeypatch.setattr(tempfile, "tempdir", "/tmp")
    assert parallel._short_temp_dir()
