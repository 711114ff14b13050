"""Argument types and shared options of the ``mbss`` subcommands (:mod:`harness.commands`).

Each type turns one command-line word into a value or raises ``argparse.ArgumentTypeError``
(the parser makes that one ``mbss: error: ...`` line, exit code 2).
"""

from __future__ import annotations

import argparse

__all__ = ["design_arg", "edition_arg", "engine_arg", "fmi_version_arg", "loop_args",
           "no_expect_arg", "positive_float", "positive_int"]


def fmi_version_arg(parser: argparse.ArgumentParser) -> None:
    """``--fmi-version N``: the FMI edition of the FMUs to run, over the scenario's
    ``fmi_version`` (None when not given; 2 or 3 is checked with the scenario's settings)."""
    parser.add_argument("--fmi-version", type=int, metavar="N",
                        help="run the FMUs' FMI 2.0 (2) or FMI 3.0 (3: FMU folder/fmi3/) "
                             "editions (default: the scenario's fmi_version, else 2)")
    edition_arg(parser)


def edition_arg(parser: argparse.ArgumentParser) -> None:
    """``--edition python|native``: which build of the FMUs to run, over the scenario's
    ``edition`` (None when not given); every command with ``--fmi-version`` has it."""
    parser.add_argument("--edition", choices=("python", "native"),
                        help="run the pythonfmu editions (python) or the native C ones "
                             "(native: FMU folder/native/) (default: the scenario's edition, "
                             "else python)")


def engine_arg(parser: argparse.ArgumentParser) -> None:
    """``--engine compiled|python|auto``: the stepping loop (None when not given: auto, or
    ``$MBSS_ENGINE``; see harness.cloop)."""
    parser.add_argument("--engine", choices=("compiled", "python", "auto"),
                        help="the stepping loop: compiled (C) or python, the same trace bit "
                             "for bit (default: auto, compiled where neither FMU runs Python; "
                             "or $MBSS_ENGINE)")


def loop_args(parser: argparse.ArgumentParser) -> None:
    """``--fmi-version`` and ``--engine`` (mbss run, mbss check)."""
    fmi_version_arg(parser)
    engine_arg(parser)


def design_arg(parser: argparse.ArgumentParser) -> None:
    """``--design keep_gap|keep_voltage``: design on the plant (:mod:`harness.design_point`)."""
    parser.add_argument("--design", choices=("keep_gap", "keep_voltage"),
                        help="design the controller on the plant's model (with --set) at a "
                             "consistent operating point: keep the controller's y_op (keep_gap) "
                             "or its e_op (keep_voltage); both FMUs get plain parameters")


def no_expect_arg(parser: argparse.ArgumentParser) -> None:
    """``--no-expect``: an unmet [expect] does not fail the command (it is still reported)."""
    parser.add_argument("--no-expect", action="store_true",
                        help="do not fail on the scenario's [expect]; the summary still says "
                             "whether it would have been met")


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
