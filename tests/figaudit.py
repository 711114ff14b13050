"""Record every PNG the report's and the studies' figure functions write, with the problems
:func:`harness.paper.figcheck.figure_problems` finds in it (the figure as drawn)."""

from __future__ import annotations

import contextlib
from pathlib import Path

import pytest

from harness.paper.figcheck import figure_problems


@contextlib.contextmanager
def audited():
    """``[(file name, problems)]``, filled while the block draws figures in this process."""
    import harness.paper.response_figures
    import harness.plot
    import harness.sweep.figures

    found = []
    original = harness.plot.png_figure

    @contextlib.contextmanager
    def recording(path, *, figsize, dpi, layout="constrained"):
        with original(path, figsize=figsize, dpi=dpi, layout=layout) as fig:
            yield fig
            found.append((Path(path).name, figure_problems(fig, dpi=dpi)))

    with pytest.MonkeyPatch.context() as mp:
        for module in (harness.sweep.figures, harness.paper.response_figures):
            mp.setattr(module, "png_figure", recording)
        yield found
