"""The native numerics (fmu_src/native/mbss_numerics.c) against scipy and the Python designs.

Compiled with the system ``cc`` into a temporary folder (skipped, with the reason, without one)
and called through ctypes; its conventions (``eig(A - B K)``, ``u = -K x``) are minus those of
:mod:`mbss_design` and :mod:`mbss_lqr` (``u = K x``).  Agreement measured here, relative to the
largest entry: expm vs ``mbss_design.expm`` (the same algorithm) 3.9e-14, vs ``scipy.linalg.expm``
2.4e-12 (random, ||A||_1 up to 500), the FMUs' ZOH 2.8e-14; Ackermann and the observer gain vs
``place_gain``/``observer_gain`` 1.9e-16; LQR vs ``mbss_lqr`` (scipy) on the shipped designs
3.9e-12 (the servo's at M = 20, K = 1e-4: 3.4e-11, scipy's error); over sweeps of M, K, y_op and
the weights (six decades) scipy's CARE residuals reach 1e-5 (K off by 6.9e-6), so the reference
is scipy's P refined by two Newton steps: 8.8e-13; native relative CARE residual <= 5.5e-16.
``MBSS_NATIVE_NUMERICS_LIB``: a prebuilt library to test instead (how the sanitizer test works)."""

from __future__ import annotations

import ctypes
import functools
import itertools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import mbss_design as d
import mbss_lqr
import numpy as np
import pytest
import scipy.linalg

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ROOT / "fmu_src" / "native"
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-shared", "-fPIC"]
DP = ctypes.POINTER(ctypes.c_double)
P0 = d.PhysicalParameters()
PAPER_A, PAPER_B = np.array(d.PAPER_A), np.array(d.PAPER_B)
C_OUT = np.array(d.C_OUT)
SERVO_Q = (1e7, 1e5, 1e4, 1e8)  # MaglevServoController's default weights, Ru = 1
A_NO_CURRENT, B_NO_CURRENT = d.linearise(0.06, 0.0, 0.0, P0)  # the magnet has no authority
NAN, INF = float("nan"), float("inf")


def compile_library(dest: Path, extra=()) -> Path:
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler `cc` on PATH to build fmu_src/native/mbss_numerics.c")
    out = dest / "libmbss_numerics.so"
    subprocess.run([cc, *CFLAGS, *extra, str(NATIVE / "mbss_numerics.c"), "-o", str(out), "-lm"],
                   check=True, capture_output=True, text=True)
    return out


class NativeError(Exception):
    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code


def _array(x, shape=None):
    return np.ascontiguousarray(x if shape is None else np.reshape(x, shape), dtype=float)


