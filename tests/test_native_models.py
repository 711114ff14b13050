"""The native model files (fmu_src/native/models) against the Python models, in-process.

Each model file is compiled with the shared model files, the numerics and a small driver
(tests/native_model_driver.py; no FMI glue) and run side by side with the pythonfmu edition's
model class. Agreement reached (and asserted):

* MaglevPlant: bit for bit (the same Dormand-Prince arithmetic in the same order, the same
  substeps), in free flight, with a disturbance force, through contact and release, and over
  random parameters, step sizes and voltage sequences;
* MaglevLinearPlant: <= 1e-13 relative in a closed loop, <= 1e-12 over the random runs
  (measured: 4e-14; the ZOH matrices come from two expm implementations);
* the designs (K, G, the servo's Kz): <= 1e-11 relative (measured: 4.3e-13 for the paper's
  LQR, below 2e-14 for the others); the outputs over a closed loop of 2 s with the Python
  nonlinear plant: <= 1e-12 of their range (measured: 8e-14, bit for bit for pole placement);
* every refusal: the same message as the Python edition's, word for word, and the same warnings.
"""

from __future__ import annotations

import math
import os
import random
import subprocess

import pytest
from native_model_driver import NativeModel, compile_model, compiler

from harness.registry import FMU_SOURCES

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc) on PATH")

NAMES = ("MaglevPlant", "MaglevLinearPlant", "MaglevStateFeedback", "MaglevObserverController",
         "MaglevLQR", "MaglevServoController")
ERROR, WARNING = 3, 2 - 1


@pytest.fixture(scope="session")
def libraries(tmp_path_factory):
    root = tmp_path_factory.mktemp("native-models")
    return {name: compile_model(name, root / name)
            for name in NAMES}


def python_model(name, **params):
    slave = FMU_SOURCES[name].slave_class(2)(instance_name=f"test-{name}")
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    for key, value in params.items():
        setattr(slave, key, value)
    slave.exit_initialization_mode()
    return slave


def native_model(libraries, name, **params):
    model = NativeModel(libraries[name])
    model.set(**params)
    model.status = model.exit_initialization()
    return model


def python_messages(slave, status):
    return [m.msg for m in slave.log_queue if m.status.name == status]


def python_failure(slave):
    """The Python edition's reason, without the call its state machine puts first."""
    prefix = "exitInitializationMode: "
    return slave.failure[len(prefix):] if slave.failure.startswith(prefix) else slave.failure


def pair(libraries, name, **params):
    return python_model(name, **params), native_model(libraries, name, **params)


def rel(a, b, scale=1.0):
    return abs(a - b) / max(abs(a), abs(b), scale)


# -- the plants ------------------------------------------------------------------------------

PAPER_K = (4268.074324324331, 242.6013513513518, -281.6666666666671)


def feedback_voltage(x, e_op=8.0, i_op=0.8):
    """The paper's state feedback; at the nonlinear plant's equilibrium of 0.06 m pass
    e_op = 8.4, i_op = 0.84 (the paper's 8 V, 0.8 A hold the linearised plant only)."""
    return e_op + PAPER_K[0] * (x[0] - 0.06) + PAPER_K[1] * x[1] + PAPER_K[2] * (x[2] - i_op)


def nonlinear_feedback(t, x):
    return feedback_voltage(x, 8.4, 0.84)


def run_plants(py, nat, steps, h, voltage, f_d=lambda t: 0.0):
    """Step both plants, each in its own loop (the voltage from its own state: the open-loop
    plant is unstable, so a common voltage would amplify any difference at 17 /s); the worst
    difference of y, v, i relative to (0.01 m, 0.01 m/s, 0.01 A) and both contact flags."""
    worst, contacts = 0.0, []
    for k in range(steps):
        t = k * h
        force = f_d(t)
        py.e, py.f_d = voltage(t, (py.y, py.v, py.i)), force
        nat.set(e=voltage(t, (nat.get("y"), nat.get("v"), nat.get("i"))), f_d=force)
        assert py.do_step(t, h) is True
        assert nat.step(t, h) == 0, nat.messages()
        for name in ("y", "v", "i"):
            worst = max(worst, rel(getattr(py, name), nat.get(name), 0.01))
        contacts.append((bool(py.contact), bool(nat.get("contact"))))
    return worst, contacts


