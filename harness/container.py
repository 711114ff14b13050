"""``mbss container``: a scenario's closed loop as ONE FMI 2.0 co-simulation FMU.

:func:`write_container` builds it with fmu-manipulation-toolbox's Python API (the extra
``container``): the scenario's plant and controller embedded, linked as the harness connects
them (:func:`harness.wiring.plan_connections`), started at the scenario's parameters with the
overrides, with the interface and the schedule harness/CONTRACT.md specifies ("The closed-loop
FMU"): :func:`sequential_schedule` picks the toolbox's mode for the scenario's algorithm, and
:func:`input_signals` gives a host the ``[inputs]`` values. Its trace is the harness's, bit for
bit (tests/test_container.py). The toolbox's model description drops the units;
:mod:`harness.container_md` writes them back and sets the ``DefaultExperiment``. The subcommand
is :mod:`harness.container_cli`.
"""

from __future__ import annotations

import dataclasses
import logging
import re
import shutil
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from .container_md import restore_model_description
from .errors import MissingExtraError, ScenarioValueError, UsageError
from .fmu_archive import read_model_description
from .fmus import ensure_fmus, fmu_path, resolve_fmu_dir
from .paths import output_file
from .registry import declared
from .result import atomic_output
from .scenario import ALGORITHMS, Scenario, load_scenario
from .wiring import ROLES, FMUInterface, column_names, plan_connections

__all__ = ["EXTRA", "ContainerFMU", "ContainerPlan", "assembly_node",
           "input_signals", "plan_container", "sequential_schedule", "write_container"]

#: The optional dependency group that installs fmu-manipulation-toolbox.
EXTRA = "container"
_TOOLBOX_LOGGER = "fmu_manipulation_toolbox"


@dataclass(frozen=True)
class Port:
    """One variable of the container: ``name`` on its interface, ``role.var`` inside."""

    name: str
    role: str
    var: str
    start: float | None = None


@dataclass(frozen=True)
class ContainerPlan:
    """What the container holds, from the scenario and the two model descriptions.

    Attributes
    ----------
    scenario : Scenario
        With the overrides applied and the algorithm chosen.
    sides : mapping
        ``{role: FMUInterface}`` of the plant and the controller.
    links : tuple of harness.wiring.Connection
        Output -> input inside the container.
    outputs, inputs : tuple of Port
        The container's interface (inputs with their start values).
    loop_starts : mapping
        ``{(role, input): value}``: the value each linked input gets from the loop at t0.
    sequential : bool
        The toolbox's scheduling flag for the scenario's algorithm (:func:`sequential_schedule`).
    """

    scenario: Scenario
    sides: Mapping[str, FMUInterface]
    links: tuple
    outputs: tuple[Port, ...]
    inputs: tuple[Port, ...]
    loop_starts: Mapping[tuple[str, str], float]
    sequential: bool = False


@dataclass(frozen=True)
class ContainerFMU:
    """A written container: its file, what it runs, and what the toolbox said while building."""

    path: Path
    scenario: str
    algorithm: str
    step: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    starts: Mapping[str, float] = dataclasses.field(default_factory=dict)
    messages: tuple[str, ...] = ()


def input_signals(scenario: Scenario, container: ContainerFMU, *,
                  stop_time: float | None = None):
    """``fmpy.simulate_fmu(..., input=...)`` that drives ``container`` as the harness drives
    the scenario's FMUs.

    Parameters
    ----------
    scenario : Scenario
        Its ``[inputs]`` (``"controller.y_ref"``, ``"plant.f_d"``) drive the container's inputs
        of the same name; the other inputs are held at their start values.
    container : ContainerFMU
        What :func:`write_container` returned.
    stop_time : float, optional
        [s] the end of the table (default: the scenario's).

    Returns
    -------
    numpy structured array or None
        ``time`` [s] then one column per container input, one row per communication point
        ``t_k = t0 + k h``, holding the harness's value over ``[t_k, t_k + h]``. fmpy steps at
        exactly those times and takes a row's value as it is where the time matches; between
        two rows it interpolates linearly, and ``(1 - w) a + w a`` is not always ``a`` in
        floating point, so a sparse table of the steps would not give the harness's values
        bit for bit. None if the container has no inputs.
    """
    import numpy as np

    from .inputs import step_values

    if not container.inputs:
        return None
    stop = scenario.stop_time if stop_time is None else stop_time
    n = round((stop - scenario.start_time) / scenario.step)
    times = scenario.start_time + np.arange(n + 1) * scenario.step
    table = np.zeros(n + 1, dtype=[("time", float)] + [(name, float)
                                                         for name in container.inputs])
    table["time"] = times
    for name in container.inputs:
        steps = scenario.inputs.get(name) or next(
            (steps for key, steps in scenario.inputs.items() if key.partition(".")[2] == name),
            ((scenario.start_time, container.starts[name]),))
        table[name] = step_values(steps, times, scenario.step)
    return table


