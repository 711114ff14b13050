"""The master on the linear plant against an exact zero-order-hold oracle written here.

The oracle is independent of the FMUs and of reference/: the paper's matrices (eq. 20), gains
from python-control (sign-converted to the paper's u = K x), the plant and the observer
discretised with scipy.linalg.expm of the augmented matrices, iterated for 50,000 steps
(50 s at 1 ms). Gauss-Seidel gives u_k = f(x_k); Jacobi, with a feedthrough controller,
u_0 = f(x_0) and u_k = f(x_{k-1}) (harness/CONTRACT.md); for the observer (no feedthrough) both
algorithms are the same loop. Every signal must agree to 1e-10 of its range.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from harness.scenario import load_scenario

A = np.array([[0.0, 1.0, 0.0], [296.29, 0.0, -22.2], [0.0, 0.0, -1.2]])
B = np.array([[0.0], [0.0], [0.12]])
C = np.array([[1.0, 0.0, 0.0]])
Y_OP, I_OP, E_OP = 0.06, 0.8, 8.0
X_OP = np.array([Y_OP, 0.0, I_OP])
X0 = np.array([0.065, 0.0, 0.8])  # the scenarios' plant start, absolute
H, N = 1e-3, 50_000
RTOL = 1e-10

FEEDBACK_SCENARIOS = {"MaglevStateFeedback": "linear_state_feedback", "MaglevLQR": "linear_lqr"}


def zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation with held input: [Ad Bd; 0 I] = expm([[a, b], [0, 0]] h)."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = a, b
    e = expm(aug * h)
    return e[:n, :n], e[:n, n:]


def gain(controller: str) -> np.ndarray:
    """The paper's K (u = K x): minus python-control's place / lqr gain, shape (3,)."""
    if controller == "MaglevStateFeedback":
        return -ct.place(A, B, [-5.0, -10.0, -20.0]).ravel()
    k, _, _ = ct.lqr(A, B, np.diag([9.0, 0.0, 0.0]), 1.0)
    return -np.asarray(k).ravel()


def feedback_oracle(controller: str, *, jacobi: bool) -> dict[str, np.ndarray]:
    """Rows k = 0..N of the sampled-data loop: y, v, i [absolute], e = e_op + u_k."""
    ad, bd = zoh(A, B, H)
    bd = bd.ravel()
    k_gain = gain(controller)
    xs, us = np.empty((N + 1, 3)), np.empty(N + 1)
    x = prev = X0 - X_OP
    for k in range(N + 1):
        u = k_gain @ (prev if jacobi else x)  # jacobi: prev == x at k = 0
        xs[k], us[k] = x, u
        prev, x = x, ad @ x + bd * u
    return {"y": Y_OP + xs[:, 0], "v": xs[:, 1], "i": I_OP + xs[:, 2], "e": E_OP + us}


def observer_oracle() -> dict[str, np.ndarray]:
    """The augmented 6-state loop [dx; z]: plant ZOH, observer z' = (A+GC) z + B u - G dy
    with u = K z and dy = C dx held over each step (also discretised exactly)."""
    k_gain = gain("MaglevStateFeedback")
    g = -ct.place(A.T, C.T, [-5.0, -10.0, -20.0]).T  # (3, 1)
    ad, bd = zoh(A, B, H)
    ao, bo = zoh(A + g @ C, np.hstack([B, -g]), H)  # inputs (u, dy)
    big = np.block([[ad, bd @ k_gain[None, :]], [bo[:, 1:] @ C, ao + bo[:, :1] @ k_gain[None, :]]])
    states = np.empty((N + 1, 6))
    s = np.concatenate([X0 - X_OP, np.zeros(3)])  # the estimate starts at the operating point
    for k in range(N + 1):
        states[k] = s
        s = big @ s
    dx, z = states[:, :3], states[:, 3:]
    return {
        "y": Y_OP + dx[:, 0], "v": dx[:, 1], "i": I_OP + dx[:, 2], "e": E_OP + z @ k_gain,
        "y_hat": Y_OP + z[:, 0], "v_hat": z[:, 1], "i_hat": I_OP + z[:, 2],
    }  # fmt: skip


def assert_matches(result, oracle: dict[str, np.ndarray]) -> None:
    assert result.status == "ok", result.message
    assert len(result.array) == N + 1
    problems = []
    for name, expected in oracle.items():
        err = np.abs(result[name] - expected)
        worst = int(np.argmax(err))
        tol = RTOL * np.ptp(expected)
        if not err[worst] <= tol:
            problems.append(
                f"{name}: |trace - oracle| = {err[worst]:.3g} at t = {result['time'][worst]:g} s "
                f"> {tol:.3g} (1e-10 of the range {np.ptp(expected):.3g})"
            )
    assert not problems, "\n".join(problems)


@pytest.fixture(scope="module")
def oracles():
    cache = {}

    def get(key):
        if key not in cache:
            cache[key] = (
                observer_oracle() if key == "observer" else feedback_oracle(*key[:1], jacobi=key[1])
            )
        return cache[key]

    return get


def test_scenarios_hold_the_oracle_parameters():
    for name in ("linear_state_feedback", "linear_lqr", "linear_observer"):
        s = load_scenario(name)
        assert (s.step, s.start_time, s.stop_time) == (H, 0.0, 50.0), name
        p = s.plant.parameters
        assert (p["y_start"], p["v_start"], p["i_start"]) == tuple(X0), name
        assert s.plant.fmu == "MaglevLinearPlant" and p.get("paper_matrices", True) is True, name
        c = s.controller.parameters
        assert (c["y_op"], c["i_op"], c["e_op"]) == (Y_OP, I_OP, E_OP), name


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("controller", list(FEEDBACK_SCENARIOS))
def test_linear_feedback_pair_equals_zoh_oracle(harness_run, oracles, controller, algorithm):
    result = harness_run(FEEDBACK_SCENARIOS[controller], algorithm)
    assert result.algorithm == algorithm
    assert_matches(result, oracles((controller, algorithm == "jacobi")))


@pytest.mark.parametrize("controller", list(FEEDBACK_SCENARIOS))
def test_oracles_tell_the_algorithms_apart(harness_run, oracles, controller):
    # Teeth: the one-step delay of Jacobi is far above the tolerance, so a master that mixed
    # up the two algorithms could not pass the test above.
    gs = harness_run(FEEDBACK_SCENARIOS[controller], "gauss-seidel")
    jacobi_oracle = oracles((controller, True))
    assert np.max(np.abs(gs["y"] - jacobi_oracle["y"])) > 1e3 * RTOL * np.ptp(jacobi_oracle["y"])


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_linear_observer_pair_equals_augmented_oracle(harness_run, oracles, algorithm):
    # The observer controller has no feedthrough: Jacobi and Gauss-Seidel are the same loop.
    assert_matches(harness_run("linear_observer", algorithm), oracles("observer"))


def test_grid_has_no_drift_over_50000_steps(harness_run):
    t = harness_run("linear_state_feedback")["time"]
    k = np.arange(N + 1)
    assert np.array_equal(t, 0.0 + k * H)
    assert t[-1] == 50.0
    # Teeth: accumulating t += h would be off by ~3e-11 s after 50,000 steps.
    assert not np.array_equal(t[1:], np.cumsum(np.full(N, H)))


def test_grid_with_nonzero_start_time(tmp_path, fmu_dir):
    from harness.session import simulate

    text = load_scenario("linear_lqr").path.read_text()
    text = text.replace("start_time = 0.0", "start_time = 0.3").replace(
        "stop_time = 50.0", "stop_time = 2.3"
    )
    path = tmp_path / "shifted.toml"
    path.write_text(text)
    result = simulate(load_scenario(path), fmu_dir=fmu_dir)
    assert result.status == "ok", result.message
    assert np.array_equal(result["time"], 0.3 + np.arange(2001) * H)
