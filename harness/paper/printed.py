"""The paper's printed artefacts as data: loading, checking and parsing the transcription.

``paper_printed.toml`` (shipped beside this module) holds every number the paper prints, as
printed.  This module reads it, checks that it has what the recomputation needs, and turns a
printed entry into a :class:`Printed` (its value and the precision its digits claim).
"""

from __future__ import annotations

import ast
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any

from ..errors import PaperDataError

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = ["PRINTED_FILE", "Printed", "check_printed", "load_printed", "map_nested",
           "parse_printed", "printed_floats", "printed_values"]

#: The transcription, a package resource of :mod:`harness.paper`.
PRINTED_FILE = "paper_printed.toml"

#: Keys the recomputation reads from each top-level table of the transcription (those of
#: [parameters] are the fields of :class:`harness.paper.model.Plant`, which checks them).
REQUIRED: dict[str, tuple[str, ...]] = {
    "parameters": (),
    "design": ("state_feedback_poles", "Q", "R"),
}
#: Artefacts the others are recomputed from: the operating point and eq. (20)/(10) as printed.
BASE_ARTEFACTS = ("x0", "A", "B", "C")


def load_printed() -> dict[str, Any]:
    """The shipped transcription as a dict (a fresh copy each call).

    Raises
    ------
    PaperDataError
        If the file is not valid TOML or lacks what :func:`check_printed` asks for.
    """
    text = resources.files(__package__).joinpath(PRINTED_FILE).read_text("utf-8")
    try:
        printed = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PaperDataError(f"{PRINTED_FILE}: not valid TOML: {exc}") from None
    check_printed(printed)
    return printed


def check_printed(printed: Mapping[str, Any]) -> None:
    """Raise :class:`PaperDataError` naming the first table, key or artefact that is missing."""
    for table, keys in REQUIRED.items():
        if not isinstance(printed.get(table), Mapping):
            raise PaperDataError(f"[{table}]: missing table")
        missing = [k for k in keys if k not in printed[table]]
        if missing:
            raise PaperDataError(f"[{table}]: missing key {missing[0]!r}")
    artefacts = printed.get("artefact")
    if not isinstance(artefacts, list):
        raise PaperDataError("[[artefact]]: missing; expected an array of tables")
    for k, art in enumerate(artefacts, 1):
        if not isinstance(art, Mapping) or not {"name", "where"} <= art.keys():
            raise PaperDataError(f"[[artefact]] number {k}: expected a table with name and where")
    names = {art["name"] for art in artefacts}
    missing = [name for name in BASE_ARTEFACTS if name not in names]
    if missing:
        raise PaperDataError(f"artefact {missing[0]!r}: missing; the recomputation starts from it")


@dataclass(frozen=True)
class Printed:
    """One printed number: its value and the precision its digits claim.

    ``decimals`` is None for a symbolic entry (eq. 19), which is exact by nature.
    """

    value: float
    decimals: int | None
    significant: int | None


def _digits(text: str) -> tuple[int, int]:
    """(decimals, significant digits) of a printed number such as ``"-1,355.5"``."""
    body = text.strip().lstrip("+-").replace(",", "")
    decimals = len(body.split(".", 1)[1]) if "." in body else 0
    significant = len(body.replace(".", "").lstrip("0"))
    return decimals, significant


_BINOPS: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}


def _evaluate(node: ast.AST, names: Mapping[str, float]) -> float:
    """Arithmetic on names and numbers only (no calls, no attributes): eq. (19) entries."""
    if isinstance(node, ast.Expression):
        return _evaluate(node.body, names)
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in names:
        return float(names[node.id])
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_evaluate(node.left, names), _evaluate(node.right, names))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        sign = -1.0 if isinstance(node.op, ast.USub) else 1.0
        return sign * _evaluate(node.operand, names)
    raise PaperDataError(
        f"printed expression: unsupported element {ast.dump(node)}; expected arithmetic on "
        f"numbers and the names {', '.join(sorted(names))}"
    )


def parse_printed(text: str, names: Mapping[str, float] | None = None) -> Printed:
    """A printed entry: a number (``"-2.6640"``) or, given ``names``, a symbolic expression.

    Raises
    ------
    PaperDataError
        If ``text`` is not a number (and no ``names`` are given) or not plain arithmetic.
    """
    if not isinstance(text, str):
        raise PaperDataError(f"printed value {text!r}: expected a string, as printed")
    try:
        value = float(text.replace(",", ""))
    except ValueError:
        if names is None:
            raise PaperDataError(f"printed value {text!r} is not a number") from None
        try:
            tree = ast.parse(text, mode="eval")
        except SyntaxError:
            raise PaperDataError(f"printed expression {text!r}: not an expression") from None
        return Printed(_evaluate(tree, names), None, None)
    return Printed(value, *_digits(text))


def map_nested(func: Callable[[Any], Any], nested: Any) -> Any:
    """``func`` applied to every leaf of nested lists (the shape is kept)."""
    return [map_nested(func, item) for item in nested] if isinstance(nested, list) else func(nested)


def printed_values(artefact: Mapping[str, Any], names: Mapping[str, float] | None = None) -> Any:
    """The artefact's ``printed`` entries as nested :class:`Printed` (shape kept)."""
    if "printed" not in artefact:
        raise PaperDataError(f"artefact {artefact['name']!r}: missing key 'printed'")
    return map_nested(lambda t: parse_printed(t, names), artefact["printed"])


def printed_floats(nested: Any) -> Any:
    """Nested :class:`Printed` -> nested floats."""
    return map_nested(lambda p: p.value, nested)
