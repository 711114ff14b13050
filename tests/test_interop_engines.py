"""The FMU pairs in two external co-simulation engines give the harness's traces.

Engines: libcosim (DNV / Open Simulation Platform, through libcosimpy), loaded both from the
scenario's SSP package (harness.ssp) and by connecting the FMUs with its API; and Ecos (ecospy),
through its API and from the same SSP package. Each of the paper's six scenarios is compared
signal by signal to 1e-9 of the signal's range.

What these engines do (read from their sources: libcosim ``fixed_step_algorithm.cpp`` and
``slave_simulator.cpp``; Ecos ``fixed_step_algorithm.cpp`` and ``simulation.cpp``):

* **Step order: Jacobi.** In each step every FMU sets the inputs transferred after the previous
  step, does its step, and reads its outputs *right after its own step*; only then are outputs
  transferred. So a feedthrough controller's voltage read after step k was computed from the
  inputs of step k: the plant gets u_{k+1} = f(x_k), exactly the harness's ``jacobi``
  (harness/CONTRACT.md). With the observer controller (no feedthrough) Jacobi and Gauss-Seidel
  coincide.
* **Initial exchange: in initialisation mode.** Both engines exchange values N times (N = number
  of FMUs) *inside* initialisation mode, then call exitInitializationMode, read the outputs
  once and transfer them without reading the controller again. The voltage over the first step
  is therefore u_0 = f(x~_0), where x~_0 are the plant outputs *as the plant reports them in
  initialisation mode*, whereas the harness exchanges after exitInitializationMode,
  u_0 = f(x_0). The plant FMUs report their start values (y_start, v_start, i_start) in
  initialisation mode and the controllers design from the parameters as set, so x~_0 = x_0 and
  the two exchanges give the same first voltage. (An earlier build reported the defaults
  (0.06, 0, 0.8) there: the engines then applied 8 V over [0, h] instead of 29.3 V and the
  traces differed by a few % of the range; ``test_engines_first_voltage...`` pins the fix.)

The comparison is kept exact rather than loosened: ``engine_semantics_run`` below runs the pair
through fmpy with the engines' initial exchange and the harness's Jacobi stepping. The test
first shows that this loop with the *harness's* initial exchange reproduces
``harness.session.simulate(..., algorithm="jacobi")`` exactly, and that the engines' first voltage
is the computed f(x~_0) with x~_0 the start values; then every engine trace must agree with the
loop with the engines' initial exchange, and with the harness's jacobi trace itself, to 1e-9 of
each signal's range.

Recording: libcosim's observers hold what was read after each step (controller e at t_k =
u_k, the voltage applied over [t_k, t_k + h], as the harness records it). Ecos transfers and then
sets the new inputs *and reads all outputs again*, so ``controller::e`` at t_k is f(x_k) (not the
applied voltage) while ``plant::e`` is the applied u_k; the test compares ``plant::e`` as e and
checks ``controller::e`` against f(x_k) separately. Ecos also advances time as t += h (its
communication points drift by rounding; these FMUs are time-invariant, so values do not).

The runs are 5 s at the scenarios' h = 1 ms (5000 steps): plenty to compare traces (the
contact and bound of nonlinear_observer and nonlinear_lqr happen before 5 s; those are compared
up to the row where the harness ends the run), and it keeps the module well under a minute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from harness.scenario import load_scenario
from harness.session import simulate
from harness.ssp import PAPER_SCENARIOS, write_ssp

pytestmark = pytest.mark.slow  # external co-simulation engines (libcosim, Ecos): .ci/run runs them

STOP_TIME = 5.0  # s: see the module docstring
RTOL = 1e-9  # of each signal's range
ENGINES = ("libcosim-ssp", "libcosim-api", "ecos-api", "ecos-ssp")
FEEDTHROUGH = ("MaglevStateFeedback", "MaglevLQR")
# how the harness ends each scenario within STOP_TIME (the others run to it: "ok")
ENDS = {"nonlinear_observer": "contact", "nonlinear_lqr": "bound"}


def _quiet_engines():
    log_output_level(CosimLogLevel.ERROR)
    EcosLib.set_log_level("warn")


# ---------------------------------------------------------------------------------------------
# The scenario and its FMUs


@dataclass
class Pair:
    """A paper scenario cut to STOP_TIME, in jacobi, with both FMUs' variable tables."""

    scenario: object
    paths: dict  # role -> FMU path
    variables: dict  # role -> {name: fmpy ScalarVariable}

    @property
    def n(self) -> int:
        return self.scenario.n_steps

    def names(self, role, causality, type_="Real"):
        return [v.name for v in self.variables[role].values()
                if v.causality == causality and v.type == type_]

    def connections(self):
        """(src_role, src, dst_role, dst): the contract's defaults plus the scenario's."""
        conns = {("controller", n): ("plant", n) for n in self.names("controller", "input")
                 if n in self.names("plant", "output")}
        conns.update({("plant", n): ("controller", n) for n in self.names("plant", "input")
                      if n in self.names("controller", "output")})
        for dst, src in self.scenario.connections.items():
            conns[tuple(dst.split(".", 1))] = tuple(src.split(".", 1))
        return [(*src, *dst) for dst, src in conns.items()]

    def parameters(self, role):
        """{name: value converted to the variable's type} of the scenario."""
        out = {}
        for name, value in getattr(self.scenario, role).parameters.items():
            kind = self.variables[role][name].type
            out[name] = bool(value) if kind == "Boolean" else float(value)
        return out

    def columns(self):
        """(role, variable) of every Real output: the signals compared."""
        return [(r, n) for r in ("plant", "controller") for n in self.names(r, "output")]


