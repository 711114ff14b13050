"""ToyPI written a second time, for the independent reference (docs/add-an-fmu.md).

The same law as ToyPI.py, from its docstring alone: ``e = e_op + k_p (y - y_set) + k_v v
+ k_c (i - i_op) + k_i z`` with ``z' = y - y_set``, the inputs held over a hold interval
(``z+ = z + h (y - y_set)``). ``MODEL`` registers it in :data:`reference.implemented.MODELS`
when this folder is on ``$MBSS_MODEL_PATH``. Nothing here imports ``fmu_src`` or ``harness``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reference.implemented import Model

PARAMETERS = {"y_set": 0.06, "i_op": 0.8, "e_op": 8.0, "k_p": 6350.0, "k_v": 357.0,
              "k_c": -357.0, "k_i": 2880.0}


@dataclass(frozen=True, eq=False)
class ToyPIReference:
    """The controller interface of :class:`reference.components.Controller`; ``z`` (1,)."""

    fmu: str
    params: dict
    h: float
    inputs: tuple[int, ...]
    feedthrough = True
    observer = False
    output_names = ("e",)
    n_state = 1

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)

    def output(self, z, xin, ext=None) -> tuple[float, tuple]:
        p = self.params
        e = (p["e_op"] + p["k_p"] * (xin[0] - p["y_set"]) + p["k_v"] * xin[1]
             + p["k_c"] * (xin[2] - p["i_op"]) + p["k_i"] * float(z[0]))
        return e, ()

    def step(self, z, e: float, xin, ext=None) -> np.ndarray:
        return z + self.h * (xin[0] - self.params["y_set"])

    def deriv(self, z, e: float, xin, ext=None) -> np.ndarray:
        return np.array([xin[0] - self.params["y_set"]])


def _make(fmu, params, h, inputs, y_ref0):
    del y_ref0  # no set-point design
    return ToyPIReference(fmu, params, h, inputs)


MODEL = Model("controller", PARAMETERS, _make, design=None, state_from_inputs=True)