@pytest.mark.slow  # sanitizer builds / closed loops of many steps
@pytest.mark.parametrize("h", [1e-3, 1e-2, 0.05])
def test_nonlinear_plant_closed_loop_is_bit_for_bit(libraries, h):
    py, nat = pair(libraries, "MaglevPlant", y_start=0.065, i_start=0.84)
    worst, _ = run_plants(py, nat, int(round(2.0 / h)), h, nonlinear_feedback)
    assert worst == 0.0
    assert nat.get("y") == py.y and abs(py.y - 0.06) < 1e-3


def test_nonlinear_plant_with_force_and_rtol_is_bit_for_bit(libraries):
    py, nat = pair(libraries, "MaglevPlant", y_start=0.062, rtol=1e-8, M=0.21)
    worst, _ = run_plants(py, nat, 400, 5e-3, nonlinear_feedback,
                          f_d=lambda t: 0.3 * math.sin(7.0 * t))
    assert worst == 0.0


@pytest.mark.parametrize("name", ["MaglevPlant", "MaglevLinearPlant"])
def test_contact_and_release_agree(libraries, name):
    """40 V pulls the ball to the face (contact, a warning), -300 V releases it; the nonlinear
    plant's negative current then pulls it back (a second contact)."""
    py, nat = pair(libraries, name, y_start=0.02, y_min=0.015)

    def voltage(t, x):
        return 40.0 if t < 0.15 else (-300.0 if t < 0.3 else 0.0)

    worst, contacts = run_plants(py, nat, 300, 2e-3, voltage)
    released = contacts.index((True, True)) + contacts[contacts.index((True, True)):].index(
        (False, False))
    assert released > 0 and all(a == b for a, b in contacts)
    assert worst <= (0.0 if name == "MaglevPlant" else 1e-12), worst
    assert nat.messages(WARNING) == python_messages(py, "warning")
    assert any(m.startswith("contact: the ball reached the magnet face y_min = 0.015 m at t = ")
               for m in nat.messages(WARNING))


@pytest.mark.parametrize("seed", range(12))
def test_random_plant_runs_agree(libraries, seed):
    """Random parameters, step sizes and voltage sequences (free flight, contact, release, a
    ball falling away): the nonlinear plant bit for bit, the linear one to 1e-12 relative."""
    rng = random.Random(seed)
    name = "MaglevPlant" if seed % 3 else "MaglevLinearPlant"
    params = {"M": rng.uniform(0.05, 1.0), "K": rng.uniform(0.002, 0.05),
              "R": rng.uniform(2.0, 30.0), "L": rng.uniform(0.1, 2.0),
              "y_min": rng.uniform(0.002, 0.02), "i_start": rng.uniform(0.0, 2.0),
              "v_start": rng.uniform(-0.2, 0.2)}
    params["y_start"] = params["y_min"] + rng.uniform(0.0, 0.05)
    if name == "MaglevPlant":
        params["rtol"] = 10.0 ** rng.uniform(-14, -4)
    else:
        params["paper_matrices"] = rng.random() < 0.5
    h = rng.choice((1e-3, 4e-3, 2e-2, 0.1))
    volts = [rng.uniform(-20.0, 60.0) for _ in range(150)]
    forces = [rng.choice((0.0, rng.uniform(-1.0, 1.0))) for _ in range(150)]
    py, nat = pair(libraries, name, **params)
    assert nat.status == 0 and not py.failure
    worst, contacts = run_plants(py, nat, 150, h, lambda t, x: volts[round(t / h)],
                                 f_d=lambda t: forces[round(t / h)])
    assert all(a == b for a, b in contacts)
    assert worst <= (0.0 if name == "MaglevPlant" else 1e-12), worst
    assert nat.messages(WARNING) == python_messages(py, "warning")


@pytest.mark.parametrize("paper", [True, False])
def test_linear_plant_agrees_near_rounding(libraries, paper):
    py, nat = pair(libraries, "MaglevLinearPlant", y_start=0.061, paper_matrices=paper)
    worst, _ = run_plants(py, nat, 500, 4e-3, lambda t, x: feedback_voltage(x),
                          f_d=lambda t: 0.05 if t > 1.0 else 0.0)
    assert worst <= 1e-13, worst


def test_plant_start_at_the_face_is_in_contact(libraries):
    for name in ("MaglevPlant", "MaglevLinearPlant"):
        py, nat = pair(libraries, name, y_start=0.005, v_start=0.3, i_start=2.0)
        assert bool(nat.get("contact")) is bool(py.contact) is True
        assert (nat.get("y"), nat.get("v")) == (py.y, py.v) == (0.005, 0.0)


