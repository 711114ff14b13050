"""Sphinx configuration of the mbss documentation site.

Build it (the docs extra installs the tools: ``pip install -e '.[docs]'``):

    sphinx-build -W --keep-going -n docs out/docs

The FMU reference and the Performance page are generated while the site is read
(``_ext/mbss_generated.py``).
"""

from __future__ import annotations

import sys
from importlib import metadata
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path[:0] = [str(DOCS.parent), str(DOCS / "_ext")]  # the clone's harness, the extension

project = "mbss"
author = "mbss developers"
copyright = "mbss developers, MIT License"
try:
    release = metadata.version("mbss")
except metadata.PackageNotFoundError:  # a clone not installed: pyproject.toml's version
    release = "0.1.0"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "mbss_generated",
]
source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_ext"]

# Markdown: heading anchors for links such as [text](page.md#a-heading), ::: fences
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence", "deflist"]

# the API reference: the docstrings as written, in numpydoc's sections
autodoc_typehints = "none"  # the docstrings name the types; signatures stay readable
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
autosummary_generate = False  # numpydoc loads autosummary; nothing here uses it

html_theme = "pydata_sphinx_theme"
html_title = f"mbss {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False
# every page is a top-level page: the sidebar shows them all (the theme's own shows a section's)
templates_path = ["_templates"]
html_sidebars = {"**": ["sidebar-all-pages.html"]}
