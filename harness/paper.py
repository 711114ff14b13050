"""The paper's printed numbers, recomputed live (``mbss paper``).

Every artefact the paper prints is transcribed, as printed, in ``reference/paper_printed.toml``.
This module recomputes each of them twice:

* **from the printed matrices** -- eq. (20) exactly as printed (A21 = 296.29, ...), which is what
  the paper's own later numbers were computed from;
* **from the exact linearisation** -- the analytic Jacobian of eq. (9) at the printed operating
  point (y, v, i) = (0.06, 0, 0.8), e = E = 8, from the physical parameters alone;

and decides a verdict by a computed comparison (:func:`classify`, rule documented there).
The only numeric literals here are physical/solver settings; every printed value comes from the
TOML file, every other number is computed.

Sign conventions are the paper's: state feedback ``u = K x`` (so ``K = -place(A, B, p)``),
closed loop ``A + B K``; LQR ``u* = -K x`` (``K`` as returned by :func:`control.lqr`); observer
``x_hat' = (A + G C) x_hat + B u - G y`` with ``G = -place(A^T, C^T, q)^T`` and, since the paper
prints no observer poles ("apply steps i-iii"), ``q`` = the state-feedback poles.
"""

from __future__ import annotations

import ast
import json
import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from importlib import resources
from typing import Any

import control as ct
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "FORMATS",
    "VERDICTS",
    "PaperRow",
    "classify",
    "load_printed",
    "paper_table",
    "render",
]

VERDICTS = (
    "match",
    "rounding",
    "typo",
    "dropped scale factor",
    "not an equilibrium",
    "not printed",
)
FORMATS = ("markdown", "json")

# Physical setting not printed in the paper: the magnet face (harness/CONTRACT.md, y_min). A
# closed-loop equilibrium closer to the magnet than this is inside the magnet, not physical.
Y_MIN = 0.005  # m

# The nonlinear claims are checked on the continuous-time loop started off the operating point,
# as the project's scenarios do (y_start = 0.065 m), and sampled where the paper's figures span.
INITIAL_GAP = 0.065  # m
CHECK_TIMES = (5.0, 10.0)  # s
_RTOL, _ATOL = 1e-10, 1e-12  # solve_ivp tolerances

# Comparison rule (see classify).
EXACT_RTOL = 1e-9  # relative to the largest entry of the artefact: "equal" in floating point
MIN_SIGNIFICANT = 3  # fewer printed significant digits than this cannot claim a "match"
MAX_SCALE_EXPONENT = 12  # search printed * 10^k for k in [-12, 12] \ {0}


# --------------------------------------------------------------------------------------------
# Printed data


def load_printed() -> dict[str, Any]:
    """The transcription ``reference/paper_printed.toml`` as a dict (a fresh copy each call)."""
    text = resources.files("reference").joinpath("paper_printed.toml").read_text("utf-8")
    return tomllib.loads(text)


@dataclass(frozen=True)
class Printed:
    """One printed number: its value and the precision its digits claim.

    ``decimals`` is None for a symbolic entry (eq. 19), which is exact by nature.
    """

    value: float
    decimals: int | None
    significant: int | None


def _digits(text: str) -> tuple[int, int]:
    """(decimals, significant digits) of a printed number such as ``"-1,355.5"``."""
    body = text.strip().lstrip("+-").replace(",", "")
    decimals = len(body.split(".", 1)[1]) if "." in body else 0
    significant = len(body.replace(".", "").lstrip("0"))
    return decimals, significant


_BINOPS: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}


def _evaluate(node: ast.AST, names: Mapping[str, float]) -> float:
    """Arithmetic on names and numbers only (no calls, no attributes): eq. (19) entries."""
    if isinstance(node, ast.Expression):
        return _evaluate(node.body, names)
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in names:
        return float(names[node.id])
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_evaluate(node.left, names), _evaluate(node.right, names))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        sign = -1.0 if isinstance(node.op, ast.USub) else 1.0
        return sign * _evaluate(node.operand, names)
    raise ValueError(f"printed expression: unsupported element {ast.dump(node)}")


