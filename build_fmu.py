"""Build the MBSS FMUs from their sources in fmu_src/: the repository's entry point.

    python build_fmu.py [--dest DIR] [--only NAME ...] [--markdown]

is ``mbss build`` with the same arguments (the code is :mod:`harness.build`): every FMU of the
registry (:mod:`harness.registry`) into the FMU folder (``$MBSS_FMU_DIR``, else ``dist/``),
completed and validated; ``--markdown`` prints the FMUs' variable tables (Markdown) instead.
"""

from __future__ import annotations

import sys

from harness.build import build_all, markdown_tables
from harness.cli import main as mbss

__all__ = ["build_all", "main", "markdown_tables"]


def main(argv: list[str] | None = None) -> int:
    """Run ``mbss build`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    return mbss(["build", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
