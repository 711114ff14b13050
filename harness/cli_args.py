"""The shared options of the ``mbss`` subcommands, their set-up, and the argument types.

The options several subcommands take (``--set``, ``--fmu-dir``, ``--fmi-version``,
``--edition``, ``--engine``, ``--design``, ``--no-expect``) are defined once, in
:data:`SHARED`; a subcommand names those it takes (:attr:`harness.commands.Subcommand.options`)
and :func:`shared_options` makes them its parent parser, so each has one spelling, one help
text and one meaning everywhere. :func:`prepare` is the one set-up of a subcommand that runs a
scenario: ``--set`` parsed, the scenario loaded (once), ``--fmi-version`` and ``--edition``
applied, the FMUs ensured, the overrides typed and ``--design`` made.

Each type turns one command-line word into a value or raises ``argparse.ArgumentTypeError``
(the parser makes that one ``mbss: error: ...`` line, exit code 2).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .fmus import FMU_DIR_HELP

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["SHARED", "Prepared", "fmu_folder", "positive_float", "positive_int", "prepare",
           "shared_options"]


def _set(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="ROLE.NAME=VALUE",
                        help="override a parameter of the scenario, e.g. --set controller.p1=-3 "
                             "--set plant.M=0.22 (typed by the FMU's variable; repeatable)")


def _fmu_dir(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--fmu-dir", metavar="DIR", help=FMU_DIR_HELP)


def _fmi_version(parser: argparse.ArgumentParser) -> None:
    # None when not given; 2 or 3 is checked with the scenario's settings
    parser.add_argument("--fmi-version", type=int, metavar="N",
                        help="run the FMUs' FMI 2.0 (2) or FMI 3.0 (3: FMU folder/fmi3/) "
                             "editions (default: the scenario's fmi_version, else 2)")


def _edition(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--edition", choices=("python", "native"),
                        help="run the pythonfmu editions (python) or the native C ones "
                             "(native: FMU folder/native/) (default: the scenario's edition, "
                             "else python)")


def _engine(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--engine", choices=("compiled", "python", "auto"),
                        help="the stepping loop: compiled (C) or python, the same trace bit "
                             "for bit (default: auto, compiled where neither FMU runs Python; "
                             "or $MBSS_ENGINE)")


def _design(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--design", choices=("keep_gap", "keep_voltage"),
                        help="design the controller on the plant's model (with --set) at a "
                             "consistent operating point: keep the controller's y_op (keep_gap) "
                             "or its e_op (keep_voltage); both FMUs get plain parameters")


def _no_expect(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-expect", action="store_true",
                        help="do not fail on the scenario's [expect]; the summary still says "
                             "whether it would have been met")


#: The shared options by name: each adds its one definition to a parser.
SHARED: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "set": _set, "fmu-dir": _fmu_dir, "fmi-version": _fmi_version, "edition": _edition,
    "engine": _engine, "design": _design, "no-expect": _no_expect,
}


def shared_options(names: Iterable[str]) -> argparse.ArgumentParser:
    """A parent parser (``argparse.ArgumentParser(parents=[...])``) with the named options of
    :data:`SHARED`, in its order."""
    names = set(names)
    unknown = names - set(SHARED)
    if unknown:
        raise ValueError(f"shared_options: {sorted(unknown)}: expected some of {list(SHARED)}")
    parent = argparse.ArgumentParser(add_help=False)
    for name, add in SHARED.items():
        if name in names:
            add(parent)
    return parent


@dataclass(frozen=True)
class Prepared:
    """A subcommand's scenario as set up by :func:`prepare`: loaded, with ``--fmi-version`` and
    ``--edition`` applied (``scenario``); the FMU folder with its FMUs (``fmu_dir``); the
    ``--set`` values typed, with ``--design``'s (``overrides``, for
    :func:`harness.session.simulate` and the writers, which check them)."""

    scenario: Scenario
    fmu_dir: Path
    overrides: dict


def prepare(args: argparse.Namespace, scenario, *, build: bool = True,
            log: Callable[[str], None] | None = None) -> Prepared:
    """The set-up of a subcommand that runs ``scenario`` (a name, file or Scenario): ``--set``
    parsed (syntax errors before anything is built), the scenario loaded once, FMUs built in
    the folder if missing (``build``; ``log`` is told, default stderr), ``--set`` typed by the
    FMUs' variables, ``--design`` made. Options the subcommand lacks count as not given."""
    from .design_point import with_design
    from .fmus import ensure_fmus, resolve_fmu_dir
    from .overrides import parse_sets, typed_overrides
    from .scenario import Scenario, load_scenario

    sets = parse_sets(getattr(args, "set", None) or [])
    loaded = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    loaded = loaded.with_overrides(fmi_version=getattr(args, "fmi_version", None),
                                   edition=getattr(args, "edition", None))
    folder = resolve_fmu_dir(getattr(args, "fmu_dir", None))
    if build:
        folder = ensure_fmus(folder, names=(loaded.plant.fmu, loaded.controller.fmu),
                             log=log or _stderr, fmi_version=loaded.fmi_version,
                             edition=loaded.edition)
    overrides = typed_overrides(sets, loaded, fmu_dir=folder) if sets else {}
    overrides = with_design(loaded, getattr(args, "design", None), overrides, fmu_dir=folder)
    return Prepared(loaded, folder, overrides)


def fmu_folder(args: argparse.Namespace, names: Iterable[str],
               log: Callable[[str], None] | None = None) -> Path:
    """The FMU folder (``--fmu-dir``'s lookup) with the FMUs the named scenarios need built if
    missing, of their FMI version and edition (``--fmi-version``, ``--edition`` if given)."""
    from .fmus import ensure_fmus, resolve_fmu_dir
    from .scenario import load_scenario

    scenarios = [load_scenario(n).with_overrides(fmi_version=getattr(args, "fmi_version", None),
                                                 edition=getattr(args, "edition", None))
                 for n in names]
    folder = resolve_fmu_dir(getattr(args, "fmu_dir", None))
    for version, kind in sorted({(s.fmi_version, s.edition) for s in scenarios}):
        needed = sorted({fmu for s in scenarios if (s.fmi_version, s.edition) == (version, kind)
                         for fmu in (s.plant.fmu, s.controller.fmu)})
        folder = ensure_fmus(folder, names=needed, log=log or _stderr, fmi_version=version,
                             edition=kind)
    return folder


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def positive_float(text: str) -> float:
    """A number > 0 (``--step``, ``--stop``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive number")
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1 (``--steps``, ``--repeat``)."""
    value = int(text) if text.strip().isdigit() else 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a positive whole number")
    return value
