"""The properties a model class declares, read from its source without importing it.

A model class of ``fmu_src/`` declares what the harness, the build and the reference's
cross-check need to know about it as class attributes with literal values (harness/CONTRACT.md,
"Add an FMU"); the defaults are ``MbssModel``'s (``mbss_fmu_base``) and a base class may set
its own (``ControllerModel.DESIGN``). :func:`declared_properties` follows the class's bases
through the ``from <module> import <Base>`` statements of the sources, as Python's attribute
lookup would (first base first), so the registry can answer without importing the scripts under
the top-level names the FMUs themselves use inside the same interpreter.
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Sequence
from pathlib import Path

from .errors import FMUBuildError

__all__ = ["PROPERTIES", "declared_properties"]

#: The declared properties and the values they may take (None: any literal of that type).
PROPERTIES = {
    "ROLE": ("plant", "controller"),
    "STATE_FROM_INPUTS": (str, type(None)),
    "DESIGN": ("operating_point", "set_point", None),
    "STEP_COST": (float, int),
    "NATIVE_MODEL": (str, type(None)),
}


def declared_properties(script: Path, name: str, folders: Sequence[Path]) -> dict[str, object]:
    """``{property: value}`` of class ``name`` of ``script``, its bases' values included.

    ``folders``: where the modules its imports name are looked for (the script's folder
    first). Raises FMUBuildError for a property that is not a literal, a value out of
    :data:`PROPERTIES`, or one that no class of the chain declares.
    """
    found: dict[str, object] = {}
    _collect(script, name, tuple(folders), found, set())
    missing = [key for key in PROPERTIES if key not in found]
    if missing:
        raise FMUBuildError(f"{name}: no class of its chain declares {missing[0]}; expected "
                            "it on the model class or a base (mbss_fmu_base.MbssModel)")
    for key, value in found.items():
        allowed = PROPERTIES[key]
        ok = any(value is a or value == a if not isinstance(a, type) else isinstance(value, a)
                 for a in allowed)
        if not ok or isinstance(value, bool):
            raise FMUBuildError(f"{name}: {key} = {value!r}; expected one of "
                                f"{', '.join(_shown(a) for a in allowed)}")
    return {key: found[key] for key in PROPERTIES}


def _shown(allowed) -> str:
    return allowed.__name__ if isinstance(allowed, type) else repr(allowed)


def _collect(path: Path, cls: str, folders: tuple[Path, ...], found: dict, seen: set) -> None:
    if (path, cls) in seen:
        return
    seen.add((path, cls))
    classes, imports = _module(path)
    if cls not in classes:
        return
    own, bases = classes[cls]
    for key, value in own.items():
        found.setdefault(key, value)
    for base in bases:
        if base in classes:
            _collect(path, base, folders, found, seen)
        elif base in imports:
            module = _find(imports[base], folders)
            if module is not None:
                _collect(module, base, folders, found, seen)


def _find(module: str, folders: tuple[Path, ...]) -> Path | None:
    for folder in folders:
        candidate = folder / f"{module}.py"
        if candidate.is_file():
            return candidate
    return None


def _module(path: Path) -> tuple[dict, dict]:
    st = path.stat()
    return _parsed(path, st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=64)
def _parsed(path: Path, mtime_ns: int, size: int) -> tuple[dict, dict]:
    """``({class: ({property: value}, (base names...))}, {imported name: module})``."""
    del mtime_ns, size  # the cache key only
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    classes, imports = {}, {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            imports.update({a.asname or a.name: node.module for a in node.names})
        elif isinstance(node, ast.ClassDef):
            bases = tuple(b.id for b in node.bases if isinstance(b, ast.Name))
            classes[node.name] = (_properties(node, path), bases)
    return classes, imports


def _properties(node: ast.ClassDef, path: Path) -> dict[str, object]:
    out = {}
    for stmt in node.body:
        if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1:
            target, value = stmt.targets[0], stmt.value
        elif isinstance(stmt, ast.AnnAssign) and stmt.value is not None:
            target, value = stmt.target, stmt.value
        else:
            continue
        if isinstance(target, ast.Name) and target.id in PROPERTIES:
            try:
                out[target.id] = ast.literal_eval(value)
            except ValueError:
                raise FMUBuildError(f"{path.name}:{stmt.lineno}: {node.name}.{target.id} must "
                                    "be a literal (it is read without importing the "
                                    "source)") from None
    return out
