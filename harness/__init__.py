"""mbss: the magnetic ball suspension system as FMUs, a co-simulation harness, its references.

Installed, this package is ``mbss`` (the repository's ``harness/``; harness/CONTRACT.md,
"Layout and imports"); its public API is importable from it directly::

    import mbss
    scenario = mbss.load_scenario("linear_state_feedback")
    result = mbss.simulate(scenario)                  # one run: a SimulationResult
    with mbss.Session(scenario) as session:           # FMUs instantiated once, many runs
        other = session.run({"controller.p1": -4.0})
    mbss.check_result(result).passed                  # against the stored reference

* :func:`load_scenario`, :class:`Scenario` - a validated scenario (:mod:`harness.scenario`);
* :func:`simulate` - one run (:mod:`harness.session`); :class:`Session` - many runs
  (:mod:`harness.session`); both give one :class:`SimulationResult` (:mod:`harness.result`);
* :func:`write_csv`, :func:`plot_result`, :func:`summarize`, :func:`check_expectation` and the
  reference check :func:`check_result` - all take that result;
* :class:`MbssError` - the base of every error mbss raises on purpose (:mod:`harness.errors`).

The names are imported on first use, so that ``import mbss`` itself costs nothing.
"""

from __future__ import annotations

import importlib

#: public name -> the module that defines it
_API = {
    "MbssError": "errors",
    "Scenario": "scenario",
    "Session": "session",
    "SimulationResult": "result",
    "check_expectation": "expect",
    "check_result": "check",
    "load_scenario": "scenario",
    "plot_result": "plot",
    "simulate": "session",
    "summarize": "summary",
    "write_csv": "result",
}

__all__ = ["__version__", *sorted(_API)]


def __getattr__(name: str):
    if name == "__version__":
        return importlib.import_module(f"{__name__}.version").package_version()
    if name in _API:
        value = getattr(importlib.import_module(f"{__name__}.{_API[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
