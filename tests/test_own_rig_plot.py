"""mbss run --plot: the full run beside a zoom, titles that fit and name the design, units."""

from __future__ import annotations

import itertools

import pytest

from harness.plot import FIGSIZE, _draw_result, png_figure, run_title
from harness.runs import run_scenario

pytestmark = pytest.mark.slow  # many run figures drawn and measured


def _texts(fig):
    """Every visible, non-empty text of ``fig`` with its window extent (after a draw): the
    figure's title and texts, and each axes' (:func:`_axis_texts`)."""
    renderer = fig.canvas.get_renderer()
    texts = [fig._suptitle, *fig.texts, *(t for ax in fig.axes for t in _axis_texts(ax)),
             *(t for ax in fig.axes for t in ax.texts)]
    unique = {id(t): t for t in texts if t is not None}.values()  # suptitle is in fig.texts
    return [(t.get_text(), t.get_window_extent(renderer)) for t in unique
            if t.get_visible() and t.get_visible() and t.get_text().strip()]


def _axis_texts(ax):
    """The texts of an axes that are drawn: titles, labels, the tick labels matplotlib lays
    out for the current view (``Axis._update_ticks``, what ``Axis.draw`` draws), the offset
    texts and its legend's."""
    ticks = [t.label1 for axis in (ax.xaxis, ax.yaxis) for t in axis._update_ticks()
             if t.label1.get_visible()]
    legend = ax.get_legend()
    return {ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label,
            ax.xaxis.offsetText, ax.yaxis.offsetText, *ticks,
            *(legend.get_texts() if legend is not None else ())}


def overlaps(fig) -> list[str]:
    """Pairs of texts that overlap, and texts outside the figure."""
    fig.canvas.draw()
    box = fig.bbox
    texts = _texts(fig)
    problems = [f"{t!r} outside the figure" for t, b in texts
                if b.x0 < box.x0 - 1 or b.x1 > box.x1 + 1 or b.y0 < box.y0 - 1
                or b.y1 > box.y1 + 1]
    for (ta, a), (tb, b) in itertools.combinations(texts, 2):
        if a.overlaps(b) and a.width > 0 and b.width > 0:
            inter_w = min(a.x1, b.x1) - max(a.x0, b.x0)
            inter_h = min(a.y1, b.y1) - max(a.y0, b.y0)
            if inter_w > 0.5 and inter_h > 0.5:
                problems.append(f"{ta!r} overlaps {tb!r}")
    return problems


CASES = {
    "servo_model_error": {},
    "servo_force_step": {},
    "servo_keep_gap": {"controller.use_lqr": False},
    "nonlinear_observer_keep_gap": {"controller.p1": -3.0},
    "linear_lqr": {},
    "nonlinear_state_feedback_keep_gap_saturated": {},
}


@pytest.fixture(scope="module")
def drawn(fmu_dir, tmp_path_factory):
    """``{name: (RunOutput, Figure)}``: each case run with --plot, and its figure laid out."""
    folder = tmp_path_factory.mktemp("plots")
    out = {}
    for name, sets in CASES.items():
        run = run_scenario(name, output_dir=folder, overrides=sets, plot=True, fmu_dir=fmu_dir,
                           stop_time=8.0 if name != "servo_model_error" else None, expect=False)
        assert run.png is not None and run.png.stat().st_size > 10_000
        holder = []
        with png_figure(folder / f"{name}_again.png", figsize=FIGSIZE, dpi=100) as fig:
            _draw_result(fig, run.result, run_title(run.result, overrides=sets,
                                                    switches=run.summary.switches),
                         summary=run.summary)
            holder.append(fig)
        out[name] = run, holder[0]
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_no_text_overlaps_or_leaves_the_figure(drawn, name):
    assert overlaps(drawn[name][1]) == []


def test_the_overlap_test_bites():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4, 3))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_title("a title long enough to run off the figure on both of its sides, surely")
    ax.text(0.5, 0.5, "here")
    ax.text(0.5, 0.5, "there")
    problems = overlaps(fig)
    assert any("outside the figure" in p for p in problems)
    assert any("'here' overlaps 'there'" in p for p in problems)