def parse_printed(text: str, names: Mapping[str, float] | None = None) -> Printed:
    """A printed entry: a number (``"-2.6640"``) or, given ``names``, a symbolic expression."""
    try:
        value = float(text.replace(",", ""))
    except ValueError:
        if names is None:
            raise ValueError(f"printed value {text!r} is not a number") from None
        return Printed(_evaluate(ast.parse(text, mode="eval"), names), None, None)
    return Printed(value, *_digits(text))


def _map(func: Callable[[Any], Any], nested: Any) -> Any:
    return [_map(func, item) for item in nested] if isinstance(nested, list) else func(nested)


# --------------------------------------------------------------------------------------------
# Comparison


def _grade(p: Printed, value: float, exponent: int, atol: float) -> str | None:
    """'match', 'rounding' or None for one entry compared as ``p * 10^exponent``."""
    target = p.value * 10.0**exponent
    err = abs(target - value)
    if err <= atol:
        return "match"
    if p.decimals is None or p.value == 0.0 or (value != 0.0 and target * value < 0.0):
        return None  # symbolic entries and printed zeros are exact; a sign is never rounding
    unit = 10.0 ** (exponent - p.decimals)  # one unit of the last printed digit
    slack = 1.0 + 1e-9
    if err <= 0.5 * unit * slack and p.significant >= MIN_SIGNIFICANT:
        return "match"
    if err < unit * slack:
        return "rounding"
    return None


def _index(k: int, shape: tuple[int, ...]) -> str:
    return "(" + ",".join(str(i + 1) for i in np.unravel_index(k, shape)) + ")" if shape else ""


def _explain(p: Printed, value: float, atol: float) -> str:
    """Why one entry fails: a sign, a power of ten, both, or neither."""
    flipped = Printed(-p.value, p.decimals, p.significant)
    for k in sorted(range(-MAX_SCALE_EXPONENT, MAX_SCALE_EXPONENT + 1), key=abs):
        for cand, what in ((p, ""), (flipped, "sign flipped")):
            if _grade(cand, value, k, atol):
                scale = f"printed x 10^{k} matches" if k else ""
                return ", ".join(s for s in (what, scale) if s)
    return "no sign or power of ten reconciles it"


def classify(printed: Any, value: Any) -> tuple[str, str]:
    """Verdict and note for a printed artefact against a computed one (same shape).

    ``printed`` holds :class:`Printed` entries or printed strings (``"-2.6640"``).

    Rule, entry by entry (``unit`` = one unit of the last printed digit):

    * equal within ``EXACT_RTOL`` x the artefact's largest entry -> match;
    * printed zeros and symbolic entries must be equal; a sign difference is never rounding;
    * ``|printed - value| <= unit / 2`` with at least ``MIN_SIGNIFICANT`` printed significant
      digits -> match (the printed digits are the value rounded for display);
    * ``|printed - value| < unit`` -> rounding (truncated, or too few digits to be a match,
      e.g. x10 = 0.06 for 0.0571);

    then for the whole artefact: every entry match -> "match"; every entry match or rounding ->
    "rounding"; else, if ONE common ``10^k`` (integer k != 0) makes every entry match or round
    -> "dropped scale factor" (MATLAB's "1.0e+05 *" header left out); else "typo", the note
    naming the entries that disagree (e.g. one entry off by 10^1 is a shifted decimal point, a
    typo, because the other entries need no factor).
    """
    p_flat = [
        parse_printed(p) if isinstance(p, str) else p
        for p in np.ravel(np.array(printed, dtype=object))
    ]
    v_arr = np.asarray(value, dtype=float)
    v_flat = list(v_arr.ravel())
    if len(p_flat) != len(v_flat):
        raise ValueError(f"printed has {len(p_flat)} entries, computed has {len(v_flat)}")
    atol = EXACT_RTOL * max(1.0, max(abs(v) for v in v_flat))
    grades = [_grade(p, v, 0, atol) for p, v in zip(p_flat, v_flat, strict=True)]
    if all(grades):
        rounded = [k for k, g in enumerate(grades) if g == "rounding"]
        if not rounded:
            return "match", ""
        worst = max(rounded, key=lambda k: abs(p_flat[k].value - v_flat[k]))
        return "rounding", (
            f"{len(rounded)} of {len(grades)} entries within one unit of the last printed digit"
            f" (largest: entry {_index(worst, v_arr.shape)} printed"
            f" {p_flat[worst].value:.10g}, computed {v_flat[worst]:.10g})"
        )
    if any(p.value != 0.0 for p in p_flat):
        for k in sorted(range(-MAX_SCALE_EXPONENT, MAX_SCALE_EXPONENT + 1), key=abs):
            if k and all(_grade(p, v, k, atol) for p, v in zip(p_flat, v_flat, strict=True)):
                return "dropped scale factor", f"printed x 10^{k} matches the computed value"
    bad = [
        f"entry {_index(k, v_arr.shape)} printed {p_flat[k].value:.10g}, computed "
        f"{v_flat[k]:.10g}: {_explain(p_flat[k], v_flat[k], atol)}"
        for k, g in enumerate(grades)
        if g is None
    ]
    return "typo", "; ".join(bad)


