"""A scenario's plant and controller under mosaik 3 with mosaik-fmi: ``python -m
harness.recipes.mosaik_pair NAME [--algorithm A] [--stop T] [-o FILE.csv]``.

Needs ``mosaik`` 3.x, ``mosaik-fmi`` 1.1 and its ``fmipp`` (see docs/hosts.md, "mosaik 3 with
mosaik-fmi"); the FMUs run in this process's Python. Each FMU is one mosaik simulator of
mosaik-fmi's ``FmuAdapter`` (module ``mosaik_components.fmi.mosaik_fmi``), stepped every mosaik
tick, one tick being the communication step ``h`` (``step_size = 1``, ``step_factor = h``: the
FMUs get ``fmi2DoStep(k h, h)``, the harness's times and steps exactly).

How the two harness algorithms are written in mosaik (a simulator's outputs after its step at
tick k are the FMU's values at ``t_{k+1}``, yet mosaik files them under tick k):

* ``jacobi``: both connections time-shifted, with ``initial_data`` the values the loop has at
  ``t0`` -- the plant's start state and the controller's first voltage, read from the harness's
  first communication point (29.34 V for the paper's start, not the controller's default 8 V).
* ``gauss-seidel``: only the controller -> plant connection time-shifted: the controller at tick
  k reads the plant's outputs filed under tick k (those at ``t_{k+1}``), so the voltage the plant
  gets at tick k + 1 is ``f(x_{k+1})``. Exact for controllers whose voltage depends on their
  inputs and that have no state (state feedback, LQR); the observer's voltage does not depend on
  its input, so its Gauss-Seidel is its Jacobi (both connections shifted); the servo, whose
  integral is advanced from its inputs, is refused as by ``mbss container``
  (:func:`harness.container.sequential_schedule`).

The CSV has the harness's columns (``time``, the plant's outputs, ``e`` = the voltage applied over
``[t_k, t_k + h]``, the controller's other outputs), one row per communication point, each
FMU read just before its step at that tick (and once more after the last).
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

from ..container import sequential_schedule
from ..errors import MbssError, UsageError
from ..fmu_archive import read_model_description
from ..fmus import fmu_path
from ..scenario import ALGORITHMS, Scenario, load_scenario
from ..session import simulate
from ..wiring import ROLES

try:
    import mosaik
    from mosaik_components.fmi.mosaik_fmi import FmuAdapter
except ImportError as exc:  # only a recipe: say what to install
    raise SystemExit(f"mosaik_pair: {exc.name} is not installed; expected mosaik 3.x and "
                     "mosaik-fmi 1.1 with fmipp (docs/hosts.md, 'mosaik 3')") from None

#: ``{instance name: [(time, {variable: value})]}`` filled by :class:`RecordingAdapter`.
RECORDS: dict[str, list[tuple[float, dict]]] = {}


class RecordingAdapter(FmuAdapter):
    """mosaik-fmi's adapter that records its FMU's variables before each step, and that does
    not terminate at the end: fmipp's ``terminate()`` frees the instance and its destructor
    frees it again, which crashes the process at exit."""

    def step(self, t, inputs=None, max_advance=None):
        if self.fmi_type == "CoSimulation":
            for eid, attrs in (inputs or {}).items():
                for attr, vals in attrs.items():
                    for val in vals.values():
                        self.set_values(eid, {attr: val}, "input")
            self._record(t)
        return super().step(t, None, max_advance)

    def _record(self, t) -> None:
        for fmu in self._entities.values():
            names = [*self.var_table["output"], *self.var_table["input"]]
            values = {n: getattr(fmu, f"get{self._kind(n)}Value")(n) for n in names}
            RECORDS.setdefault(self.instance_name, []).append((t * self.step_factor, values))

    def _kind(self, name: str) -> str:
        return self.var_table["output"].get(name) or self.var_table["input"][name]

    def finalize(self):
        self._record(self.stop_time)  # the values at t_N, without a step
        self._entities.clear()  # dropped without terminate(): see the class docstring


def run(scenario: Scenario, *, algorithm: str, work_dir: Path, stop_time: float) -> list[dict]:
    """Run ``scenario`` under mosaik; return the rows of the harness's trace columns."""
    h, n = scenario.step, round((stop_time - scenario.start_time) / scenario.step)
    if scenario.inputs:
        raise UsageError(f"{scenario.name}: has [inputs] ({', '.join(scenario.inputs)}); "
                         "expected a scenario without (this recipe connects two FMUs only)")
    scenario = scenario.with_overrides(algorithm=algorithm)
    md = read_model_description(fmu_path(scenario.controller.fmu))
    shifted = not sequential_schedule(scenario, md)  # raises for the servo's gauss-seidel
    first = simulate(scenario, stop_time=scenario.start_time + h).array[0]
    RECORDS.clear()
    world = mosaik.World({"FMU": {"python": f"{__name__}:RecordingAdapter"}},
                         skip_greetings=True)
    entities = {}
    for role in ROLES:
        spec = getattr(scenario, role)
        Path(work_dir, f"{spec.fmu}.fmu").write_bytes(fmu_path(spec.fmu).read_bytes())
        sim = world.start("FMU", work_dir=str(work_dir), fmu_name=spec.fmu, fmi_type="cs",
                          instance_name=role, step_size=1, step_factor=h, logging_on=False,
                          stop_time=n)
        entities[role] = getattr(sim, role)(**dict(spec.parameters))
    _connect(world, entities, md, first, shifted=shifted)
    world.run(until=n, print_progress=False)
    return _rows()


