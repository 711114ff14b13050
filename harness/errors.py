"""Typed exceptions of the harness, all in one place.

Every exception mbss raises on purpose derives from :class:`MbssError` (the CLI maps it to exit
code 2 and a one-line message) and from the builtin that fits the kind of mistake, so that
callers can also catch ``LookupError``, ``TypeError`` and so on. Those that mean "the input is
wrong" derive from :class:`ConfigurationError`. Messages lead with the offending name, then say
what was expected.

A simulation that fails numerically or because an FMU reports an error is *not* an exception:
it is returned as data (``SimulationResult.status == "error"``, see :mod:`harness.result`).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "MbssError",
    "ConfigurationError",
    "UsageError",
    "UnknownScenarioError",
    "ScenarioSyntaxError",
    "UnknownKeyError",
    "ScenarioTypeError",
    "ScenarioValueError",
    "FMUNotFoundError",
    "FMUFileError",
    "FMURefusedError",
    "FMUBuildError",
    "UnknownVariableError",
    "UnknownParameterError",
    "SessionClosedError",
    "MissingExtraError",
    "nearest",
    "ReferenceNotFoundError",
    "ReferenceFormatError",
    "OutputError",
    "LimitError",
]


class MbssError(Exception):
    """Base class of every error mbss raises on purpose (CLI exit code 2, one stderr line)."""


class ConfigurationError(MbssError):
    """Bad usage or configuration (CLI exit code 2)."""


class UsageError(ConfigurationError, ValueError):
    """Bad command-line usage (unknown option, missing argument, ...)."""


class UnknownScenarioError(ConfigurationError, LookupError):
    """A scenario name that is neither a file nor one of ``harness/scenarios/*.toml``."""


class ScenarioSyntaxError(ConfigurationError, ValueError):
    """A scenario file that is not valid TOML."""


class UnknownKeyError(ConfigurationError, KeyError):
    """A key that the scenario schema does not know."""

    # KeyError.__str__ would print the repr of the message (quoted); keep it readable.
    __str__ = Exception.__str__


class ScenarioTypeError(ConfigurationError, TypeError):
    """A scenario value of the wrong type (e.g. a string where a number is expected)."""


class ScenarioValueError(ConfigurationError, ValueError):
    """A scenario value of the right type but out of range (e.g. a negative step)."""


class FMUNotFoundError(ConfigurationError, FileNotFoundError):
    """An FMU file that does not exist."""


class FMUFileError(ConfigurationError, ValueError):
    """An FMU file that is not a well-formed, safe FMU archive (not a zip, truncated, a member
    outside its folder, a link): refused before anything is extracted."""


class FMURefusedError(ConfigurationError, ValueError):
    """An FMU that refused the configuration at initialisation (a parameter out of range, a
    start value below the magnet face, a design that cannot be made): the run did not start."""


class FMUBuildError(ConfigurationError, RuntimeError):
    """The FMUs were missing and could not be built."""


class UnknownVariableError(ConfigurationError, LookupError):
    """A connection to a variable that the FMU does not have (or of the wrong causality)."""


class UnknownParameterError(UnknownVariableError):
    """A parameter name that the FMU does not have (or that cannot be set)."""


class SessionClosedError(ConfigurationError, ValueError):
    """A run asked of a :class:`harness.session.Session` that was already closed."""


class MissingExtraError(ConfigurationError, ImportError):
    """A command that needs an optional dependency group (an extra) that is not installed."""


def nearest(name: str, candidates: Iterable[str]) -> str:
    """Return ``"; did you mean 'x'?"`` for the closest candidate, or ``""`` if none is close.

    Parameters
    ----------
    name : str
        The offending name.
    candidates : iterable of str
        The valid names.
    """
    match = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{match[0]}'?" if match else ""


class PaperDataError(ConfigurationError, ValueError):
    """A malformed transcription of the paper (``paper_printed.toml`` or a dict like it)."""


class PaperRecomputationError(ConfigurationError, RuntimeError):
    """A recomputation of a printed artefact that fails on the transcribed data."""


__all__ += ["PaperDataError", "PaperRecomputationError"]


class ReferenceNotFoundError(ConfigurationError, FileNotFoundError):
    """A scenario to check that has no reference files (``reference/<name>_ref.csv``, ``.opt``)."""


class ReferenceFormatError(MbssError, ValueError):
    """A reference file (``_ref.csv`` or ``_ref.opt``) that does not read or does not match its
    sidecar (columns, rows)."""


class LimitError(ConfigurationError, ValueError):
    """Work refused before it starts because it is over a size limit (:mod:`harness.limits`)."""


class OutputError(MbssError, OSError):
    """An output file or folder that cannot be created (e.g. ``-o`` names a read-only place)."""


# ---------------------------------------------------------------------------------------------
# Sweep specs (harness.sweep)


class UnknownSweepError(ConfigurationError, LookupError):
    """A sweep name that is neither a spec file nor one of the shipped studies."""


class SweepSpecError(ConfigurationError, ValueError):
    """A sweep spec value of the right type but not usable (group lengths differ, ...)."""


class EmptyGridError(SweepSpecError):
    """A sweep spec that gives no point: an empty [grid], an empty list, ``num = 0``."""


class UnknownDistributionError(SweepSpecError, LookupError):
    """A [sample] distribution that the sweep does not know."""


class SweepResultsMismatchError(ConfigurationError, FileExistsError):
    """A results folder that holds the results of a different sweep spec."""


class FolderInUseError(ConfigurationError, BlockingIOError):
    """An output folder that another live mbss process is writing (harness/folder_lock.py)."""


class SchedulerError(ConfigurationError, ConnectionError):
    """A ``--scheduler`` address where no Dask scheduler answers (in time, or at all)."""


__all__ += ["UnknownSweepError", "SweepSpecError", "EmptyGridError", "UnknownDistributionError",
            "SweepResultsMismatchError", "SchedulerError", "FolderInUseError"]
