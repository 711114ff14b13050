"""What reaches the user of a host whose FMI logger cannot carry an MBSS FMU's error.

pythonfmu 0.7.0 (the FMI 2 editions) forwards a message to the host's ``fmi2CallbackLogger``
only while debug logging is on (``loggingOn`` of ``fmi2Instantiate``, or
``fmi2SetDebugLogging``) and its category is one of those enabled; otherwise the message is
dropped, errors included, and pythonfmu cannot return ``fmi2Error`` either (see
:mod:`mbss_fmi_states`).  pythonfmu3 0.3.4 (the FMI 3 editions) forwards every message whatever
``loggingOn`` says, which FMI 3.0 forbids (section 2.3.1: no ``logMessage`` with logging off);
a message sent as *debug* is forwarded only with logging on, so the FMI 3 front end sends all of
them so (the filter on our side).  Either way, with logging off a user of a default host (``fmpy
simulate``, ``fmusim``) would see nothing of a design error.

:class:`HostLog` closes that gap: for a message of status error or fatal that the host's logger
will not receive, it writes one line to the process's standard error::

    MaglevStateFeedback (instance 'ctrl', FMI 2): error: exitInitializationMode: p1: pole ...

once per error (a key per error: the refusals that follow from the error state repeat the
first cause and are not printed again).  ``MBSS_FMU_STDERR=0`` (or ``false``, ``no``, ``off``)
in the environment turns it off for hosts that want silence; with logging on nothing is printed
twice.

Whether the host's logger is on is read from the wrapper's C++ logger object, whose address
both packages pass to the slave as the ``logger`` keyword.  The layouts are those of the pinned
packages (pythonfmu 0.7.0's ``PyLogger``: vtable, ``debugLogging_``, instance name,
``categories_``; pythonfmu3 0.3.4's ``cppfmu::Logger`` inside its ``Component``: a
``shared_ptr<Settings>`` held twice), and each is checked before it is trusted (the vtable lies
in the FMU's own binary; the two ``shared_ptr`` copies agree).  Memory is read through
``/proc/self/mem``, which answers an unmapped address with an error instead of a crash.  When
the check fails (another platform, another wrapper version) the state is unknown and the line
is printed: an error shown twice is better than one shown never.  A slave made in-process
without a wrapper (no ``logger`` address: tests, the harness's in-process use) has no host
logger to stand in for and prints nothing.
"""

from __future__ import annotations

import os
import struct
import sys

__all__ = ["ENV", "HostLog", "enabled", "read_memory"]

#: The environment variable that turns the standard-error lines off ("0", "false", "no", "off").
ENV = "MBSS_FMU_STDERR"
_OFF = {"0", "false", "no", "off"}
_ERROR = 3  # fmi2Error / fmi3Error: the lowest status printed
_STATUS_NAMES = {3: "error", 4: "fatal"}


def enabled() -> bool:
    """True unless ``MBSS_FMU_STDERR`` says off (read at each message: a host may change it)."""
    return os.environ.get(ENV, "1").strip().lower() not in _OFF


def read_memory(address: int, size: int) -> bytes | None:
    """``size`` bytes of this process at ``address``, or None where they cannot be read."""
    if not address or address < 0:
        return None
    try:
        fd = os.open("/proc/self/mem", os.O_RDONLY)
    except OSError:
        return None
    try:
        data = os.pread(fd, size, address)
    except (OSError, OverflowError, ValueError):
        return None
    finally:
        os.close(fd)
    return data if len(data) == size else None


def _words(address: int, count: int) -> tuple[int, ...] | None:
    data = read_memory(address, 8 * count)
    return None if data is None else struct.unpack(f"<{count}Q", data)


def _mapped_file(address: int) -> str | None:
    """The file mapped at ``address`` in this process (``/proc/self/maps``), or None."""
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                fields = line.split()
                low, high = (int(x, 16) for x in fields[0].split("-"))
                if low <= address < high:
                    return fields[5] if len(fields) > 5 else None
    except (OSError, ValueError, IndexError):
        return None
    return None


def _string(address: int) -> str | None:
    """A libstdc++ ``std::string`` at ``address`` (data pointer, then length)."""
    words = _words(address, 2)
    if words is None or words[1] > 4096:
        return None
    data = read_memory(words[0], words[1]) if words[1] else b""
    return None if data is None else data.decode("utf-8", "replace")


