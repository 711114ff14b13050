"""harness.paper: the paper's printed numbers recomputed live, against python-control directly,
against closed forms, and against the verdict each row of the project's errata table must reach.

The transcription itself is checked against the paper's text, read from ``shared/paper/`` beside
the repository when it is there."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from harness import paper

# Eq. (20) and (10) as printed, and the printed design choices (sec. III.a, III.c).
A_PRINTED = np.array([[0.0, 1.0, 0.0], [296.29, 0.0, -22.2], [0.0, 0.0, -1.2]])
B_PRINTED = np.array([[0.0], [0.0], [0.12]])
C_PRINTED = np.array([[1.0, 0.0, 0.0]])
POLES = [-5.0, -10.0, -20.0]
Q, RU = np.diag([9.0, 0.0, 0.0]), 1.0
# Physical parameters (sec. II.d) and the printed operating point (eq. 16).
E, R, K, M, L, G = 8.0, 10.0, 0.01, 0.2, 0.5, 9.8
Y0, I0 = 0.06, 0.8

# The paper's text lives beside the repository, not in it (it is not ours to ship).
PAPER_MD = Path(__file__).resolve().parents[1].parent / "shared" / "paper" / "mbss-paper.md"


def plant(x, e):
    """Eq. (9), written again here so that the module's model is checked, not reused."""
    y, v, i = x
    return np.array([v, G - K * i**2 / (M * y**2), (y / L) * (e - R * i)])


def fd_jacobian(x, e, h=1e-7):
    """Central-difference (A, B) of eq. (9): independent of the module's analytic Jacobian."""
    x = np.asarray(x, dtype=float)
    A = np.column_stack([(plant(x + h * u, e) - plant(x - h * u, e)) / (2 * h) for u in np.eye(3)])
    B = ((plant(x, e + h) - plant(x, e - h)) / (2 * h))[:, None]
    return A, B


@pytest.fixture(scope="module")
def rows():
    return {r.name: r for r in paper.paper_table()}


# --- table shape -------------------------------------------------------------------------


def test_one_row_per_transcribed_artefact_in_paper_order():
    printed = paper.load_printed()
    names = [r.name for r in paper.paper_table()]
    assert names == [a["name"] for a in printed["artefact"]]


def test_every_verdict_is_from_the_vocabulary(rows):
    assert {r.verdict for r in rows.values()} <= set(paper.VERDICTS)


def test_unknown_artefact_is_refused():
    printed = paper.load_printed()
    printed["artefact"].append({"name": "eq99", "where": "eq. (99)", "printed": "1"})
    with pytest.raises(ValueError, match="artefact 'eq99'"):
        paper.paper_table(printed)


# --- the verdict each row must reach, and why (the paper's errors, row by row) -------------


@pytest.mark.parametrize(
    ("name", "verdict"),
    [
        ("x0", "rounding"),  # x10 = 0.0571 printed 0.06
        ("x0_is_equilibrium", "not an equilibrium"),  # v' = 0.9111 m/s^2 there
        ("A_eq19", "typo"),  # "MK" and signs
        ("B_eq19", "match"),
        ("A", "rounding"),  # truncated
        ("B", "match"),
        ("C", "match"),
        ("ctrb", "match"),
        ("ctrb_rank", "match"),
        ("obsv", "match"),
        ("obsv_rank", "match"),
        ("charpoly", "match"),
        ("Ac", "match"),
        ("desired_poly", "typo"),  # sign typo
        ("Tc", "match"),
        ("Kc", "match"),
        ("K", "typo"),  # K3 decimal point
        ("G", "not printed"),
        ("lqr_S", "dropped scale factor"),  # 1e5
        ("lqr_K", "dropped scale factor"),  # 1e3
        ("lqr_u_gain", "dropped scale factor"),
        ("nl_state_feedback", "not an equilibrium"),
        ("nl_observer", "not an equilibrium"),
        ("nl_lqr", "not an equilibrium"),  # drifts away
    ],
)
def test_verdict_of_each_row(rows, name, verdict):
    assert rows[name].verdict == verdict, rows[name].note