def make_pair(name, built_fmus) -> Pair:
    scenario = load_scenario(name).with_overrides(stop_time=STOP_TIME, algorithm="jacobi")
    paths = {r: built_fmus[getattr(scenario, r).fmu] for r in ("plant", "controller")}
    variables = {r: {v.name: v for v in read_model_description(str(p)).modelVariables}
                 for r, p in paths.items()}
    return Pair(scenario, paths, variables)


# ---------------------------------------------------------------------------------------------
# The reference loop: fmpy, the harness's Jacobi stepping, either initial exchange


class _Slave:
    def __init__(self, pair, role, extracted):
        md = read_model_description(str(pair.paths[role]))
        self.vars = pair.variables[role]
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=extracted[pair.paths[role]],
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=role)

    def get(self, names):
        return dict(zip(names, self.slave.getReal([self.vars[n].valueReference for n in names])))

    def set(self, values):
        if values:
            self.slave.setReal([self.vars[n].valueReference for n in values],
                               list(values.values()))

    def set_parameters(self, values):
        for name, value in values.items():
            vr = [self.vars[name].valueReference]
            if isinstance(value, bool):
                self.slave.setBoolean(vr, [value])
            else:
                self.slave.setReal(vr, [value])


def engine_semantics_run(pair, extracted, *, exchange_in_init_mode, n_rows):
    """Run the pair through fmpy with Jacobi stepping and the chosen initial exchange.

    ``exchange_in_init_mode=False``: the harness's initial exchange (after
    exitInitializationMode, u_0 = f(x_0)). ``True``: libcosim's and Ecos's (plant outputs read in
    initialisation mode go to the controller; the controller's output after
    exitInitializationMode is applied over the first step, u_0 = f(x~_0)).

    Returns ``{column: array}`` with ``n_rows`` rows: every Real output (``e`` = the voltage
    applied over [t_k, t_k + h]), ``x_init`` (the plant outputs seen in initialisation mode) and
    ``e_now`` (the controller's e once its inputs hold x_k: what Ecos records as controller::e).
    """
    s = pair.scenario
    roles = ("plant", "controller")
    slaves = {r: _Slave(pair, r, extracted) for r in roles}
    outs = {r: pair.names(r, "output") for r in roles}
    conns = pair.connections()
    rows = {f"{r}.{n}": np.empty(n_rows) for r in roles for n in outs[r]}
    rows["controller.e_now"] = np.empty(n_rows)

    def inputs(values, dst_role):
        return {d: values[sr][so] for sr, so, dr, d in conns if dr == dst_role}

    try:
        for sl in slaves.values():
            sl.slave.instantiate(loggingOn=False)
            sl.slave.setupExperiment(startTime=s.start_time, stopTime=s.stop_time)
            sl.slave.enterInitializationMode()
        for r in roles:
            slaves[r].set_parameters(pair.parameters(r))
        x_init = slaves["plant"].get(outs["plant"])
        if exchange_in_init_mode:
            slaves["controller"].set(inputs({"plant": x_init}, "controller"))
        for sl in slaves.values():
            sl.slave.exitInitializationMode()
        values = {"plant": slaves["plant"].get(outs["plant"])}
        if not exchange_in_init_mode:
            slaves["controller"].set(inputs(values, "controller"))
        values["controller"] = slaves["controller"].get(outs["controller"])
        for k in range(n_rows):
            for r in roles:
                for n in outs[r]:
                    rows[f"{r}.{n}"][k] = values[r][n]
            slaves["controller"].set(inputs(values, "controller"))
            rows["controller.e_now"][k] = slaves["controller"].get(["e"])["e"]
            if k == n_rows - 1:
                break
            slaves["plant"].set(inputs(values, "plant"))
            t = s.start_time + k * s.step
            for sl in slaves.values():
                sl.slave.doStep(currentCommunicationPoint=t, communicationStepSize=s.step)
            values = {r: slaves[r].get(outs[r]) for r in roles}
    finally:
        for sl in slaves.values():
            sl.slave.terminate()
            sl.slave.freeInstance()
    rows["x_init"] = x_init
    return rows