class Native:
    """The library's functions on numpy arrays; a non-zero code raises :class:`NativeError`."""

    def __init__(self, path: Path):
        self.lib = ctypes.CDLL(str(path))

    def call(self, fn: str, *args, whylen: int = 512):
        why = ctypes.create_string_buffer(whylen)
        ptrs = [a.ctypes.data_as(DP) if isinstance(a, np.ndarray) else a for a in args]
        rc = getattr(self.lib, fn)(*ptrs, why, ctypes.c_size_t(whylen))
        if rc:
            raise NativeError(rc, why.value.decode())

    def expm(self, A):
        self.call("mbss_expm", len(A := _array(A)), A, out := np.zeros_like(A))
        return out

    def zoh(self, A, B, h):
        A, B = _array(A), _array(B, (len(A), -1))
        Ad, Bd = np.zeros_like(A), np.zeros_like(B)
        self.call("mbss_zoh", len(A), B.shape[1], A, B, ctypes.c_double(h), Ad, Bd)
        return Ad, Bd

    def place(self, A, B, poles, names=None, fn="mbss_place"):
        K = np.full(len(A := _array(A)), 12345.0)
        self.call(fn, len(A), A, _array(B).ravel(), _array(poles), names and names.encode(), K)
        return K

    observer = functools.partialmethod(place, fn="mbss_observer_gain")  # (A, C, poles, names)

    def lqr(self, A, B, Q, R, q_names=None, r_name=None):
        """``(K, P, residual)`` of mbss_lqr_care, checked to be mbss_lqr's K bit for bit."""
        n, A, B, Q, R = len(A), _array(A), _array(B).ravel(), _array(Q, (len(A), -1)), float(R)
        K, P, res, K2 = np.zeros(n), np.zeros((n, n)), ctypes.c_double(), np.zeros(n)
        args = (n, A, B, Q, ctypes.c_double(R), q_names and q_names.encode(),
                r_name and r_name.encode())
        self.call("mbss_lqr_care", *args, K, P, ctypes.byref(res))
        self.call("mbss_lqr", *args, K2)
        assert np.array_equal(K, K2)
        return K, P, res.value

    def stabilise(self, A, B):
        self.call("mbss_stabilise", len(A := _array(A)), A, _array(B), K := np.zeros(len(A)))
        return K

    def eig(self, A):
        re, im = np.zeros(len(A := _array(A))), np.zeros(len(A))
        self.call("mbss_eig", len(A), A, re, im)
        return re + 1j * im

    def sym_eig(self, S):
        self.call("mbss_sym_eig", len(S := _array(S)), S, w := np.zeros(len(S)))
        return w

    def rank(self, M):
        self.call("mbss_rank", *(M := _array(M)).shape, M, ctypes.byref(r := ctypes.c_int()))
        return r.value

    def solve(self, A, B):
        A, B = _array(A), _array(B)
        self.call("mbss_solve", len(A), B.shape[1], A, B, X := np.zeros_like(B))
        return X


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> Native:
    given = os.environ.get("MBSS_NATIVE_NUMERICS_LIB")
    return Native(Path(given) if given else compile_library(tmp_path_factory.mktemp("numerics")))


def rel(x, ref) -> float:
    return float(np.abs(np.asarray(x) - np.asarray(ref)).max() / np.abs(ref).max())


def plant(y_op=0.06, M=0.2, K=0.01):
    """``(A, B)`` linearised at the consistent equilibrium of the gap y_op."""
    p = d.PhysicalParameters(M=M, K=K)
    return d.linearise(*d.consistent_operating_point(y_op, p), p)


def servo_system(y_ref=0.06, M=0.2, K=0.01):
    return d.augment_integrator(*plant(y_ref, M, K))


GRID = [(A, B.ravel()) for A, B in itertools.starmap(plant, itertools.product(
    (0.005, 0.06, 1.0), (0.002, 0.2, 20.0), (1e-4, 0.01, 1.0)))]
POLES = [(-5, -10, -20), (-3, -4, -30), (-50, -60, -70), (-1, -2, -3)]


# -- the matrix exponential and the zero-order hold --------------------------------------------

def test_expm_of_random_matrices_and_closed_forms(lib):
    rng = np.random.default_rng(1)
    worst_design = worst_scipy = 0.0
    for n, scale in itertools.product(range(1, 11), (1e-4, 1e-2, 1.0, 10.0, 50.0)):
        for _ in range(4):
            A = rng.standard_normal((n, n)) * scale
            E = lib.expm(A)
            worst_design = max(worst_design, rel(E, d.expm(A)))
            worst_scipy = max(worst_scipy, rel(E, scipy.linalg.expm(A)))
    assert worst_design <= 5e-13 and worst_scipy <= 1e-10  # measured 3.9e-14, 2.4e-12
    c, s = np.cos(2.5), np.sin(2.5)  # closed forms
    np.testing.assert_allclose(lib.expm([[0.0, -2.5], [2.5, 0.0]]), [[c, -s], [s, c]], atol=1e-14)
    np.testing.assert_allclose(lib.expm(np.diag([-40.0, 3.0])), np.diag(np.exp([-40.0, 3.0])),
                               rtol=1e-13)
    assert np.array_equal(lib.expm(np.zeros((3, 3))), np.eye(3))
    assert np.abs(lib.expm([[0.0, 1.0], [0.0, 0.0]]) - [[1.0, 1.0], [0.0, 1.0]]).max() <= 1e-15


