"""What a figure of the report must be to be read: the rules, checked on the drawn figure.

:func:`figure_problems` draws a matplotlib figure and returns a list of problems (empty: none),
each naming the axes and the text:

* **readable text**: every visible text (tick labels, axis labels, titles, legends) is at least
  :data:`MIN_PT` points as the page shows it. A text of ``s`` pt in a PNG saved at ``dpi`` and
  shown ``k`` times its natural size on a 96 px/inch screen is ``s * dpi / 96 * k`` pt there;
  the report shows every figure on its own line, at most :data:`PAGE_WIDTH_PX` CSS px wide
  (the page's 1100 px column less its padding), so ``k = min(1, PAGE_WIDTH_PX / PNG width)``;
* **no overlapping tick labels**: the window extents of the visible tick labels of each axis
  (major and minor together) do not intersect;
* **no empty axes**: every visible axes has data (a line with a point, a filled collection, an
  image or a bar);
* **legends outside the data**: no legend box lies over any visible axes' plotting area (the
  report places every legend beside or below its panels);
* **nothing cut off**: every text and legend lies inside the figure (a legend wider than its
  figure loses its ends in the PNG).
"""

from __future__ import annotations

__all__ = ["MIN_PT", "PAGE_WIDTH_PX", "figure_problems", "shown_scale"]

MIN_PT = 8.0
PAGE_WIDTH_PX = 1068


def shown_scale(fig, dpi: float, width_px: float = PAGE_WIDTH_PX) -> float:
    """How much the page shrinks the PNG of ``fig`` saved at ``dpi`` (1: natural size)."""
    return min(1.0, width_px / (fig.get_figwidth() * dpi))


def _texts(fig):
    """Every visible, non-empty text artist of the figure that is drawn (a tick label outside
    its axis' limits is not)."""
    from matplotlib.text import Text

    off = set()
    for ax in fig.axes:
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = sorted((lo, hi))
            for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
                if not lo - 1e-12 * abs(hi - lo) <= tick.get_loc() <= hi + 1e-12 * abs(hi - lo):
                    off.update((id(tick.label1), id(tick.label2)))
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()
            and _shown(t) and id(t) not in off]


def _shown(artist) -> bool:
    """Visible along its whole chain of parents (a hidden axes hides its texts)."""
    axes = getattr(artist, "axes", None)
    return axes is None or axes.get_visible()


def _has_data(ax) -> bool:
    lines = any(len(line.get_xdata()) for line in ax.get_lines() if line.get_visible())
    collections = any(c.get_visible() and (len(c.get_offsets()) or
                                           (c.get_array() is not None and c.get_array().size) or
                                           len(c.get_paths()))
                      for c in ax.collections)
    bars = any(p.get_visible() and p.get_height() != 0 for p in ax.patches
               if hasattr(p, "get_height"))
    return lines or collections or bars or bool(ax.images)


def _tick_overlaps(ax, renderer, name: str) -> list[str]:
    axis = ax.xaxis if name == "x" else ax.yaxis
    lo, hi = sorted(ax.get_xlim() if name == "x" else ax.get_ylim())
    boxes = []
    for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
        label = tick.label1
        if not (label.get_visible() and label.get_text().strip()):
            continue
        if not lo - 1e-12 * abs(hi - lo) <= tick.get_loc() <= hi + 1e-12 * abs(hi - lo):
            continue
        boxes.append((label.get_text(), label.get_window_extent(renderer)))
    problems = []
    for k, (text, box) in enumerate(boxes):
        for other, obox in boxes[k + 1:]:
            if box.overlaps(obox) and box.intersection(box, obox).width > 0.5 and \
                    box.intersection(box, obox).height > 0.5:
                problems.append(f"{_name(ax)}: {name} tick labels {text!r} and {other!r} overlap")
    return problems


def _name(ax) -> str:
    return f"axes {ax.get_title()!r}" if ax.get_title() else "an untitled axes"


def figure_problems(fig, *, dpi: float, width_px: float = PAGE_WIDTH_PX,
                    min_pt: float = MIN_PT) -> list[str]:
    """The problems of ``fig`` (saved at ``dpi``, shown at most ``width_px`` wide) against the
    rules of this module; an empty list when it follows all of them."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    scale = shown_scale(fig, dpi, width_px)
    problems = []
    for text in _texts(fig):
        shown = text.get_fontsize() * dpi / 96.0 * scale
        if shown < min_pt - 1e-9:
            problems.append(f"text {text.get_text()[:40]!r} is {shown:.1f} pt as shown "
                            f"(< {min_pt:g} pt)")
    axes = [ax for ax in fig.axes if ax.get_visible()]
    for ax in axes:
        if not _has_data(ax):
            problems.append(f"{_name(ax)} is empty")
        problems += _tick_overlaps(ax, renderer, "x") + _tick_overlaps(ax, renderer, "y")
    legends = [*fig.legends, *(ax.get_legend() for ax in axes if ax.get_legend() is not None)]
    canvas = fig.bbox
    for artist in [*legends, *_texts(fig)]:
        box = artist.get_window_extent(renderer)
        if box.x0 < canvas.x0 - 1 or box.x1 > canvas.x1 + 1 or box.y0 < canvas.y0 - 1 or \
                box.y1 > canvas.y1 + 1:
            what = getattr(artist, "get_text", lambda: "a legend")()
            problems.append(f"{what[:40]!r} is cut off at the figure's edge")
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in axes:
            area = ax.get_window_extent(renderer)
            inter = box.intersection(box, area)
            if inter is not None and inter.width > 1 and inter.height > 1:
                problems.append(f"a legend lies over the plotting area of {_name(ax)}")
    return problems