# ---------------------------------------------------------------------------------------------
# The engines


def _libcosim_trace(ex, pair, index):
    """Step a libcosim execution N times and return its trace from a time-series observer."""
    n = pair.n
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    refs = {}
    for role in ("plant", "controller"):
        for name in pair.names(role, "output"):
            ref = pair.variables[role][name].valueReference
            assert obs.start_time_series(index[role], ref, CosimVariableType.REAL)
            refs[f"{role}.{name}"] = (index[role], ref)
    assert ex.step(n), "libcosim: a step failed"
    h_ns = round(pair.scenario.step * 1e9)
    trace = {}
    for col, (slave, ref) in refs.items():
        # libcosimpy 0.0.6 trims as many samples as there are step numbers equal to 0, so
        # step 0 is fetched on its own (2 requested, 1 returned) and steps 1..N in one call.
        _, steps0, first = obs.time_series_real_samples(slave, ref, from_step=0, sample_count=2)
        times, steps, rest = obs.time_series_real_samples(slave, ref, from_step=1,
                                                          sample_count=n)
        assert steps0[0] == 0 and list(steps) == list(range(1, n + 1)), col
        assert list(times) == [k * h_ns for k in range(1, n + 1)], col
        trace[col] = np.array([first[0], *rest])
    return trace


def run_libcosim_api(pair):
    ex = CosimExecution.from_step_size(step_size=round(pair.scenario.step * 1e9))
    index = {r: ex.add_local_slave(CosimLocalSlave(fmu_path=str(pair.paths[r]), instance_name=r))
             for r in ("plant", "controller")}
    for role in index:
        for name, value in pair.parameters(role).items():
            ref = pair.variables[role][name].valueReference
            if isinstance(value, bool):
                assert ex.boolean_initial_value(index[role], ref, value), name
            else:
                assert ex.real_initial_value(index[role], ref, value), name
    for src_role, src, dst_role, dst in pair.connections():
        status = ex.connect_real_variables(
            index[src_role], pair.variables[src_role][src].valueReference,
            index[dst_role], pair.variables[dst_role][dst].valueReference)
        assert status == 0, f"libcosim: connecting {src_role}.{src} -> {dst_role}.{dst} failed"
    return _libcosim_trace(ex, pair, index)


def run_libcosim_ssp(pair, ssp):
    ex = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=round(pair.scenario.step * 1e9))
    index = {r: ex.slave_index_from_instance_name(r) for r in ("plant", "controller")}
    assert None not in index.values(), index
    return _libcosim_trace(ex, pair, index)


