"""Time-varying inputs of a scenario (``[inputs]``): which FMU input no connection feeds each
signal drives, and its values on the communication grid.

The values are held over each step as harness/CONTRACT.md specifies ("Sampled-data semantics
of the harness", the [inputs] paragraph); :mod:`harness.loop` sets them with the connected
inputs, and the value at t0 also in initialisation mode.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .errors import UnknownVariableError, nearest
from .wiring import ROLES, Connection, FMUInterface

__all__ = ["Feed", "plan_inputs", "step_values"]

#: Slack on the comparison of a step time with t_k = t0 + k h, relative to h: a step time
#: written as a decimal (2.0) meets the grid point computed as t0 + k h despite rounding.
GRID_SLACK = 1e-9


@dataclass(frozen=True)
class Feed:
    """The driven inputs of one FMU and their values.

    ``names``: the inputs; ``values``: (N + 1, len(names)) float64, row k the values held over
    [t_k, t_k + h].
    """

    names: tuple[str, ...]
    values: np.ndarray


def step_values(steps, times: np.ndarray, h: float) -> np.ndarray:
    """The piecewise-constant signal ``steps`` ((t, value) pairs) at ``times`` (shape (n,))."""
    t_steps = np.array([t for t, _ in steps])
    values = np.array([v for _, v in steps])
    k = np.searchsorted(t_steps, times + GRID_SLACK * h, side="right") - 1
    return values[np.maximum(k, 0)]


def plan_inputs(inputs: Mapping[str, tuple], sides: Mapping[str, FMUInterface],
                conns: list[Connection], *, t0: float, h: float, n: int) -> dict[str, Feed]:
    """``{role: Feed}`` of a scenario's ``[inputs]`` ({} without any).

    Raises
    ------
    UnknownVariableError
        A key that names no Real input of the plant or the controller, or an input that a
        connection already feeds.
    """
    fed = {(c.dst_role, c.dst): str(c) for c in conns}
    times = t0 + np.arange(n + 1) * h
    by_role: dict[str, list] = {}
    for key, steps in inputs.items():
        role, _, name = key.partition(".")
        if role not in sides:
            raise UnknownVariableError(f"inputs.{key}: expected 'plant.<input>' or "
                                       "'controller.<input>'")
        names = sides[role].real_inputs
        if name not in names:
            raise UnknownVariableError(
                f"inputs.{key}: {sides[role].name} ({role}) has no Real input {name!r}"
                f"{nearest(name, names)}; its Real inputs: {', '.join(names)}")
        if (role, name) in fed:
            raise UnknownVariableError(f"inputs.{key}: the input is connected "
                                       f"({fed[role, name]}); expected an unconnected input")
        by_role.setdefault(role, []).append((name, step_values(steps, times, h)))
    # the plant's first, then the controller's (ROLES order): the order of the trace columns
    return {role: Feed(tuple(m for m, _ in rows), np.column_stack([v for _, v in rows]))
            for role in ROLES if (rows := by_role.get(role))}
