"""``--set role.name=value``: parameter overrides from the command line, typed by the FMU.

The command line gives text; a scenario file gives TOML values. :func:`typed_overrides` turns
each ``--set`` into the value a scenario file would hold, converted by the FMI type the FMU's
model description gives the variable (Real: ``float``, Integer: ``int``, Boolean: ``true`` /
``false`` / ``1`` / ``0``, String: the text). The result is an overrides mapping for
:meth:`harness.session.Session.run` (``{"controller.p1": -3.0, "plant.M": 0.22}``), which checks
it like a scenario file (unknown names with the nearest one, values of the wrong type): there
is one checker, and it is not here. A name the FMU does not have, or a text that does not
convert, is passed on unchanged, so that checker rejects it with its own message.

:func:`configure` is the one place overrides are merged into a scenario. :func:`overrides_text`
is the canonical text of a set of overrides: the same for the harness and the reference
generator (:func:`reference.opt.format_overrides`), and part of a sweep's digest.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import MappingProxyType

from .describe import describe_fmu
from .errors import UsageError, nearest
from .layers import format_overrides
from .scenario import FMUSpec, Scenario
from .wiring import ROLES

__all__ = ["configure", "overrides_text", "parse_sets", "typed_overrides"]

#: Texts a Boolean ``--set`` accepts (as a TOML file would write them, and 1/0).
_BOOLEANS = {"true": True, "false": False, "1": True, "0": False}


def parse_sets(texts: Iterable[str]) -> dict[str, str]:
    """``["controller.p1=-3", ...]`` -> ``{"controller.p1": "-3"}`` (syntax only; a later
    ``--set`` of the same name wins).

    Raises
    ------
    UsageError
        A text that is not ``role.name=value`` with role ``plant`` or ``controller``.
    """
    sets: dict[str, str] = {}
    for text in texts:
        key, sep, value = text.partition("=")
        role, dot, name = key.strip().partition(".")
        if not sep or not dot or not name.strip() or not value.strip():
            raise UsageError(f"--set {text}: expected role.name=value, e.g. controller.p1=-3")
        if role not in ROLES:
            raise UsageError(f"--set {text}: {role!r} is not a role{nearest(role, ROLES)}; "
                             f"expected one of {', '.join(ROLES)}")
        sets[f"{role}.{name.strip()}"] = value.strip()
    return sets


def typed_overrides(sets: Mapping[str, str], scenario: Scenario, *,
                    fmu_dir: str | Path | None = None,
                    fmu_paths: Mapping[str, Path] | None = None) -> dict[str, object]:
    """The ``--set`` texts as values of each variable's FMI type (see the module notes).

    Parameters
    ----------
    sets : mapping
        ``{"role.name": text}`` from :func:`parse_sets`.
    scenario : Scenario
        Names the FMU of each role.
    fmu_dir, fmu_paths
        Where the FMUs are (as for :class:`harness.session.Session`).
    """
    types = {}
    for role in {key.partition(".")[0] for key in sets}:
        fmu = describe_fmu(getattr(scenario, role).fmu, fmu_dir=fmu_dir, fmu_paths=fmu_paths,
                           fmi_version=scenario.fmi_version, edition=scenario.edition)
        types[role] = {v.name: v.type for v in fmu.variables}
    typed = {}
    for key, text in sets.items():
        role, _, name = key.partition(".")
        typed[key] = _convert(text, types[role].get(name))
    return typed


def _convert(text: str, fmi_type: str | None) -> object:
    """``text`` as a value of ``fmi_type``; the text itself if it does not convert."""
    try:
        if fmi_type == "Real":
            return float(text)
        if fmi_type == "Integer":
            return int(text)
    except ValueError:
        return text
    if fmi_type == "Boolean":
        return _BOOLEANS.get(text.lower(), text)
    return text


def configure(scenario: Scenario, overrides: Mapping[str, object] | None = None, *,
              defaults: Mapping[str, Mapping] | None = None,
              **settings: float | int | str | None) -> Scenario:
    """The scenario of one run: ``overrides`` written into its FMUs' parameter tables, its
    ``[design]`` made into the plain parameters it sets, ``settings`` applied.

    The one place overrides are merged (:class:`harness.session.Session` checks them first;
    the SSP writer checks the tables itself). The result remembers ``origin`` (the scenario as
    read from its file) and ``overrides`` (these over any it had), hence its
    :attr:`~harness.scenario.Scenario.changes`; its ``design`` is None (made, in its tables).

    Parameters
    ----------
    scenario : Scenario
        The base (a scenario as read, or one configured already).
    overrides : mapping, optional
        ``{"plant.<parameter>": value, "controller.<parameter>": value}``.
    defaults : mapping, optional
        ``{role: {name: start value}}`` of the FMUs, for a scenario with ``[design]``.
    settings
        ``algorithm``, ``step``, ``stop_time``, ``start_time``, ``fmi_version``, ``edition``
        (None keeps the scenario's: :meth:`~harness.scenario.Scenario.with_overrides`).

    Raises
    ------
    UsageError
        An override that does not name a role and a parameter.
    DesignError
        A design that cannot be made, or that contradicts a given value.
    """
    overrides = dict(overrides or {})
    params = {role: dict(getattr(scenario, role).parameters) for role in ROLES}
    for key, value in overrides.items():
        role, _, name = str(key).partition(".")
        if role not in params or not name:
            raise UsageError(f"{key}: expected 'plant.<parameter>' or 'controller.<parameter>'")
        params[role][name] = value
    if scenario.design is not None:
        if defaults is None:
            raise UsageError(f"scenario '{scenario.name}': its [design] needs the FMUs' "
                             "defaults (configure(..., defaults=...))")
        from .design_point import designed_parameters

        params = designed_parameters(scenario, params, defaults)
    specs = {role: FMUSpec(getattr(scenario, role).fmu, MappingProxyType(params[role]))
             for role in ROLES}
    made = dataclasses.replace(scenario, **specs, design=None,
                               overrides=MappingProxyType({**scenario.overrides, **overrides}),
                               origin=scenario.origin or scenario)
    return made.with_overrides(**settings)


def overrides_text(overrides: Mapping[str, object]) -> str:
    """Canonical text, ``"controller.p1=-3.0 plant.M=0.22"`` (sorted; numbers as floats)."""
    return format_overrides(overrides)
