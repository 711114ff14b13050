"""The lock files: every dependency of pyproject.toml pinned within its range, with hashes.

requirements-test.txt is what the README's test command and .ci/run install (the test extra,
which takes in the docs extra); requirements.txt what the README's main command installs (the
run-time dependencies and the build backend, at the same versions). docs/testing.md, "The
locked environment", says how both are written; pyproject.toml keeps ranges. A range changed
without refreshing the locks, a pin without a hash, a path of one machine in a lock, or the two
locks disagreeing fails here.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements-test.txt"
MAIN_LOCK = ROOT / "requirements.txt"


def locked(lock: Path = LOCK) -> dict[str, tuple[str, list[str]]]:
    """``{canonical name: (version, [sha256, ...])}`` of every pin of the lock."""
    pins, name = {}, None
    for line in lock.read_text().splitlines():
        pin = re.match(r"^([A-Za-z0-9_.\-]+(?:\[[^\]]*\])?)==([^ ;\\]+)", line)
        if pin:
            name = canonicalize_name(pin.group(1).split("[")[0])
            pins[name] = (pin.group(2), [])
        for digest in re.findall(r"--hash=sha256:([0-9a-f]{64})", line):
            pins[name][1].append(digest)
    return pins


def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def direct_requirements(extras: tuple[str, ...] = ("test",)) -> list[Requirement]:
    """The run-time dependencies and those of ``extras``, an extra's ``mbss[...]`` expanded."""
    project = _project()["project"]
    listed, todo, seen = list(project["dependencies"]), list(extras), set()
    while todo:
        extra = todo.pop()
        if extra in seen:
            continue
        seen.add(extra)
        for text in project["optional-dependencies"][extra]:
            req = Requirement(text)
            if canonicalize_name(req.name) == "mbss":
                todo.extend(req.extras)
            else:
                listed.append(text)
    return [Requirement(r) for r in listed]


def test_every_direct_dependency_is_pinned_within_its_range():
    pins = locked()
    env = {"python_version": "3.11", "extra": "test"}
    for req in direct_requirements():
        if req.marker is not None and not req.marker.evaluate(env):
            continue  # tomli: Python 3.10 only, below the lock's Python
        name = canonicalize_name(req.name)
        assert name in pins, f"{req}: not in {LOCK.name}; refresh it (docs/testing.md)"
        assert req.specifier.contains(pins[name][0], prereleases=True), (
            f"{LOCK.name} pins {name}=={pins[name][0]}, outside pyproject's {req}")


def test_the_test_lock_takes_in_the_docs_extra():
    names = {canonicalize_name(r.name) for r in direct_requirements()}
    assert {"sphinx", "pydata-sphinx-theme", "numpydoc", "myst-parser"} <= names


def test_the_main_lock_pins_what_the_main_job_needs_as_the_test_lock_does():
    main, test = locked(MAIN_LOCK), locked()
    for req in direct_requirements(extras=()):
        if req.marker is not None and not req.marker.evaluate({"python_version": "3.11",
                                                               "extra": ""}):
            continue
        name = canonicalize_name(req.name)
        assert name in main, f"{req}: not in {MAIN_LOCK.name}; refresh it (docs/testing.md)"
    backend = Requirement(_project()["build-system"]["requires"][0])
    # the build backend: the main command installs mbss with --no-build-isolation
    assert backend.specifier.contains(main[canonicalize_name(backend.name)][0])
    assert {n: v for n, (v, _) in main.items()} == {n: test[n][0] for n in main}
    runtime = {canonicalize_name(r.name) for r in direct_requirements(extras=())}
    tools = {canonicalize_name(r.name) for r in direct_requirements()} - runtime
    assert (tools - {canonicalize_name(backend.name)}) & main.keys() == set()  # no test tools


@pytest.mark.parametrize("lock", [LOCK, MAIN_LOCK], ids=lambda p: p.name)
def test_every_pin_has_hashes_and_the_lock_names_no_machine(lock):
    pins = locked(lock)
    assert len(pins) > 50
    assert all(hashes for _, hashes in pins.values()), [n for n, (_, h) in pins.items() if not h]
    text = lock.read_text()
    assert not re.search(r"(file:|/tmp/|/opt/|/home/|/root/|--find-links|--index-url|"
                         r"--extra-index-url)", text)
    assert "mbss" not in pins  # the project itself is installed from the clone, --no-deps
