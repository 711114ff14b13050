"""The words of :mod:`harness.check`: its table, and the commands its hints print.

Every command a hint prints works when pasted into a shell in the folder the check ran from: the
scenario is named as it was given (a ``.toml`` path of one's own, or a shipped name), each
argument is quoted for a POSIX shell where needed, and folders are the real ones (a new one,
``refs-set``, for a reference with overrides, so that no reference of one's own is replaced).
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping
from pathlib import Path

from .layers import REFERENCE, format_overrides

__all__ = ["OVERRIDES_DIR", "check_command", "format_table", "generate_command",
           "pair_of_commands", "regenerate", "scenario_argument"]

#: Where the hint for a run with overrides puts the reference it makes.
OVERRIDES_DIR = "refs-set"


def scenario_argument(name: str, path: Path | str | None) -> str:
    """How a command names the scenario: its file as given for one of one's own, its name for
    a shipped one (``reference.generate`` and ``mbss`` read both)."""
    from .scenario import SCENARIO_DIR

    if path is None or Path(path).resolve().parent == SCENARIO_DIR.resolve():
        return name
    return str(path)


def _sets(overrides: Mapping[str, object] | None) -> list[str]:
    args = []
    for key, value in sorted((overrides or {}).items()):
        args += ["--set", format_overrides({key: value})]
    return args


def _join(args: list[str]) -> str:
    return " ".join(shlex.quote(str(a)) for a in args)


def generate_command(scenario: str, *, out: Path | str | None = None,
                     overrides: Mapping[str, object] | None = None) -> str:
    """``python -m reference.generate SCENARIO [--set ROLE.NAME=VALUE ...] [--out DIR]``
    (no ``--out``: the package's folder)."""
    args = ["python", "-m", f"{REFERENCE}.generate", scenario, *_sets(overrides)]
    return _join(args + ([] if out is None else ["--out", str(out)]))


def check_command(scenario: str, *, references: Path | str | None = None,
                  overrides: Mapping[str, object] | None = None) -> str:
    """``mbss check SCENARIO [--set ...] [--references DIR]``."""
    args = ["mbss", "check", scenario, *_sets(overrides)]
    return _join(args + ([] if references is None else ["--references", str(references)]))


def pair_of_commands(scenario: str, *, out: Path | str | None,
                     overrides: Mapping[str, object] | None = None) -> str:
    """The two commands that make a reference and check against it, each in backquotes."""
    return (f"`{generate_command(scenario, out=out, overrides=overrides)}` then "
            f"`{check_command(scenario, references=out, overrides=overrides)}`")


def regenerate(name: str, ref_dir: Path | str | None, source: Path | str | None = None,
               overrides: Mapping[str, object] | None = None) -> str:
    """The command that (re)makes a scenario's reference in ``ref_dir`` (None: the package's
    folder), in backquotes."""
    from .layers import REFERENCE_DIR

    package = ref_dir is None or Path(ref_dir).resolve() == REFERENCE_DIR.resolve()
    out = (OVERRIDES_DIR if overrides else None) if package else ref_dir
    command = generate_command(scenario_argument(name, source), overrides=overrides, out=out)
    return f"`{command}`"


def format_table(checks) -> str:
    """A plain-text table: scenario, signal, max abs error, max rel error, tolerance,
    outliers, verdict; under every failed signal one indented line per check it failed (the
    first and the worst outlier: time, values, what was allowed)."""
    w = max([len("scenario")] + [len(c.scenario) for c in checks])
    head = (f"{'scenario':<{w}} {'signal':<7} {'max abs err':>12} {'max rel err':>12} "
            f"{'tol (abs)':>10} {'outliers':>8}  result")
    lines = [head, "-" * len(head)]
    for c in checks:
        for s in c.signals:
            lines.append(f"{c.scenario:<{w}} {s.signal:<7} {s.max_abs:>12.3e} {s.max_rel:>12.3e} "
                         f"{s.tol:>10.2e} {s.band_outliers:>8d}  "
                         f"{'PASS' if s.passed else 'FAIL'}")
            lines.extend(f"    {line}" for line in s.failures)
        for p in c.problems:
            lines.append(f"{c.scenario:<{w}} {'-':<7} {'':>12} {'':>12} {'':>10} {'':>8}  "
                         f"FAIL: {p}")
    n_pass = sum(c.passed for c in checks)
    lines.append(f"{n_pass} passed, {len(checks) - n_pass} failed")
    return "\n".join(lines)
