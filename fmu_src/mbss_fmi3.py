"""The FMI 3.0 front end of the MBSS FMUs, on pythonfmu3 0.3.4.

The FMI 3.0 edition of an FMU is its model behind :class:`Fmi3Slave`; the build writes that
script (``resources/<Name>_fmi3.py``) and in-process :func:`edition` makes the same class::

    import MaglevPlant as model
    from mbss_fmi3 import Fmi3Slave

    class MaglevPlant(model.MaglevPlant, Fmi3Slave):
        ...

pythonfmu3 finds the class, at build time and in its native loader, by a regular expression on
the script's text: a line ``class <Name>(... Fmi3Slave ...):``; hence this front end's name.
It maps FMI 3 onto the model (:mod:`mbss_fmu_base`): the table's variables become ``Float64``
(with their ``unit``) and ``Boolean`` variables, ``fmi3Get/SetFloat64`` and
``fmi3Get/SetBoolean`` are the model's guarded reads and writes, a log status becomes an
``Fmi3Status``, and a discarded step returns fmi3Discard with ``terminateSimulation`` set.
What FMI 3 adds, and pythonfmu3 needs, is the independent variable ``time`` (after the table's,
so every other value reference is the FMI 2 one): it reads the end of the last communication
step.  pythonfmu3 0.3.4 passes ``startTime`` to the slave nowhere (fmi3EnterInitializationMode
calls ``enter_initialization_mode()`` without it, and no ``setup_experiment``), so from
instantiation to the first fmi3DoStep ``time`` reads the DefaultExperiment's startTime, 0 s,
whatever the host's; the first step sets it (a controller's is not part of its FMU state).
pythonfmu3 forwards every message to ``logMessage``, logging on or off; FMI 3.0 allows none with
logging off, so :meth:`Fmi3Slave.log` sends them as debug messages, which it forwards only with
logging on, and an error it drops goes to standard error (:mod:`mbss_host_log`).
Event mode: pythonfmu3 accepts ``eventModeUsed`` and answers fmi3EnterEventMode itself; the
first fmi3UpdateDiscreteStates is refused (:meth:`Fmi3Slave.update_discrete_states`).
pythonfmu3 sets ``description``, ``author`` etc. to None on the instance (pythonfmu reads the
class attributes): the front end sets them again from the class.
"""

from __future__ import annotations

from mbss_fmi_states import Status
from mbss_fmu_base import DEFAULT_EXPERIMENT, INDEPENDENT, MbssModel, Var, description_attributes
from mbss_fmu_base import edition as _edition
from pythonfmu3 import Boolean, DefaultExperiment, Float64, Fmi3StepResult
from pythonfmu3 import Fmi3Slave as _PythonFmu3Slave
from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability
from pythonfmu3.modelexchange import Fmi3UpdateDiscreteStatesResult

__all__ = ["TIME", "Fmi3Slave", "edition"]

#: The independent variable of the FMI 3 editions.
TIME = Var("time", INDEPENDENT, "s", "Simulation time: the end of the last communication step")
_MODEL_ATTRIBUTES = ("description", "author", "license", "version", "copyright")


class Fmi3Slave(_PythonFmu3Slave):
    """pythonfmu3's ``Fmi3Slave`` answering with the MBSS model before it in the MRO."""

    FMI = "fmi3"
    # pythonfmu3 0.3.4 calls setup_experiment from no FMI call; a direct call is named so
    SETUP_CALL = "fmi3EnterInitializationMode"
    TYPE_NAMES = {"Real": "Float64", "Boolean": "Boolean"}
    EXTRA_VARIABLES = (TIME,)
    # a discarded step: the error state holds until fmi3Reset or fmi3SetFMUState, so the
    # simulation cannot go on (pythonfmu3 reads status and terminateSimulation from it)
    DISCARDED = Fmi3StepResult(Fmi3Status.discard, terminateSimulation=True)

    get_float64 = MbssModel.read_real
    set_float64 = MbssModel.write_real
    get_boolean = MbssModel.read_boolean
    set_boolean = MbssModel.write_boolean

    PER_STEP_CALLS = ("get_float64", "set_float64", "get_boolean", "do_step")  # see MbssModel

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = type(self)
        for name in _MODEL_ATTRIBUTES:
            setattr(self, name, getattr(cls, name, None))
        self.default_experiment = DefaultExperiment(**DEFAULT_EXPERIMENT)

    def register_table_variable(self, var: Var, getter, setter):
        """Register ``var`` with pythonfmu3; returns the getter it keeps."""
        variability, initial = description_attributes(var)
        options = {"causality": Fmi3Causality[var.causality],
                   "variability": Fmi3Variability[variability],
                   "initial": None if initial is None else Fmi3Initial[initial],
                   "description": var.description, "getter": getter, "setter": setter}
        if var.kind == "Boolean":
            mv = Boolean(var.name, **options)
        else:
            mv = Float64(var.name, unit=var.unit or "1", **options)
        self.register_variable(mv)
        return mv.getter

    def log(self, msg: str, status=Status.ok, category=None, debug=True, *, key=None):
        """pythonfmu3's log with the status as an ``Fmi3Status``, sent as a debug message
        whatever ``debug`` says: pythonfmu3 forwards those only with logging on (FMI 3.0
        section 2.3.1).  An error it drops goes to standard error (:mod:`mbss_host_log`)."""
        super().log(msg, Fmi3Status(int(status)), category, True)
        self.note_on_stderr(msg, status, key)

    def update_discrete_states(self):
        """fmi3UpdateDiscreteStates: refused, the FMUs have no event mode.

        pythonfmu3 accepts ``eventModeUsed = true`` at instantiation and answers
        fmi3EnterEventMode itself (the slave hears of neither), then calls this: the refusal
        enters the error state, logs why and asks the host to terminate (pythonfmu3 returns
        fmi3OK for it; an exception would be fmi3Fatal)."""
        self.refused_if(True, f"{self.FMI}UpdateDiscreteStates",
                        "the FMU has no event mode (hasEventMode = false): instantiate it with "
                        "eventModeUsed = false")
        return Fmi3UpdateDiscreteStatesResult(terminateSimulation=True)


def edition(model: type) -> type:
    """The FMI 3.0 slave class of the model class ``model`` (as its FMU script defines it)."""
    return _edition(model, Fmi3Slave)
