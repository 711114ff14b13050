"""Argument types and shared options of the ``mbss`` subcommands (:mod:`harness.commands`).

Each type turns one command-line word into a value or raises ``argparse.ArgumentTypeError``
(the parser makes that one ``mbss: error: ...`` line, exit code 2).
"""

from __future__ import annotations

import argparse

__all__ = ["design_arg", "fmi_version_arg", "no_expect_arg", "positive_float", "positive_int"]


def fmi_version_arg(parser: argparse.ArgumentParser) -> None:
    """``--fmi-version N``: the FMI edition of the FMUs to run, over the scenario's
    ``fmi_version`` (None when not given; 2 or 3 is checked with the scenario's settings)."""
    parser.add_argument("--fmi-version", type=int, metavar="N",
                        help="run the FMUs' FMI 2.0 (2) or FMI 3.0 (3: FMU folder/fmi3/) "
                             "editions (default: the scenario's fmi_version, else 2)")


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