# --------------------------------------------------------------------------------------------
# Model (eq. 9) and its exact linearisation


@dataclass(frozen=True)
class Plant:
    """Physical parameters (sec. II.d): E [V], R [ohm], K [N m^2/A^2], M [kg], L [H], g [m/s^2]."""

    E: float
    R: float
    K: float
    M: float
    L: float
    g: float


def plant_rhs(x: np.ndarray, e: float, p: Plant) -> np.ndarray:
    """Eq. (9): x = [y, v, i] (m, m/s, A), e in V -> x' (shape (3,))."""
    y, v, i = x
    return np.array([v, p.g - p.K * i**2 / (p.M * y**2), (y / p.L) * (e - p.R * i)])


def jacobian(y: float, i: float, e: float, p: Plant) -> tuple[np.ndarray, np.ndarray]:
    """Analytic Jacobian of eq. (9) at (y, 0, i), input e: A (3, 3), B (3, 1)."""
    A = np.array(
        [
            [0.0, 1.0, 0.0],
            [2 * p.K * i**2 / (p.M * y**3), 0.0, -2 * p.K * i / (p.M * y**2)],
            [(e - p.R * i) / p.L, 0.0, -p.R * y / p.L],
        ]
    )
    return A, np.array([[0.0], [0.0], [y / p.L]])


def output_matrix() -> np.ndarray:
    """C (1, 3): the measured output is the gap y = x1 (eq. 10)."""
    return np.eye(3)[:1]


# --------------------------------------------------------------------------------------------
# Linear designs (sec. II.b, III)


@dataclass(frozen=True)
class Design:
    """Everything sec. II.b-III computes from one (A, B, C); gains in the paper's conventions."""

    ctrb: np.ndarray
    obsv: np.ndarray
    charpoly: np.ndarray  # det(sI - A), s^3 .. s^0
    Ac: np.ndarray
    desired: np.ndarray  # prod (s - p), s^3 .. s^0
    Tc: np.ndarray
    Kc: np.ndarray  # [a0 - abar0, a1 - abar1, a2 - abar2]
    K: np.ndarray  # u = K x: -place(A, B, p), shape (3,)
    G: np.ndarray  # -place(A^T, C^T, q)^T, shape (3,)
    S: np.ndarray
    K_lqr: np.ndarray  # u* = -K_lqr x, shape (3,)