@pytest.mark.parametrize("h", [1e-9, 1e-6, 1e-4, 1e-3, 5e-3, 2e-2, 0.1, 0.5, 1.0])
@pytest.mark.parametrize("paper", [True, False])
def test_zoh_is_held_input_zoh(lib, h, paper):  # the plant, its force input, the observer
    A, B, Cm = d.plant_matrices(paper_matrices=paper, y_op=0.06, i_op=0.8, e_op=8.0, p=P0)
    G = d.observer_gain(A, Cm, (-5, -10, -20))
    for a, b in [(A, B), (A, np.array([[0.0], [1.0 / P0.M], [0.0]])),
                 (A + np.outer(G, Cm), np.column_stack([B.ravel(), -G]))]:
        ad, bd = d.HeldInputZOH(a, b).matrices(h)
        Ad, Bd = lib.zoh(a, b, h)
        assert rel(Ad, ad) <= 1e-13 and rel(Bd, bd) <= 1e-13  # measured 2.8e-14
        aug = np.zeros((len(a) + b.shape[1],) * 2)
        aug[:3, :3], aug[:3, 3:] = a * h, b * h
        assert rel(np.hstack([Ad, Bd]), scipy.linalg.expm(aug)[:3]) <= 1e-12


# -- pole placement and the observer gain ------------------------------------------------------

@pytest.mark.parametrize("poles", POLES)
def test_place_and_observer_gain_are_the_python_designs(lib, poles):
    for A, B in [(PAPER_A, PAPER_B)] + GRID:
        K, L = lib.place(A, B, poles), lib.observer(A, C_OUT, poles)
        assert rel(K, -d.place_gain(A, B, poles)) <= 1e-13  # measured 1.3e-16
        assert rel(L, -d.observer_gain(A, C_OUT, poles)) <= 1e-13
        for closed in (A - np.outer(B, K), A - np.outer(L, C_OUT)):
            assert np.allclose(np.sort(np.linalg.eigvals(closed).real), np.sort(poles), 1e-6)


def test_default_gains_are_the_paper_recomputed(lib):
    np.testing.assert_allclose(lib.place(PAPER_A, PAPER_B, (-5, -10, -20)),
                               [-4268.07, -242.60, 281.67], atol=0.01)
    np.testing.assert_allclose(lib.observer(PAPER_A, C_OUT, (-5, -10, -20)),
                               [33.8, 605.73, -28.32], atol=0.01)
    K, P, _ = lib.lqr(PAPER_A, PAPER_B, np.diag([9.0, 0, 0]), 1.0)
    np.testing.assert_allclose(K, [-4095.9, -238.0, 286.9], atol=0.1)  # u = -K x
    np.testing.assert_allclose(P[0, 0], 4.8731e5, rtol=1e-4)


# -- LQR ---------------------------------------------------------------------------------------

def polished_care(A, B, Q, R, steps=1):
    """scipy's CARE solution refined by Newton steps in defect-correction form, P + D with
    (A - B K)' D + D (A - B K) = -res(P), solved by scipy's Bartels-Stewart Lyapunov solver."""
    B = B.reshape(len(A), 1)
    P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[R]]))
    for _ in range(steps):
        K = B.T @ P / R
        res = A.T @ P + P @ A - P @ B @ K + Q
        P = P + scipy.linalg.solve_continuous_lyapunov((A - B @ K).T, -res)
        P = (P + P.T) / 2
    return (B.T @ P / R).ravel(), P


@pytest.mark.parametrize("Q, R", [((9, 0, 0), 1.0), ((100, 1, 0.1), 0.5), ((1, 0, 0), 10.0),
                                  ((0, 0, 0), 1.0)])
@pytest.mark.parametrize("paper", [True, False])
def test_lqr_is_lqr_gain(lib, Q, R, paper):
    A, B, _ = d.plant_matrices(paper_matrices=paper, y_op=0.06, i_op=0.84, e_op=8.4, p=P0)
    (K, P, res), (K_py, S_py) = lib.lqr(A, B, np.diag(Q), R), mbss_lqr.lqr_gain(A, B, Q, R)
    assert rel(K, -K_py) <= 1e-10 and rel(P, S_py) <= 1e-10 and res <= 1e-15  # 3.9e-12, 2e-16
    assert np.all(np.linalg.eigvals(A - np.outer(B, K)).real < 0)


