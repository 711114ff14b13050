"""The compiled co-simulation loop: :func:`harness.loop.run_loop` in C, for a whole run per call.

``mbss_loop.c`` is a co-simulation master for one plant-controller pair of FMI 2.0 or FMI 3.0
co-simulation FMUs (Real/Float64 and Boolean outputs, Real inputs): the schedule, the calls and
their order, the trace and the end conditions of the Python loop, so that both give the same
trace bit for bit (tests/test_cloop.py). Python keeps the initialisation, the initial exchange
and the messages. docs/compiled-loop.md says how it is built, found and chosen.

The engine of a run (:func:`resolve_engine`): ``"compiled"``, ``"python"``, or ``"auto"`` (the
default, also from ``$MBSS_ENGINE``): compiled where neither FMU runs Python itself (a native
FMU: pythonfmu's FMUs hold the GIL at every call, so a compiled loop cannot make them fast),
else Python. Where the library cannot be built (no C compiler), the Python loop runs, said once
in one line.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from ..errors import ScenarioValueError
from .call import ErrorList, python_hosted, run_compiled
from .library import LoopLibrary, build_loop, loop_library, source_hash

__all__ = ["ENGINES", "ErrorList", "LoopLibrary", "build_loop", "loop_library",
           "python_hosted", "requested_engine", "resolve_engine", "run_compiled",
           "source_hash"]

#: The engines a user can ask for (``--engine``, ``Session(engine=...)``, ``$MBSS_ENGINE``).
ENGINES = ("auto", "compiled", "python")


def requested_engine(engine: str | None) -> str:
    """``engine``, or ``$MBSS_ENGINE``, or ``"auto"``; checked against :data:`ENGINES`."""
    where = "engine"
    if engine is None:
        engine, where = os.environ.get("MBSS_ENGINE") or "auto", "MBSS_ENGINE"
    if engine not in ENGINES:
        raise ScenarioValueError(f"{where}: expected one of {', '.join(ENGINES)}, "
                                 f"got {engine!r}")
    return engine


def resolve_engine(engine: str | None, insts: Iterable, fmu_dir: str | Path | None = None
                   ) -> tuple[str, LoopLibrary | None]:
    """``(engine that runs, library or None)`` for a pair of :class:`harness.instance.Instance`.

    ``"auto"`` is ``"compiled"`` when no FMU of ``insts`` is python-hosted; ``"compiled"``
    falls back to ``"python"`` (with a one-line notice) where the library cannot be built.
    """
    engine = requested_engine(engine)
    if engine == "python" or (engine == "auto" and any(map(python_hosted, insts))):
        return "python", None
    library = loop_library(fmu_dir)
    return ("compiled", library) if library is not None else ("python", None)