def design(A: np.ndarray, B: np.ndarray, C: np.ndarray, settings: Mapping[str, Any]) -> Design:
    """All of sec. II.b-III for (A, B, C) and the printed design choices ``settings``."""
    poles = np.asarray(settings["state_feedback_poles"], dtype=float)
    n = A.shape[0]
    a = np.poly(A)
    abar = np.real(np.poly(poles))
    Ac = np.vstack([np.eye(n)[1:], -a[:0:-1]])  # companion form, last row -a0 .. -a_{n-1}
    Bc = np.eye(n)[:, -1:]
    Tc = ct.ctrb(A, B) @ np.linalg.inv(ct.ctrb(Ac, Bc))
    K_lqr, S, _ = ct.lqr(A, B, np.asarray(settings["Q"], dtype=float), settings["R"])
    return Design(
        ctrb=ct.ctrb(A, B),
        obsv=ct.obsv(A, C),
        charpoly=a,
        Ac=Ac,
        desired=abar,
        Tc=Tc,
        Kc=(a[1:] - abar[1:])[::-1],
        K=-ct.place(A, B, poles).ravel(),
        G=-ct.place(A.T, C.T, poles).T.ravel(),
        S=S,
        K_lqr=np.asarray(K_lqr).ravel(),
    )


# --------------------------------------------------------------------------------------------
# Nonlinear closed loops (sec. IV)


@dataclass(frozen=True)
class Loop:
    """A controller around eq. (9): full state s = [y, v, i, z...] (z: observer deviation).

    ``voltage(s)`` is the applied e [V]; ``controller(s, e)`` is z' (empty for static feedback);
    ``z_steady(y)`` is the controller state at an equilibrium with gap y.
    """

    plant: Plant
    x_op: np.ndarray
    voltage: Callable[[np.ndarray], float]
    controller: Callable[[np.ndarray, float], np.ndarray]
    z_steady: Callable[[float], np.ndarray]

    def rhs(self, s: np.ndarray) -> np.ndarray:
        e = self.voltage(s)
        return np.concatenate([plant_rhs(s[:3], e, self.plant), self.controller(s, e)])


def static_loop(plant: Plant, x_op: np.ndarray, K: np.ndarray) -> Loop:
    """e = E + K (x - x_op): the paper's state feedback and LQR (with K = -K_lqr)."""
    return Loop(
        plant,
        x_op,
        voltage=lambda s: plant.E + float(K @ (s[:3] - x_op)),
        controller=lambda s, e: np.empty(0),
        z_steady=lambda y: np.empty(0),
    )


def observer_loop(plant: Plant, x_op: np.ndarray, d: Design, A, B, C) -> Loop:
    """e = E + K z, z' = (A + G C) z + B (e - E) - G (y - y_op): eq. (37) in deviations."""
    F = A + np.outer(d.G, C[0])
    closed = F + np.outer(B[:, 0], d.K)

    def controller(s: np.ndarray, e: float) -> np.ndarray:
        return F @ s[3:] + B[:, 0] * (e - plant.E) - d.G * (s[0] - x_op[0])

    return Loop(
        plant,
        x_op,
        voltage=lambda s: plant.E + float(d.K @ s[3:]),
        controller=controller,
        z_steady=lambda y: np.linalg.solve(closed, d.G * (y - x_op[0])),
    )


def _numeric_jacobian(f: Callable[[np.ndarray], np.ndarray], s: np.ndarray) -> np.ndarray:
    steps = 1e-7 * np.maximum(1.0, np.abs(s))
    cols = [(f(s + h * u) - f(s - h * u)) / (2 * h) for h, u in zip(steps, np.eye(s.size))]
    return np.column_stack(cols)


def equilibria(loop: Loop, y_max: float = 100.0) -> list[dict[str, Any]]:
    """Closed-loop equilibria with 0 < y < y_max [m], by root finding, with their stability.

    At an equilibrium v = 0 and K i^2 = M g y^2, so i = +-y sqrt(M g / K); on each branch the
    remaining condition "controller voltage = R i" is a scalar equation in y, solved by brentq
    on every sign change over a log grid. Each root is checked on the full vector field.
    """
    p = loop.plant
    c = math.sqrt(p.M * p.g / p.K)
    found = []
    for branch in (1.0, -1.0):

        def state(y: float, branch: float = branch) -> np.ndarray:
            return np.concatenate([[y, 0.0, branch * c * y], loop.z_steady(y)])

        def mismatch(y: float, branch: float = branch) -> float:
            return loop.voltage(state(y)) - p.R * branch * c * y

        grid = np.geomspace(1e-6, y_max, 400)
        vals = [mismatch(y) for y in grid]
        for lo, hi, f_lo, f_hi in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
            if f_lo * f_hi > 0.0:
                continue
            y = brentq(mismatch, lo, hi, xtol=1e-15, rtol=1e-13)
            s = state(y)
            residual = float(np.max(np.abs(loop.rhs(s))))
            eig = np.linalg.eigvals(_numeric_jacobian(loop.rhs, s))
            found.append(
                {
                    "y": y,
                    "i": s[2],
                    "e": loop.voltage(s),
                    "residual": residual,
                    "stable": bool(np.max(eig.real) < 0.0),
                    "max_real_eig": float(np.max(eig.real)),
                    "inside_magnet": bool(y <= Y_MIN),
                }
            )
    return found


