"""The report as pages: an index with the verdicts and links, a page per part.

:func:`site_pages` takes the report's sections (:mod:`harness.paper.sections`) and returns
``{file name: (title, body HTML)}``:

* ``index.html``: what the report is, how it was made, a contents list linking every page,
  the verdicts at a glance (the numbers table's verdict counts, the scenarios that pass per
  group, the paper's claims with their verdicts) and any sections a caller adds;
* ``numbers.html`` (the paper's printed numbers), ``figures.html`` (Figs. 8-19);
* ``scenarios-<group>.html``: one page per group of scenarios (:data:`GROUPS`): their lines
  and their sampled-vs-continuous gaps;
* ``study-<key>.html``: one page per study (:func:`harness.paper.study_page.study_pages`).

Every in-page link ``href="#id"`` whose target lives on another page is rewritten to
``page.html#id`` (:func:`retarget`), so the sections link each other as on one page.
"""

from __future__ import annotations

import html
import re
from collections import Counter
from collections.abc import Mapping, Sequence

from ..scenario import PAPER_SCENARIOS
from .sections import ScenarioEntry, Section, gap_section, scenarios_section

__all__ = ["GROUPS", "retarget", "scenario_group", "site_pages"]

#: Scenario groups: key -> title. :func:`scenario_group` puts each scenario in one.
GROUPS = {"paper": "The paper's scenarios",
          "operating_points": "Consistent operating points and supply limits",
          "servo": "The servo controller"}


def scenario_group(name: str) -> str:
    """The key of :data:`GROUPS` of scenario ``name``."""
    if name.startswith("servo"):
        return "servo"
    if name in PAPER_SCENARIOS or name.endswith("_nominal_08"):
        return "paper"
    return "operating_points"


def _ids(body: str) -> set[str]:
    return set(re.findall(r'\bid="([^"]+)"', body))


def retarget(pages: Mapping[str, tuple[str, str]]) -> dict[str, tuple[str, str]]:
    """Each page with its ``href="#id"`` links pointing at the page that holds ``id``."""
    owner = {}
    for name, (_, body) in pages.items():
        for anchor in _ids(body):
            owner.setdefault(anchor, name)
    out = {}
    for name, (title, body) in pages.items():
        here = _ids(body)

        def fix(match: re.Match, here=here) -> str:
            anchor = match.group(1)
            if anchor in here or anchor not in owner:
                return match.group(0)
            return f'href="{owner[anchor]}#{anchor}"'

        out[name] = (title, re.sub(r'href="#([^"]+)"', fix, body))
    return out


def _page_body(title: str, sections: Sequence[Section]) -> str:
    from .sections import sections_html

    return ('<p><a href="index.html">Back to the report</a></p>'
            f"<h1>{html.escape(title)}</h1>{sections_html(sections)}")


def _glance(rows, entries: Sequence[ScenarioEntry], groups: dict[str, list]) -> Section:
    """The verdicts at a glance: the numbers table's, the scenarios', per page."""
    counts = Counter(row.verdict for row in rows)
    numbers = ", ".join(f"{n} {verdict}" for verdict, n in counts.most_common())
    passed = sum(e.run.check.passed for e in entries)
    lines = [f'<li><a href="numbers.html">The paper\'s printed numbers</a>: {len(rows)} rows '
             f"recomputed: {html.escape(numbers)}.</li>"]
    for key, members in groups.items():
        ok = sum(e.run.check.passed for e in members)
        lines.append(f'<li><a href="scenarios-{key}.html">{html.escape(GROUPS[key])}</a>: '
                     f"{ok} of {len(members)} scenarios pass their check.</li>")
    body = (f"<p>{passed} of {len(entries)} scenarios pass: every signal of the co-simulation "
            "within its tolerance of the independent reference.</p>"
            f"<ul>{''.join(lines)}</ul>")
    return Section("verdicts", "Verdicts at a glance", body)


def site_pages(intro: str, rows, entries: Sequence[ScenarioEntry], figures: Section,
               numbers: Section, studies: Section | None,
               study_pages: Mapping[str, tuple[str, str]],
               extra: Sequence[Section]) -> dict[str, tuple[str, str]]:
    """``{file name: (title, body)}`` of every page; ``intro`` heads the index."""
    from .sections import sections_html

    groups: dict[str, list] = {}
    for e in entries:
        groups.setdefault(scenario_group(e.name), []).append(e)
    pages = {"numbers.html": (numbers.title, _page_body(numbers.title, [numbers]))}
    if figures.body:
        pages["figures.html"] = (figures.title, _page_body(figures.title, [figures]))
    for key, members in groups.items():
        sections = [scenarios_section(members), gap_section(members)]
        pages[f"scenarios-{key}.html"] = (GROUPS[key], _page_body(GROUPS[key], sections))
    pages.update(study_pages)
    contents = "".join(f'<li><a href="{name}">{html.escape(title)}</a></li>'
                       for name, (title, _) in pages.items())
    index = [_glance(rows, entries, groups), *([studies] if studies else []), *extra]
    body = (intro + f'<h2 id="pages">Pages</h2><ol>{contents}</ol>' + sections_html(index))
    return retarget({"index.html": ("mbss report", body), **pages})