@pytest.mark.parametrize(
    ("name", "pattern"),
    [
        ("K", r"^entry \(3\) printed -28\.17, .*printed x 10\^1 matches$"),
        ("lqr_S", r"10\^5"),
        ("lqr_K", r"10\^3"),
        ("desired_poly", r"entry \(3\).*sign flipped; entry \(4\).*sign flipped"),
        ("A_eq19", r"entry \(2,1\).*10\^-2.*entry \(2,3\).*sign flipped.*entry \(3,3\).*sign"),
        ("A", r"entry \(2,1\) printed 296\.29"),
        ("x0", r"entry \(1\) printed 0\.06"),
    ],
)
def test_note_names_the_disagreeing_entries(rows, name, pattern):
    assert re.search(pattern, rows[name].note), rows[name].note


def test_verdicts_follow_the_printed_data_not_the_row_name():
    printed = paper.load_printed()
    arts = {a["name"]: a for a in printed["artefact"]}
    arts["K"]["printed"] = ["4,268.1", "242.6", "-281.67"]
    arts["desired_poly"]["printed"] = ["1", "35", "350", "1000"]
    arts["lqr_K"]["printed"] = ["-4,095.9", "-237.95", "286.89"]
    arts["x0"]["printed"] = [repr(E / R * math.sqrt(K / (M * G))), "0", "0.8"]
    got = {r.name: r.verdict for r in paper.paper_table(printed)}
    assert got["K"] == got["desired_poly"] == got["lqr_K"] == "match"
    assert got["x0"] == "match"
    assert got["x0_is_equilibrium"] == "match"  # the corrected point is at rest


def test_load_printed_returns_a_fresh_copy():
    first = paper.load_printed()
    first["artefact"].clear()
    assert paper.load_printed()["artefact"]


# --- the comparison rule ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("printed", "value", "verdict"),
    [
        (["-22.2"], [-200 / 9], "match"),  # nearest rounding, 3 significant digits
        (["296.29"], [8000 / 27], "rounding"),  # truncated 296.296
        (["0.06"], [0.4 / 7], "rounding"),  # nearest, but one significant digit
        (["0.06"], [0.0751], "typo"),
        (["4.8731", "0.0164"], [487308.2, 1644.7], "dropped scale factor"),
        (["4,268.1", "242.6", "-28.17"], [4268.07, 242.60, -281.67], "typo"),
        (["-350"], [350.0], "typo"),
        (["0"], [1e-3], "typo"),  # printed zeros are exact
        (["0", "1.5"], [1e-15, 1.5], "match"),
    ],
)
def test_classify_rule(printed, value, verdict):
    assert paper.classify(printed, value)[0] == verdict


def test_classify_refuses_mismatched_shapes():
    with pytest.raises(ValueError, match="printed has 2 entries, computed has 3"):
        paper.classify(["1", "2"], [1.0, 2.0, 3.0])


def test_printed_digits_are_kept():
    p = paper.parse_printed("-1,355.5")
    assert (p.value, p.decimals, p.significant) == (-1355.5, 1, 5)
    assert paper.parse_printed("-0.2380").decimals == 4


def test_symbolic_entries_only_do_arithmetic():
    with pytest.raises(ValueError, match="unsupported"):
        paper.parse_printed("__import__('os')", {"K": 1.0})


# --- computed entries against python-control and closed forms -----------------------------


def test_ctrb_and_obsv(rows):
    np.testing.assert_allclose(rows["ctrb"].from_printed, ct.ctrb(A_PRINTED, B_PRINTED))
    np.testing.assert_allclose(rows["obsv"].from_printed, ct.obsv(A_PRINTED, C_PRINTED))
    assert rows["ctrb_rank"].from_printed == np.linalg.matrix_rank(ct.ctrb(A_PRINTED, B_PRINTED))
    assert rows["obsv_rank"].exact == 3


def test_polynomials(rows):
    np.testing.assert_allclose(rows["charpoly"].from_printed, np.poly(A_PRINTED))
    np.testing.assert_allclose(rows["desired_poly"].from_printed, np.poly(POLES))
    Ac = np.array(rows["Ac"].from_printed)
    eig_ac, eig_a = np.linalg.eigvals(Ac), np.linalg.eigvals(A_PRINTED)
    np.testing.assert_allclose(np.sort(eig_ac), np.sort(eig_a))