@pytest.mark.parametrize("y_ref", [0.005, 0.02, 0.06, 0.2, 1.0])
@pytest.mark.parametrize("M, K", [(0.2, 0.01), (0.002, 1e-4), (20.0, 1.0), (20.0, 1e-4)])
def test_servo_designs_are_servo_gain(lib, y_ref, M, K):
    (A, B), (Aa, Ba) = plant(y_ref, M, K), servo_system(y_ref, M, K)
    k, _, res = lib.lqr(Aa, Ba, np.diag(SERVO_Q), 1.0, "Q1,Q2,Q3,Qz")
    k_py = mbss_lqr.servo_gain(A, B, use_lqr=True, weights=SERVO_Q, Ru=1.0)
    assert rel(k, -k_py) <= 1e-10 and res <= 1e-15  # measured 3.4e-11 (scipy's error), 1.6e-16
    poles = (-5, -10, -20, -3)  # the servo's defaults with use_lqr = false
    k = lib.place(Aa, Ba, poles, "p1,p2,p3,p4")
    assert rel(k, -mbss_lqr.servo_gain(A, B, use_lqr=False, poles=poles)) <= 1e-13


def test_lqr_over_the_sweep_ranges(lib):
    """M, K, y_op, the weights' and Ru's scales over six decades, on both LQR designs."""
    worst_k = worst_res = 0.0
    for (A, B), w, R in itertools.product(GRID, (1e-3, 1.0, 1e3), (1e-3, 1.0, 1e3)):
        Aa, Ba = d.augment_integrator(A, B.reshape(3, 1))
        for a, b, Q in ((A, B, np.diag([9.0, 0, 0]) * w), (Aa, Ba, np.diag(SERVO_Q) * w)):
            k, _, res = lib.lqr(a, b, Q, R)
            worst_k = max(worst_k, rel(k, polished_care(a, b, Q, R, steps=2)[0]))
            worst_res = max(worst_res, res)
    assert worst_k <= 1e-11  # measured 8.8e-13 (scipy alone: 6.9e-6)
    assert worst_res <= 1e-14  # measured 5.5e-16


def test_lqr_of_random_systems(lib):
    rng = np.random.default_rng(7)
    worst_k = worst_res = solved = 0
    for n in range(1, 9):
        for _ in range(25):
            A = rng.standard_normal((n, n)) * 10 ** rng.uniform(-1, 1)
            B = rng.standard_normal(n)
            G = rng.standard_normal((n, n))
            Q, R = G @ G.T * 10 ** rng.uniform(-3, 3), 10 ** rng.uniform(-3, 3)
            k, _, res = lib.lqr(A, B, Q, R)
            worst_k = max(worst_k, rel(k, polished_care(A, B, Q, R, steps=2)[0]))
            assert np.all(np.linalg.eigvals(A - np.outer(B, k)).real < 0)
            worst_res, solved = max(worst_res, res), solved + 1
    print(f"random LQR: {solved} solved, K within {worst_k:.1e}, residual <= {worst_res:.1e}")
    assert solved == 200 and worst_k <= 1e-9 and worst_res <= 1e-10  # 9.3e-11, 2.1e-11


# -- the kernels -------------------------------------------------------------------------------

def test_eig_sym_eig_rank_solve_stabilise_match_numpy(lib):
    rng = np.random.default_rng(3)
    worst_eig = worst_sym = worst_solve = worst_stab = 0.0
    for n, _ in itertools.product(range(1, 17), range(10)):
        A = rng.standard_normal((n, n)) * 10 ** rng.uniform(-3, 3)
        ev = np.linalg.eigvals(A)
        worst_eig = max(worst_eig, rel(np.sort_complex(lib.eig(A)), np.sort_complex(ev)))
        if n <= 8:
            S, X, B = A + A.T, rng.standard_normal((n, 2)), rng.standard_normal(n)
            worst_sym = max(worst_sym, rel(lib.sym_eig(S), np.linalg.eigvalsh(S)))
            worst_solve = max(worst_solve, rel(lib.solve(A, A @ X), X))
            A, ev = A / np.abs(ev).max(), ev / np.abs(ev).max()  # |eig| <= 1: Ackermann's range
            reflected = np.minimum(-np.abs(ev.real), -1e-3) + 1j * ev.imag
            closed = np.linalg.eigvals(A - np.outer(B, lib.stabilise(A, B)))
            worst_stab = max(worst_stab, rel(np.sort_complex(closed), np.sort_complex(reflected)))
    assert worst_eig <= 1e-12 and worst_sym <= 1e-13 and worst_solve <= 1e-9
    assert worst_stab <= 1e-7  # measured 5.6e-10, complex pairs included
    for rows, cols in itertools.product(range(1, 9), repeat=2):
        for k in range(min(rows, cols) + 1):
            M = rng.standard_normal((rows, k)) @ rng.standard_normal((k, cols))
            assert lib.rank(M) == np.linalg.matrix_rank(M) == k
    assert lib.rank(d.ctrb(A_NO_CURRENT, B_NO_CURRENT)) == 1  # no current: rank 1


