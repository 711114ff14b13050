"""What the FMI 3.0 fuzz (tests/test_fuzz_fmi3.py) and the clause tests
(tests/test_fmi3_standard.py) share: a driver of one FMI 3.0 FMU through fmpy, the editions'
known deviations from the standard, and the FMU files of each edition.

:data:`DEVIATIONS` is the one list of what an edition does instead of the standard: the fuzz
accepts that behaviour there (and only there, counting it), and ``test_the_standard`` asserts
the standard's clause, ``xfail(strict=True)`` for the editions that deviate, so that the fix of
a deviation fails that test until its entry here is removed.
"""

from __future__ import annotations

from collections import Counter

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

from tests.native_support import native_fmu_dir, native_paths

OK, DISCARD, ERROR, FATAL = 0, 2, 3, 4
INSTANTIATED, INITIALISATION, STEPPING, TERMINATED = "instantiated", "init", "stepping", "ended"
EDITIONS = ("python", "native")

#: What an edition does instead of the standard, and why (see the module).
DEVIATIONS: dict[str, dict[str, str]] = {
    "python": {
        "ok after an error": "pythonfmu3 0.3.4 returns fmi3OK from every call but fmi3DoStep "
                             "(a refused set, get, terminate, enter/exit initialisation, a bad "
                             "value reference), though the FMU logs Error (FMI 3.0 sec. 2.2.3)",
        "refused step is discard": "pythonfmu3 0.3.4 returns what do_step returns: a refused "
                                   "fmi3DoStep gives fmi3Discard, not fmi3Error",
        "time before the first step": "pythonfmu3 0.3.4 passes startTime to no callback: time "
                                      "reads 0 until the first fmi3DoStep",
        "time not in the FMU state": "the pythonfmu3 controllers keep time out of their FMU "
                                     "state (fmu_src/mbss_fmi3.py): after fmi3SetFMUState it "
                                     "reads the end of the last step",
        "start time unchecked": "pythonfmu3 0.3.4 passes startTime to no callback: a "
                                "non-finite startTime is accepted",
        "event mode accepted": "pythonfmu3 0.3.4 instantiates with eventModeUsed = true "
                               "although hasEventMode is false (FMI 3.0 sec. 4.2.1)",
    },
    "native": {},
}
COUNTS = Counter()


class Driver:
    """One FMI 3.0 FMU loaded once; its calls' messages collected per call."""

    def __init__(self, path, edition: str):
        self.edition, self.deviations = edition, DEVIATIONS[edition]
        self.path = path
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName="fuzz3")
        self.messages: list[tuple[int, str]] = []
        self.log = fmi3LogMessageCallback(
            lambda env, status, cat, msg: self.messages.append((status, msg.decode())))
        self.tolerated: Counter = Counter()
        self.logging_on = True  # as instantiated, or as fmi3SetDebugLogging last set it

    def names(self, *, kind=None, causality=None):
        return sorted(n for n, v in self.vars.items() if (kind is None or v.type == kind)
                      and (causality is None or v.causality in causality))

    def vr(self, *names) -> list[int]:
        return [self.vars[n].valueReference for n in names]

    def instantiate(self, logging_on: bool, event_mode=False) -> bool:
        """fmi3InstantiateCoSimulation; False when it returned NULL (the reason may be
        logged: the one message FMI 3.0 allows with logging off)."""
        self.messages.clear()
        self.logging_on = logging_on
        try:
            self.slave.instantiate(loggingOn=logging_on, logMessage=self.log,
                                   eventModeUsed=event_mode)
        except Exception:  # noqa: BLE001 - fmpy raises a bare Exception for a NULL instance
            return False
        self._silent("fmi3InstantiateCoSimulation")
        return True

    def call(self, fn, *args):
        """``(status, error messages, result)`` of one call; fmi3Fatal fails."""
        self.messages.clear()
        COUNTS["calls"] += 1
        result, status = None, OK
        try:
            result = fn(*args)
        except FMICallException as exc:
            status = exc.status
        assert status != FATAL, f"{fn.__name__}{args}: fmi3Fatal; {self.messages}"
        self._silent(fn.__name__)
        return status, [m for s, m in self.messages if s >= ERROR], result

    def _silent(self, call: str) -> None:
        """With logging off the FMU calls no logMessage (FMI 3.0 sec. 2.3.1)."""
        if not self.logging_on and self.messages:
            self.expect(self.messages, [], "log with logging off", self.messages)

    def expect(self, got, wanted, deviation: str, deviant) -> None:
        """``got == wanted``, or ``got == deviant`` where this edition has ``deviation``."""
        if got != wanted and deviation in self.deviations and got == deviant:
            self.tolerated[deviation] += 1
            return
        assert got == wanted, (got, wanted, deviation)

    def free(self) -> None:
        if self.slave.component:
            self.slave.fmi3FreeInstance(self.slave.component)
        self.slave.component = None


_DRIVERS: dict[tuple[str, str], Driver] = {}


def edition_paths(built_fmus, tmp_path_factory):
    """``paths(edition)``: ``{name: FMI 3.0 FMU}`` (native: skips without a C compiler)."""
    def paths(edition: str):
        if edition == "python":
            return {n: p.parent / "fmi3" / f"{n}.fmu" for n, p in built_fmus.items()}
        return native_paths(native_fmu_dir(tmp_path_factory), 3)
    return paths


def driver(fmi3_paths, edition: str, name: str) -> Driver:
    if (name, edition) not in _DRIVERS:
        _DRIVERS[name, edition] = Driver(fmi3_paths(edition)[name], edition)
    return _DRIVERS[name, edition]


def started(d: Driver, t0: float = 0.0) -> None:
    """Instantiate (logging on) and initialise at ``t0``."""
    assert d.instantiate(True), d.messages
    d.call(d.slave.enterInitializationMode, None, t0)
    d.call(d.slave.exitInitializationMode)