def assembly_node():
    """The toolbox's ``AssemblyNode`` class.

    Raises
    ------
    MissingExtraError
        fmu-manipulation-toolbox is not installed (the message names the extra).
    """
    try:
        from fmu_manipulation_toolbox.assembly import AssemblyNode
    except ImportError:
        raise MissingExtraError(
            f"fmu-manipulation-toolbox: not installed; expected the optional extra "
            f"'{EXTRA}' (pip install 'mbss[{EXTRA}]')") from None
    return AssemblyNode


def write_container(
    name_or_file: Scenario | str | Path,
    *,
    output: str | Path | None = None,
    algorithm: str | None = None,
    overrides: Mapping[str, object] | None = None,
    fmu_dir: str | Path | None = None,
    build: bool = True,
    log: Callable[[str], None] | None = None,
    edition: str | None = None,
) -> ContainerFMU:
    """Write the scenario's closed loop as one FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    name_or_file : Scenario, str or path
        A shipped scenario name or a ``.toml`` file.
    output : path, optional
        The ``.fmu`` to write (default ``out/<scenario>.fmu``).
    algorithm : {"jacobi", "gauss-seidel"}, optional
        The schedule of the container (default: the scenario's).
    overrides : mapping, optional
        ``{"controller.p1": -3.0, ...}`` typed as :func:`harness.overrides.typed_overrides`
        gives them: written into the start values.
    fmu_dir : path, optional
        The FMU folder (FMUs built there if missing with ``build=True``; ``log`` is told).
    edition : {"python", "native"}, optional
        The edition of the FMUs contained (default: the scenario's).

    Raises
    ------
    MissingExtraError
        fmu-manipulation-toolbox is not installed.
    ConfigurationError
        (subclasses of) for a bad scenario, override, algorithm, parameter or connection.
    OutputError
        ``output`` cannot be written.
    """
    node_class = assembly_node()  # before any work: the missing extra is the first error
    scenario = name_or_file if isinstance(name_or_file, Scenario) else load_scenario(name_or_file)
    scenario = scenario.with_overrides(edition=edition)
    folder = resolve_fmu_dir(fmu_dir)
    if build:
        folder = ensure_fmus(folder, names=(scenario.plant.fmu, scenario.controller.fmu),
                             log=log, edition=scenario.edition)
    plan = plan_container(scenario, overrides=overrides, algorithm=algorithm, fmu_dir=folder)
    target = Path(output) if output is not None else Path("out") / f"{scenario.name}.fmu"
    output_file(target, "-o")  # a folder there, or a file where the folder should be: refused
    return _build(node_class, plan, target, fmu_dir=folder)


def _build(node_class, plan: ContainerPlan, target: Path, *, fmu_dir: Path) -> ContainerFMU:
    """Assemble the container in a temporary folder, then write it to ``target`` (atomically)
    with its model description completed."""
    scenario = plan.scenario
    with tempfile.TemporaryDirectory(prefix="mbss-container-") as tmp:
        built, messages = _assemble(node_class, plan, Path(tmp), fmu_dir=fmu_dir)
        with atomic_output(target) as partial:
            restore_model_description(
                built, partial, units=_variable_units(plan),
                embedded=[Path(tmp) / f"{role}.fmu" for role in ROLES],
                experiment=(scenario.start_time, scenario.stop_time, scenario.step))
    return ContainerFMU(path=target, scenario=scenario.name, algorithm=scenario.algorithm,
                        step=scenario.step, inputs=tuple(p.name for p in plan.inputs),
                        outputs=tuple(p.name for p in plan.outputs),
                        starts={p.name: p.start for p in plan.inputs}, messages=messages)


