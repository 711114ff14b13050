"""Row builders of the sec. IV claims: "the nonlinear loop settles at y_claim".

A claim matches only if y_claim is a stable closed-loop equilibrium outside the magnet that the
continuous-time loop, started off the operating point, actually ends at.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..errors import PaperDataError
from .linear import Builder
from .model import Design
from .nonlinear_loops import (
    INITIAL_GAP,
    NonlinearLoop,
    equilibria,
    observer_loop,
    run_continuous,
    static_loop,
)
from .printed import Printed, parse_printed
from .rows import Context, PaperRow, make_row

__all__ = ["CLAIM_KINDS", "claim_row", "judge_claim"]

#: The controllers of sec. IV.
CLAIM_KINDS = ("state_feedback", "observer", "lqr")


def _loop(kind: str, cx: Context, d: Design, matrices) -> NonlinearLoop:
    if kind == "observer":
        return observer_loop(cx.plant, cx.x_op, d, *matrices)
    gain = -d.K_lqr if kind == "lqr" else d.K
    return static_loop(cx.plant, cx.x_op, gain)


def _outcome(loop: NonlinearLoop) -> dict[str, Any]:
    return {"equilibria": equilibria(loop), "simulation": run_continuous(loop, INITIAL_GAP)}


def claim_row(kind: str) -> Builder:
    """A sec. IV claim for the controller ``kind`` (one of :data:`CLAIM_KINDS`)."""
    if kind not in CLAIM_KINDS:
        raise PaperDataError(f"claim kind {kind!r}: expected one of {', '.join(CLAIM_KINDS)}")

    def build(art: Mapping[str, Any], cx: Context) -> PaperRow:
        if "printed" not in art:
            raise PaperDataError(f"artefact {art['name']!r}: missing key 'printed' (the claim)")
        claim = parse_printed(art["printed"])
        outcomes = [
            _outcome(_loop(kind, cx, d, m))
            for d, m in ((cx.d_paper, cx.paper), (cx.d_exact, cx.exact))
        ]
        verdict, note = judge_claim(claim, outcomes[0])
        return make_row(art, "from_printed", outcomes[0], outcomes[1], printed=claim,
                        verdict=verdict, note=note)

    return build


def _where(equilibria: Sequence[Mapping[str, Any]]) -> str:
    """The equilibria outside the magnet, then those inside it, in words."""
    physical = [q for q in equilibria if not q["inside_magnet"]]
    where = ", ".join(
        f"y = {q['y']:.6g} m ({'stable' if q['stable'] else 'unstable'})" for q in physical
    ) or "none"
    inside = [q for q in equilibria if q["inside_magnet"]]
    if inside:
        where += "; inside the magnet (y <= y_min): " + ", ".join(
            f"y = {q['y']:.3g} m, i = {q['i']:.3g} A" for q in inside
        )
    return where


def _ran(sim: Mapping[str, Any]) -> str:
    """The simulation's outcome in words."""
    if sim["contact_t"] is not None:
        return (
            f"from y = {INITIAL_GAP} m the ball reaches the magnet at t = {sim['contact_t']:.4f} s"
        )
    return f"from y = {INITIAL_GAP} m: " + ", ".join(
        f"y({t:g} s) = {y:.6g} m" for t, y in zip(sim["t"], sim["y"], strict=True)
    )


def judge_claim(claim: Printed, outcome: Mapping[str, Any]) -> tuple[str, str]:
    """'match' iff the claimed gap is a stable physical equilibrium the simulation ends at."""
    half_unit = 0.5 * 10.0 ** -(claim.decimals or 0)
    y_last = outcome["simulation"]["y"][-1]
    reached = [
        q
        for q in outcome["equilibria"]
        if not q["inside_magnet"]
        and q["stable"]
        and abs(q["y"] - claim.value) <= half_unit
        and y_last is not None
        and abs(y_last - q["y"]) <= half_unit
    ]
    if reached:
        return "match", ""
    return "not an equilibrium", (
        f"claimed y = {claim.value:g} m is not a stable closed-loop equilibrium; closed-loop "
        f"equilibria with y > y_min: {_where(outcome['equilibria'])}; "
        f"{_ran(outcome['simulation'])}"
    )