def simulate(loop: Loop, y_start: float) -> dict[str, Any]:
    """Continuous-time loop from (y_start, 0, i_op), z = 0, to CHECK_TIMES[-1] [s].

    Stops at the magnet face (y = Y_MIN). Returns y [m] at CHECK_TIMES (None after contact).
    """
    s0 = np.concatenate([[y_start, 0.0, loop.x_op[2]], loop.z_steady(loop.x_op[0])])

    def contact(t: float, s: np.ndarray) -> float:
        return s[0] - Y_MIN

    contact.terminal = True
    sol = solve_ivp(
        lambda t, s: loop.rhs(s),
        (0.0, CHECK_TIMES[-1]),
        s0,
        method="LSODA",  # the LQR loop turns stiff as the gap grows
        rtol=_RTOL,
        atol=_ATOL,
        dense_output=True,
        events=contact,
    )
    if sol.status < 0:
        raise RuntimeError(f"simulate: solve_ivp failed: {sol.message}")
    t_end = float(sol.t[-1])
    return {
        "t": list(CHECK_TIMES),
        "y": [float(sol.sol(t)[0]) if t <= t_end else None for t in CHECK_TIMES],
        "contact_t": t_end if sol.status == 1 else None,
    }


# --------------------------------------------------------------------------------------------
# Rows


@dataclass(frozen=True)
class PaperRow:
    """One printed artefact and its live recomputation.

    ``printed`` is the parsed printed value (None if not printed or symbolic), ``printed_text``
    the transcription; ``from_printed`` is recomputed from eq. (20) as printed, ``exact`` from
    the exact linearisation at the printed operating point; ``verdict`` (one of VERDICTS)
    compares ``printed`` with the column named by ``basis`` ("from_printed" or "exact").
    """

    name: str
    where: str
    what: str
    printed: Any
    printed_text: Any
    from_printed: Any
    exact: Any
    verdict: str
    basis: str
    note: str


@dataclass(frozen=True)
class _Context:
    printed: Mapping[str, Any]
    plant: Plant
    x_op: np.ndarray
    names: Mapping[str, float]
    paper: tuple[np.ndarray, np.ndarray, np.ndarray]  # A, B, C of eq. (20)/(10) as printed
    exact: tuple[np.ndarray, np.ndarray, np.ndarray]
    d_paper: Design
    d_exact: Design


def _values(artefact: Mapping[str, Any], names: Mapping[str, float] | None = None) -> Any:
    return _map(lambda t: parse_printed(t, names), artefact["printed"])


def _floats(nested: Any) -> Any:
    return _map(lambda p: p.value, nested)


