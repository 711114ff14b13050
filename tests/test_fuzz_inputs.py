"""The harness's inputs, generated bad: scenario files, sweep specs and FMU files.

Every bad input must give a typed error: exit code 2 and one line on stderr (``mbss: error:``),
never a traceback, and nothing written. The scenario and sweep files are a valid file mutated by
hypothesis in one way that makes it invalid: a syntax error, an unknown key, a value of the wrong
type, or one out of range. The FMU files are truncated, not a zip, of the wrong FMU, or zips with
members outside their folder or links: refused before anything is extracted.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from harness.cli import main
from harness.errors import FMUFileError, FMUNotFoundError
from harness.fmu_archive import check_fmu_archive, extract_fmu

hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies
SETTINGS = hypothesis.settings(max_examples=60, derandomize=True, database=None, deadline=None,
                               suppress_health_check=list(hypothesis.HealthCheck))

SCENARIO = """\
description = "A short linear state-feedback run"
stop_time = 0.05
step = 0.001
algorithm = "gauss-seidel"

[plant]
fmu = "MaglevLinearPlant"
[plant.parameters]
y_start = 0.065

[controller]
fmu = "MaglevStateFeedback"
[controller.parameters]
p1 = -5.0

[bounds]
y_max = 1.0

[expect]
outcome = "settles"
signal = "y"
value = 0.06
atol = 1.0

[check]
rtol = 1e-9
"""

SWEEP = """\
[sweep]
scenario = "linear_state_feedback"
stop_time = 0.05

