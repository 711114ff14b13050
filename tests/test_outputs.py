"""What the harness writes and shows: file modes (the umask), decimated traces (the same
envelope), mbss fmu, the process pool behind check and report."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from harness.cli import main
from harness.parallel import run_parallel
from harness.plot import column_index, decimate
from harness.result import atomic_output
from reference.atomic import atomic_output as reference_atomic_output

# -- file modes --------------------------------------------------------------------------------

@pytest.fixture
def umask():
    """Set a umask for one test and put the old one back."""
    old = os.umask(0o022)
    os.umask(old)

    def set_(value: int) -> None:
        os.umask(value)

    yield set_
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077])
@pytest.mark.parametrize("writer", [atomic_output, reference_atomic_output])
def test_atomic_output_gives_files_the_users_umask(tmp_path, umask, mask, writer):
    umask(mask)
    target = tmp_path / "out.csv"
    with writer(target) as tmp:
        tmp.write_text("x\n")
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask  # as open(..., "w") gives
    plain = tmp_path / "plain.txt"
    plain.write_text("x\n")
    assert stat.S_IMODE(target.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)


def test_an_explicit_mode_still_wins(tmp_path, umask):
    umask(0o077)
    with reference_atomic_output(tmp_path / "r.csv", mode=0o644) as tmp:
        tmp.write_text("x\n")
    assert stat.S_IMODE((tmp_path / "r.csv").stat().st_mode) == 0o644


def test_run_outputs_follow_the_umask(fmu_dir, tmp_path, umask):
    from harness.runs import run_scenario

    umask(0o002)
    out = run_scenario("linear_lqr", output_dir=tmp_path, stop_time=0.05, plot=True,
                       fmu_dir=fmu_dir)
    for path in (out.csv, out.json, out.png):
        assert stat.S_IMODE(path.stat().st_mode) == 0o664, path


# -- decimation ---------------------------------------------------------------------------------

def _envelope(t, y, columns, span):
    col = column_index(t, columns, span)
    return {c: (y[col == c].min(), y[col == c].max()) for c in np.unique(col)}


@pytest.mark.parametrize("columns", [1, 7, 100, 900])
def test_decimation_keeps_every_columns_min_and_max(columns):
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 50.0, 50_001)
    y = np.sin(t) + 0.01 * rng.standard_normal(t.size)
    y[[17, 20_000, 49_999]] = [5.0, -7.0, 3.0]  # single-sample spikes must survive
    td, yd = decimate(t, y, columns)
    assert len(td) <= 2 * columns + 2 < len(t)
    assert np.all(np.diff(td) > 0)  # a subsequence, in time order
    assert td[0] == t[0] and td[-1] == t[-1]
    span = (t[0], t[-1])
    assert _envelope(td, yd, columns, span) == _envelope(t, y, columns, span)
    assert yd.max() == 5.0 and yd.min() == -7.0


def test_short_traces_are_drawn_as_they_are():
    t, y = np.arange(10.0), np.arange(10.0) ** 2
    td, yd = decimate(t, y, 5)
    assert np.array_equal(td, t) and np.array_equal(yd, y)


def test_a_figure_draws_far_fewer_points_than_the_run(harness_run, tmp_path):
    from harness.plot import plot_result

    result = harness_run("linear_observer")
    drawn = []
    import matplotlib.axes

    real = matplotlib.axes.Axes.plot

    def counted(self, *args, **kwargs):
        lines = real(self, *args, **kwargs)
        drawn.extend(len(line.get_xdata()) for line in lines)
        return lines

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(matplotlib.axes.Axes, "plot", counted)
        plot_result(result, tmp_path / "run.png")
    assert len(result.array) == 50_001
    assert drawn and max(drawn) <= 2 * 1100 + 2  # 11 in at 100 dpi


@pytest.mark.parametrize(("name", "label"), [("servo_setpoint_steps", "set point y_ref"),
                                           ("linear_observer", "set point y_op")])
def test_the_figure_draws_the_set_point_in_force(harness_run, tmp_path, name, label):
    """A scenario that moves y_ref draws y_ref as applied, not the design point y_op."""
    import matplotlib.figure

    from harness.plot import _draw_result

    result = harness_run(name)
    fig = matplotlib.figure.Figure(figsize=(11, 7.5), dpi=100)
    _draw_result(fig, result, None)
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    assert set(lines) == {"y", label}
    if label.endswith("y_ref"):  # the schedule's steps, drawn (decimated: its extremes kept)
        drawn = lines[label].get_ydata()
        assert min(drawn) == result.array["y_ref"].min()
        assert max(drawn) == result.array["y_ref"].max()
        assert max(drawn) > result.parameters["controller"]["y_op"]


# -- mbss fmu -----------------------------------------------------------------------------------

def test_mbss_fmu_describes_the_built_fmu(fmu_dir, capsys):
    assert main(["fmu", "MaglevObserverController", "--fmu-dir", str(fmu_dir)]) == 0
    out = capsys.readouterr().out
    from fmpy import read_model_description

    md = read_model_description(str(fmu_dir / "MaglevObserverController.fmu"))
    assert md.guid in out.splitlines()[0]
    assert "z' = (A + G C) z + B du - G dy" in out  # the model's equations
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line[:1].isalpha()}
    for v in md.modelVariables:
        row = rows[v.name]
        assert row[1] == v.causality and row[3] == (v.unit or "-"), row
        if v.start is not None:
            assert row[4] == str(v.start)
        assert " ".join(row).endswith(v.description.split()[-1])


def test_mbss_fmu_takes_a_file_and_names_an_unknown_one(fmu_dir, tmp_path, capsys):
    assert main(["fmu", str(fmu_dir / "MaglevPlant.fmu")]) == 0
    assert "y' = v,   v' = g - K i^2 / (M y^2)" in capsys.readouterr().out
    assert main(["fmu", "MaglevPlnt", "--fmu-dir", str(fmu_dir)]) == 2
    assert "did you mean 'MaglevPlant'?" in capsys.readouterr().err


# -- the pool -------------------------------------------------------------------------------------

def _square(x):
    if x == 13:
        raise ValueError("13: unlucky")
    return x * x, os.getpid()


def test_run_parallel_returns_in_task_order_from_worker_processes():
    seen = []
    results = run_parallel(_square, list(range(8)), workers=2, cost=lambda x: x,
                           on_done=lambda k, r: seen.append(k))
    assert [r[0] for r in results] == [x * x for x in range(8)]
    assert sorted(seen) == list(range(8))
    assert os.getpid() not in {r[1] for r in results}
    assert seen[0] in (7, 6)  # the dearest were started first


def test_run_parallel_raises_a_tasks_exception():
    with pytest.raises(ValueError, match="13: unlucky"):
        run_parallel(_square, [1, 13, 2], workers=2)
    assert run_parallel(_square, [3], workers=2)[0][1] == os.getpid()  # one task: here
