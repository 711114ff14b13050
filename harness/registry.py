"""The FMU registry: the scripts in ``fmu_src/`` are the one list of FMUs.

A model is a file ``fmu_src/<Name>.py`` that defines the model class ``<Name>`` (the model
identifier, the ``.fmu`` file name and the class name are one name), or such a file in a folder
of ``$MBSS_MODEL_PATH`` (:data:`MODEL_PATH_VARIABLE`: extra model folders, ``os.pathsep``
separated; their scripts import the helpers of ``fmu_src/`` as the shipped ones do). The build,
the harness, the docs' FMU tables and the cross-checks of the independent reference all read this
registry, and what differs between FMUs is read from the properties their model classes declare
(:attr:`FMUSource.properties`, :mod:`harness.declared`), never from their names. The other
modules of ``fmu_src/`` (``mbss_*.py``) are shared helpers: each FMU ships the ones its script
imports, directly or through another helper.

The registry is found by reading the sources (:mod:`ast`), without importing them, so that
listing the FMUs never imports the scripts under the top-level names the FMUs themselves use
inside the same interpreter; only the build and the tests import one
(:meth:`FMUSource.slave_class`), for its variable table and its role.

Each FMU has an FMI 2.0 and an FMI 3.0 edition: the model ``fmu_src/<Name>.py`` behind the front
end of that edition (:data:`FRONT_ENDS`, a module of ``fmu_src/`` each); the build writes the
edition's script, the class ``<Name>(model.<Name>, <front end>)``, into the FMU.
"""

from __future__ import annotations

import ast
import functools
import importlib
import importlib.util
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .declared import declared_properties
from .errors import FMUBuildError
from .layers import FMU_SRC_DIR

__all__ = ["FMI_VERSIONS", "FMU_NAMES", "FMU_SOURCES", "FRONT_ENDS", "MODEL_PATH_VARIABLE",
           "REQUIREMENTS", "SOURCE_DIR", "FMUSource", "declared", "discover", "model_folders"]

#: The folder of the FMU scripts (the ``fmu_src`` package: in the clone or in site-packages).
SOURCE_DIR = FMU_SRC_DIR
#: Packages an FMU module may import at run time -> its line in ``resources/requirements.txt``.
REQUIREMENTS = {"numpy": "numpy>=1.24", "scipy": "scipy>=1.10"}
#: Imports that need no requirement: pythonfmu (FMI 2) and pythonfmu3 (FMI 3) copy themselves
#: into every FMU's resources/.
_EMBEDDED = frozenset({"pythonfmu", "pythonfmu3"})
#: FMI version -> the module of ``fmu_src/`` that is its front end (each edition ships its own).
FRONT_ENDS = {2: "mbss_fmi2", 3: "mbss_fmi3"}
#: The FMI versions the build makes, in the order built.
FMI_VERSIONS = tuple(FRONT_ENDS)
#: The environment variable naming extra model folders (``os.pathsep`` separated).
MODEL_PATH_VARIABLE = "MBSS_MODEL_PATH"
#: The base class of each role, whose declared properties an FMU outside the registry (a path
#: to an ``.fmu``) is taken to have.
_ROLE_BASES = {"plant": ("mbss_plant_core", "PlantModel"),
               "controller": ("mbss_controller_core", "ControllerModel")}


@dataclass(frozen=True)
class FMUSource:
    """One FMU of the registry.

    Attributes
    ----------
    name : str
        Model identifier = script stem = model class name.
    script : Path
        ``fmu_src/<name>.py``.
    modules : tuple of Path
        The helper modules of ``fmu_src/`` it imports (directly or not): shipped in resources/.
    packages : tuple of str
        The other packages the script and those modules import (top-level names), beyond the
        standard library and the embedded pythonfmu.
    """

    name: str
    script: Path
    modules: tuple[Path, ...]
    packages: tuple[str, ...]

    @functools.cached_property
    def properties(self) -> Mapping[str, object]:
        """What its model class declares (:data:`harness.declared.PROPERTIES`: ROLE,
        STATE_FROM_INPUTS, DESIGN, STEP_COST, NATIVE_MODEL), read from the sources (its bases'
        values included). Raises FMUBuildError for a declaration that is not valid."""
        return declared_properties(self.script, self.name, self.folders)

    def requirements(self) -> list[str]:
        """The lines of ``resources/requirements.txt``: one per package, from REQUIREMENTS.

        Raises
        ------
        FMUBuildError
            A package has no entry in :data:`REQUIREMENTS`.
        """
        unknown = [p for p in self.packages if p not in REQUIREMENTS]
        if unknown:
            raise FMUBuildError(f"{self.name}: imports {unknown[0]!r}, which has no requirement "
                                f"line; expected one of {', '.join(REQUIREMENTS)} "
                                "(harness.registry.REQUIREMENTS)")
        return [REQUIREMENTS[p] for p in self.packages]

    def model_class(self):
        """The FMI-independent model class, imported as inside the FMU (helpers by their
        top-level names)."""
        return getattr(_import(self.script.parent, self.name), self.name)

    @property
    def folders(self) -> tuple[Path, ...]:
        """Where its imports of helper modules are found: its own folder, then fmu_src/."""
        return _folders(self.script)

    def slave_class(self, fmi_version: int = 2):
        """The slave class of the FMI ``fmi_version`` edition: the model behind its front end,
        the class the FMU's script defines."""
        front = _import(SOURCE_DIR, _front_end(self.name, fmi_version))
        return front.edition(self.model_class())

    def edition_modules(self, fmi_version: int) -> tuple[Path, ...]:
        """The helper modules the FMI ``fmi_version`` edition ships: :attr:`modules` and the
        front end with what it imports."""
        front = SOURCE_DIR / f"{_front_end(self.name, fmi_version)}.py"
        helpers, _ = _closure(front, self.folders)
        return tuple(sorted({*self.modules, front, *helpers}))

    @property
    def role(self) -> str:
        """``"plant"`` or ``"controller"``: the scenario table the FMU can fill."""
        return self.properties["ROLE"]

    def parameter_defaults(self) -> dict[str, float | bool]:
        """``{parameter name: default}`` from the variable table (causality ``parameter``)."""
        return {v.name: v.start for v in self.model_class().VARIABLES
                if v.causality == "parameter"}