# -- refusals: the Python designs' messages, word for word where both refuse --------------------

def python_message(fn, *args, **kwargs) -> str:
    with pytest.raises(d.DesignError) as info:
        fn(*args, **kwargs)
    return str(info.value)


def lqr_diagonal(A, B, Q, R):
    return mbss_lqr.lqr_gain(A, B, [float(q) for q in np.diag(Q)], R)  # floats, as the FMUs


REPR_POLES = [0.1, 1e-05, 1e16, 123456.0, 2.5e-300, -7.25, 1 / 3, -0.0, 1234567890123456.0, 5e-324]
SAME_AS_PYTHON = [  # (native method, Python design, arguments), numbers in messages as repr()
    *(("place", d.place_gain, (PAPER_A, PAPER_B, poles)) for poles in
      [(NAN, -1, -2), (-1, INF, -2), (-1, -2, -INF), (-5, -5, -20), (-20, -5, -5),
       *((p, p, -3.0) for p in REPR_POLES)]),
    ("place", d.place_gain, (A_NO_CURRENT, B_NO_CURRENT, (-5, -10, -20))),
    ("observer", d.observer_gain, (PAPER_A, np.array([0.0, 0.0, 1.0]), (-5, -10, -20))),
    ("observer", d.observer_gain, (PAPER_A, C_OUT, (-5, NAN, -20))),
    *(("lqr", lqr_diagonal, (PAPER_A, PAPER_B, np.diag(Q), R)) for Q, R in
      [((9, 0, 0), 0.0), ((9, 0, 0), -1.0), ((9, 0, 0), NAN), ((9, -1, 0), 1.0),
       ((-9, -1, 0), 1.0), ((9, 0, NAN), 1.0), ((INF, 0, 0), 1.0)]),
    ("lqr", lqr_diagonal, (A_NO_CURRENT, B_NO_CURRENT, np.diag([9.0, 0, 0]), 1.0))]


@pytest.mark.parametrize("which, python, args", SAME_AS_PYTHON)
def test_refusals_are_the_python_messages(lib, which, python, args):
    expected = python_message(python, *args)
    with pytest.raises(NativeError) as info:
        getattr(lib, which)(*args)
    assert str(info.value) == expected
    assert info.value.code == (5 if "> 0" in expected or "semi-definite" in expected else
                               3 if "not" in expected else 4 if "repeated" in expected else 2)


@pytest.mark.parametrize("weights", [(0, 0, 0, 0), (9, 0, 0, 0), (1e7, 1e5, 1e4, 0), (0, 0, 1, 0)])
def test_servo_without_an_integral_weight_has_no_stabilising_solution(lib, weights):
    """Qz = 0: the integrator's eigenvalue 0 is unobservable in Q and stays in every closed loop.
    Python refuses too, or returns by rounding a loop with a pole at |s| < 1e-12 (Kz ~ 1e-17)."""
    Aa, Ba = servo_system()
    with pytest.raises(NativeError, match=r"^Q1, Q2, Q3, Qz: the Riccati equation has no "
                                          r"stabilising solution \(\(Q, A\) must be detect"):
        lib.lqr(Aa, Ba, np.diag(weights), 1.0, "Q1,Q2,Q3,Qz")
    try:
        k = mbss_lqr.servo_gain(*plant(), use_lqr=True, weights=weights, Ru=1.0)
        assert np.abs(np.linalg.eigvals(Aa + Ba @ k.reshape(1, 4)).real).min() < 1e-12
    except d.DesignError as exc:
        assert "detectable" in str(exc)