def _strings(begin: int, end: int) -> list[str] | None:
    """The ``std::vector<std::string>`` ``[begin, end)`` (32 bytes an element)."""
    if end < begin or (end - begin) % 32 or end - begin > 32 * 64:
        return None
    out = []
    for address in range(begin, end, 32):
        text = _string(address)
        if text is None:
            return None
        out.append(text)
    return out


def _fmi2_state(address: int, library: str | None) -> tuple[bool, list[str]] | None:
    """pythonfmu 0.7.0's ``PyLogger``: (debug logging on, categories), or None if unsure."""
    words = _words(address, 8)
    if words is None or library is None:
        return None
    vtable, flag, _name, _length, _buffer, _spare, begin, end = words
    mapped = _mapped_file(vtable)
    if mapped is None or os.path.realpath(mapped) != os.path.realpath(library):
        return None
    categories = _strings(begin, end)
    on = flag & 0xFF  # a bool; the bytes after it are padding
    return None if categories is None or on > 1 else (bool(on), categories)


def _fmi3_state(address: int) -> tuple[bool, list[str]] | None:
    """pythonfmu3 0.3.4's ``cppfmu::Logger`` (after the ``Component``'s own ``shared_ptr`` to
    the same settings): (debug logging on, categories), or None if unsure."""
    words = _words(address - 16, 6)
    if words is None:
        return None
    settings, control, _env, _callback, logger_settings, logger_control = words
    if not settings or (settings, control) != (logger_settings, logger_control):
        return None
    fields = _words(settings, 3)  # bool debugLoggingEnabled; vector<string> loggedCategories
    if fields is None or fields[0] & 0xFF > 1:  # a bool; the bytes after it are padding
        return None
    categories = _strings(fields[1], fields[2])
    return None if categories is None else (bool(fields[0] & 0xFF), categories)


class HostLog:
    """The standard-error stand-in for one instance's FMI logger.

    Parameters
    ----------
    fmi : str
        "fmi2" or "fmi3": which wrapper's logger object ``address`` is.
    address : int or None
        The ``logger`` keyword the wrapper passed to the slave (None: no wrapper, no host).
    model, instance : str
        The model identifier and the instance name the lines name.
    library : str or None
        The FMU's binary (FMI 2: the logger's vtable must lie in it).
    """

    def __init__(self, fmi: str, address, model: str, instance: str, library: str | None):
        self.fmi = fmi
        self.address = address if isinstance(address, int) and address > 0 else None
        self.model = model
        self.instance = instance
        self.library = library
        self.said: set = set()  # the keys of the errors printed

    def carried(self, category: str) -> bool | None:
        """Will the host's logger receive a message of ``category``? None: unknown."""
        if self.address is None or not sys.platform.startswith("linux"):
            return None
        state = (_fmi2_state(self.address, self.library) if self.fmi == "fmi2"
                 else _fmi3_state(self.address))
        if state is None:
            return None
        on, categories = state
        return on and (not categories or category in categories)

    def note(self, message: str, status: int, category: str, key=None) -> bool:
        """Print ``message`` (status ``status``) if the host's logger drops it; once per ``key``
        (default: the message).  Returns True when a line was written.  Never raises."""
        try:
            if int(status) < _ERROR or self.address is None or not enabled():
                return False
            key = message if key is None else key
            if key in self.said or self.carried(category):
                return False
            self.said.add(key)
            return _write(self.line(message, int(status)))
        except Exception:  # noqa: BLE001 - it runs inside an FMU callback: nothing may escape
            return False

    def line(self, message: str, status: int) -> str:
        """The line written for ``message``: the FMU, the instance, the status, the reason."""
        text = " ".join(str(message).split())  # one line, whatever the message holds
        return (f"{self.model} (instance {self.instance!r}, FMI {self.fmi[-1]}): "
                f"{_STATUS_NAMES.get(status, 'error')}: {text} "
                f"[FMI logging is off; {ENV}=0 hides these lines]\n")


def _write(line: str) -> bool:
    stream = sys.stderr
    try:
        if stream is not None:
            stream.write(line)
            stream.flush()
            return True
    except Exception:  # noqa: BLE001 - a closed or replaced stream: the file descriptor
        pass
    try:
        os.write(2, line.encode("utf-8", "replace"))
        return True
    except OSError:
        return False
