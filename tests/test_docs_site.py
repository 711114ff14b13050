"""The documentation site builds with warnings as errors, and its internal links all land.

``sphinx-build -E -W --keep-going -n`` (nitpicky: every cross-reference must resolve) into a
temporary folder, with a quick bench for the Performance page; then every relative ``href`` and
``src`` of every page must name a file of the site, and every ``#fragment`` an ``id`` in it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

pytest.importorskip("sphinx", reason="sphinx: the docs extra")

ROOT = Path(__file__).resolve().parents[1]

SLOW = pytest.mark.slow  # the site: a quick bench (about 20 s) and the build (about 20 s)


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.ids = [], set()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if attrs.get("id"):
            self.ids.add(attrs["id"])
        for key in ("href", "src"):
            if attrs.get(key):
                self.links.append(attrs[key])


def _parse(page: Path) -> _Links:
    parser = _Links()
    parser.feed(page.read_text(encoding="utf-8"))
    return parser


@pytest.fixture(scope="module")
def site(tmp_path_factory, fmu_dir):
    """The site built as CI builds it, with the build's own quick bench: (folder, its bench)."""
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, MBSS_FMU_DIR=str(Path(fmu_dir).resolve()), MBSS_BENCH_STEPS="300",
               MBSS_BENCH_REPEAT="1")
    env.pop("MBSS_BENCH_JSON", None)
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-n",
                           "-q", "docs", str(out)], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=900, check=False)
    assert proc.returncode == 0, f"sphinx-build failed:\n{proc.stderr[-5000:]}"
    return out, json.loads((out / "bench.json").read_text(encoding="utf-8"))


def broken_links(out: Path) -> list[str]:
    """Every relative link of the site's pages (the theme's templates under _static/ left
    out) that names no file, or an anchor its page does not have."""
    pages = sorted(p for p in out.rglob("*.html") if "_static" not in p.relative_to(out).parts)
    ids = {page: _parse(page).ids for page in pages}
    broken = []
    for page in pages:
        for link in _parse(page).links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:")):
                continue
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if not target.exists():
                broken.append(f"{page.relative_to(out)}: {link}: no such file")
            elif parts.fragment and target.suffix == ".html":
                known = ids[target] if target in ids else _parse(target).ids
                if unquote(parts.fragment) not in known:
                    broken.append(f"{page.relative_to(out)}: {link}: no such anchor")
    return broken


def test_the_link_check_sees_a_missing_file_and_a_missing_anchor(tmp_path):
    (tmp_path / "a.html").write_text('<p id="here"><a href="b.html#there">b</a>'
                                     '<a href="#here">a</a><a href="c.html">c</a>'
                                     '<a href="https://example.org/x.html">x</a></p>')
    (tmp_path / "b.html").write_text('<p id="elsewhere"><a href="a.html#here">a</a></p>')
    assert broken_links(tmp_path) == ["a.html: b.html#there: no such anchor",
                                      "a.html: c.html: no such file"]


@SLOW
def test_every_internal_link_lands(site):
    out, _ = site
    assert len(list(out.glob("*.html"))) > 15
    broken = broken_links(out)
    assert not broken, "\n".join(broken)


@SLOW
def test_the_fmu_reference_has_every_variable_of_every_fmu(site):
    from harness.registry import FMU_SOURCES

    page = (site[0] / "fmus.html").read_text(encoding="utf-8")
    for source in FMU_SOURCES.values():
        assert f"<code class=\"docutils literal notranslate\"><span class=\"pre\">{source.name}" \
               f"</span></code>" in page, source.name
        for var in source.model_class().VARIABLES:
            assert f"<span class=\"pre\">{var.name}</span>" in page, (source.name, var.name)


@SLOW
def test_the_performance_page_is_the_bench_given_to_the_build(site):
    out, bench = site
    page = (out / "performance.html").read_text(encoding="utf-8")
    assert bench["machine"] in page and bench["steps"] == 300 and bench["repeat"] == 1
    assert "300 communication steps" in page and "run by this build of the site" in page
    for name, rows in bench["cases"].items():
        assert name in page
        for row in rows:
            if row["wall_us"] is not None:
                assert f"{row['wall_us']:.2f}" in page, (name, row["contender"])


@SLOW
def test_the_api_reference_documents_the_public_api(site):
    page = (site[0] / "api-reference.html").read_text(encoding="utf-8")
    for name in ("harness.session.simulate", "harness.session.Session", "harness.runs.run_scenario",
                 "harness.result.SimulationResult", "harness.scenario.load_scenario",
                 "harness.check.run_and_check", "harness.check.check_result"):
        assert f'id="{name}"' in page, name


def test_only_internal_names_that_exist_may_stay_unresolved(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "docs" / "_ext"))
    from mbss_generated import _existing

    assert _existing("harness.loop.run_loop", None)
    assert _existing("load_scenario", "harness.ssp")  # relative to the docstring's module
    assert _existing("Session.run", "harness.session")
    assert not _existing("harness.loop.no_such_function", None)
    assert not _existing("load_scenarios", "harness.ssp")
    assert not _existing("numpy.ndarray", None)  # not mbss's: Sphinx decides