def test_servo_with_tiny_or_huge_weights_is_designed(lib):
    Aa, Ba = servo_system()
    k_default = lib.lqr(Aa, Ba, np.diag(SERVO_Q), 1.0)[0]
    for weights, R in [((1, 0, 0, 1e-12), 1.0), ((1e12, 1e10, 1e8, 1e14), 1e-6), ((1e-300, 0, 0,
                       1e-300), 1.0), ((1e-6, 0, 0, 1e-6), 1e6), (np.multiply(SERVO_Q, 1e-250),
                       1e-250), (np.multiply(SERVO_Q, 1e250), 1e250)]:  # res <= 3.9e-14
        k, P, res = first = lib.lqr(Aa, Ba, np.diag(weights), R)
        assert res <= 1e-13 and np.all(np.linalg.eigvals(Aa - np.outer(Ba, k)).real < 0)
        assert all(map(np.array_equal, first, lib.lqr(Aa, Ba, np.diag(weights), R)))  # bit for bit
        assert abs(np.log10(R)) < 200 or rel(k, k_default) <= 1e-14  # (c Q, c R): the same K


@pytest.mark.parametrize("y, M, K, w", [(1e-4, 1e3, 1e-6, 1e-6), (1e-4, 1e3, 1e-6, 1.0),
                                        (10.0, 1e3, 1e-6, 1e-6), (1.0, 1e3, 1e-6, 1e-6)])
def test_lqr_where_scipy_fails_is_the_cheap_state_limit(lib, y, M, K, w):
    """Weak magnet, Q / Ru ~ 1e-11: scipy finds no solution (Python refuses); the native design
    does, and its closed loop is the open loop reflected: the limit of LQR as Q / Ru -> 0."""
    A, B = plant(y, M, K)
    with pytest.raises(d.DesignError, match="no stabilising solution"):
        lqr_diagonal(A, B, np.diag([9.0 * w, 0, 0]), 1e6)
    k, _, res = lib.lqr(A, B, np.diag([9.0 * w, 0, 0]), 1e6)
    closed = np.sort(np.linalg.eigvals(A - np.outer(B, k)).real)
    assert res <= 1e-15 and np.allclose(closed, np.sort(-abs(np.linalg.eigvals(A).real)), 1e-5)


# -- arguments, messages and outputs on failure ------------------------------------------------

@pytest.mark.parametrize("call, code, match", [
    (lambda lib: lib.expm(np.array([[INF]])), 2, r"^A must be finite, got inf at entry 0"),
    (lambda lib: lib.expm(np.diag([800.0])), 2, r"^expm: the exponential overflows"),
    (lambda lib: lib.expm(np.zeros((11, 11))), 1, r"^mbss_expm: expected 1 <= n <= 10"),
    (lambda lib: lib.zoh(PAPER_A, PAPER_B, NAN), 2, r"^h must be finite, got nan$"),
    (lambda lib: lib.zoh(PAPER_A, np.zeros((3, 3)), 0.1), 1, r"1 <= m <= 2 .*m = 3"),
    (lambda lib: lib.place(np.eye(9), np.ones(9), -np.arange(1.0, 10)), 1, r"1 <= n <= 8"),
    (lambda lib: lib.place(PAPER_A, PAPER_B, (-1, -2, -3), "a,b"), 1,
     r'^names: expected 3 comma-separated names, got 2 \("a,b"\)$'),
    (lambda lib: lib.place(PAPER_A, PAPER_B, (-1, -2, -3), "a,,c"), 1, r"^names: expected 3"),
    (lambda lib: lib.place(PAPER_A, PAPER_B, (-1, NAN, -3), " a , b,c "), 2,
     r"^b must be finite, got nan$"),
    (lambda lib: lib.place(PAPER_A, [0.0, NAN, 1.0], (-1, -2, -3)), 2, r"^B must be finite"),
    (lambda lib: lib.lqr(PAPER_A, PAPER_B, np.eye(3), 1.0, None, "Ru,x"), 1, r"^names: "),
    (lambda lib: lib.lqr(PAPER_A, PAPER_B, np.eye(3), 0.0, None, "Rw"), 5,
     r"^Rw must be > 0 \(input weight\), got 0.0$"),
    (lambda lib: lib.solve(np.zeros((2, 2)), np.ones((2, 1))), 7, r"^A is singular"),
    (lambda lib: lib.eig(np.full((2, 2), NAN)), 2, r"^A must be finite"),
    (lambda lib: lib.lqr(PAPER_A, PAPER_B, [[9, 1, 0], [0, 0, 0], [0, 0, 0]], 1), 5,
     r"^Q must be symmetric, got Q\(1,2\) = 1.0 but Q\(2,1\) = 0.0$"),
    (lambda lib: lib.lqr(PAPER_A, PAPER_B, [[1, 2, 0], [2, 1, 0], [0, 0, 0]], 1), 5,
     r"^Q: Q must be positive semi-definite, eigenvalues \[-0.99999999999999\d*, 0.0, 2.9999"),
    (lambda lib: lib.lqr(PAPER_A, PAPER_B, [[9, NAN, 0], [NAN, 0, 0], [0, 0, 0]], 1), 2,
     r"^Q must be a finite real matrix, got nan in row 1, column 2$")])