def test_plant_outputs_before_initialisation_are_the_starts(libraries):
    nat = NativeModel(libraries["MaglevPlant"])
    nat.set(y_start=0.07, v_start=-0.1, i_start=0.9)
    assert (nat.get("y"), nat.get("v"), nat.get("i")) == (0.07, -0.1, 0.9)


def test_plant_state_copy_continues_bit_identically(libraries):
    nat = native_model(libraries, "MaglevPlant", y_start=0.065)
    for k in range(50):
        nat.set(e=nonlinear_feedback(0.0, (nat.get("y"), nat.get("v"), nat.get("i"))))
        nat.step(k * 1e-3, 1e-3)
    saved = nat.state()
    nat.set(e=9.0)
    nat.step(0.05, 0.02)
    first = (nat.get("y"), nat.get("v"), nat.get("i"))
    nat.set_state(saved)
    nat.set(e=9.0)
    nat.step(0.05, 0.02)
    assert (nat.get("y"), nat.get("v"), nat.get("i")) == first


# -- the controllers -------------------------------------------------------------------------

GAINS = {"MaglevStateFeedback": ("K1", "K2", "K3"), "MaglevLQR": ("K1", "K2", "K3"),
         "MaglevObserverController": ("K1", "K2", "K3", "G1", "G2", "G3"),
         "MaglevServoController": ("K1", "K2", "K3", "Kz")}
NONLINEAR_DESIGN = {"paper_matrices": False, "i_op": 0.84, "e_op": 8.4}
DESIGNS = [
    ("MaglevStateFeedback", {}),
    ("MaglevStateFeedback", {"p1": -2.0, "p2": -30.0, "p3": -70.0}),
    ("MaglevStateFeedback", {**NONLINEAR_DESIGN, "M": 0.05, "y_op": 0.02, "i_op": 0.14,
                             "e_op": 1.4}),
    ("MaglevLQR", {}),
    ("MaglevLQR", {"Q1": 1e6, "Q2": 10.0, "Q3": 1.0, "Ru": 0.01}),
    ("MaglevLQR", {**NONLINEAR_DESIGN, "K": 0.02, "Q1": 400.0}),
    ("MaglevLQR", {"Q1": 0.0}),  # Q = 0: the least-effort stabilising gain
    ("MaglevObserverController", {}),
    ("MaglevObserverController", {**NONLINEAR_DESIGN, "q1": -40.0, "q2": -50.0, "q3": -60.0}),
    ("MaglevServoController", {}),
    ("MaglevServoController", {"use_lqr": False}),
    ("MaglevServoController", {"consistent_operating_point": False, "M": 0.3}),
    ("MaglevServoController", {"y_ref": 0.04, "Qz": 1e6, "Q2": 1e3}),
]


@pytest.mark.parametrize(("name", "params"), DESIGNS)
def test_designs_agree(libraries, name, params):
    py, nat = pair(libraries, name, **params)
    assert nat.status == 0, nat.messages()
    worst = max(rel(getattr(py, g), nat.get(g)) for g in GAINS[name])
    assert worst <= 1e-11, worst  # measured: 4.3e-13 (the paper LQR), most below 1e-14


@pytest.mark.parametrize(("name", "params"), DESIGNS[:3] + DESIGNS[4:5] + DESIGNS[6:8]
                         + DESIGNS[8:10])
def test_designs_in_initialisation_mode_agree(libraries, name, params):
    """Before initialisation ends the gains are the design of the parameters as set."""
    py = FMU_SOURCES[name].slave_class(2)(instance_name="init")
    py.setup_experiment(0.0, None, None)
    py.enter_initialization_mode()
    nat = NativeModel(libraries[name])
    for key, value in params.items():
        setattr(py, key, value)
        nat.set(**{key: value})
    assert max(rel(getattr(py, g), nat.get(g)) for g in GAINS[name]) <= 1e-11
    assert rel(py.e, nat.get("e")) <= 1e-11


@pytest.mark.parametrize(("name", "params"), [
    ("MaglevServoController", {"y_ref": 0.04}),
    ("MaglevServoController", {"y_ref": 0.05, "use_lqr": False, "y": 0.051}),
    ("MaglevObserverController", {"q1": -30.0, "estimate_from_operating_point": False,
                                  "y_hat_start": 0.061}),
    ("MaglevLQR", {"Q1": 100.0, "y": 0.061}),
])
def test_values_in_initialisation_mode_are_those_after_it(libraries, name, params):
    """What a master reads in initialisation mode (the gains and the outputs of the parameters
    and inputs as set) is what it reads once initialisation ends. (The Python servo reads the
    gains of the previous y_ref there: it redesigns only when a parameter changes, and y_ref
    is an input.)"""
    nat = NativeModel(libraries[name])
    nat.get("e")  # the design of the defaults, as a master reading first would get it
    nat.set(**params)
    names = [*GAINS[name], "e"]
    before = [nat.get(n) for n in names]
    assert nat.exit_initialization() == 0
    assert [nat.get(n) for n in names] == before


