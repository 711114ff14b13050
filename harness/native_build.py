"""Build the native (C) editions of the FMUs: ``mbss build --edition native``.

Each FMU of the registry with a model file ``fmu_src/native/models/<Name>.c`` is built in
both FMI versions into ``<dest>/native/<Name>.fmu`` (FMI 2.0) and
``<dest>/native/fmi3/<Name>.fmu`` (FMI 3.0) (:data:`NATIVE_FOLDERS`):

1. its sources (:func:`harness.native_sources.source_files`, with the generated
   ``<Name>_vars.h`` and ``mbss_fmu.h``) are written flat into a private folder, the very
   folder that becomes the archive's ``sources/``, so the binary is compiled from what the
   archive ships and nothing else;
2. the system C compiler (``$CC``, else ``cc``, ``gcc``, ``clang``: :func:`find_compiler`)
   compiles them with :data:`CFLAGS` (C99, ``-fvisibility=hidden``: only the fmi2/fmi3
   functions are exported) into one shared library, linked with libm only;
3. the archive gets ``modelDescription.xml`` (:func:`harness.native_sources.model_description`:
   the pythonfmu edition's variables), ``binaries/linux64`` (FMI 2) or ``binaries/x86_64-linux``
   (FMI 3), ``sources/`` (+ FMI 3's ``buildDescription.xml``) and ``documentation/index.html``,
   and is checked with ``fmpy.validation.validate_fmu``.
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterable
from pathlib import Path

from .errors import FMUBuildError
from .native_sources import (
    build_description,
    documentation,
    generated_sources,
    instantiation_token,
    model_description,
    native_names,
    no_native_line,
    source_files,
)
from .registry import FMU_SOURCES

__all__ = ["CFLAGS", "NATIVE_FOLDERS", "build_native", "build_native_one", "compile_sources",
           "find_compiler", "no_compiler_line", "platform_folder"]

#: FMI version -> the folder of its native FMUs under the FMU folder.
NATIVE_FOLDERS = {2: "native", 3: "native/fmi3"}
#: The compiler flags of every native binary (``-shared`` and the output come after).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-fvisibility=hidden")


def find_compiler() -> str | None:
    """The C compiler: ``$CC`` if set (None if it is not found), else the first of cc, gcc,
    clang on PATH, else None."""
    given = os.environ.get("CC")
    if given:
        return shutil.which(given)
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return found
    return None


def no_compiler_line() -> str:
    """The one line the build prints when there is no C compiler."""
    return ("mbss build: no C compiler found ($CC, cc, gcc, clang): the native editions are "
            "not built; the pythonfmu editions are")


def platform_folder(version: int) -> str:
    """``binaries/<folder>`` of this platform: FMI 2 ``linux64``, FMI 3 ``x86_64-linux``."""
    machine = platform.machine().lower()
    system = {"linux": "linux", "darwin": "darwin", "win32": "windows"}.get(sys.platform,
                                                                           sys.platform)
    arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    if version == 2:
        two = {"linux": "linux", "darwin": "darwin", "windows": "win"}[system]
        return f"{two}64" if arch in ("x86_64", "aarch64") else f"{two}32"
    return f"{arch}-{system}"


def _suffix() -> str:
    return {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")


def compile_sources(folder: Path, output: Path, *, compiler: str | None = None,
                    extra_flags: Iterable[str] = (), optimise: bool = True) -> Path:
    """Compile every ``*.c`` of ``folder`` (includes from it alone) into the shared library
    ``output``; FMUBuildError with the compiler's message if it fails."""
    cc = compiler or find_compiler()
    if cc is None:
        raise FMUBuildError(no_compiler_line())
    flags = [f for f in CFLAGS if optimise or f != "-O2"]
    sources = sorted(str(p) for p in folder.glob("*.c"))
    command = [cc, *flags, *extra_flags, f"-I{folder}", "-shared", "-o", str(output),
               *sources, "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise FMUBuildError(f"{output.stem}: {Path(cc).name} failed (exit {done.returncode}):"
                            f" {(done.stderr or done.stdout).strip()[-3000:]}")
    return output


def write_sources(name: str, version: int, folder: Path, token: str) -> None:
    """The archive's ``sources/`` of ``name``'s FMI ``version`` edition, written into
    ``folder``."""
    generated = generated_sources(FMU_SOURCES[name], token)
    for file, path in source_files(name, version).items():
        target = folder / file
        if path is None:
            target.write_text(generated[file])
        else:
            shutil.copyfile(path, target)
    if version == 3:
        (folder / "buildDescription.xml").write_bytes(build_description(name))


def build_native_one(name: str, version: int, dest: Path, *, compiler: str | None = None,
                     extra_flags: Iterable[str] = ()) -> Path:
    """Build the native FMI ``version`` edition of FMU ``name`` into ``dest/<name>.fmu``."""
    source = FMU_SOURCES[name]
    token = instantiation_token(name)
    xml = model_description(source, version, token)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mbss_native_") as tmp:
        sources = Path(tmp) / "sources"
        sources.mkdir()
        write_sources(name, version, sources, token)
        binary = compile_sources(sources, Path(tmp) / f"{name}{_suffix()}", compiler=compiler,
                                 extra_flags=extra_flags)
        path = dest / f"{name}.fmu"
        part = path.with_suffix(".fmu.tmp")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", xml)
            fmu.write(binary, f"binaries/{platform_folder(version)}/{binary.name}")
            for file in sorted(sources.iterdir()):
                fmu.write(file, f"sources/{file.name}")
            fmu.writestr("documentation/index.html", documentation(source, version, xml))
        os.replace(part, path)
    return path


def build_native(dest: str | Path, only: Iterable[str] | None = None, *,
                 fmi_versions: Iterable[int] = (2, 3), validate: bool = True,
                 log: Callable[[str], None] | None = None,
                 compiler: str | None = None) -> dict[int, dict[str, Path]]:
    """Build (and validate) the native editions into ``dest/native/`` and
    ``dest/native/fmi3/``; returns ``{FMI version: {name: path}}``.

    ``only`` names FMUs of the registry (default: all); one that declares no native model
    (NATIVE_MODEL = None) is skipped with a note through ``log``. FMUBuildError for a name
    outside the registry, a missing compiler, a failed compile or a failed validation (the
    message names the FMU).
    """
    names = list(FMU_SOURCES) if only is None else list(only)
    unknown = [n for n in names if n not in FMU_SOURCES]
    if unknown:
        raise FMUBuildError(f"{unknown[0]}: no such FMU; expected one of "
                            f"{', '.join(FMU_SOURCES)}")
    for name in (n for n in names if n not in native_names()):
        if log is not None:
            log(no_native_line(name) + ": skipped")
    names = [n for n in names if n in native_names()]
    built: dict[int, dict[str, Path]] = {}
    for version in sorted(set(fmi_versions)):
        folder = Path(dest) / NATIVE_FOLDERS[version]
        built[version] = {}
        for name in names:
            path = built[version][name] = build_native_one(name, version, folder,
                                                           compiler=compiler)
            if validate:
                _validate(name, path)
            if log is not None:
                log(f"{name} (native, FMI {version}.0): {path}"
                    + (" (validate_fmu: no problems)" if validate else ""))
    return built


def _validate(name: str, path: Path) -> None:
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(path))
    if problems:
        raise FMUBuildError(f"{name} (native): validate_fmu reports {problems}")