def test_bad_arguments_are_named(lib, call, code, match):
    with pytest.raises(NativeError, match=match) as info:
        call(lib)
    assert info.value.code == code


def test_null_pointers_short_or_absent_message_buffers_and_untouched_outputs(lib):
    K, poles = np.full(3, 7.0), np.array([-5.0, -5.0, -20.0])
    ptr = [x.ctypes.data_as(DP) for x in (PAPER_A, PAPER_B, poles, K)]
    assert lib.lib.mbss_place(3, None, *ptr[1:3], None, ptr[3], None, ctypes.c_size_t(0)) == 1
    why = ctypes.create_string_buffer(b"\xff" * 16)
    assert lib.lib.mbss_place(3, None, *ptr[1:3], None, ptr[3], why, ctypes.c_size_t(8)) == 1
    assert why.raw[:8] == b"mbss_pl\x00" and why.raw[8:16] == b"\xff" * 8  # truncated in bounds
    assert lib.lib.mbss_place(3, *ptr[:3], None, ptr[3], None, ctypes.c_size_t(0)) == 4
    assert np.array_equal(K, np.full(3, 7.0))


# -- the same cases on an AddressSanitizer + UndefinedBehaviorSanitizer build -------------------

SANITIZE = ["-g", "-O1", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all"]


@pytest.mark.slow  # a sanitizer build of the whole library
def test_sanitizer_build_runs_every_case_cleanly(tmp_path):
    """Compile with -fsanitize=address,undefined and run this file's other tests on that build
    in a subprocess (the ASan runtime must be loaded first, hence LD_PRELOAD)."""
    cc = shutil.which("cc")
    runtime = cc and subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                                    text=True).stdout.strip()
    if not runtime or not os.path.isabs(runtime):
        pytest.skip("no C compiler with an AddressSanitizer runtime (libasan.so)")
    try:
        lib_path = compile_library(tmp_path, SANITIZE)
    except subprocess.CalledProcessError as exc:
        pytest.skip(f"cc cannot build with -fsanitize=address,undefined: {exc.stderr[-300:]}")
    env = dict(os.environ, MBSS_NATIVE_NUMERICS_LIB=str(lib_path), LD_PRELOAD=runtime,
               ASAN_OPTIONS=f"detect_leaks=0:log_path={tmp_path / 'asan'}",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-x",
                          __file__, "-k", "not sanitizer"], env=env, cwd=ROOT,
                         capture_output=True, text=True, timeout=1800)
    logs = "".join(p.read_text()[:3000] for p in tmp_path.glob("asan*"))
    report = run.stdout[-3000:] + run.stderr[-3000:] + logs
    assert run.returncode == 0, report
    assert not logs and "runtime error" not in report, report
    summary = run.stdout.strip().splitlines()[-1]  # "122 passed, 1 deselected in ...", no skip
    assert " passed" in summary and "skipped" not in summary and "failed" not in summary, report
