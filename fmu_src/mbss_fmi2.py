"""The FMI 2.0 front end of the MBSS FMUs, on pythonfmu 0.7.0.

The FMI 2.0 edition of an FMU is its model behind :class:`Fmi2Slave`; the build writes that
script (``resources/<Name>_fmi2.py``) and in-process :func:`edition` makes the same class::

    import MaglevPlant as model
    from mbss_fmi2 import Fmi2Slave

    class MaglevPlant(model.MaglevPlant, Fmi2Slave):
        ...

The front end only maps FMI 2 onto the model (:mod:`mbss_fmu_base`): the variables of the table
become pythonfmu ``Real``/``Boolean`` variables, ``fmi2Get/SetReal`` and ``fmi2Get/SetBoolean``
are the model's guarded reads and writes, and a log status becomes an ``Fmi2Status``.  pythonfmu
forwards a message only while debug logging is on: an error it drops is written to standard
error instead (:mod:`mbss_host_log`).
pythonfmu 0.7.0 finds the model class both at build time and in its native loader as the class of
the script whose ``__mro__`` holds pythonfmu's ``Fmi2Slave`` and is the longest.
"""

from __future__ import annotations

from mbss_fmi_states import Status
from mbss_fmu_base import DEFAULT_EXPERIMENT, MbssModel, Var, description_attributes
from mbss_fmu_base import edition as _edition
from pythonfmu import Boolean, DefaultExperiment, Real
from pythonfmu import Fmi2Slave as _PythonFmuSlave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

__all__ = ["Fmi2Slave", "edition"]


class Fmi2Slave(_PythonFmuSlave):
    """pythonfmu's ``Fmi2Slave`` answering with the MBSS model before it in the MRO."""

    FMI = "fmi2"
    SETUP_CALL = "fmi2SetupExperiment"
    TYPE_NAMES = {"Real": "Real", "Boolean": "Boolean"}
    EXTRA_VARIABLES: tuple[Var, ...] = ()
    DISCARDED = False  # pythonfmu: fmi2Discard (and fmi2Terminated = true)
    # pythonfmu writes it to the modelDescription (a class attribute, as it reads it)
    default_experiment = DefaultExperiment(**DEFAULT_EXPERIMENT)

    # the model's guarded reads and writes are the FMI 2 calls themselves (no extra call)
    get_real = MbssModel.read_real
    set_real = MbssModel.write_real
    get_boolean = MbssModel.read_boolean
    set_boolean = MbssModel.write_boolean

    PER_STEP_CALLS = ("get_real", "set_real", "get_boolean", "do_step")  # MbssModel hoists them

    def register_table_variable(self, var: Var, getter, setter):
        """Register ``var`` with pythonfmu; returns the getter it keeps."""
        variability, initial = description_attributes(var)
        cls = Boolean if var.kind == "Boolean" else Real
        sv = cls(var.name, causality=Fmi2Causality[var.causality],
                 variability=Fmi2Variability[variability],
                 initial=None if initial is None else Fmi2Initial[initial],
                 description=var.description, getter=getter, setter=setter)
        self.register_variable(sv)
        return sv.getter

    def log(self, msg: str, status=Status.ok, category=None, debug=None, *, key=None):
        """pythonfmu's log with the status as an ``Fmi2Status``; an error the host's logger
        drops goes to standard error (:mod:`mbss_host_log`, once per ``key``)."""
        super().log(msg, Fmi2Status(int(status)), category)
        self.note_on_stderr(msg, status, key)


def edition(model: type) -> type:
    """The FMI 2.0 slave class of the model class ``model`` (as its FMU script defines it)."""
    return _edition(model, Fmi2Slave)
