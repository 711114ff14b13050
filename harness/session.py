"""One run of a scenario, :func:`simulate`, and the :class:`Session` it opens: two FMUs loaded
and instantiated once, then many runs.

Lifecycle::

    with Session(scenario, fmu_dir=...) as session:    # check, load, instantiate (once)
        a = session.run()                              # the scenario as it is
        b = session.run({"controller.p1": -4.0, "plant.y_start": 0.07}, stop_time=5.0)
    # closed: both instances terminated and freed

* ``Session(...)`` reads both model descriptions and checks the scenario's parameters,
  connections, bounds and [inputs] (:class:`~harness.errors.ConfigurationError` subclasses,
  before anything is loaded), then extracts, loads and instantiates both FMUs.
* ``run(...)`` checks its overrides and settings (before any FMU call), makes the run's
  scenario (:func:`harness.overrides.configure`, returned as ``result.configured``), resets
  both FMUs after a first run (an instance that cannot be reset, or that returned fmi2Fatal,
  is instantiated again), initialises them and runs the stepping loop (:mod:`harness.loop`,
  or the compiled :mod:`harness.cloop`, bit for bit the same: ``engine``). Every run starts
  from the FMUs' own defaults: overrides of one run do not carry over to the next, and a
  failed run (status ``"error"``) leaves the next one clean.
* ``close()`` terminates and frees both instances (idempotent; the context manager calls it
  on every exit). The semantics of a run: harness/CONTRACT.md, "Sampled-data semantics".
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .cloop import ErrorList, resolve_engine
from .design_point import defaults_of
from .errors import (
    ConfigurationError,
    ScenarioTypeError,
    SessionClosedError,
    UnknownParameterError,
    UnknownVariableError,
    nearest,
)
from .fmus import fmu_path, resolve_fmu_dir
from .inputs import plan_inputs
from .instance import FMUFailureError, Instance, call, instance_class
from .limits import check_rows
from .loop import Loop, bind, initial_exchange, initialise, make_sides, run_loop
from .overrides import configure
from .result import SimulationResult
from .scenario import Scenario
from .wiring import ROLES, check_parameters, column_names, plan_connections

__all__ = ["Session", "scenario_table", "simulate"]

_SETTINGS = ("start_time", "stop_time", "step")  # the numeric run settings of run()


def simulate(scenario: Scenario, overrides: Mapping[str, object] | None = None, *,
             fmu_dir: str | Path | None = None, fmu_paths: Mapping[str, Path] | None = None,
             engine: str | None = None, **settings: float | str | None) -> SimulationResult:
    """One co-simulation run of ``scenario`` with ``overrides``: a :class:`Session` opened,
    run once and closed (harness/CONTRACT.md, "Sampled-data semantics of the harness").

    Parameters
    ----------
    scenario : Scenario
        What to run (:func:`harness.scenario.load_scenario`).
    overrides : mapping, optional
        ``{"controller.p1": -3.0, "plant.y_start": 0.07}`` (see :class:`Session`'s notes).
    fmu_dir, fmu_paths, engine
        As for :class:`Session`.
    settings
        ``start_time``, ``stop_time``, ``step`` [s], ``algorithm``: as for :meth:`Session.run`
        (None keeps the scenario's).

    Returns
    -------
    SimulationResult
        ``N + 1`` rows for a complete run; status ``ok``, ``bound``, ``contact``, ``error`` or
        ``interrupted``; ``configured`` the scenario that ran; ``wall_time`` [s] includes
        reading, loading, instantiating and freeing the FMUs.

    Raises
    ------
    ConfigurationError
        (subclasses of) for a missing FMU, an unknown parameter or connection endpoint, a value
        of the wrong type; one in the scenario file names the file and its table
        (:func:`scenario_table`). Nothing is instantiated then.
    """
    t_start = time.perf_counter()
    try:
        session = Session(scenario, fmu_dir=fmu_dir, fmu_paths=fmu_paths, engine=engine)
    except ConfigurationError as exc:
        raise type(exc)(f"{exc}{scenario_table(str(exc), scenario)}") from None
    with session:
        result = session.run(overrides, **settings)
    return dataclasses.replace(result, wall_time=time.perf_counter() - t_start)


def scenario_table(message: str, scenario: Scenario) -> str:
    """``" (in [controller.parameters] of FILE)"``: where the name a message leads with is
    written in the scenario file (``""`` for a scenario that has no file)."""
    if scenario.path is None:
        return ""
    name = message.partition(":")[0].strip()
    tables = [f"[{role}.parameters]" for role in ROLES
              if name in getattr(scenario, role).parameters]
    tables += [f"[{role}] fmu" for role in ROLES if name == getattr(scenario, role).fmu]
    if name in scenario.connections or name in scenario.connections.values():
        tables.append("[connections]")
    if name == "bounds.y_max":
        tables.append("[bounds]")
    where = f"{tables[0]} of " if tables else ""
    return f" (in {where}{scenario.path})"


class Session:
    """A plant FMU and a controller FMU loaded and instantiated once; many runs, reset between.

    Parameters
    ----------
    scenario : Scenario
        The base of every run (see :func:`harness.scenario.load_scenario`).
    fmu_dir : path, optional
        Folder with ``<Name>.fmu`` (default ``$MBSS_FMU_DIR`` or ``<repo>/dist``); the FMI 3.0
        editions, for a scenario with ``fmi_version = 3``, in its ``fmi3/`` folder.
    fmu_paths : mapping, optional
        ``{model identifier: path}``, taking precedence over ``fmu_dir`` (the files must be of
        the scenario's FMI version).
    engine : str, optional
        The stepping loop: ``"auto"`` (default, or ``$MBSS_ENGINE``), ``"compiled"`` or
        ``"python"`` (see :func:`harness.cloop.resolve_engine`).

    Raises
    ------
    ConfigurationError
        (subclasses of) for a missing FMU file or one of another FMI version, an unknown
        parameter or connection endpoint, a value of the wrong type, or a bound on an output
        the plant lacks; nothing is loaded then.

    Notes
    -----
    Overrides (:meth:`run`) are ``{"plant.<parameter>": value, "controller.<parameter>":
    value}``, applied over the scenario's own parameter values for one run; start values
    such as ``plant.y_start`` are parameters too. They are checked like a scenario file: the
    name must be a settable parameter of that FMU (else :class:`UnknownParameterError`, with
    the nearest name) and the value must fit its FMI type (else :class:`ScenarioTypeError`);
    a numpy scalar counts as the Python number it holds.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        fmu_dir: str | Path | None = None,
        fmu_paths: Mapping[str, Path] | None = None,
        engine: str | None = None,
    ) -> None:
        self._scenario = scenario
        # error-status messages of the current run, both FMUs (and a flag for the C loop)
        self._errors: list = ErrorList()
        self._insts: dict[str, Instance] = {}
        self._closed = True  # until loaded: close() then has nothing to free
        version = scenario.fmi_version  # FMI 3: <fmu_dir>/fmi3/<Name>.fmu, fmpy's FMU3Slave
        kind = instance_class(version)
        insts = {
            role: kind(
                role,
                fmu_path(getattr(scenario, role).fmu, fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                         fmi_version=version, edition=scenario.edition),
                self._errors,
            )
            for role in ROLES
        }
        for role, inst in insts.items():
            check_parameters(inst.vars, getattr(scenario, role).parameters, _who(inst))
        conns = plan_connections(insts["plant"].interface, insts["controller"].interface,
                                 scenario.connections)
        if scenario.bounds.y_max is not None and "y" not in insts["plant"].real_outputs:
            raise UnknownVariableError(
                f"bounds.y_max: {insts['plant'].name} (plant) has no Real output 'y' to bound"
            )
        self._sides, self._out, self._bool_out = make_sides(
            insts["plant"], insts["controller"], conns
        )
        self._conns, self._interfaces = conns, {r: i.interface for r, i in insts.items()}
        self._feeds(scenario)  # [inputs] checked before anything is loaded
        self._fmu_dir = resolve_fmu_dir(fmu_dir)  # where the build put the compiled loop
        self._engine = resolve_engine(engine, insts.values(), self._fmu_dir)
        self._insts, self._closed, self._used = insts, False, False
        self._defaults = {role: defaults_of(inst.vars) for role, inst in insts.items()}
        try:
            for inst in insts.values():
                inst.load()
        except BaseException:
            self.close()
            raise

    @property
    def scenario(self) -> Scenario:
        """The scenario every run starts from."""
        return self._scenario

    @property
    def engine(self) -> str:
        """The stepping loop of a run without ``engine=``: ``"compiled"`` or ``"python"``."""
        return self._engine[0]

    @property
    def library(self):
        """The compiled loop's :class:`harness.cloop.LoopLibrary` the runs use, or None."""
        return self._engine[1]

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called (or loading failed)."""
        return self._closed

    def run(
        self,
        overrides: Mapping[str, object] | None = None,
        *,
        start_time: float | None = None,
        stop_time: float | None = None,
        step: float | None = None,
        algorithm: str | None = None,
        engine: str | None = None,
    ) -> SimulationResult:
        """One co-simulation run of the scenario, with parameters and settings changed.

        Parameters
        ----------
        overrides : mapping, optional
            ``{"plant.<parameter>": value, ...}`` for this run only (see the class notes).
        start_time, stop_time, step : float, optional
            [s] replace the scenario's (the grid must still end on ``stop_time``).
        algorithm : str, optional
            ``"gauss-seidel"`` or ``"jacobi"``.
        engine : str, optional
            ``"auto"``, ``"compiled"`` or ``"python"`` for this run (default: the session's).

        Returns
        -------
        SimulationResult
            Bit for bit what :func:`simulate` returns for the scenario with
            those parameters and settings, except ``wall_time`` (here: reset, initialisation
            and loop [s]). Status ``error`` for an FMU failure or a non-finite value.

        Raises
        ------
        UnknownParameterError, ScenarioTypeError, ScenarioValueError
            A bad override or setting (before any FMU call; the session stays as it was).
        SessionClosedError
            The session was closed.
        """
        scenario = self._configured(overrides or {}, start_time=start_time,
                                    stop_time=stop_time, step=step, algorithm=algorithm)
        used, library = self._engine if engine is None else resolve_engine(
            engine, self._insts.values(), self._fmu_dir)
        t_start, lp, parameters = time.perf_counter(), self._new_loop(scenario), {}
        try:
            self._begin(scenario, lp, parameters)
            end = run_loop(lp, jacobi=scenario.algorithm == "jacobi", library=library)
        except FMUFailureError as failure:  # at initialisation: refused, a configuration error
            end = (lp.rows, "error", failure.message(),
                   failure.refusal() if failure.initialisation else "")
        return self._result(scenario, lp, end, parameters, t_start=t_start, engine=used)

    def _result(self, scenario: Scenario, lp: Loop, end: tuple, parameters: dict, *,
                t_start: float, engine: str) -> SimulationResult:
        """The result of a run that ended with ``end`` = (n_rows, status, message[, why an
        FMU refused the configuration at initialisation])."""
        n_rows, status, message, *refused = end
        return SimulationResult(
            array=self._to_array(lp, n_rows), status=status, message=message,
            scenario=scenario.name, parameters=parameters,
            log=tuple(line for inst in self._insts.values() for line in inst.formatted_log()),
            wall_time=time.perf_counter() - t_start, engine=engine, configured=scenario,
            refused="".join(refused),
            **{key: getattr(scenario, key) for key in ("algorithm", *_SETTINGS)},
        )

    def prepare(self, overrides: Mapping[str, object] | None = None, **settings) -> Loop:
        """Reset and initialise for a run and do the initial exchange; return the loop's state.

        For hosts that step the FMUs themselves (the benchmark): the returned
        :class:`harness.loop.Loop` is ready for :func:`harness.loop.run_loop`, and its sides'
        ``inst.slave`` are the fmpy slaves. ``overrides`` and ``settings`` are those of
        :meth:`run`. Raises :class:`harness.instance.FMUFailureError` if the FMUs fail.
        """
        scenario = self._configured(overrides or {}, **settings)
        lp = self._new_loop(scenario)
        self._begin(scenario, lp, {})
        return lp

    def close(self) -> None:
        """Terminate and free both instances (the libraries stay loaded); idempotent."""
        self._closed = True
        insts, self._insts = self._insts, {}
        for inst in insts.values():
            inst.close()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"<Session {self._scenario.name!r} ({state})>"

    # -- one run ----------------------------------------------------------------------------

    def _configured(self, overrides: Mapping[str, object], *, algorithm: str | None = None,
                    **settings: float | None) -> Scenario:
        """The scenario of one run: overrides and settings checked and applied (no FMU call)."""
        if self._closed:
            raise SessionClosedError(
                f"{self._scenario.name}: the session is closed; expected an open Session"
            )
        if not isinstance(overrides, Mapping):
            raise ScenarioTypeError(
                f"overrides: expected a mapping of 'role.parameter' to values, "
                f"got {type(overrides).__name__} {overrides!r}"
            )
        for key, value in settings.items():
            if value is not None and (isinstance(value, bool)
                                      or not isinstance(value, (int, float))):
                raise ScenarioTypeError(
                    f"{key}: expected a number, got {type(value).__name__} {value!r}"
                )
        checked = {}
        for key, value in overrides.items():
            self._parameter(key, value)
            checked[key] = _plain(value)
        return configure(self._scenario, checked, defaults=self._defaults, algorithm=algorithm,
                         **{key: _float(value) for key, value in settings.items()})

    def _parameter(self, key: str, value: object) -> tuple[str, str]:
        """(role, name) of one override, checked against that FMU's parameters (the checker
        of every override: :func:`harness.wiring.check_parameters`)."""
        role, _, name = str(key).partition(".")
        if role not in self._insts or not name:
            known = [f"{r}.{n}" for r, inst in self._insts.items() for n in _settable(inst)]
            raise UnknownParameterError(
                f"{key}: expected 'plant.<parameter>' or 'controller.<parameter>'"
                f"{nearest(str(key), known)}"
            )
        inst = self._insts[role]
        try:
            check_parameters(inst.vars, {name: _plain(value)}, _who(inst))
        except (UnknownParameterError, ScenarioTypeError) as exc:
            raise type(exc)(f"{role}.{exc}") from None
        return role, name

    def _new_loop(self, scenario: Scenario) -> Loop:
        n = scenario.n_steps
        check_rows(f"scenario {scenario.name!r}", stop_time=scenario.stop_time,
                   start_time=scenario.start_time, step=scenario.step, n_rows=n + 1,
                   n_columns=len(self._out) + len(self._bool_out))
        return Loop(
            plant=self._sides["plant"],
            controller=self._sides["controller"],
            out=self._out,
            bool_out=self._bool_out,
            data=np.zeros((n + 1, len(self._out))),
            bdata=np.zeros((n + 1, len(self._bool_out)), dtype=np.int32),
            errors=self._errors,
            t0=scenario.start_time,
            h=scenario.step,
            n=n,
            y_max=scenario.bounds.y_max,
            feeds=self._feeds(scenario),
        )

    def _feeds(self, scenario: Scenario) -> dict:
        return plan_inputs(scenario.inputs, self._interfaces, self._conns, t0=scenario.start_time,
                           h=scenario.step, n=scenario.n_steps)

    def _begin(self, scenario: Scenario, lp: Loop, parameters: dict) -> None:
        """Reset (after a first run), initialise, read the parameters, exchange once.

        ``parameters`` receives the Real parameters and calculated parameters of both FMUs,
        by role, as soon as they are read (a failing initial exchange keeps them).
        """
        if self._used:  # the FMUs are dirty: every call since the last reset counts
            for inst in self._insts.values():
                inst.clear_log()
                inst.reset()
        self._errors.clear()
        self._used = True
        initialise(self._insts, scenario, self._errors, feeds=lp.feeds)
        for role, inst in self._insts.items():
            parameters[role] = call(inst, scenario.start_time, inst.read_reals,
                                    ("parameter", "calculatedParameter"))
        bind(lp)  # the components may be new after a re-instantiation
        initial_exchange(lp)
        return parameters

    def _to_array(self, lp: Loop, n_rows: int) -> np.ndarray:
        """The structured trace: ``time`` then every output column (see column_names)."""
        plant, controller = self._insts["plant"], self._insts["controller"]
        real_pos, bool_pos = {}, {}
        for role in ROLES:
            for name in self._insts[role].real_outputs:
                real_pos[(role, name)] = len(real_pos)
            for name in self._insts[role].bool_outputs:
                bool_pos[(role, name)] = len(bool_pos)
        cols = column_names(plant.interface, controller.interface)
        dtype = [("time", np.float64)] + [
            (col, np.bool_ if (role, var) in bool_pos else np.float64) for role, var, col in cols
        ] + [(name, np.float64) for name in _feed_columns(lp.feeds, cols)]
        arr = np.zeros(n_rows, dtype=dtype)
        arr["time"] = lp.times(n_rows)
        for role, var, col in cols:
            if (role, var) in bool_pos:
                arr[col] = lp.bdata[:n_rows, bool_pos[(role, var)]] != 0
            else:
                arr[col] = lp.data[:n_rows, real_pos[(role, var)]]
        for name, (feed, j) in _feed_columns(lp.feeds, cols).items():
            arr[name] = feed.values[:n_rows, j]  # the value held over [t_k, t_k + h]
        return arr


def _feed_columns(feeds: Mapping, cols) -> dict:
    """``{column: (feed, j)}`` of the [inputs] signals, recorded after the outputs under the
    input's name (``role.name`` if an output has that name)."""
    taken = {col for _, _, col in cols}
    return {(f"{role}.{name}" if name in taken else name): (feed, j)
            for role, feed in feeds.items() for j, name in enumerate(feed.names)}


def _who(inst: Instance) -> str:
    return f"{inst.name} ({inst.role})"


def _settable(inst: Instance) -> list[str]:
    return [n for n, v in inst.vars.items()
            if v.causality == "parameter" and v.variability != "constant"]


def _plain(value: object) -> object:
    """A numpy scalar as the Python scalar it holds (sweeps pass numpy values)."""
    return value.item() if isinstance(value, np.generic) else value


def _float(value: float | None) -> float | None:
    return None if value is None else float(value)