def test_state_feedback_gain_against_place_and_acker(rows):
    Kfb = np.array(rows["K"].from_printed)
    np.testing.assert_allclose(Kfb, -ct.place(A_PRINTED, B_PRINTED, POLES).ravel(), rtol=1e-10)
    np.testing.assert_allclose(Kfb, -np.ravel(ct.acker(A_PRINTED, B_PRINTED, POLES)), rtol=1e-9)
    closed = np.linalg.eigvals(A_PRINTED + B_PRINTED @ Kfb[None, :])
    np.testing.assert_allclose(np.sort(closed.real), np.sort(POLES), rtol=1e-8)


def test_paper_route_kc_tc_gives_the_same_gain(rows):
    Kc, Tc = np.array(rows["Kc"].from_printed), np.array(rows["Tc"].from_printed)
    np.testing.assert_allclose(Kc @ np.linalg.inv(Tc), rows["K"].from_printed, rtol=1e-9)
    # eq. (29): a_i - abar_i, from the polynomials directly
    a, abar = np.poly(A_PRINTED), np.poly(POLES)
    np.testing.assert_allclose(Kc, (a[1:] - abar[1:])[::-1])


def test_observer_gain(rows):
    Gobs = np.array(rows["G"].from_printed)
    np.testing.assert_allclose(Gobs, -ct.place(A_PRINTED.T, C_PRINTED.T, POLES).T.ravel())
    err = np.linalg.eigvals(A_PRINTED + Gobs[:, None] @ C_PRINTED)
    np.testing.assert_allclose(np.sort(err.real), np.sort(POLES), rtol=1e-8)
    assert rows["G"].printed is None


def test_lqr(rows):
    K_lqr, S, _ = ct.lqr(A_PRINTED, B_PRINTED, Q, RU)
    np.testing.assert_allclose(rows["lqr_S"].from_printed, S, rtol=1e-9)
    np.testing.assert_allclose(rows["lqr_K"].from_printed, np.ravel(K_lqr), rtol=1e-9)
    np.testing.assert_allclose(rows["lqr_u_gain"].from_printed, -np.ravel(K_lqr), rtol=1e-9)


