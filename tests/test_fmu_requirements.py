"""Each FMU's resources/requirements.txt lists what the FMU really imports at run time.

The FMU's resources/ run in a fresh interpreter that sees the standard library, the resources
folder and only the packages the FMU lists (``python -I -S`` with ``sys.path`` set by hand, each
listed distribution linked into a folder of its own), and must instantiate, initialise and step.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

from harness.registry import FMU_NAMES, REQUIREMENTS

_RUN = """
import json
import sys
sys.path[:0] = [{resources!r}, {packages!r}]
import {module} as script
slave = getattr(script, {name!r})(instance_name="isolated", resources={resources!r})
slave.setup_experiment(0.0)
slave.enter_initialization_mode()
slave.exit_initialization_mode()
assert slave.do_step(0.0, 1e-3), slave.failure
print(json.dumps(sorted({{m.partition(".")[0] for m in sys.modules}} & set({watched!r}))))
"""


def listed(resources: Path) -> list[str]:
    """The distribution names of the requirement lines."""
    text = (resources / "requirements.txt").read_text()
    lines = [line.strip() for line in text.splitlines()]
    return [re.match(r"[A-Za-z0-9_.-]+", line).group() for line in lines
            if line and not line.startswith("#")]


def link_distributions(names: list[str], folder: Path) -> Path:
    """A folder holding links to the top-level files of each distribution and nothing else."""
    folder.mkdir()
    for name in names:
        dist = metadata.distribution(name)
        tops = {Path(str(f)).parts[0] for f in dist.files}
        for top in sorted(t for t in tops if t != ".." and not t.endswith(".dist-info")):
            source = Path(dist.locate_file(top))
            if source.exists() and not (folder / top).exists():
                (folder / top).symlink_to(source)
    return folder


def run_isolated(name: str, resources: Path, packages: Path):
    # the module the FMU's loader imports: its edition's script, which imports the model
    module = (resources / "slavemodule.txt").read_text().strip()
    code = _RUN.format(resources=str(resources), packages=str(packages), name=name,
                       module=module, watched=list(REQUIREMENTS))
    return subprocess.run([sys.executable, "-I", "-S", "-c", code], capture_output=True,
                          text=True, timeout=120)


def extracted(path: Path, into: Path) -> Path:
    with zipfile.ZipFile(path) as z:
        z.extractall(into)
    return into / "resources"


@pytest.mark.parametrize("name", FMU_NAMES)
def test_resources_run_with_only_the_listed_packages(built_fmus, tmp_path, name):
    resources = extracted(built_fmus[name], tmp_path / "fmu")
    packages = link_distributions(listed(resources), tmp_path / "packages")
    proc = run_isolated(name, resources, packages)
    assert proc.returncode == 0, proc.stderr
    # and nothing is listed that it does not import (import name = distribution name here)
    assert json.loads(proc.stdout) == sorted(listed(resources))


@pytest.mark.parametrize("name", ["MaglevLinearPlant", "MaglevStateFeedback"])
def test_an_unlisted_package_is_not_importable_there(built_fmus, tmp_path, name):
    # the isolation would catch a missing line: without its packages the FMU does not import
    resources = extracted(built_fmus[name], tmp_path / "fmu")
    assert listed(resources)
    proc = run_isolated(name, resources, link_distributions([], tmp_path / "packages"))
    assert proc.returncode != 0
    assert "ModuleNotFoundError: No module named 'numpy'" in proc.stderr
