"""``mbss build``: the pythonfmu editions (:mod:`harness.build`) and the native C editions
(:mod:`harness.native_build`) of the registry's FMUs, into the FMU folder.

``--edition all`` (the default, also ``python build_fmu.py``) builds the pythonfmu editions and,
when a C compiler is found, the native ones and the compiled loop (:mod:`harness.cloop`);
without a compiler it says so in one line and builds the pythonfmu editions as before.
``--edition native`` needs the compiler (a usage error without one); ``--edition python``
builds what the build always built.
"""

from __future__ import annotations

from .fmus import FMU_DIR_LOOKUP, resolve_fmu_dir
from .paths import output_dir

__all__ = ["add_arguments", "build_requested", "handle"]


def add_arguments(parser) -> None:
    from .registry import FMU_NAMES

    parser.add_argument("--dest", metavar="DIR",
                        help=f"folder for the .fmu files (default: {FMU_DIR_LOOKUP})")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=FMU_NAMES,
                        help="build only these FMUs")
    parser.add_argument("--markdown", action="store_true",
                        help="print the FMUs' variable tables (Markdown) and exit (builds nothing)")
    parser.add_argument("--fmi-version", choices=("2", "3", "both"), default="both",
                        help="the FMI versions to build: FMI 2 (DIR/<Name>.fmu), FMI 3 "
                             "(DIR/fmi3/<Name>.fmu) or both (the default)")
    parser.add_argument("--edition", choices=("python", "native", "all"), default="all",
                        help="the editions to build: pythonfmu (python), the native C ones "
                             "(native: DIR/native/<Name>.fmu, DIR/native/fmi3/<Name>.fmu) or "
                             "all (the default; native only when a C compiler is found)")


def build_requested(dest, only=None, *, fmi_versions=(2, 3), edition: str = "all",
                    log=print) -> dict[str, dict[int, dict]]:
    """Build ``edition`` ("python", "native", "all") of the FMUs ``only`` (default: all) in
    ``fmi_versions`` into ``dest``; returns ``{edition: {FMI version: {name: path}}}``.

    Raises FMUBuildError for a failed build, UsageError for ``native`` without a compiler.
    """
    from .build import build_compiled_loop, build_editions
    from .errors import UsageError
    from .native_build import build_native, find_compiler, no_compiler_line

    built = {}
    if edition in ("python", "all"):
        built["python"] = build_editions(dest, only, log=log, fmi_versions=fmi_versions)
    if edition in ("native", "all"):
        if find_compiler() is None:
            if edition == "native":
                raise UsageError(no_compiler_line().replace("mbss build: ", "mbss build "
                                                            "--edition native: "))
            log(no_compiler_line())
        else:
            built["native"] = build_native(dest, only, fmi_versions=fmi_versions, log=log)
            build_compiled_loop(dest, log)  # the loop that runs native pairs, beside them
    return built


def handle(args) -> int:
    from .build import markdown_tables

    if args.markdown:
        print(markdown_tables())
        return 0
    versions = (2, 3) if args.fmi_version == "both" else (int(args.fmi_version),)
    if args.dest is not None:  # a file there: refused before anything is built
        output_dir(args.dest, "--dest")
    dest = resolve_fmu_dir(args.dest)
    build_requested(dest, args.only, fmi_versions=versions,
                    edition=args.edition)
    return 0