def _connect(world, entities, md, first, *, shifted: bool) -> None:
    """plant -> controller (time-shifted or not, see the module docstring) and controller ->
    plant (always time-shifted), the shifted ones starting from the harness's t0 values."""
    ctrl_inputs = [v.name for v in md.modelVariables
                   if v.causality == "input" and v.name in ("y", "v", "i")]
    world.connect(entities["plant"], entities["controller"], *ctrl_inputs,
                  time_shifted=shifted,
                  initial_data={n: float(first[n]) for n in ctrl_inputs})
    world.connect(entities["controller"], entities["plant"], "e", time_shifted=True,
                  initial_data={"e": float(first["e"])})


def _rows() -> list[dict]:
    """The harness's columns from the records: plant outputs, the applied ``e``, then the
    controller's other outputs."""
    plant, ctrl = RECORDS["plant"], RECORDS["controller"]
    rows = []
    for k, ((t, p), (_, c)) in enumerate(zip(plant, ctrl)):
        # at t_N nothing is applied any more: the voltage is the controller's output then,
        # as the harness records it
        e = c["e"] if k == len(plant) - 1 else p["e"]
        row = {"time": t, **{n: p[n] for n in ("y", "v", "i", "contact")}, "e": e}
        row.update({n: c[n] for n in ("y_hat", "v_hat", "i_hat") if n in c})
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m harness.recipes.mosaik_pair",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("scenario", metavar="NAME|FILE")
    parser.add_argument("--algorithm", choices=ALGORITHMS, default="jacobi")
    parser.add_argument("--stop", type=float, metavar="T", help="stop time [s]")
    parser.add_argument("-o", "--output", default="mosaik_pair.csv", metavar="FILE.csv")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        stop = scenario.stop_time if args.stop is None else args.stop
        with tempfile.TemporaryDirectory(prefix="mbss-mosaik-") as work_dir:
            rows = run(scenario, algorithm=args.algorithm, work_dir=Path(work_dir),
                       stop_time=stop)
    except MbssError as exc:
        print(f"mosaik_pair: error: {exc}", file=sys.stderr)
        return 2
    with open(args.output, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: repr(float(v)) if k != "contact" else int(v)
                          for k, v in row.items()} for row in rows)
    print(f"wrote {args.output}: {len(rows)} rows, {scenario.name}, {args.algorithm}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