def _ecos_trace(sim, pair, parameter_set):
    cols = [(r, n) for r, n in pair.columns()]
    ids = {f"{r}.{n}": f"{r}::{n}" for r, n in cols}
    ids["controller.e"] = "plant::e"  # the applied voltage; controller::e is re-read (docstring)
    ids["controller.e_now"] = "controller::e"
    trace = {c: np.empty(pair.n + 1) for c in ids}
    assert sim.init(parameter_set=parameter_set), EcosLib.get_last_error()
    for k in range(pair.n + 1):
        if k:
            sim.step()
        for col, ident in ids.items():
            trace[col][k] = sim.get_real(ident)
    trace["time_end"] = sim.get_time()
    sim.terminate()
    return trace


def run_ecos_api(pair):
    structure = EcosSimulationStructure()
    params = {}
    for role in ("plant", "controller"):
        structure.add_model(role, str(pair.paths[role]))
        params.update({f"{role}::{n}": v for n, v in pair.parameters(role).items()})
    for src_role, src, dst_role, dst in pair.connections():
        structure.make_real_connection(f"{src_role}::{src}", f"{dst_role}::{dst}")
    structure.add_parameter_set("scenario", params)
    with EcosSimulation(structure=structure, step_size=pair.scenario.step) as sim:
        return _ecos_trace(sim, pair, "scenario")


def run_ecos_ssp(pair, ssp):
    with EcosSimulation(ssp_path=str(ssp), step_size=pair.scenario.step) as sim:
        # the SSP's parameter sets carry the scenario's name (harness.ssp)
        return _ecos_trace(sim, pair, pair.scenario.name)


# ---------------------------------------------------------------------------------------------
# Fixtures: one harness run, two loop runs and each engine run per scenario, cached per module


@pytest.fixture(scope="module", params=["python", "native"])
def runs(request, tmp_path_factory):
    """Every run of a scenario, cached; once with the pythonfmu editions, once with the native
    (C) editions (the same scenarios, the same tolerances)."""
    if request.param == "python":
        built_fmus = request.getfixturevalue("built_fmus")
    else:
        from tests.native_support import native_fmu_dir, native_paths

        built_fmus = native_paths(native_fmu_dir(tmp_path_factory), 2)
    _quiet_engines()
    cache = {}
    extracted = {}
    ssp_dir = tmp_path_factory.mktemp("ssp")
    unzip_dir = tmp_path_factory.mktemp("extracted")

    def get(name, what):
        key = (name, what)
        if key in cache:
            return cache[key]
        pair = make_pair(name, built_fmus)
        for p in pair.paths.values():
            if p not in extracted:
                extracted[p] = extract(str(p), unzipdir=str(unzip_dir / p.stem))
        if what == "pair":
            value = pair
        elif what == "harness":
            value = simulate(pair.scenario, fmu_paths=built_fmus)
            assert value.ok, value.message
        elif what in ("loop-harness", "loop-engine"):
            value = engine_semantics_run(pair, extracted, n_rows=len(get(name, "harness").array),
                                         exchange_in_init_mode=what == "loop-engine")
        else:
            ssp = ssp_dir / f"{name}.ssp"
            if what.endswith("-ssp") and not ssp.exists():
                write_ssp(pair.scenario, ssp, fmu_paths=built_fmus)
            value = {
                "libcosim-ssp": lambda: run_libcosim_ssp(pair, ssp),
                "libcosim-api": lambda: run_libcosim_api(pair),
                "ecos-api": lambda: run_ecos_api(pair),
                "ecos-ssp": lambda: run_ecos_ssp(pair, ssp),
            }[what]()
        cache[key] = value
        return value

    return get


def _worst(actual, expected, n_rows, columns):
    """{column: max |actual - expected| / range(expected)} over the first n_rows rows."""
    out = {}
    for col in columns:
        a, e = np.asarray(actual[col][:n_rows]), np.asarray(expected[col][:n_rows])
        assert len(a) == len(e) == n_rows, col
        span = float(np.max(e) - np.min(e))
        err = float(np.max(np.abs(a - e)))
        out[col] = err / span if span > 0 else err
    return out


