"""``python -m tests.golden [--update] [--fmu-dir DIR] [--edition E ...] [--only NAME ...]``:
compare the built FMUs' modelDescription.xml with the golden files (exit 1 on a difference,
each explained), or rewrite the golden files from them (``--update``; review with git diff)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.fmus import resolve_fmu_dir
from harness.registry import FMU_NAMES
from tests.golden import (
    EDITIONS,
    GOLDEN_DIR,
    canonical,
    compare,
    fmu_file,
    golden_file,
    model_description,
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.golden", description=__doc__)
    parser.add_argument("--update", action="store_true",
                        help="rewrite the golden files from the built FMUs")
    parser.add_argument("--fmu-dir", help="the FMU folder (default: the harness's lookup)")
    parser.add_argument("--golden-dir", default=str(GOLDEN_DIR), help=argparse.SUPPRESS)
    parser.add_argument("--edition", action="append", choices=list(EDITIONS),
                        help="only these editions (repeatable; default: every one)")
    parser.add_argument("--only", action="append", choices=list(FMU_NAMES), metavar="NAME",
                        help="only these FMUs (repeatable; default: every one)")
    args = parser.parse_args(argv)
    fmu_dir = Path(args.fmu_dir) if args.fmu_dir else resolve_fmu_dir(None)
    missing, differ, written = [], 0, 0
    for edition in args.edition or EDITIONS:
        for name in args.only or FMU_NAMES:
            fmu = fmu_file(fmu_dir, edition, name)
            if not fmu.is_file():
                missing.append(str(fmu))
                continue
            if args.update:
                written += _write(golden_file(edition, name, Path(args.golden_dir)), fmu)
            elif (problem := compare(fmu, edition, name, golden_dir=Path(args.golden_dir),
                                     fmu_dir=fmu_dir)):
                differ += 1
                print(problem, end="\n\n")
    for path in missing:
        print(f"python -m tests.golden: no FMU {path} (mbss build --dest {fmu_dir})",
              file=sys.stderr)
    if args.update:
        print(f"{written} golden file(s) rewritten in {args.golden_dir}; review: git diff")
    else:
        print(f"{differ} modelDescription(s) differ from their golden files")
    return 1 if differ or missing else 0


def _write(path: Path, fmu: Path) -> int:
    text = canonical(model_description(fmu))
    if path.is_file() and path.read_text(encoding="utf-8") == text:
        return 0
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return 1


if __name__ == "__main__":
    sys.exit(main())
