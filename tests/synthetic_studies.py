"""Results folders of every shipped study spec, synthesised without running anything: each point
of the spec (full or coarse) gets a row whose outcome follows a simple rule of its values, so the
studies' tables, texts and figures can be drawn at full resolution in a test."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from harness.sweep.spec import load_spec, points
from harness.sweep.studies import STUDIES, coarse_of

COLUMNS = ("status", "message", "t_end", "final_y", "final_v", "final_i", "final_e", "offset",
           "settling_time", "overshoot", "swings", "peak_e", "peak_i", "effort", "wall_s")


def _y_op(scenario: str, values) -> float:
    if "controller.y_op" in values:
        return float(values["controller.y_op"])
    return 0.05714 if "keep_voltage" in scenario else 0.06


def _row(spec, point, rng) -> dict:
    v = dict(point.values)
    scenario = v.get("scenario", spec.scenario)
    y_op = _y_op(scenario, v)
    start = float(v.get("plant.y_start", y_op + 0.005))
    limited = math.isfinite(float(v.get("controller.e_max", math.inf)))
    reach = (0.3 if limited else 0.6) * y_op * (0.5 if "observer" in scenario else 1.0)
    step = float(v.get("step", 0.001))
    good = abs(start - y_op) < reach and step < 0.03 and (
        "plant.M" not in v or rng.random() < 0.8)
    y = y_op + (rng.normal(0, 1e-4) if good else 0.0)
    row = {"status": "ok" if good else "contact", "message": "", "t_end": 3.0,
           "final_y": y if good else 0.005, "final_v": 0.0, "final_i": 0.84, "final_e": 8.4,
           "offset": (y if good else 0.005) - y_op,
           "settling_time": 1.0 + 20 * step if good else math.nan, "overshoot": 0.1,
           "swings": float(rng.integers(0, 4)), "peak_e": 20 + 5e3 * abs(start - y_op),
           "peak_i": 1.2, "effort": 100 + 1e5 * abs(start - y_op) * rng.random(),
           "wall_s": 0.5}
    return {"point": point.index, **v, **row}


def write_results(root: Path, *, coarse_points: int | None = None) -> Path:
    """``root/<spec>/results.csv`` for every spec of :data:`STUDIES` (``coarse_points``: of
    its coarse version)."""
    rng = np.random.default_rng(7)
    for study in STUDIES.values():
        for name in study.specs:
            spec = (load_spec(name) if coarse_points is None
                    else coarse_of(name, max_points=coarse_points))
            rows = [_row(spec, p, rng) for p in points(spec)]
            columns = list(dict.fromkeys(k for r in rows for k in r))
            folder = root / name
            folder.mkdir(parents=True, exist_ok=True)
            with open(folder / "results.csv", "w", newline="", encoding="utf-8") as f:
                out = csv.DictWriter(f, columns, restval="")
                out.writeheader()
                out.writerows(rows)
    return root
