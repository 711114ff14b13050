"""The contenders of ``mbss bench`` that are not the harness: other engines, FMU-free loops.

* **libcosim** (libcosimpy) and **Ecos** (ecospy) run the same two FMU files. Both step
  Jacobi-wise (see tests/test_interop_engines.py), so their traces are compared with the Jacobi
  reference. libcosim records with its time-series observer (timed: ``step(N)``; fetching the
  samples afterwards is not). Ecos is timed twice: reading the four signals with ``get_real``
  after every step (its CSV writer keeps only six digits, too few to compare), and stepping
  alone (``step(N)``, nothing recorded: the engine's own cost).
* **python-control** ``input_output_response`` of the same closed loop built from its blocks
  (the plant as an ``nlsys`` with input e, the state feedback as a static ``nlsys``, joined by
  ``interconnect``), and **scipy** ``solve_ivp`` of the same continuous loop: both RK45 at
  rtol 1e-8 (atol 1e-12), evaluated on the grid; no FMU, so they are compared with the
  continuous reference. The plant's equations and the gains are the reference generator's
  (:mod:`reference.scenario`), written here once as plain-float right-hand sides.
"""

from __future__ import annotations

import math

import numpy as np

from ..scenario import SCENARIO_DIR
from ..wiring import FMUInterface, plan_connections
from .cases import SIGNALS, Case
from .contenders import Contender, Job

__all__ = ["RTOL", "ATOL", "external_contenders"]

RTOL, ATOL = 1e-8, 1e-12  # of the continuous-time integrations (RK45)


def _interfaces(case: Case) -> dict:
    from fmpy import read_model_description

    return {role: FMUInterface.of(read_model_description(str(path)))
            for role, path in case.paths.items()}


def _parameters(case: Case, interfaces: dict):
    """``(role, variable, value)`` of the scenario's parameters, typed by the FMU."""
    for role, iface in interfaces.items():
        for name, value in getattr(case.scenario, role).parameters.items():
            kind = iface.variables[name].type
            yield role, iface.variables[name], bool(value) if kind == "Boolean" else float(value)


def _libcosim(case: Case) -> Job:
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)  # its default prints every FMI call it makes
    iface, h_ns = _interfaces(case), round(case.scenario.step * 1e9)
    ex = CosimExecution.from_step_size(step_size=h_ns)
    index = {role: ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=role))
             for role, path in case.paths.items()}
    for role, var, value in _parameters(case, iface):
        set_initial = ex.boolean_initial_value if isinstance(value, bool) else \
            ex.real_initial_value
        set_initial(index[role], var.valueReference, value)
    for c in plan_connections(iface["plant"], iface["controller"], case.scenario.connections):
        ex.connect_real_variables(index[c.src_role], iface[c.src_role].variables[c.src]
                                  .valueReference, index[c.dst_role],
                                  iface[c.dst_role].variables[c.dst].valueReference)
    observer, refs = CosimObserver.create_time_series(buffer_size=case.n + 10), {}
    ex.add_observer(observer)
    for role in ("plant", "controller"):
        for name in iface[role].real_outputs:
            ref = iface[role].variables[name].valueReference
            observer.start_time_series(index[role], ref, CosimVariableType.REAL)
            refs[name] = (index[role], ref)

    def trace() -> dict:
        out = {}
        for name, (slave, ref) in refs.items():
            # libcosimpy 0.0.6 drops step 0 from a request that starts there: fetch it alone
            _, _, first = observer.time_series_real_samples(slave, ref, from_step=0,
                                                            sample_count=2)
            _, _, rest = observer.time_series_real_samples(slave, ref, from_step=1,
                                                           sample_count=case.n)
            out[name] = np.array([first[0], *rest])
        return out

    return Job(lambda: _require(ex.step(case.n), "libcosim: a step failed"), trace, case.n)


def _require(ok, message: str) -> None:
    if not ok:
        raise RuntimeError(message)


def _ecos_simulation(case: Case):
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    EcosLib.set_log_level("warn")

    iface, structure, params = _interfaces(case), EcosSimulationStructure(), {}
    for role, path in case.paths.items():
        structure.add_model(role, str(path))
    for role, var, value in _parameters(case, iface):
        params[f"{role}::{var.name}"] = value
    for c in plan_connections(iface["plant"], iface["controller"], case.scenario.connections):
        structure.make_real_connection(f"{c.src_role}::{c.src}", f"{c.dst_role}::{c.dst}")
    structure.add_parameter_set("scenario", params)
    return EcosSimulation(structure=structure, step_size=case.scenario.step)