def model_folders(environ: Mapping[str, str] = os.environ) -> tuple[Path, ...]:
    """fmu_src/, then the folders of ``$MBSS_MODEL_PATH`` that exist (as in ``PYTHONPATH``,
    one that does not is left out)."""
    extra = [Path(p).resolve() for p in environ.get(MODEL_PATH_VARIABLE, "").split(os.pathsep)
             if p]
    return tuple(dict.fromkeys([SOURCE_DIR, *(f for f in extra if f.is_dir())]))


def discover(src_dir: Path | None = None) -> dict[str, FMUSource]:
    """Every FMU script in ``src_dir`` (default: :func:`model_folders`), ``{model identifier:
    FMUSource}`` sorted by name. A name defined again in a later folder is the first folder's
    (fmu_src/ first: a shipped FMU cannot be replaced), with a warning naming both files."""
    found: dict[str, Path] = {}
    for folder in (model_folders() if src_dir is None else (Path(src_dir),)):
        for script in sorted(p for p in folder.glob("*.py") if _defines_own_class(p)):
            if script.stem in found:
                warnings.warn(f"{script}: {script.stem} is {found[script.stem]} already; this "
                              f"one is left out (expected one model per name)", stacklevel=2)
                continue
            found[script.stem] = script
    return {name: _source(found[name]) for name in sorted(found)}


def declared(name: str, role: str) -> Mapping[str, object]:
    """The declared properties of FMU ``name`` in the scenario table ``role``: the registry's,
    or those of the role's base class for an FMU outside it (an ``.fmu`` given by path)."""
    source = FMU_SOURCES.get(name)
    if source is not None:
        return source.properties
    module, cls = _ROLE_BASES[role]
    return declared_properties(SOURCE_DIR / f"{module}.py", cls, (SOURCE_DIR,))


def _defines_own_class(path: Path) -> bool:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return any(isinstance(n, ast.ClassDef) and n.name == path.stem for n in tree.body)


def _import(folder: Path, module: str):
    for path in reversed(_folders(folder / "_")):
        if str(path) not in sys.path:
            sys.path.insert(0, str(path))
    return importlib.import_module(module)


def _folders(script: Path) -> tuple[Path, ...]:
    return tuple(dict.fromkeys([script.parent, SOURCE_DIR]))


def _front_end(name: str, fmi_version: int) -> str:
    if fmi_version not in FRONT_ENDS:
        raise FMUBuildError(f"{name}: fmi_version {fmi_version!r}; expected one of "
                            f"{', '.join(map(str, FRONT_ENDS))}")
    return FRONT_ENDS[fmi_version]


def _source(script: Path) -> FMUSource:
    folders = _folders(script)
    helpers, packages = _closure(script, folders)
    return FMUSource(script.stem, script, tuple(sorted(helpers)), tuple(sorted(packages)))


def _closure(script: Path, folders: tuple[Path, ...]) -> tuple[set[Path], set[str]]:
    """The helper modules of ``folders`` that ``script`` imports, directly or not, and the
    other packages they import (beyond the standard library and the embedded packages)."""
    helpers, packages, todo = set(), set(), [script]
    while todo:
        path = todo.pop()
        for module in _imported_modules(path):
            local = next((f / f"{module}.py" for f in folders if (f / f"{module}.py").is_file()),
                         None)
            if local is not None:
                if local not in helpers and local != script:
                    helpers.add(local)
                    todo.append(local)
            elif module not in sys.stdlib_module_names and module not in _EMBEDDED:
                packages.add(module)
    return helpers, packages


def _imported_modules(path: Path) -> frozenset[str]:
    """The top-level names of the absolute imports anywhere in the module."""
    st = path.stat()
    return _imports_of(path, st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=256)
def _imports_of(path: Path, mtime_ns: int, size: int) -> frozenset[str]:
    # One parse per file version (the helpers are shared by several FMUs), and only the
    # statements are visited: an import is always a statement, and the expressions, most of
    # the tree, cannot hold one (this runs when the harness is imported).
    del mtime_ns, size  # the cache key only
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names = set()
    for node in _statements(tree.body):
        if isinstance(node, ast.Import):
            names.update(alias.name.partition(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.partition(".")[0])
    return frozenset(names)


def _statements(body):
    """Every statement of a statement list, the nested ones included."""
    for node in body:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            yield from _statements(getattr(node, field, ()))


FMU_SOURCES = discover()
#: The model identifiers of the FMUs, sorted.
FMU_NAMES = tuple(FMU_SOURCES)
