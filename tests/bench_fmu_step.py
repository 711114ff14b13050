"""Benchmark (not a test): the cost of one ``fmi2DoStep`` of each plant FMU through fmpy.

    python tests/bench_fmu_step.py [--fmu-dir dist] [--steps 20000] [--repeat 5]

Reports microseconds per call for the plants' doStep at h = 1 ms along the paper's
state-feedback transient, side by side in one run with the cost of a bare fmi2GetReal of one
variable (the FMI/pythonfmu call overhead), and their ratio: on a shared, noisy machine the ratio
is what carries over. Best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import ctypes
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

K = (4268.07, 242.60, -281.67)


def load(path: Path, name: str):
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.setReal([vr["y_start"]], [0.065])
    s.exitInitializationMode()
    return s, vr


def time_plant(path: Path, steps: int) -> tuple[float, float]:
    """(µs per doStep, µs per bare getReal) measured in the same loop."""
    s, vr = load(path, path.stem)
    out = (ctypes.c_uint * 3)(vr["y"], vr["v"], vr["i"])
    one = (ctypes.c_uint * 1)(vr["y"])
    e_ref = (ctypes.c_uint * 1)(vr["e"])
    values, scratch, e_val = (ctypes.c_double * 3)(), (ctypes.c_double * 1)(), \
        (ctypes.c_double * 1)()
    t_step = t_get = 0.0
    h = 1e-3
    for k in range(steps):
        s.fmi2GetReal(s.component, out, 3, values)
        y, v, i = values
        e_val[0] = 8 + K[0] * (y - 0.06) + K[1] * v + K[2] * (i - 0.8)
        s.fmi2SetReal(s.component, e_ref, 1, e_val)
        t0 = time.perf_counter()
        s.fmi2DoStep(s.component, k * h, h, 1)
        t1 = time.perf_counter()
        s.fmi2GetReal(s.component, one, 1, scratch)
        t2 = time.perf_counter()
        t_step += t1 - t0
        t_get += t2 - t1
    s.terminate()
    s.freeInstance()
    return t_step / steps * 1e6, t_get / steps * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", default=str(Path(__file__).resolve().parents[1] / "dist"))
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    print(f"{'FMU':<20} {'doStep [us]':>12} {'getReal(1) [us]':>16} {'ratio':>7}")
    for name in ("MaglevPlant", "MaglevLinearPlant"):
        runs = [time_plant(Path(args.fmu_dir) / f"{name}.fmu", args.steps)
                for _ in range(args.repeat)]
        step, get = min(r[0] for r in runs), min(r[1] for r in runs)
        print(f"{name:<20} {step:>12.2f} {get:>16.2f} {step / get:>7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
