"""Which files and functions a ``--set controller.p1=-3.5`` crosses in one ``mbss run``.

Run from a clone (``python tests/trace_override.py [OUT_DIR]``, with ``MBSS_FMU_DIR`` or
dist/ holding the FMUs): the run is profiled (``sys.setprofile``) and every call of a function
of harness/ or fmu_src/ whose arguments carry the override (the ``--set`` text, a mapping with
``controller.p1`` or ``p1`` set to -3.5, a scenario or FMU spec holding it, the value itself)
is counted; not its ``self``, nor what a run produced (the result, the summary). Prints one
line per file with its functions, then the totals. A measurement for the closing note of
issue 21, not a test.
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

VALUE, KEY, TEXT = -3.5, "controller.p1", "controller.p1=-3.5"
ROOT = Path(__file__).resolve().parents[1]
#: What a run produced: records of it, not the override on its way (not looked into).
OUTPUTS = ("SimulationResult", "Summary", "RunOutput")


def _carries(value, depth: int = 0) -> bool:
    """True if ``value`` holds the override (a few levels into containers and dataclasses)."""
    if depth > 3 or type(value).__name__ in OUTPUTS:
        return False
    if isinstance(value, str):
        return TEXT in value
    if isinstance(value, float) and not isinstance(value, bool):
        return value == VALUE
    if isinstance(value, Mapping):
        try:
            items = list(value.items())
        except Exception:  # noqa: BLE001 - a mapping that cannot be listed carries nothing
            return False
        return any((k in (KEY, "p1") and v == VALUE) or _carries(v, depth + 1) for k, v in items)
    if isinstance(value, (list, tuple)):
        return any(_carries(v, depth + 1) for v in value[:20])
    fields = getattr(value, "__dataclass_fields__", None)
    if fields:
        return any(_carries(getattr(value, f, None), depth + 1) for f in fields)
    if hasattr(value, "__dict__") and type(value).__module__.startswith(("harness", "fmu_src")):
        return any(_carries(v, depth + 1) for v in list(vars(value).values())[:30])
    return False


def _counted(counts: dict[str, int]) -> None:
    """Count the scenario files read and the computations of what a run changed (wherever a
    version of mbss keeps them)."""
    import harness.record
    import harness.scenario

    for module, name, label in ((harness.scenario, "_build", "scenario files read"),
                                (harness.scenario, "run_changes", "run_changes"),
                                (harness.record, "run_changes", "run_changes")):
        real = getattr(module, name, None)
        if real is None:
            continue

        def counting(*args, _real=real, _label=label, **kwargs):
            counts[_label] = counts.get(_label, 0) + 1
            return _real(*args, **kwargs)

        setattr(module, name, counting)


def main(out_dir: str) -> None:
    from harness.cli import main as mbss

    seen: dict[str, set[str]] = {}
    counts: dict[str, int] = {}
    _counted(counts)

    def profile(frame, event, arg):
        if event != "call":
            return
        path = Path(frame.f_code.co_filename)
        try:
            rel = path.resolve().relative_to(ROOT)
        except ValueError:
            if "fmu_src" not in path.parts and "resources" not in path.parts:
                return
            rel = Path("fmu_src") / path.name  # an FMU's copy of its script
        if rel.parts[0] not in ("harness", "fmu_src") and "resources" not in path.parts:
            return
        args = frame.f_code.co_varnames[:frame.f_code.co_argcount
                                       + frame.f_code.co_kwonlyargcount]
        if any(_carries(frame.f_locals.get(a)) for a in args if a != "self"):
            seen.setdefault(str(rel), set()).add(frame.f_code.co_qualname)

    sys.setprofile(profile)
    try:
        code = mbss(["run", "linear_state_feedback", "--set", TEXT, "--stop", "0.05",
                     "--no-expect", "-o", out_dir])
    finally:
        sys.setprofile(None)
    for rel in sorted(seen):
        print(f"{rel}: {', '.join(sorted(seen[rel]))}")
    files = {rel for rel in seen}
    print(f"exit {code}; harness files {sum(f.startswith('harness') for f in files)}, "
          f"fmu_src files {sum(f.startswith('fmu_src') for f in files)}, "
          f"functions {sum(len(v) for v in seen.values())}; {counts}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="mbss-trace-"))