def controller_inputs(name, plant):
    inputs = {"y": plant.y} if name == "MaglevObserverController" else {
        "y": plant.y, "v": plant.v, "i": plant.i}
    return inputs


@pytest.mark.parametrize(("name", "params"), [
    ("MaglevStateFeedback", {**NONLINEAR_DESIGN, "limit_voltage": True, "e_max": 16.0}),
    ("MaglevLQR", NONLINEAR_DESIGN),
    ("MaglevObserverController", {**NONLINEAR_DESIGN, "estimate_from_operating_point": False,
                                  "y_hat_start": 0.064, "limit_voltage": True,
                                  "e_min": 2.0, "e_max": 16.0}),
    ("MaglevServoController", {"limit_voltage": True, "e_max": 16.0}),
    ("MaglevServoController", {"use_lqr": False, "M": 0.22}),
])
def test_closed_loops_agree(libraries, name, params):
    """Each controller in the loop with the Python nonlinear plant, its native twin fed the same
    inputs; the outputs agree to 1e-9 of their range over 2 s (a set-point step for the
    servo)."""
    plant = python_model("MaglevPlant", y_start=0.062, i_start=0.84)
    py, nat = pair(libraries, name, **params)
    outputs = [v.name for v in FMU_SOURCES[name].model_class().VARIABLES
               if v.causality == "output"]
    worst, h, clipped = 0.0, 2e-3, 0
    for k in range(1000):
        t = k * h
        inputs = controller_inputs(name, plant)
        if name == "MaglevServoController":
            inputs["y_ref"] = 0.06 if t < 1.0 else 0.05
        for key, value in inputs.items():
            setattr(py, key, value)
        nat.set(**inputs)
        for out in outputs:
            worst = max(worst, rel(getattr(py, out), nat.get(out), 0.1 if out == "y_hat" else 1.0))
        plant.e = py.e
        clipped += params.get("limit_voltage", False) and py.e in (params.get("e_min", 0.0),
                                                                    params.get("e_max"))
        assert plant.do_step(t, h) and py.do_step(t, h) is True
        assert nat.step(t, h) == 0, nat.messages()
    assert worst <= 1e-12, worst
    if params.get("limit_voltage"):
        assert clipped > 0
    else:
        assert abs(plant.y - (0.05 if name == "MaglevServoController" else 0.06)) < 2e-3


# -- refusals and warnings: the Python edition's messages, word for word -------------------------

NAN, INF = math.nan, math.inf
REFUSALS = [
    ("MaglevPlant", {"M": 0.0}), ("MaglevPlant", {"K": NAN}), ("MaglevPlant", {"y_min": -1.0}),
    ("MaglevPlant", {"y_start": 0.001}), ("MaglevPlant", {"rtol": 0.1}),
    ("MaglevPlant", {"rtol": NAN}), ("MaglevPlant", {"e": INF}), ("MaglevPlant", {"g": -9.8}),
    ("MaglevLinearPlant", {"y_op": NAN}), ("MaglevLinearPlant", {"L": 0.0}),
    ("MaglevLinearPlant", {"paper_matrices": False, "y_op": -0.01}),
    ("MaglevLinearPlant", {"v_start": INF}),
    ("MaglevStateFeedback", {"p1": -2.0, "p2": -2.0}),
    ("MaglevStateFeedback", {"p3": NAN}),
    ("MaglevStateFeedback", {"paper_matrices": False, "i_op": 0.0}),
    ("MaglevStateFeedback", {"e_min": 5.0, "e_max": 1.0}),
    ("MaglevStateFeedback", {"e_max": NAN}),
    ("MaglevStateFeedback", {"paper_matrices": False, "M": -0.2}),
    ("MaglevStateFeedback", {"y_op": INF}),
    ("MaglevLQR", {"Ru": 0.0}), ("MaglevLQR", {"Ru": NAN}), ("MaglevLQR", {"Q1": NAN}),
    ("MaglevLQR", {"Q2": -1.0}), ("MaglevLQR", {"Q3": -1e-3, "Q1": 1e4}),
    ("MaglevLQR", {"paper_matrices": False, "i_op": 0.0}),
    ("MaglevObserverController", {"q1": -7.0, "q3": -7.0}),
    ("MaglevObserverController", {"p2": INF}),
    ("MaglevObserverController", {"y_hat_start": NAN}),
    ("MaglevObserverController", {"y": NAN}),
    ("MaglevObserverController", {"paper_matrices": False, "i_op": 0.0}),
    ("MaglevServoController", {"Ru": -1.0}), ("MaglevServoController", {"y_ref": -0.01}),
    ("MaglevServoController", {"M": -1.0}), ("MaglevServoController", {"K": NAN}),
    ("MaglevServoController", {"limit_voltage": True, "e_min": 5.0, "e_max": 5.0}),
    ("MaglevServoController", {"limit_voltage": True, "e_min": -INF}),
    ("MaglevServoController", {"use_lqr": False, "p1": -3.0}),
    ("MaglevServoController", {"consistent_operating_point": False, "y_op": NAN}),
    ("MaglevServoController", {"consistent_operating_point": False, "y_op": 0.0}),
    ("MaglevServoController", {"Qz": -1e8}),
]


