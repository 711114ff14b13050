"""``--set role.name=value``: parameter overrides from the command line, typed by the FMU.

The command line gives text; a scenario file gives TOML values. :func:`typed_overrides` turns
each ``--set`` into the value a scenario file would hold, converted by the FMI type the FMU's
model description gives the variable (Real: ``float``, Integer: ``int``, Boolean: ``true`` /
``false`` / ``1`` / ``0``, String: the text). The result is an overrides mapping for
:meth:`harness.session.Session.run` (``{"controller.p1": -3.0, "plant.M": 0.22}``), which checks
it like a scenario file (unknown names with the nearest one, values of the wrong type): there
is one checker, and it is not here. A name the FMU does not have, or a text that does not
convert, is passed on unchanged, so that checker rejects it with its own message.

:func:`overrides_text` is the canonical text of a set of overrides: the same for the harness
and the reference generator (:func:`reference.opt.format_overrides`), and part of a run's
default output name (:func:`harness.record.output_stem`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import MappingProxyType

from harness.describe import describe_fmu
from harness.errors import UsageError, nearest
from harness.layers import format_overrides
from harness.scenario import FMUSpec, Scenario
from harness.wiring import ROLES

__all__ = ["apply_overrides", "changed_overrides", "overrides_text", "parse_sets",
           "typed_overrides"]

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
        fmu = describe_fmu(getattr(scenario, role).fmu, fmu_dir=fmu_dir, fmu_paths=fmu_paths)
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


def changed_overrides(scenario: Scenario, overrides: Mapping[str, object]) -> dict[str, object]:
    """The overrides whose value differs from the scenario's own (those that change the run)."""
    changed = {}
    for key, value in overrides.items():
        role, _, name = key.partition(".")
        own = getattr(scenario, role).parameters if role in ROLES else {}
        same = (name in own and own[name] == value
                and isinstance(own[name], bool) == isinstance(value, bool))  # 1 is not true
        if not same:
            changed[key] = value
    return changed


def apply_overrides(scenario: Scenario, overrides: Mapping[str, object], *,
                    fmu_dir: str | Path | None = None) -> Scenario:
    """The scenario with the overrides written into its FMUs' parameter tables, and its
    ``[design]`` made into the plain parameters it sets (:mod:`harness.design_point`; the FMUs'
    defaults read from ``fmu_dir``, default the usual lookup), so the copy has no ``[design]``.

    For writers that take a scenario and check its parameters themselves (the SSP export, with
    :func:`harness.wiring.check_parameters`); a run passes the overrides to
    :meth:`harness.session.Session.run` instead.
    """
    params = {role: dict(getattr(scenario, role).parameters) for role in ROLES}
    for key, value in overrides.items():
        role, _, name = key.partition(".")
        if role not in params or not name:
            raise UsageError(f"{key}: expected 'plant.<parameter>' or 'controller.<parameter>'")
        params[role][name] = value
    if scenario.design is not None:
        from harness.design_point import designed_parameters, fmu_defaults

        params = designed_parameters(scenario, params, fmu_defaults(scenario, fmu_dir=fmu_dir))
    specs = {role: FMUSpec(getattr(scenario, role).fmu, MappingProxyType(params[role]))
             for role in ROLES}
    return dataclasses.replace(scenario, **specs, design=None)


def overrides_text(overrides: Mapping[str, object]) -> str:
    """Canonical text, ``"controller.p1=-3.0 plant.M=0.22"`` (sorted; numbers as floats)."""
    return format_overrides(overrides)