# ---------------------------------------------------------------------------------------------
# The tests


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_loop_with_the_harness_exchange_is_the_harness_jacobi(runs, name):
    """The reference loop, given the harness's initial exchange, *is* harness jacobi."""
    pair, res, loop = runs(name, "pair"), runs(name, "harness"), runs(name, "loop-harness")
    n_rows = len(res.array)
    cols = [f"{r}.{n}" for r, n in pair.columns()]
    harness_cols = {f"{r}.{n}": res[n] for r, n in pair.columns()}
    worst = _worst(loop, harness_cols, n_rows, cols)
    assert max(worst.values()) <= 1e-15, worst
    assert res.status == ENDS.get(name, "ok"), res.message
    assert (n_rows == pair.n + 1) == (res.status == "ok")


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_engines_first_voltage_is_f_of_the_initialisation_mode_outputs(runs, name):
    """The one difference from harness jacobi, computed: u_0 = e_op + K (x~_0 - x_op)."""
    pair, res, loop = runs(name, "pair"), runs(name, "harness"), runs(name, "loop-engine")
    ctrl = res.parameters["controller"]
    x_init = loop["x_init"]
    start = {n: pair.scenario.plant.parameters.get(f"{n}_start", d)
             for n, d in (("y", 0.06), ("v", 0.0), ("i", 0.8))}
    assert {n: x_init[n] for n in start} == start  # the plant reports its start values
    if pair.scenario.controller.fmu in FEEDTHROUGH:
        k1, k2, k3 = ctrl["K1"], ctrl["K2"], ctrl["K3"]
        expected = (ctrl["e_op"] + k1 * (x_init["y"] - ctrl["y_op"]) + k2 * x_init["v"]
                    + k3 * (x_init["i"] - ctrl["i_op"]))
        assert loop["controller.e"][0] == pytest.approx(expected, rel=1e-12, abs=1e-12)
        # and from the second voltage on, Jacobi: u_{k+1} = f(x_k), as in the harness
        assert loop["controller.e"][1] == pytest.approx(res["e"][1], rel=1e-12)
    else:  # no feedthrough: the estimate alone sets e, the initial exchange does not matter
        assert loop["controller.e"][0] == res["e"][0]
    assert loop["plant.y"][0] == res["y"][0]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_engine_trace_agrees(runs, name, engine):
    """Every Real output of both FMUs, to 1e-9 of its range, up to the harness's last row."""
    pair, res, loop = runs(name, "pair"), runs(name, "harness"), runs(name, "loop-engine")
    trace = runs(name, engine)
    n_rows = len(res.array)
    cols = [f"{r}.{n}" for r, n in pair.columns()]
    worst = _worst(trace, loop, n_rows, cols)
    print(f"{engine} {name}: max |error| / range = "
          + ", ".join(f"{c} {w:.2e}" for c, w in worst.items()))
    bad = {c: w for c, w in worst.items() if not w <= RTOL}
    assert not bad, f"{engine} {name}: {bad} exceed {RTOL} of the range"
    direct = _worst(trace, {f"{r}.{n}": res[n] for r, n in pair.columns()}, n_rows, cols)
    bad = {c: w for c, w in direct.items() if not w <= RTOL}
    assert not bad, f"{engine} {name} vs harness jacobi: {bad} exceed {RTOL} of the range"
    if engine.startswith("ecos"):
        e_now = _worst(trace, loop, n_rows, ["controller.e_now"])
        assert e_now["controller.e_now"] <= RTOL, e_now
        # Ecos accumulates its time (t += h): it drifts by rounding only
        assert math.isclose(trace["time_end"], pair.scenario.stop_time, rel_tol=1e-12)


@pytest.mark.parametrize("name", [n for n in PAPER_SCENARIOS if "observer" in n])
def test_observer_scenarios_agree_with_harness_jacobi_directly(runs, name):
    """No feedthrough: the engines' initial exchange makes no difference, harness = engine."""
    pair, res = runs(name, "pair"), runs(name, "harness")
    n_rows = len(res.array)
    harness_cols = {f"{r}.{n}": res[n] for r, n in pair.columns()}
    for engine in ENGINES:
        worst = _worst(runs(name, engine), harness_cols, n_rows, list(harness_cols))
        assert max(worst.values()) <= RTOL, (engine, worst)
