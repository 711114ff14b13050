"""A sweep spec thinned to a few points: the coarse runs of the studies (``mbss report``'s quick
studies, the tests)."""

from __future__ import annotations

import dataclasses
import math

from .spec import Axis, SweepSpec

__all__ = ["coarse_spec"]


def _thinnable(axis: Axis) -> bool:
    """A one-parameter numeric axis (a design list or run settings are kept whole)."""
    return len(axis.columns) == 1 and axis.columns[0] not in ("scenario", "algorithm") and all(
        isinstance(level[0], float) for level in axis.levels)


def _thin(axis: Axis, keep: int) -> Axis:
    """About ``keep`` levels evenly spaced around (and always including) the middle one."""
    n, mid = len(axis.levels), len(axis.levels) // 2
    stride = n if keep <= 1 else math.ceil((n - 1) / (keep - 1))
    picks = [k for k in range(mid % stride, n, stride)]
    return Axis(axis.name, axis.columns, tuple(axis.levels[k] for k in picks))


def coarse_spec(spec: SweepSpec, *, max_points: int) -> SweepSpec:
    """``spec`` thinned to at most about ``max_points``: numeric axes lose levels (the longest
    first), the sample keeps its first draws; designs and run settings are kept whole."""
    axes = list(spec.axes)
    fixed = math.prod(len(a.levels) for a in axes if not _thinnable(a)) if axes else 1
    while axes and math.prod(len(a.levels) for a in axes) > max(max_points, fixed):
        k = max((i for i, a in enumerate(axes) if _thinnable(a) and len(a.levels) > 1),
                key=lambda i: len(axes[i].levels), default=None)
        if k is None:
            break
        axes[k] = _thin(axes[k], max(1, len(axes[k].levels) // 2))
    digest = f"{spec.digest}-coarse-{max_points}"
    return dataclasses.replace(spec, axes=tuple(axes),
                               n_samples=min(spec.n_samples, max_points), digest=digest)
