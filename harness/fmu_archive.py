"""An FMU file checked before anything of it is read or extracted.

An ``.fmu`` is a zip archive.  Before its model description is read or it is extracted,
:func:`check_fmu_archive` refuses, with :class:`~harness.errors.FMUFileError`, a file that is

* missing, not a zip archive, or truncated (no central directory, or a member whose CRC fails);
* holding a member that would land outside the folder it is extracted to: an absolute path, a
  drive letter, a backslash, or a ``..`` component (fmpy's own check misses ``..``);
* holding a symbolic link or any other entry that is not a plain file or folder (zip tools
  create links from the Unix mode in a member's external attributes);
* without a ``modelDescription.xml`` at its top;
* larger, unpacked, than :data:`MAX_UNPACKED` bytes in all (``$MBSS_MAX_FMU_UNPACKED``), by
  the sizes its members declare: refused before anything is decompressed (a member whose data
  is longer than it declares fails its CRC check, so no size a header understates gets through).

:func:`read_model_description` and :func:`extract_fmu` check first (a model description that
is not well-formed XML or not a valid FMI one is refused too); :func:`check_binary` refuses, before
anything is loaded, an FMU without a library for this platform or whose library is not one (not
ELF on Linux, say); extraction goes into a
private temporary folder (mode 0700) under :func:`temp_root`, the one folder of the whole
process tree: the process that makes it removes it at exit, with what its worker processes
extracted there too (they inherit it, and leave through ``os._exit`` without cleaning up).
The check of one file version (path, size, modification time) is done once per process.
"""

from __future__ import annotations

import atexit
import os
import shutil
import stat
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from .errors import FMUFileError, FMUNotFoundError
from .limits import limit

__all__ = ["MAX_UNPACKED", "check_binary", "check_fmu_archive", "extract_fmu",
           "read_model_description", "temp_root"]

#: Bytes an FMU may take unpacked (ours take about 1 MB); ``$MBSS_MAX_FMU_UNPACKED`` changes it.
MAX_UNPACKED = 1 << 30
_TEMP_ROOT = "MBSS_TEMP_ROOT"

_CHECKED: set[tuple] = set()


def _version(path: Path) -> tuple:
    st = path.stat()
    return str(path.resolve()), st.st_mtime_ns, st.st_size


def check_fmu_archive(path: str | Path) -> Path:
    """Raise :class:`FMUFileError` unless ``path`` is a well-formed, safe FMU archive.

    Returns the path.  Nothing is extracted; every member is read once (its CRC is checked).
    """
    path = Path(path)
    if not path.is_file():
        if path.exists():  # a folder, a FIFO, a device: named, never opened
            raise FMUFileError(f"{path}: is not a regular file; expected an FMU (a zip archive)")
        raise FMUNotFoundError(f"{path}: no such FMU file")
    key = _version(path)
    if key in _CHECKED:
        return path
    try:
        with zipfile.ZipFile(path) as zf:
            members = zf.infolist()
            problems = [p for info in members if (p := _member_problem(info))]
            problems += _size_problems(members)
            if not problems:
                bad = zf.testzip()
                if bad is not None:
                    problems.append(f"member {bad!r} is corrupt (CRC check failed)")
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        raise FMUFileError(f"{path}: not a valid FMU (a zip archive) - {exc}") from None
    if not problems and "modelDescription.xml" not in {m.filename for m in members}:
        problems.append("no modelDescription.xml at the top of the archive")
    if problems:
        raise FMUFileError(f"{path}: refused, nothing extracted: {problems[0]}"
                           + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""))
    _CHECKED.add(key)
    return path


def _member_problem(info: zipfile.ZipInfo) -> str:
    """What makes one member unsafe to extract, or ``""``."""
    name = info.filename
    parts = PurePosixPath(name).parts
    if name.startswith("/") or "\\" in name or (parts and ":" in parts[0]):
        return f"member {name!r} has an absolute path, a drive or a backslash"
    if ".." in parts:
        return f"member {name!r} would be extracted outside the FMU's folder"
    kind = stat.S_IFMT(info.external_attr >> 16)  # 0: no Unix file type recorded, a plain file
    if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        return f"member {name!r} is a link or a special file, not a plain file"
    return ""


def _size_problems(members: list[zipfile.ZipInfo]) -> list[str]:
    most = limit("MBSS_MAX_FMU_UNPACKED", MAX_UNPACKED)
    total = sum(m.file_size for m in members)
    if total <= most:
        return []
    return [f"it unpacks to {total:,} bytes, more than the limit of {most:,} "
            "(MBSS_MAX_FMU_UNPACKED=N raises it)"]