[grid]
"plant.y_start" = [0.059, 0.061]
"""

# lines that are not TOML wherever they stand outside a string
BROKEN_LINES = ["key =", "= 1", "[table", 'x = "unterminated', "x = [1, 2", "x = 1 2", "[[", "x.=1"]
WRONG_TYPES = ['"text"', "true", "[1, 2]", "{ a = 1 }", "1979-05-27"]


def _scenario_mutations():
    """(table, key, TOML value) making the scenario invalid: wrong types and out-of-range."""
    wrong = [(t, k, v) for t, k in (("", "stop_time"), ("", "step"), ("", "algorithm"),
                                    ("plant", "fmu"), ("plant.parameters", "y_start"),
                                    ("controller.parameters", "p1"), ("bounds", "y_max"),
                                    ("expect", "atol"), ("check", "rtol"))
             for v in WRONG_TYPES if not (k in ("algorithm", "fmu") and v == '"text"')]
    out_of_range = [("", "step", "0.0"), ("", "step", "-1e-3"), ("", "stop_time", "-1.0"),
                    ("", "stop_time", "0.0505"), ("", "step", "nan"), ("", "stop_time", "inf"),
                    ("", "algorithm", '"euler"'), ("plant", "fmu", '"MaglevNothing"'),
                    ("expect", "outcome", '"flies"'), ("check", "rtol", "-1.0"),
                    ("expect", "atol", "-0.5"), ("bounds", "y_max", "nan"),
                    ("", "start_time", "0.1")]
    return wrong + out_of_range


def _set(text: str, table: str, key: str, value: str) -> str:
    """``text`` with ``key = value`` in ``[table]`` (replacing the key if it is there)."""
    lines = text.splitlines()
    header = f"[{table}]" if table else None
    start = 0 if header is None else lines.index(header) + 1
    end = next((j for j in range(start, len(lines)) if lines[j].startswith("[")), len(lines))
    for j in range(start, end):
        if lines[j].split("=")[0].strip() == key:
            lines[j] = f"{key} = {value}"
            break
    else:
        lines.insert(end if header else 0, f"{key} = {value}")
    return "\n".join(lines) + "\n"


def mutated(base: str, tables: list[str], values):
    """A strategy of invalid variants of ``base``."""
    syntax = st.builds(lambda line, top: f"{line}\n{base}" if top else f"{base}{line}\n",
                       st.sampled_from(BROKEN_LINES), st.booleans())
    unknown = st.builds(lambda t, k: _set(base, t, f"zz_{k}", "1.0"), st.sampled_from(tables),
                        st.from_regex(r"[a-z][a-z0-9_]{0,10}", fullmatch=True))
    bad_value = st.sampled_from(values).map(lambda tkv: _set(base, *tkv))
    return st.one_of(syntax, unknown, bad_value)


def _assert_refused(code: int, err: str, out: Path) -> None:
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("mbss: error: "), err
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir()), sorted(out.iterdir())


SCENARIO_TABLES = ["", "plant", "controller", "plant.parameters", "controller.parameters",
                   "bounds", "expect", "check"]


@pytest.mark.slow
def test_bad_scenario_files_are_typed_errors(fmu_dir, tmp_path_factory, capsys):
    generated = []  # this test's own count (safe under pytest-xdist)

    @hypothesis.given(text=mutated(SCENARIO, SCENARIO_TABLES, _scenario_mutations()))
    @SETTINGS
    def refused(text):
        folder = tmp_path_factory.mktemp("scenario")
        path = folder / "generated.toml"
        path.write_text(text)
        code = main(["run", str(path), "-o", str(folder / "out"), "--fmu-dir", str(fmu_dir)])
        _assert_refused(code, capsys.readouterr().err, folder / "out")
        generated.append(text)

    refused()
    _report(capsys, len(generated), "bad scenario files")


def _report(capsys, n: int, what: str) -> None:
    with capsys.disabled():
        print(f"\n[reliability] harness inputs: {n} generated {what}: each exit code 2 with "
              "one line")
    assert n >= 50


def test_the_base_files_are_valid(fmu_dir, tmp_path):
    """The generated files are invalid because of the mutation, not of their base."""
    from harness.sweep.spec import load_spec

    (tmp_path / "base.toml").write_text(SCENARIO)
    assert main(["run", str(tmp_path / "base.toml"), "-o", str(tmp_path / "out"),
                 "--fmu-dir", str(fmu_dir)]) == 0
    (tmp_path / "sweep.toml").write_text(SWEEP)
    assert load_spec(tmp_path / "sweep.toml").n_points == 2


SWEEP_VALUES = [("sweep", "stop_time", "-1.0"), ("sweep", "stop_time", '"long"'),
                ("sweep", "scenario", '"no_such_scenario"'), ("sweep", "scenario", "3"),
                ("sweep", "algorithm", '"euler"'), ("sweep", "step", "0.0"),
                ("grid", '"plant.y_start"', "[]"), ("grid", '"plant.y_start"', '"x"'),
                ("grid", '"plant.zz_mass"', "[1.0]"), ("grid", '"controller.p1"', "[true]"),
                ("grid", '"plant.y_start"', "{ start = 0.05, stop = 0.07, num = -1 }"),
                ("grid", '"plant.y_start"', "{ start = 0.05, stop = 0.07 }"),
                ("grid", '"nowhere.y_start"', "[0.06]"),
                ("grid", '"plant.y_start"', "{ uniform = [0.05, 0.07] }")]


@pytest.mark.slow
def test_bad_sweep_specs_are_typed_errors(fmu_dir, tmp_path_factory, capsys):
    generated = []

    @hypothesis.given(text=mutated(SWEEP, ["sweep", "grid"], SWEEP_VALUES))
    @SETTINGS
    def refused(text):
        folder = tmp_path_factory.mktemp("sweep")
        path = folder / "generated.toml"
        path.write_text(text)
        code = main(["sweep", str(path), "-o", str(folder / "out"), "--fmu-dir", str(fmu_dir),
                     "--workers", "1"])
        _assert_refused(code, capsys.readouterr().err, folder / "out")
        generated.append(text)

    refused()
    _report(capsys, len(generated), "bad sweep specs")


# -- FMU files ---------------------------------------------------------------------------------

def _fmu_folder(tmp_path: Path, fmu_dir: Path, name: str, content: bytes | Path) -> Path:
    """A copy of the FMU folder in which ``name``.fmu is replaced by ``content``."""
    folder = tmp_path / "fmus"
    shutil.copytree(fmu_dir, folder)
    target = folder / f"{name}.fmu"
    if isinstance(content, Path):
        shutil.copyfile(content, target)
    else:
        target.write_bytes(content)
    return folder


def _zip_with(tmp_path: Path, good: Path, name: str, *, link: bool = False) -> Path:
    """``good`` with one more member ``name`` (a symbolic link when ``link``)."""
    path = tmp_path / f"crafted{len(list(tmp_path.glob('crafted*')))}.fmu"
    shutil.copyfile(good, path)
    with zipfile.ZipFile(path, "a") as zf:
        info = zipfile.ZipInfo(name)
        if link:
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(info, "/etc/passwd" if link else "planted")
    return path


def _bomb(tmp_path: Path, good: Path) -> Path:
    """``good`` with a member of 64 MB of zeros (64 kB compressed): refused under a 32 MB
    limit, as a 4 GiB one is under the default (the test sets the limit: BOMB_LIMIT)."""
    path = tmp_path / "bomb.fmu"
    shutil.copyfile(good, path)
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("resources/zeros.bin", bytes(64 << 20))
    return path


BOMB_LIMIT = str(32 << 20)


def _bad_fmus(tmp_path: Path, fmu_dir: Path) -> dict[str, bytes | Path]:
    good = fmu_dir / "MaglevLinearPlant.fmu"
    data = good.read_bytes()
    corrupt = bytearray(data)
    corrupt[len(data) // 3: len(data) // 3 + 64] = bytes(64)  # inside a member's data
    return {
        "bomb": _bomb(tmp_path, good),
        "truncated": data[: len(data) // 2],
        "not a zip": b"this is not an FMU\n" * 10,
        "empty": b"",
        "corrupt member": bytes(corrupt),
        "member outside its folder": _zip_with(tmp_path, good, "../../planted.txt"),
        "absolute member": _zip_with(tmp_path, good, str(tmp_path / "abs-planted.txt")),
        "link": _zip_with(tmp_path, good, "resources/passwd", link=True),
        "the wrong FMU": fmu_dir / "MaglevStateFeedback.fmu",
    }


def _extractions(root: Path) -> set[Path]:
    """Every FMU extraction folder under ``root``, the test's own temporary root of mbss
    (``$MBSS_TEMP_ROOT``: harness.fmu_archive.temp_root), so that what other tests or other
    pytest-xdist workers extract meanwhile is not counted."""
    return set(root.glob("fmu-*"))


CASES = ["bomb", "truncated", "not a zip", "empty", "corrupt member", "member outside its folder",
         "absolute member", "link", "the wrong FMU"]


@pytest.mark.parametrize("case", CASES)
def test_a_bad_fmu_file_is_refused_before_extraction(case, fmu_dir, tmp_path, capsys,
                                                     monkeypatch):
    monkeypatch.setenv("MBSS_MAX_FMU_UNPACKED", BOMB_LIMIT)
    root = tmp_path / "mbss-temp"
    root.mkdir(mode=0o700)
    monkeypatch.setenv("MBSS_TEMP_ROOT", str(root))  # this test's own: extractions counted here
    content = _bad_fmus(tmp_path, fmu_dir)[case]
    folder = _fmu_folder(tmp_path, fmu_dir, "MaglevLinearPlant", content)
    before = _extractions(root)
    code = main(["run", "linear_state_feedback", "-o", str(tmp_path / "out"),
                 "--fmu-dir", str(folder)])
    err = capsys.readouterr().err
    _assert_refused(code, err, tmp_path / "out")
    assert "MaglevLinearPlant" in err or "MaglevStateFeedback" in err
    if case != "the wrong FMU":
        assert "MaglevLinearPlant.fmu" in err
        assert _extractions(root) == before == set()  # none extracted
    for planted in (tmp_path.parent / "planted.txt", tmp_path / "abs-planted.txt"):
        assert not planted.exists()


def test_the_archive_checks_name_the_problem(fmu_dir, tmp_path, monkeypatch):
    monkeypatch.setenv("MBSS_MAX_FMU_UNPACKED", BOMB_LIMIT)
    bad = _bad_fmus(tmp_path, fmu_dir)
    expected = {"bomb": "unpacks to 6[0-9],[0-9,]+ bytes, more than the limit of 33,554,432",
                "member outside its folder": "outside the FMU's folder",
                "absolute member": "absolute path", "link": "is a link",
                "corrupt member": "not a valid FMU|corrupt", "truncated": "not a valid FMU",
                "not a zip": "not a valid FMU", "empty": "not a valid FMU"}
    for case, match in expected.items():
        path = bad[case] if isinstance(bad[case], Path) else tmp_path / f"{case}.fmu"
        if not isinstance(bad[case], Path):
            path.write_bytes(bad[case])
        with pytest.raises(FMUFileError, match=match):
            check_fmu_archive(path)
    with pytest.raises(FMUNotFoundError):
        check_fmu_archive(tmp_path / "missing.fmu")
    assert check_fmu_archive(fmu_dir / "MaglevPlant.fmu") == fmu_dir / "MaglevPlant.fmu"


def test_the_extraction_is_private_and_removed_at_exit(fmu_dir):
    code = ("import os, sys; from harness.fmu_archive import extract_fmu; "
            f"d = extract_fmu({str(fmu_dir / 'MaglevPlant.fmu')!r}); "
            "print(d, oct(os.stat(d).st_mode & 0o777), "
            "oct(os.stat(os.path.dirname(d)).st_mode & 0o777), "
            "os.path.isfile(d + '/modelDescription.xml'))")
    root = Path(__file__).resolve().parents[1]
    env = {k: v for k, v in os.environ.items() if k != "MBSS_TEMP_ROOT"}  # its own root
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=root, check=True, env=env)
    folder, mode, root_mode, found = proc.stdout.split()
    assert mode == root_mode == "0o700" and found == "True"
    assert not Path(folder).exists()  # removed when the process ended
    assert not Path(folder).parent.exists()  # and the process's root with it


def test_extract_fmu_gives_the_fmu(fmu_dir):
    folder = Path(extract_fmu(fmu_dir / "MaglevPlant.fmu"))
    assert (folder / "modelDescription.xml").is_file()
    assert (folder / "binaries").is_dir()