@pytest.mark.parametrize("name", list(CASES))
def test_every_label_has_its_unit(drawn, name):
    fig = drawn[name][1]
    for ax in fig.axes:
        label = ax.get_ylabel()
        assert label.endswith("]") and "[" in label, label
    bottom = fig.axes[-2:]
    assert [ax.get_xlabel() for ax in bottom] == ["time [s]", "time [s]"]


@pytest.mark.parametrize(("name", "has", "lacks"), [
    ("servo_model_error", ["servo LQR Q = diag(1e+07, 1e+05, 1e+04, 1e+08)", "Kz = 10000"],
     ["p = ("]),
    ("servo_keep_gap", ["servo poles p = (-5, -10, -20, -3) 1/s", "Kz = 1071.43",
                        "controller.use_lqr = False"], ["Q ="]),
    ("linear_lqr", ["LQR: Q = (9, 0, 0), Ru = 1, K = (4095.87"], ["p = ("]),
    ("nonlinear_observer_keep_gap", ["observer: p = (-3, -10, -20) 1/s, q = (-5, -10, -20)",
                                     "[contact at t = "], ["Q ="]),
    ("nonlinear_state_feedback_keep_gap_saturated", ["state feedback: p = (-5, -10, -20) 1/s"],
     ["Q =", "q ="]),
])
def test_the_title_names_the_design_used(drawn, name, has, lacks):
    title = drawn[name][1]._suptitle.get_text().replace("\n", " ")
    for text in has:
        assert text in title, title
    for text in lacks:
        assert text not in title, title


def test_supply_limits_and_the_force_are_drawn(drawn):
    fig = drawn["servo_model_error"][1]
    e_axes = [ax for ax in fig.axes if ax.get_ylabel() == "coil voltage e [V]"]
    limits = [line for line in e_axes[0].get_lines() if line.get_linestyle() == "--"]
    assert sorted(line.get_ydata()[0] for line in limits) == [-50.0, 50.0]
    assert "supply limits e_min, e_max" in [t.get_text() for t in e_axes[0].get_legend().texts]
    force = [ax for ax in drawn["servo_force_step"][1].axes if ax.get_ylabel() ==
             "force f_d [N]"]
    assert len(force) == 2 and max(force[0].get_lines()[0].get_ydata()) == 0.5
    unlimited = [ax for ax in drawn["servo_force_step"][1].axes
                 if ax.get_ylabel() == "coil voltage e [V]"][0]
    assert all(line.get_linestyle() != "--" for line in unlimited.get_lines())


def test_the_zoom_shows_the_transient(drawn):
    fig = drawn["servo_force_step"][1]
    lo, hi = fig.axes[1].get_xlim()  # the zoom beside the gap's full run
    assert 1.8 < lo < 2.0 and 2.5 < hi < 4.5  # the force steps at 2 s
    assert fig.axes[1].get_title().startswith("zoom on the transient after t = 2 s")
    lo, hi = drawn["servo_model_error"][1].axes[1].get_xlim()
    assert lo == 0.0 and 0.5 < hi <= 2.0  # the first step of y_ref is at 2 s
    observer = drawn["nonlinear_observer_keep_gap"][1]
    assert observer.axes[1].get_title().startswith("zoom on the end")
    assert "y_hat" in [line.get_label() for line in observer.axes[1].get_lines()]


def test_the_servo_s_set_point_is_its_y_ref(drawn):
    """The servo regulates to y_ref (its start value without [inputs]); its y_op is unused."""
    run, fig = drawn["servo_keep_gap"]
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert labels == ["y", "set point y_ref"]
    assert run.summary.set_point_name == "y_ref" and run.summary.set_point == 0.06
    lqr = [line.get_label() for line in drawn["linear_lqr"][1].axes[0].get_lines()]
    assert lqr == ["y", "set point y_op"]