def _ecos(*, record: bool):
    # Ecos reads every output again after the transfer, so controller::e at t_k is f(x_k);
    # the voltage applied over [t_k, t_k + h] is the plant's input e (the harness's e column).
    ids = {"y": "plant::y", "v": "plant::v", "i": "plant::i", "e": "plant::e"}

    def prepare(case: Case) -> Job:
        sim, rows = _ecos_simulation(case), []

        def run() -> None:
            _require(sim.init(parameter_set="scenario"), "Ecos: init failed")
            if not record:
                sim.step(case.n)
                return
            for k in range(case.n + 1):
                if k:
                    sim.step()
                rows.append([sim.get_real(ident) for ident in ids.values()])

        def trace() -> dict | None:
            return dict(zip(ids, np.array(rows).T, strict=True)) if record else None

        return Job(run, trace, case.n, close=lambda: (sim.terminate(), sim.free()))

    return prepare


def _closed_loop(case: Case):
    """``(rhs(t, x), x0, f(y, v, i) -> e, plant equations f(x, e))`` of the continuous loop."""
    from ..layers import load

    load_scenario = load("scenario").load_scenario

    sc = load_scenario(SCENARIO_DIR / f"{case.name}.toml")
    plant, ctrl, p = sc.plant, sc.controller, sc.plant.params
    if ctrl.observer:
        raise ValueError(f"{case.name}: the continuous contenders need a state-feedback loop")
    (k1, k2, k3), c = (float(k) for k in ctrl.K), ctrl.params
    y_op, i_op, e_op, e_min, e_max = (c[n] for n in ("y_op", "i_op", "e_op", "e_min", "e_max"))
    if not c["limit_voltage"]:  # the limits apply only with the switch
        e_min, e_max = -math.inf, math.inf

    def voltage(y, v, i):
        return min(max(e_op + k1 * (y - y_op) + k2 * v + k3 * (i - i_op), e_min), e_max)

    if plant.linear:
        A, B, x_op, pe = plant.A, plant.B, plant.x_op, p["e_op"]

        def f(x, e):
            return A @ (np.asarray(x) - x_op) + B * (e - pe)
    else:
        g, K, M, L, R = (p[n] for n in ("g", "K", "M", "L", "R"))

        def f(x, e):
            y, v, i = x
            return [v, g - K * i * i / (M * y * y), (y / L) * (e - R * i)]

    return (lambda t, x: f(x, voltage(*x))), plant.output(plant.initial_state()), voltage, f


def _continuous_trace(states: np.ndarray, voltage) -> dict:
    out = dict(zip(("y", "v", "i"), states, strict=True))
    out["e"] = np.array([voltage(*x) for x in states.T])
    return out


def _solve_ivp(case: Case) -> Job:
    import scipy.integrate

    rhs, x0, voltage, _ = _closed_loop(case)
    times, out = case.times, {}

    def run() -> None:
        out["sol"] = scipy.integrate.solve_ivp(rhs, (times[0], times[-1]), x0, method="RK45",
                                               t_eval=times, rtol=RTOL, atol=ATOL)

    return Job(run, lambda: _continuous_trace(out["sol"].y, voltage), case.n)


def _python_control(case: Case) -> Job:
    import control as ct

    _, x0, voltage, f = _closed_loop(case)
    plant = ct.nlsys(lambda t, x, u, params: f(x, u[0]), lambda t, x, u, params: x, states=3,
                     inputs=["e"], outputs=["y", "v", "i"], name="plant")
    feedback = ct.nlsys(None, lambda t, x, u, params: [voltage(*u)], inputs=["y", "v", "i"],
                        outputs=["e"], name="state_feedback")
    loop = ct.interconnect([plant, feedback], inputs=[], outputs=list(SIGNALS))
    out = {}

    def run() -> None:
        out["resp"] = ct.input_output_response(
            loop, T=case.times, X0=x0, solve_ivp_method="RK45",
            solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL})

    return Job(run, lambda: dict(zip(SIGNALS, out["resp"].outputs, strict=True)), case.n)


def external_contenders() -> list[Contender]:
    """The contenders of this module, in the order of the report."""
    return [
        Contender("libcosim (libcosimpy)", "jacobi", _libcosim, requires=("libcosimpy",)),
        Contender("Ecos (ecospy), trace by get_real", "jacobi", _ecos(record=True),
                  requires=("ecospy",)),
        Contender("Ecos (ecospy), stepping only", None, _ecos(record=False),
                  requires=("ecospy",)),
        Contender(f"python-control input_output_response (rtol {RTOL:g})", "continuous",
                  _python_control, requires=("control",)),
        Contender(f"scipy solve_ivp of the continuous loop (rtol {RTOL:g})", "continuous",
                  _solve_ivp, requires=("scipy",)),
    ]