@pytest.mark.parametrize(("name", "params"), REFUSALS, ids=lambda p: str(p)[:40])
def test_refusals_agree(libraries, name, params):
    py, nat = pair(libraries, name, **params)
    assert py.failure, "the Python edition accepts it"
    assert nat.status == 3
    assert nat.messages(ERROR) == [python_failure(py)]
    for gain in GAINS.get(name, ()):  # a failed design: the calculated parameters read NaN
        assert math.isnan(nat.get(gain)) and math.isnan(getattr(py, gain))


@pytest.mark.parametrize(("name", "params"), [
    ("MaglevStateFeedback", {"e_min": 1.0}),
    ("MaglevLQR", {"e_min": -5.0, "e_max": 30.0}),
    ("MaglevObserverController", {"y_hat_start": 0.07, "e_max": 12.0}),
    ("MaglevObserverController", {"estimate_from_operating_point": False, "i_hat_start": 0.7}),
    ("MaglevServoController", {"e_max": 20.0}),
    ("MaglevServoController", {"limit_voltage": True, "e_max": 20.0}),
])
def test_warnings_agree(libraries, name, params):
    py, nat = pair(libraries, name, **params)
    assert nat.status == 0 and not py.failure
    assert nat.messages(WARNING) == python_messages(py, "warning")


@pytest.mark.parametrize(("name", "inputs"), [
    ("MaglevPlant", {"f_d": NAN}), ("MaglevLinearPlant", {"e": -INF}),
    ("MaglevStateFeedback", {"v": NAN}), ("MaglevLQR", {"i": INF}),
    ("MaglevObserverController", {"y": NAN}), ("MaglevServoController", {"y_ref": NAN}),
])
def test_step_refusals_agree(libraries, name, inputs):
    """A non-finite input at a step (the glue refuses to set one; the models check anyway)."""
    py, nat = pair(libraries, name)
    py.__dict__.update(inputs)
    nat.set(**inputs)
    assert py.do_step(0.0, 1e-3) is False
    assert nat.step(0.0, 1e-3) == 3
    assert nat.messages(ERROR) == [py.failure.split(" s: ", 1)[1]]


# -- memory and undefined behaviour ----------------------------------------------------------

SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g", "-O1")


def sanitizers_work(folder) -> bool:
    probe = folder / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    done = subprocess.run([compiler(), *SANITIZE, str(probe), "-o", str(folder / "probe")],
                          capture_output=True, check=False)
    return done.returncode == 0 and subprocess.run([str(folder / "probe")],
                                                   check=False).returncode == 0


@pytest.mark.slow  # sanitizer builds / closed loops of many steps
@pytest.mark.parametrize("name", NAMES)
def test_models_are_clean_under_address_and_undefined_sanitizers(tmp_path, name):
    """The defaults, a state copy, and every parameter and input set to NaN, inf, 0, +-1e300
    in turn (the refusals, their messages, designs far out of range, a step after each)."""
    if not sanitizers_work(tmp_path):
        pytest.skip("the C compiler cannot build with -fsanitize=address,undefined here")
    exe = compile_model(name, tmp_path / name, extra=SANITIZE, main=True)
    done = subprocess.run([str(exe)], capture_output=True, text=True, check=False, timeout=300,
                          env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1",
                               "UBSAN_OPTIONS": "print_stacktrace=1"})
    assert done.returncode == 0, done.stderr[-3000:]
    assert "runtime error" not in done.stderr and "Sanitizer" not in done.stderr, done.stderr