def test_exact_column_is_the_jacobian_at_the_printed_point(rows):
    A_fd, B_fd = fd_jacobian([Y0, 0.0, I0], E)
    np.testing.assert_allclose(rows["A"].exact, A_fd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(rows["B"].exact, B_fd.ravel(), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(rows["A_eq19"].exact, rows["A"].exact)
    Kfb = -ct.place(A_fd, B_fd, POLES).ravel()
    np.testing.assert_allclose(rows["K"].exact, Kfb, rtol=1e-5)


def test_eq19_as_printed_evaluates_with_the_stray_k(rows):
    # "MK" in the denominator: the printed entry is the true one divided by K
    assert rows["A_eq19"].from_printed[1][0] == pytest.approx(2 * I0**2 / (M * Y0**3))


def test_equilibrium_formula_and_residual(rows):
    x10 = E / R * math.sqrt(K / (M * G))
    assert rows["x0"].from_printed[0] == pytest.approx(x10, rel=1e-12)
    assert rows["x0"].exact[0] == pytest.approx(x10, rel=1e-9)
    residual = rows["x0_is_equilibrium"].exact
    assert residual[1] == pytest.approx(G - K * I0**2 / (M * Y0**2), rel=1e-12)
    assert residual[1] == pytest.approx(0.9111, abs=5e-5)  # row x0_is_equilibrium


# --- nonlinear claims (sec. IV) -------------------------------------------------------------


def _physical(outcome):
    return [q for q in outcome["equilibria"] if q["y"] > paper.Y_MIN]


def test_state_feedback_settles_near_0_1232_not_0_06(rows):
    out = rows["nl_state_feedback"].from_printed
    (eq,) = _physical(out)
    # closed form: v = 0, i = c y, R i = E + K1 (y - y0) + K3 (i - i0)
    K1, _, K3 = -ct.place(A_PRINTED, B_PRINTED, POLES).ravel()
    c = math.sqrt(M * G / K)
    y_star = (-E + K1 * Y0 + K3 * I0) / (K1 + K3 * c - R * c)
    assert eq["y"] == pytest.approx(y_star, rel=1e-9)
    assert eq["y"] == pytest.approx(0.1232, abs=5e-5)  # row nl_state_feedback
    assert eq["i"] == pytest.approx(1.724, abs=5e-4)
    assert eq["stable"] and eq["residual"] < 1e-9
    assert out["simulation"]["y"][-1] == pytest.approx(y_star, abs=1e-5)
    assert out["simulation"]["contact_t"] is None


def test_lqr_loop_drifts_with_no_physical_equilibrium(rows):
    out = rows["nl_lqr"].from_printed
    assert _physical(out) == []
    y5, y10 = out["simulation"]["y"]
    assert out["simulation"]["t"] == [5.0, 10.0]
    assert 0.6 < y5 < 0.75 and 2.0 < y10 < 2.5  # row nl_lqr: about 0.66 m and 2.2 m
    assert y10 > y5


def test_observer_loop_hits_the_magnet(rows):
    out = rows["nl_observer"].from_printed
    (eq,) = _physical(out)
    assert not eq["stable"]
    assert out["simulation"]["contact_t"] < 5.0
    assert out["simulation"]["y"] == [None, None]


# --- rendering ------------------------------------------------------------------------------


def test_markdown_has_every_row():
    table = paper.paper_table()
    text = paper.render(table, "markdown")
    lines = text.strip().splitlines()
    assert len(lines) == 2 + len(table)
    for k, r in enumerate(table, 1):
        assert lines[1 + k].startswith(f"| {k} | {r.name} | {r.where} |")
        assert f"| {r.verdict} |" in lines[1 + k]
    assert "[4,268.1 242.6 -28.17]" in text  # printed digits as printed


def test_json_round_trips():
    table = paper.paper_table()
    data = json.loads(paper.render(table, "json"))
    assert [d["name"] for d in data] == [r.name for r in table]
    by = {d["name"]: d for d in data}
    assert by["K"]["printed"] == [4268.1, 242.6, -28.17]
    assert by["K"]["printed_text"] == ["4,268.1", "242.6", "-28.17"]
    assert isinstance(by["lqr_S"]["from_printed"][0], list)
    rows_by = {r.name: r for r in table}
    np.testing.assert_allclose(by["Tc"]["from_printed"], rows_by["Tc"].from_printed)
    assert by["G"]["printed"] is None and by["G"]["verdict"] == "not printed"


def test_unknown_format_is_refused():
    with pytest.raises(ValueError, match=r"^fmt must be one of 'markdown', 'json'; got 'xml'$"):
        paper.render(paper.paper_table(), "xml")


def test_table_integrates_each_claim_loop_once(monkeypatch):
    # The cost of the table is its six continuous-time runs (three claims x two linearisations);
    # counted, not timed, so that the test cannot fail on a busy machine.
    from harness.paper import nonlinear_loops

    calls = []

    def counted(*args, **kwargs):
        calls.append(args[1])
        return solve_ivp(*args, **kwargs)

    monkeypatch.setattr(nonlinear_loops, "solve_ivp", counted)
    paper.paper_table()
    assert calls == [(0.0, max(nonlinear_loops.CHECK_TIMES))] * 6


# --- the transcription against the paper text ----------------------------------------------


def _numbers(nested):
    if isinstance(nested, list):
        return [n for item in nested for n in _numbers(item)]
    return [nested]


def test_every_printed_number_is_in_the_paper():
    if not PAPER_MD.is_file():
        pytest.skip("the paper's text (shared/paper/mbss-paper.md beside the repository) is "
                    "not available here")
    text = PAPER_MD.read_text("utf-8").replace(" ", "")
    for art in paper.load_printed()["artefact"]:
        for entry in _numbers(art.get("printed", [])):
            if re.fullmatch(r"[-+]?[\d,]*\.?\d+", entry):
                assert entry.lstrip("+-") in text, (art["name"], entry)
