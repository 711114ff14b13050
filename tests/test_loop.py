"""harness.loop.end_conditions, the one place the end conditions of a run are written.

Driven on the loop's own buffers with stand-in instances (no FMU): the real FMUs refuse
non-finite parameters and reach contact before any value overflows, so the non-finite end
cannot be reached through them.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from harness.loop import Loop, end_conditions, make_sides
from harness.wiring import Connection

NAN, INF = math.nan, math.inf


def loop_with(y_max=None, *, contact_output=True):
    plant = SimpleNamespace(name="P", real_outputs=("y", "v", "i"), real_inputs=("e",),
                            bool_outputs=("contact",) if contact_output else ())
    controller = SimpleNamespace(name="C", real_outputs=("e",), real_inputs=("y", "v", "i"),
                                 bool_outputs=())
    conns = [Connection("plant", "e", "controller", "e")]
    sides, out, bool_out = make_sides(plant, controller, conns)
    lp = Loop(plant=sides["plant"], controller=sides["controller"], out=out, bool_out=bool_out,
              data=np.zeros((3, 4)), bdata=np.zeros((3, len(bool_out)), dtype=np.int32),
              errors=[], t0=0.0, h=0.5, n=2, y_max=y_max)
    return lp, end_conditions(lp)


def record(lp, k, values, contact=False):
    """What the loop does at t_k: outputs read into the shared buffers, then row k recorded."""
    lp.out[:] = values
    if len(lp.bool_out):
        lp.bool_out[0] = int(contact)
    lp.data[k] = values


@pytest.mark.parametrize(
    "values, contact, y_max, expected",
    [
        ((0.06, 0.0, 0.8, 8.0), False, 1.0, None),
        ((0.06, 0.0, 0.8, NAN), False, None, (1, "error", "non-finite value of C.e at t = 0.5 s")),
        ((INF, 0.0, -INF, 8.0), True, 1.0,
         (1, "error", "non-finite value of P.y, P.i at t = 0.5 s")),
        ((1e308, 1e308, 0.8, 8.0), False, None, None),  # the sum overflows, no value does
        ((0.005, -1.0, 0.8, 8.0), True, 1.0,
         (2, "contact", "ball at the magnet face (y = 0.005 m) at t = 0.5 s")),
        ((1.5, 1.0, 0.8, 8.0), False, 1.0,
         (2, "bound", "y = 1.5 m exceeds y_max = 1 m at t = 0.5 s")),
        ((1.5, 1.0, 0.8, 8.0), False, None, None),  # no bound, no end
    ],
    ids=["running", "nan", "inf", "overflowing_sum", "contact", "bound", "unbounded"],
)  # fmt: skip
def test_end_conditions(values, contact, y_max, expected):
    lp, ended = loop_with(y_max)
    record(lp, 1, values, contact)
    assert ended(1, 0.5) == expected


def test_without_a_contact_output_contact_never_ends_a_run():
    lp, ended = loop_with(contact_output=False)
    record(lp, 0, (0.005, -1.0, 0.8, 8.0))
    assert len(lp.bool_out) == 0 and ended(0, 0.0) is None


# -- the wiring as the loop sets it: straight from the output buffer, or gathered ---------------

@pytest.mark.parametrize("connections, inputs", [
    # a permutation of a contiguous block: set straight from the buffer, in the block's order
    ({"controller.y": "plant.v", "controller.v": "plant.y"}, ("v", "y", "i")),
    # one output to two inputs: not one block, gathered into the input buffer first
    ({"controller.v": "plant.y"}, ("y", "y", "i")),
], ids=["permuted", "gathered"])
def test_each_input_takes_its_planned_output(fmu_dir, connections, inputs):
    import dataclasses
    from types import MappingProxyType

    from harness.scenario import load_scenario
    from harness.session import simulate

    base = load_scenario("linear_state_feedback").with_overrides(stop_time=0.2)
    result = simulate(dataclasses.replace(base, connections=MappingProxyType(connections)),
                      fmu_dir=fmu_dir)
    assert result.status == "ok", result.message
    c = result.parameters["controller"]
    y, v, i = (result[name] for name in inputs)  # what the controller's y, v, i inputs held
    expected = c["e_op"] + c["K1"] * (y - c["y_op"]) + c["K2"] * v + c["K3"] * (i - c["i_op"])
    np.testing.assert_allclose(result["e"], expected, rtol=1e-13, atol=1e-12)