def plan_container(scenario: Scenario, *, overrides: Mapping[str, object] | None = None,
                   algorithm: str | None = None,
                   fmu_dir: str | Path | None = None) -> ContainerPlan:
    """The container of ``scenario``: links, interface and the loop's values at t0.

    The scenario (with ``overrides``) is checked by running its first communication step in
    the harness (:func:`harness.session.simulate`), whose first row is also what the loop gives
    every linked input at t0 (see :func:`_loop_starts`).
    """
    from .session import simulate

    if algorithm is not None and algorithm not in ALGORITHMS:
        raise _algorithm_error(algorithm)
    # the container is FMI 2.0 and the toolbox assembles FMI 2.0 FMUs: a scenario written for
    # the FMI 3.0 editions gets their FMI 2.0 editions, whose traces are bit-equal to them
    scenario = scenario.with_overrides(fmi_version=2)
    paths = {role: fmu_path(getattr(scenario, role).fmu, fmu_dir=fmu_dir,
                            edition=scenario.edition) for role in ROLES}
    # the overrides checked as `mbss run --set` checks them (not as the file's own values)
    first = simulate(scenario, overrides, stop_time=scenario.start_time + scenario.step,
                     fmu_paths={getattr(scenario, r).fmu: paths[r] for r in ROLES})
    first.raise_if_refused()  # a parameter an FMU refused: the one line mbss run gives
    if not first.ok:
        raise _first_step_error(scenario, first.message)
    # the scenario that ran (overrides and [design] in its tables), over the whole run
    scenario = first.configured.with_overrides(stop_time=scenario.stop_time, algorithm=algorithm)
    mds = {role: read_model_description(paths[role]) for role in ROLES}
    sides = {role: FMUInterface.of(mds[role]) for role in ROLES}
    links = plan_connections(sides["plant"], sides["controller"], scenario.connections)
    outputs = tuple(Port(column, role, var)
                    for role, var, column in column_names(sides["plant"], sides["controller"]))
    return ContainerPlan(scenario=scenario, sides=sides, links=tuple(links), outputs=outputs,
                         inputs=_free_inputs(scenario, sides, links),
                         loop_starts=_loop_starts(links, first.array[0], outputs),
                         sequential=sequential_schedule(scenario, mds["controller"]))


def sequential_schedule(scenario: Scenario, controller_md) -> bool:
    """Whether the controller must step after the plant, with the plant's outputs of the same
    communication point, to give the harness's ``scenario.algorithm``: the toolbox's
    ``sequential`` flag (and the mosaik recipe's single time-shifted connection).

    Jacobi is the toolbox's default mode. Gauss-Seidel (``u_k = f(x_k)``) is its sequential
    mode, plant first, for a controller whose outputs depend on its inputs directly (declared
    in its ModelStructure): the controller then reads the plant's outputs of the same
    communication point. A controller without that feedthrough (the observer's voltage comes
    from its estimate) gives the same trace under both harness algorithms, and the sequential
    mode would feed it ``y_{k+1}`` over ``[t_k, t_k + h]``: it gets the default mode.

    A controller whose model class declares ``STATE_FROM_INPUTS`` (a state its step advances
    from its inputs, the servo's integral) and has that feedthrough too has no exact
    Gauss-Seidel container: the sequential mode steps it with the plant's NEW outputs
    (``y_{k+1}`` over ``[t_k, t_k + h]``), a one-step lead of that state that no schedule of
    the toolbox avoids (its Jacobi container is exact).

    Raises
    ------
    ScenarioValueError
        Gauss-Seidel for a controller that declares ``STATE_FROM_INPUTS``.
    """
    if scenario.algorithm == "jacobi":
        return False
    feedthrough = any(unknown.dependencies for unknown in controller_md.outputs)
    name = scenario.controller.fmu
    state = declared(name, "controller")["STATE_FROM_INPUTS"]
    if feedthrough and state is not None:
        raise ScenarioValueError(
            f"{name}: no exact gauss-seidel schedule: stepping it after the plant (the "
            f"toolbox's sequential mode) advances {state} with the plant's "
            f"outputs at the end of each step, not at its start; expected --algorithm jacobi "
            f"(exact) for scenario {scenario.name}")
    return feedthrough


def _algorithm_error(algorithm: str) -> UsageError:
    return UsageError(f"{algorithm}: unknown algorithm; expected one of {', '.join(ALGORITHMS)}")


def _first_step_error(scenario: Scenario, message: str) -> ScenarioValueError:
    return ScenarioValueError(f"{scenario.name}: the first communication step fails in the "
                              f"harness ({message}); expected a scenario that runs")


def _free_inputs(scenario: Scenario, sides: Mapping[str, FMUInterface],
                 links) -> tuple[Port, ...]:
    """The Real inputs no link feeds, started at the scenario's first [inputs] value (else the
    FMU's own start value); a name both FMUs have gets the role prefix, as trace columns do."""
    linked = {(c.dst_role, c.dst) for c in links}
    free = [(role, n) for role in ROLES for n in sides[role].real_inputs
            if (role, n) not in linked]
    names = [n for _, n in free]
    ports = []
    for role, var in free:
        steps = scenario.inputs.get(f"{role}.{var}")
        start = steps[0][1] if steps else float(sides[role].variables[var].start)
        name = f"{role}.{var}" if names.count(var) > 1 else var
        ports.append(Port(name, role, var, start))
    return tuple(ports)


