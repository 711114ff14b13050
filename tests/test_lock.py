"""The lock file: every dependency of pyproject.toml pinned within its range, with hashes.

requirements-test.txt is what the README's commands and .ci/run install (docs/testing.md, "The
locked environment"); pyproject.toml keeps ranges.  A range changed without refreshing the lock,
a pin without a hash or a path of one machine in the lock fails here.
"""

from __future__ import annotations

import re
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements-test.txt"


def locked() -> dict[str, tuple[str, list[str]]]:
    """``{canonical name: (version, [sha256, ...])}`` of every pin of the lock."""
    pins, name = {}, None
    for line in LOCK.read_text().splitlines():
        pin = re.match(r"^([A-Za-z0-9_.\-]+(?:\[[^\]]*\])?)==([^ ;\\]+)", line)
        if pin:
            name = canonicalize_name(pin.group(1).split("[")[0])
            pins[name] = (pin.group(2), [])
        for digest in re.findall(r"--hash=sha256:([0-9a-f]{64})", line):
            pins[name][1].append(digest)
    return pins


def direct_requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    listed = project["dependencies"] + project["optional-dependencies"]["test"]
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


def test_every_pin_has_hashes_and_the_lock_names_no_machine():
    pins = locked()
    assert len(pins) > 50
    assert all(hashes for _, hashes in pins.values()), [n for n, (_, h) in pins.items() if not h]
    text = LOCK.read_text()
    assert not re.search(r"(file:|/tmp/|/opt/|/home/|/root/|--find-links|--index-url|"
                         r"--extra-index-url)", text)
    assert "mbss" not in pins  # the project itself is installed from the clone, --no-deps
