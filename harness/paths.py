"""Files the user names, checked before they are read or written.

Input files (scenarios, sweep specs): :func:`input_kind` says what a path that exists but is not
a regular file is (a folder, a FIFO, a device, a socket), so that it is refused by name and never
read: a FIFO would block the command, ``/dev/zero`` would be read forever. :func:`read_toml`
reads a TOML document with every way it can fail turned into one typed error: not UTF-8, larger
than :data:`MAX_TOML_BYTES`, not TOML, or nested deeper than the parser's recursion allows.

Output places (``-o DIR``, ``-o FILE``, ``--dest DIR``, ``--name STEM``): :func:`output_dir`,
:func:`output_file` and :func:`file_stem` refuse, before any work starts, a folder that is a
file, a file that is a folder, and a stem that is a path. :func:`os_error_message` is the one
line for an operating-system error that ends a command (a full disk, a read-only file system,
a permission), for the CLI's last line of defence.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from .errors import OutputError, ScenarioSyntaxError
from .limits import limit

__all__ = ["MAX_TOML_BYTES", "WRITE_ERRNOS", "file_stem", "input_kind", "os_error_message",
           "output_dir", "output_file", "read_toml", "resolve_input", "run_outputs"]

#: Bytes a scenario file or a sweep spec may have (ours have a few kB); ``$MBSS_MAX_TOML_BYTES``.
MAX_TOML_BYTES = 16 << 20

#: errno values of a write that failed for a reason of the place, not of the program.
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO,
                          errno.EACCES, errno.EPERM, errno.ENOTDIR, errno.EISDIR,
                          errno.EEXIST, errno.ENAMETOOLONG, errno.ENXIO})

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def input_kind(path: str | Path) -> str | None:
    """``None`` if ``path`` does not exist, ``""`` for a regular file (or a link to one), else
    what it is (``"a folder"``, ``"a FIFO (named pipe)"``, ``"a character device"``, ...).

    Only ``stat`` is called: a FIFO is not opened, a device not read.
    """
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:  # a permission, a loop of links, a name too long
        return f"unreadable ({exc.strerror or exc})"
    except ValueError as exc:  # a NUL character in the name
        return f"not a usable file name ({exc})"
    if stat.S_ISREG(mode):
        return ""
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def resolve_input(text: str, shipped: Path, what: str, error: type[Exception]) -> Path | None:
    """The file a command-line ``NAME|FILE`` argument means, or ``None`` for an unknown name.

    A regular file at ``text`` wins; then a shipped ``shipped/<text>.toml`` when ``text`` is a
    plain name (even beside a folder of that name); a path that exists but is not a regular
    file (a folder, a FIFO, ``/dev/zero``) or a file path that does not exist raises ``error``
    naming it (``what``: "scenario", "sweep spec"); ``None`` leaves the unknown name to the
    caller, who knows the names to suggest.
    """
    if not text.strip():
        raise error(f"{text!r}: expected the name of a shipped {what} or a .toml file")
    kind = input_kind(text)
    if kind == "":
        return Path(text)
    is_name = not (text.endswith(".toml") or "/" in text or "\\" in text)
    if is_name and (shipped / f"{text}.toml").is_file():
        return shipped / f"{text}.toml"
    if kind:  # named for what it is, never opened
        raise error(f"{text}: is {kind}; expected a {what} file (.toml) or the name of a "
                    f"shipped {what}")
    if not is_name:
        raise error(f"{text}: no such {what} file")
    return None


def read_toml(path: Path, what: str) -> dict:
    """The TOML document in the regular file ``path`` (``what``: "scenario", "sweep spec").

    Raises
    ------
    ScenarioSyntaxError
        Not a regular file, too large, not UTF-8, not TOML, or nested too deeply; the message
        leads with the path (and line, for a syntax error).
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    kind = input_kind(path)
    if kind:
        raise ScenarioSyntaxError(f"{path}: is {kind}; expected a {what} file (TOML text)")
    most = limit("MBSS_MAX_TOML_BYTES", MAX_TOML_BYTES)
    try:
        with open(path, "rb") as f:
            data = f.read(most + 1)
    except OSError as exc:
        raise ScenarioSyntaxError(f"{path}: cannot read the {what} file "
                                  f"({exc.strerror or exc})") from None
    if len(data) > most:
        raise ScenarioSyntaxError(f"{path}: more than {most:,} bytes; expected a {what} file of "
                                  "a few kB (MBSS_MAX_TOML_BYTES=N raises the limit)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:  # TOML is UTF-8
        raise ScenarioSyntaxError(f"{path}: not UTF-8 text ({exc.reason} at byte "
                                  f"{exc.start}); expected a {what} file (TOML is UTF-8)"
                                  ) from None
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise ScenarioSyntaxError(f"{path}: TOML nested too deeply (arrays or tables inside "
                                  f"one another); expected a {what} file") from None


def output_dir(path: str | Path, option: str, *, given: str | Path | None = None) -> Path:
    """``path`` as a folder to write into: refused (:class:`OutputError`) if it, or a folder
    above it, exists and is not a folder (``given``: what the user wrote, if not ``path``).
    Nothing is created."""
    path = Path(path)
    shown = path if given is None else Path(given)
    for place in (path, *path.parents):
        kind = input_kind(place)
        if kind is None:
            continue  # made when the first file is written
        if kind != "a folder":
            what = "a file" if kind == "" else kind
            where = "" if place == shown else f"{place} "
            raise OutputError(f"{option} {shown}: {where}is {what}; expected a folder")
        break
    return path


def output_file(path: str | Path, option: str) -> Path:
    """``path`` as a file to write: refused if it is a folder or another non-file, or if the
    place it is in cannot be a folder. Nothing is created."""
    path = Path(path)
    kind = input_kind(path)
    if kind:
        raise OutputError(f"{option} {path}: is {kind}; expected a file name to write")
    output_dir(path.parent, option, given=path)
    return path


def file_stem(name: str | None, option: str) -> str | None:
    """``name`` as the stem of output files in the output folder: one plain file name."""
    if name is None:
        return None
    if not name.strip() or name in (".", "..") or "/" in name or "\\" in name or "\0" in name:
        raise OutputError(f"{option} {name!r}: expected a file stem (a name without a folder, "
                          "e.g. run2); the folder is -o DIR")
    return name


def run_outputs(folder: str | Path, stem: str | None) -> None:
    """``mbss run -o DIR --name STEM``: refused before the run if DIR is a file (or below one)
    or STEM is a path (:func:`output_dir`, :func:`file_stem`)."""
    output_dir(folder, "-o")
    file_stem(stem, "--name")


def os_error_message(exc: OSError) -> str | None:
    """One line for an operating-system error that ended a command, or ``None`` for one that
    is not about the place written or read (a bug: let it show its traceback)."""
    if exc.errno not in WRITE_ERRNOS:
        return None
    where = exc.filename if exc.filename is not None else "writing the output"
    return f"{where}: {exc.strerror or exc}; the command stopped there"