def read_model_description(path: str | Path):
    """fmpy's model description of the checked FMU file ``path``.

    Raises :class:`FMUFileError` for a ``modelDescription.xml`` that does not parse (malformed
    XML; entities are not resolved) or is not a valid FMI model description.
    """
    from fmpy import read_model_description as fmpy_read

    checked = check_fmu_archive(path)
    try:
        return fmpy_read(str(checked))
    except Exception as exc:  # noqa: BLE001 - lxml, fmpy's schema check, a missing attribute
        what = " ".join(str(exc).split())[:300] or type(exc).__name__
        raise FMUFileError(f"{path}: its modelDescription.xml is not a valid FMI model "
                           f"description ({type(exc).__name__}: {what})") from None


#: The first bytes of a shared library of each operating system (ELF; Mach-O thin and fat; PE).
_LIBRARY_MAGIC = {"linux": (b"\x7fELF",), "darwin": (b"\xcf\xfa\xed\xfe", b"\xce\xfa\xed\xfe",
                                                 b"\xca\xfe\xba\xbe"), "win32": (b"MZ",)}


def check_binary(path: str | Path, md) -> str:
    """Raise :class:`FMUFileError` unless the FMU ``path`` (model description ``md``) holds a
    shared library for this platform that starts as one of this operating system does.

    Returns the member's name. Nothing is extracted or loaded: a library that passes can still
    fail to load (a missing dependency), which :class:`harness.instance.Instance` reports.
    """
    import sys

    import fmpy

    version = str(md.fmiVersion)
    folder = fmpy.platform_tuple if version.startswith("3.") else fmpy.platform
    identifier = (md.coSimulation or md.modelExchange).modelIdentifier
    member = f"binaries/{folder}/{identifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(check_fmu_archive(path)) as zf:
        names = zf.namelist()
        if member not in names:
            built = sorted({n.split("/")[1] for n in names
                            if n.startswith("binaries/") and n.count("/") >= 2})
            raise FMUFileError(f"{path}: no binary for this platform ({member}); the FMU has "
                               f"binaries for: {', '.join(built) or 'none'}")
        with zf.open(member) as f:
            head = f.read(64)
        size = zf.getinfo(member).file_size
    magic = next((m for key, m in _LIBRARY_MAGIC.items() if sys.platform.startswith(key)), ())
    if magic and not head.startswith(magic):
        raise FMUFileError(f"{path}: {member} is not a shared library of this system (its first "
                           f"bytes are {head[:4]!r}, expected {magic[0]!r})")
    if head.startswith(b"\x7fELF") and (why := _elf_problem(head, size)):
        raise FMUFileError(f"{path}: {member} is not a shared library this process can load "
                           f"({why})")
    return member


def _elf_problem(head: bytes, size: int) -> str:
    """What makes an ELF file unloadable here, from its 64-byte header, or ``""``: the wrong
    word size or byte order, not a shared object, or a file shorter than its section table."""
    import struct

    bits = 64 if struct.calcsize("P") == 8 else 32
    if len(head) < 64 or head[4] != (2 if bits == 64 else 1) or head[5] != 1:
        return f"not a little-endian {bits}-bit ELF file"
    e_type = struct.unpack_from("<H", head, 16)[0]
    if e_type != 3:  # ET_DYN
        return f"ELF type {e_type}, not a shared object (3)"
    if bits == 64:
        shoff, = struct.unpack_from("<Q", head, 0x28)
        shentsize, shnum = struct.unpack_from("<HH", head, 0x3A)
        if shoff + shentsize * shnum > size:
            return f"truncated: {size:,} bytes, its section table ends at byte " \
                   f"{shoff + shentsize * shnum:,}"
    return ""


def temp_root() -> str:
    """The temporary folder of this process tree (made on first use, removed at exit by the
    process that made it); worker processes started after the first call inherit it."""
    root = os.environ.get(_TEMP_ROOT)
    if root and os.path.isdir(root):
        return root
    root = tempfile.mkdtemp(prefix="mbss-")  # mode 0700: this user's only
    os.environ[_TEMP_ROOT] = root
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    return root


def extract_fmu(path: str | Path) -> str:
    """Extract the checked FMU into a new private folder under :func:`temp_root`."""
    from fmpy import extract

    folder = tempfile.mkdtemp(prefix="fmu-", dir=temp_root())
    return str(extract(str(check_fmu_archive(path)), unzipdir=folder))