def _loop_starts(links, row0, outputs: tuple[Port, ...]) -> dict[tuple[str, str], float]:
    """``{(role, input): value}`` that each linked input has in the harness at t0.

    The toolbox initialises the embedded FMUs one after the other in link order and, the loop
    having no first FMU, cuts it before the plant: the plant goes through its initialisation
    with its own start value of ``e`` (8 V), not the controller's first voltage (29.34 V for
    the paper's start), and it warns so. Our plants do not read ``e`` before their first step
    and the container sets the linked inputs before it, so the trace would still agree
    (measured); but an embedded FMU that evaluates an input when initialisation ends (as the
    servo designs at the ``y_ref`` it has then) would start from values no loop produces.
    Writing what the loop gives at t0 -- the harness's first row: the plant's start state and
    the controller's first voltage -- as the start value of every linked input makes the
    initialisation the harness's whatever the order, so the container's first communication
    point equals the harness's.
    """
    column = {(p.role, p.var): p.name for p in outputs}
    return {(c.dst_role, c.dst): float(row0[column[c.src_role, c.src]]) for c in links}


def _assemble(node_class, plan: ContainerPlan, tmp: Path, *,
              fmu_dir: Path) -> tuple[Path, tuple[str, ...]]:
    """Build the container in ``tmp`` with the toolbox; return it and the toolbox's warnings.

    The FMUs are copied as ``plant.fmu`` and ``controller.fmu``, so that the container's
    local variables read ``plant.y``, ``controller.e``; the plant is declared first (the
    sequential mode steps in that order, the harness's Gauss-Seidel order).
    """
    scenario = plan.scenario
    for role in ROLES:
        shutil.copyfile(fmu_path(getattr(scenario, role).fmu, fmu_dir=fmu_dir,
                                 edition=scenario.edition), tmp / f"{role}.fmu")
    node = node_class(f"{_identifier(scenario.name)}.fmu", step_size=scenario.step,
                      sequential=plan.sequential, auto_link=False,
                      auto_input=False, auto_output=False)
    for role in ROLES:
        node.add_fmu(f"{role}.fmu")
        for name, value in getattr(scenario, role).parameters.items():
            node.add_start_value(f"{role}.fmu", name, _start_text(value))
    for c in plan.links:
        node.add_link(f"{c.src_role}.fmu", c.src, f"{c.dst_role}.fmu", c.dst)
    for (role, var), value in plan.loop_starts.items():
        node.add_start_value(f"{role}.fmu", var, _start_text(value))
    for p in plan.outputs:
        node.add_output(f"{p.role}.fmu", p.var, p.name)
    for p in plan.inputs:
        node.add_input(p.name, f"{p.role}.fmu", p.var)
        node.add_start_value(f"{p.role}.fmu", p.var, _start_text(p.start))
    with _ToolboxLog() as messages:
        node.make_fmu(tmp)
    return tmp / node.name, tuple(messages)


def _identifier(name: str) -> str:
    """A C identifier from a scenario name (the container's modelIdentifier)."""
    text = re.sub(r"\W", "_", name)
    return text if text[:1].isalpha() else f"mbss_{text}"


def _start_text(value: object) -> str:
    """A start value as the toolbox reads it: ``true``/``false``, or the shortest repr."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value)) if isinstance(value, float) else str(value)


class _ToolboxLog(logging.Handler):
    """Collects the toolbox's warnings and errors (its info lines are dropped) and keeps them
    off the root logger while a container is built."""

    def __init__(self) -> None:
        super().__init__(level=logging.WARNING)
        self.messages: list[str] = []
        self._saved: tuple[bool, int] = (True, logging.NOTSET)  # the logger's, while inside

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(f"{record.levelname.lower()}: {record.getMessage()}")

    def __enter__(self) -> list[str]:
        logger = logging.getLogger(_TOOLBOX_LOGGER)
        self._saved = (logger.propagate, logger.level)
        logger.addHandler(self)
        logger.propagate = False
        logger.setLevel(logging.WARNING)
        return self.messages

    def __exit__(self, *exc) -> None:
        logger = logging.getLogger(_TOOLBOX_LOGGER)
        logger.removeHandler(self)
        logger.propagate, level = self._saved
        logger.setLevel(level)


def _variable_units(plan: ContainerPlan) -> dict[str, str]:
    """``{container variable: unit}``: each variable of the container is one variable of an
    embedded FMU (outputs and inputs by the plan, the locals of the links as ``role.var``)."""
    units = {f"{role}.{n}": v.unit for role in ROLES
             for n, v in plan.sides[role].variables.items() if getattr(v, "unit", None)}
    units.update({p.name: units[f"{p.role}.{p.var}"] for p in (*plan.outputs, *plan.inputs)
                  if f"{p.role}.{p.var}" in units})
    return units