def _plain(value: Any) -> Any:
    """numpy -> JSON-ready Python (lists, floats, ints, bools, None, dicts)."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _row(
    art: Mapping[str, Any],
    basis: str,
    from_printed: Any,
    exact: Any,
    printed: Any = None,
    verdict: str | None = None,
    note: str = "",
) -> PaperRow:
    if verdict is None:
        verdict, note = classify(printed, from_printed if basis == "from_printed" else exact)
    return PaperRow(
        name=art["name"],
        where=art["where"],
        what=art.get("what", ""),
        printed=_plain(_floats(printed)) if printed is not None and basis != "symbolic" else None,
        printed_text=art.get("printed"),
        from_printed=_plain(from_printed),
        exact=_plain(exact),
        verdict=verdict,
        basis="exact" if basis == "symbolic" else basis,
        note=note,
    )


def _design_row(field: str) -> Callable[[Mapping[str, Any], _Context], PaperRow]:
    """A row comparing the printed artefact with Design.<field>, from the printed matrices."""

    def build(art: Mapping[str, Any], cx: _Context) -> PaperRow:
        value = getattr(cx.d_paper, field)
        return _row(art, "from_printed", value, getattr(cx.d_exact, field), _values(art))

    return build


def _rank_row(field: str) -> Callable[[Mapping[str, Any], _Context], PaperRow]:
    def build(art: Mapping[str, Any], cx: _Context) -> PaperRow:
        ranks = [int(np.linalg.matrix_rank(getattr(d, field))) for d in (cx.d_paper, cx.d_exact)]
        return _row(art, "from_printed", ranks[0], ranks[1], _values(art))

    return build


def _row_x0(art: Mapping[str, Any], cx: _Context) -> PaperRow:
    p = cx.plant
    i0 = p.E / p.R
    formula = [i0 * math.sqrt(p.K / (p.M * p.g)), 0.0, i0]  # eq. (14)-(15)
    # Independently: the gap where eq. (9) is at rest with e = E (so i = E/R), by root finding.
    y_rest = brentq(
        lambda y: plant_rhs(np.array([y, 0.0, i0]), p.E, p)[1], 1e-4, 10.0, xtol=1e-15, rtol=1e-13
    )
    return _row(art, "exact", formula, [y_rest, 0.0, i0], _values(art))


def _row_x0_is_equilibrium(art: Mapping[str, Any], cx: _Context) -> PaperRow:
    residual = plant_rhs(cx.x_op, cx.plant.E, cx.plant)
    atol = EXACT_RTOL * cx.plant.g
    at_rest = bool(np.all(np.abs(residual) <= atol))
    note = (
        f"at the printed point, e = E: x' = f(x0, E) = [{residual[0]:.6g}, {residual[1]:.6g},"
        f" {residual[2]:.6g}]; v' = g - K i^2/(M y^2) != 0"
    )
    return _row(
        art,
        "exact",
        None,
        residual,
        _values(art),
        verdict="match" if at_rest else "not an equilibrium",
        note="" if at_rest else note,
    )


def _symbolic_row(which: int) -> Callable[[Mapping[str, Any], _Context], PaperRow]:
    """Eq. (19) evaluated at the printed point vs the analytic Jacobian there."""

    def build(art: Mapping[str, Any], cx: _Context) -> PaperRow:
        printed = _values(art, cx.names)
        exact = cx.exact[which]
        if which == 1:
            exact = exact.ravel()
        return _row(art, "symbolic", _floats(printed), exact, printed)

    return build


def _eq20_row(which: int) -> Callable[[Mapping[str, Any], _Context], PaperRow]:
    """Eq. (20)/(10) as printed vs the exact linearisation (the printed matrix is the input)."""

    def build(art: Mapping[str, Any], cx: _Context) -> PaperRow:
        exact = cx.exact[which]
        return _row(art, "exact", None, exact.ravel() if which else exact, _values(art))

    return build


def _row_G(art: Mapping[str, Any], cx: _Context) -> PaperRow:
    return _row(
        art,
        "from_printed",
        cx.d_paper.G,
        cx.d_exact.G,
        verdict="not printed",
        note="no G printed; recomputed with the observer poles = the state-feedback poles",
    )


def _row_lqr_u_gain(art: Mapping[str, Any], cx: _Context) -> PaperRow:
    return _row(art, "from_printed", -cx.d_paper.K_lqr, -cx.d_exact.K_lqr, _values(art))


def _claim_outcome(loop: Loop) -> dict[str, Any]:
    return {"equilibria": equilibria(loop), "simulation": simulate(loop, INITIAL_GAP)}


def _claim_row(kind: str) -> Callable[[Mapping[str, Any], _Context], PaperRow]:
    """A sec. IV claim "the ball settles at y_claim": is y_claim a stable equilibrium reached?"""

    def loop_for(cx: _Context, d: Design, matrices) -> Loop:
        if kind == "observer":
            return observer_loop(cx.plant, cx.x_op, d, *matrices)
        gain = -d.K_lqr if kind == "lqr" else d.K
        return static_loop(cx.plant, cx.x_op, gain)

    def build(art: Mapping[str, Any], cx: _Context) -> PaperRow:
        claim = parse_printed(art["printed"])
        outcomes = [
            _claim_outcome(loop_for(cx, d, m))
            for d, m in ((cx.d_paper, cx.paper), (cx.d_exact, cx.exact))
        ]
        verdict, note = _judge_claim(claim, outcomes[0])
        return _row(
            art, "from_printed", outcomes[0], outcomes[1], claim, verdict=verdict, note=note
        )

    return build


def _judge_claim(claim: Printed, outcome: Mapping[str, Any]) -> tuple[str, str]:
    """'match' iff the claimed gap is a stable physical equilibrium the simulation ends at."""
    half_unit = 0.5 * 10.0 ** -(claim.decimals or 0)
    physical = [q for q in outcome["equilibria"] if not q["inside_magnet"]]
    sim = outcome["simulation"]
    y_last = sim["y"][-1]
    reached = [
        q
        for q in physical
        if q["stable"]
        and abs(q["y"] - claim.value) <= half_unit
        and y_last is not None
        and abs(y_last - q["y"]) <= half_unit
    ]
    if reached:
        return "match", ""
    where = (
        ", ".join(
            f"y = {q['y']:.6g} m ({'stable' if q['stable'] else 'unstable'})" for q in physical
        )
        or "none"
    )
    inside = [q for q in outcome["equilibria"] if q["inside_magnet"]]
    if inside:
        where += "; inside the magnet (y <= y_min): " + ", ".join(
            f"y = {q['y']:.3g} m, i = {q['i']:.3g} A" for q in inside
        )
    if sim["contact_t"] is not None:
        ran = (
            f"from y = {INITIAL_GAP} m the ball reaches the magnet at t = {sim['contact_t']:.4f} s"
        )
    else:
        ran = f"from y = {INITIAL_GAP} m: " + ", ".join(
            f"y({t:g} s) = {y:.6g} m" for t, y in zip(sim["t"], sim["y"], strict=True)
        )
    return "not an equilibrium", (
        f"claimed y = {claim.value:g} m is not a stable closed-loop equilibrium; closed-loop "
        f"equilibria with y > y_min: {where}; {ran}"
    )


_BUILDERS: dict[str, Callable[[Mapping[str, Any], _Context], PaperRow]] = {
    "x0": _row_x0,
    "x0_is_equilibrium": _row_x0_is_equilibrium,
    "A_eq19": _symbolic_row(0),
    "B_eq19": _symbolic_row(1),
    "A": _eq20_row(0),
    "B": _eq20_row(1),
    "C": _eq20_row(2),
    "ctrb": _design_row("ctrb"),
    "ctrb_rank": _rank_row("ctrb"),
    "obsv": _design_row("obsv"),
    "obsv_rank": _rank_row("obsv"),
    "charpoly": _design_row("charpoly"),
    "Ac": _design_row("Ac"),
    "desired_poly": _design_row("desired"),
    "Tc": _design_row("Tc"),
    "Kc": _design_row("Kc"),
    "K": _design_row("K"),
    "G": _row_G,
    "lqr_S": _design_row("S"),
    "lqr_K": _design_row("K_lqr"),
    "lqr_u_gain": _row_lqr_u_gain,
    "nl_state_feedback": _claim_row("state_feedback"),
    "nl_observer": _claim_row("observer"),
    "nl_lqr": _claim_row("lqr"),
}


def _context(printed: Mapping[str, Any]) -> _Context:
    par = printed["parameters"]
    plant = Plant(**{k: float(par[k]) for k in ("E", "R", "K", "M", "L", "g")})
    arts = {a["name"]: a for a in printed["artefact"]}
    x_op = np.array(_floats(_values(arts["x0"])))
    names = {"x10": x_op[0], "x20": x_op[1], "x30": x_op[2], **asdict(plant)}
    A_p = np.array(_floats(_values(arts["A"])))
    B_p = np.array(_floats(_values(arts["B"])))[:, None]
    C_p = np.array(_floats(_values(arts["C"])))[None, :]
    A_e, B_e = jacobian(x_op[0], x_op[2], plant.E, plant)
    exact = (A_e, B_e, output_matrix())
    settings = printed["design"]
    return _Context(
        printed,
        plant,
        x_op,
        names,
        (A_p, B_p, C_p),
        exact,
        design(A_p, B_p, C_p, settings),
        design(*exact, settings),
    )


def paper_table(printed: Mapping[str, Any] | None = None) -> list[PaperRow]:
    """Every printed artefact, recomputed; one row each, in paper order.

    Parameters
    ----------
    printed : mapping, optional
        The transcription (as :func:`load_printed` returns it); default: the shipped TOML.
        Pass a modified copy to see a verdict change.
    """
    printed = load_printed() if printed is None else printed
    cx = _context(printed)
    rows = []
    for art in printed["artefact"]:
        if art["name"] not in _BUILDERS:
            raise ValueError(f"artefact {art['name']!r}: no recomputation is defined for it")
        rows.append(_BUILDERS[art["name"]](art, cx))
    return rows


# --------------------------------------------------------------------------------------------
# Rendering


def _fmt_number(v: Any, tiny: float = 0.0) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return v
    return f"{(0.0 if abs(v) <= tiny else v) + 0.0:.6g}"


def _fmt_array(value: list) -> str:
    """[a b c] or [a b c; d e f], float noise below 1e-12 x the largest entry shown as 0."""
    flat = [x for x in np.ravel(np.array(value, dtype=object)) if isinstance(x, int | float)]
    tiny = 1e-12 * max((abs(x) for x in flat), default=0.0)
    if value and isinstance(value[0], list):
        return "[" + "; ".join(" ".join(_fmt_number(x, tiny) for x in r) for r in value) + "]"
    return "[" + " ".join(_fmt_number(x, tiny) for x in value) + "]"


def _fmt_outcome(value: Mapping[str, Any]) -> str:
    eqs = [
        f"y={q['y']:.5g} i={q['i']:.4g} "
        + ("inside magnet" if q["inside_magnet"] else "stable" if q["stable"] else "unstable")
        for q in value["equilibria"]
    ]
    sim = value["simulation"]
    runs = [f"y({t:g} s)={_fmt_number(y)}" for t, y in zip(sim["t"], sim["y"], strict=True)]
    if sim["contact_t"] is not None:
        runs.append(f"contact at {sim['contact_t']:.4f} s")
    return "equilibria: " + (", ".join(eqs) or "none") + "; " + ", ".join(runs)


def format_cell(value: Any) -> str:
    """One table cell as plain text: a number, an array ``[a b; c d]`` or a claim's outcome."""
    if isinstance(value, dict):
        return _fmt_outcome(value)
    if isinstance(value, list):
        return _fmt_array(value)
    return _fmt_number(value)


def _fmt_cell(value: Any) -> str:
    return format_cell(value).replace("|", "\\|")


def _markdown(rows: Sequence[PaperRow]) -> str:
    head = (
        "| # | artefact | where | printed | from printed eq. (20) | exact at (0.06, 0, 0.8), e=8 "
        "| verdict | note |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    for k, r in enumerate(rows, 1):
        cells = [
            str(k),
            r.name,
            r.where,
            _fmt_cell(r.printed_text),
            _fmt_cell(r.from_printed),
            _fmt_cell(r.exact),
            r.verdict,
            r.note.replace("|", "\\|"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def render(rows: Sequence[PaperRow], fmt: str) -> str:
    """The table as ``"markdown"`` (for people) or ``"json"`` (a list of row objects)."""
    if fmt == "markdown":
        return _markdown(rows)
    if fmt == "json":
        return json.dumps([asdict(r) for r in rows], indent=2, allow_nan=False) + "\n"
    raise ValueError(f"fmt must be one of {', '.join(repr(f) for f in FORMATS)}; got {fmt!r}")
