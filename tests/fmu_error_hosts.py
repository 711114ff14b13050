"""What the FMU-error tests and the host matrix share: the error kinds, the editions, and how
to run an FMU in ``fmpy simulate`` and in the C host ``fmusim`` as a user would (a subprocess,
logging left off).

``fmusim`` is the Modelica Reference-FMUs' C host; docs/reliability.md says how to build it.
It is found as ``$MBSS_FMUSIM`` or ``fmusim`` on PATH.  A pythonfmu FMU needs, in a host that is
not Python, this interpreter's libpython preloaded and its ``bin`` folder first on PATH
(tests/test_interop_c_host.py).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass, field
from pathlib import Path

#: edition -> (sub-folder of the FMU folder, FMI version)
EDITIONS = {
    "python FMI 2": ("", 2),
    "python FMI 3": ("fmi3", 3),
    "native FMI 2": ("native", 2),
    "native FMI 3": ("native/fmi3", 3),
}


@dataclass(frozen=True)
class ErrorKind:
    """One mistake a user makes: the FMU, the start values that make it, the reason's text."""

    name: str
    fmu: str
    start: dict = field(default_factory=dict)
    reason: str = ""


ERROR_KINDS = (
    ErrorKind("design error", "MaglevStateFeedback", {"p1": "-2", "p2": "-2", "p3": "-2"},
              "pole -2.0 is repeated 3 times but rank(B) = 1"),
    ErrorKind("non-finite input", "MaglevStateFeedback", {"y": "nan"},
              "y: an input must be a finite number"),
    ErrorKind("start below the magnet face", "MaglevPlant", {"y_start": "0.001"},
              "y_start must be >= y_min = 0.005, got 0.001"),
)
STOP = 0.01  # s
STEP = 0.001  # s


def fmu_path(folder: Path, edition: str, fmu: str) -> Path:
    return Path(folder) / EDITIONS[edition][0] / f"{fmu}.fmu"


def libpython() -> Path | None:
    """This interpreter's shared libpython, or None (a static build cannot be preloaded)."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for key in ("INSTSONAME", "LDLIBRARY"):
        name = sysconfig.get_config_var(key) or ""
        path = Path(libdir) / name
        if (name.endswith(".so") or ".so." in name) and path.is_file():
            return path
    return None


def fmusim() -> Path | None:
    """The fmusim executable: ``$MBSS_FMUSIM``, else ``fmusim`` on PATH, else None."""
    given = os.environ.get("MBSS_FMUSIM")
    if given:
        return Path(given) if Path(given).is_file() else None
    found = shutil.which("fmusim")
    return Path(found) if found else None


def host_env(**extra: str) -> dict[str, str]:
    """The environment of a host process: this interpreter's ``bin`` first on PATH, its
    libpython preloaded (pythonfmu FMUs in a host that is not Python), no PYTHONPATH."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONHOME", "PYTHONPATH", "MBSS_FMU_STDERR")}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    lib = libpython()
    if lib is not None:
        env["LD_PRELOAD"] = str(lib)
    env.update(extra)
    return env


def run_fmpy_cli(fmu: Path, start: dict, out: Path, *, debug_logging=False, **env):
    """``fmpy simulate`` in a subprocess: the completed process (text)."""
    args = [sys.executable, "-c", "from fmpy.cli import main; main()", "simulate", str(fmu),
            "--stop-time", str(STOP), "--output-interval", str(STEP), "--output-file", str(out)]
    if debug_logging:
        args.append("--debug-logging")
    if start:
        args.append("--start-values")
        for name, value in start.items():
            args += [name, value]
    base = host_env(**env)
    base.pop("LD_PRELOAD", None)  # a Python host: pythonfmu uses its interpreter
    return subprocess.run(args, env=base, capture_output=True, text=True, timeout=300)


def run_fmusim(exe: Path, fmu: Path, start: dict, out: Path, *, logging_on=False, **env):
    """``fmusim`` (co-simulation) in a subprocess: the completed process (text)."""
    args = [str(exe), "--interface-type", "cs", "--stop-time", str(STOP), "--output-interval",
            str(STEP), "--output-file", str(out)]
    if logging_on:
        args.append("--logging-on")
    for name, value in start.items():
        args += ["--start-value", name, value]
    return subprocess.run([*args, str(fmu)], env=host_env(**env), capture_output=True,
                          text=True, timeout=300)


def csv_rows(path: Path) -> int:
    """The data rows of a CSV written by a host (0: none, or no file)."""
    try:
        lines = [line for line in Path(path).read_text().splitlines() if line.strip()]
    except OSError:
        return 0
    return max(len(lines) - 1, 0)
