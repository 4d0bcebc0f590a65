"""Sphinx configuration of lubberline's documentation.

Build (from the repository root, with the ``docs`` extra installed)::

    sphinx-build -W --keep-going -b html docs docs/_build/html

The build runs the guide pages' code (myst-nb), so a failing example fails it. Cross-references to
Python, NumPy, SciPy, python-control, Gymnasium and Matplotlib resolve offline: see
docs/_ext/lubberline_docs.py, which writes their inventories at the start of the build. The pages'
MathJax is served from the build too (no network needed to read them).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import lubberline_docs  # noqa: E402  (docs/_ext, put on the path just above)

project = "lubberline"
author = "The lubberline developers"
copyright = "the lubberline developers, MIT licence"
release = lubberline_docs.project_version()
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_nb",  # MyST Markdown pages (myst-parser) and executed guide pages
    "lubberline_docs",
]

exclude_patterns = ["_build", "jupyter_execute", "**.ipynb_checkpoints", "_generated"]
templates_path = ["_templates"]
# .rst first: autosummary writes its stubs in the first suffix
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb"}
root_doc = "index"

# -- HTML: the theme of NumPy, SciPy and Matplotlib; MathJax for the math, served from the build -------------
html_theme = "pydata_sphinx_theme"
html_title = "lubberline"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 6,
    "secondary_sidebar_items": ["page-toc"],
}
html_sidebars = {"index": []}
html_show_sourcelink = False
html_static_path = ["_static", lubberline_docs.mathjax_static_path()]
html_css_files = ["lubberline.css"]
# MathJax from the docs extra's sphinx-mathjax-offline, copied into _static/mathjax (the path above), so
# that the pages render their equations without a network; relative to _static.
mathjax_path = "mathjax/tex-chtml.js"

# -- Markdown (MyST) -----------------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# -- Executed pages (myst-nb): every guide page runs in a fresh kernel at every build ------------------------
nb_execution_mode = "force"
nb_execution_raise_on_error = True  # an example that fails fails the build
nb_execution_show_tb = True
nb_execution_timeout = 300
nb_execution_in_temp = True  # files the examples write land in a temporary directory
nb_merge_streams = True
nb_output_stderr = "remove-warn"

# -- API reference: autosummary pages of every name in the packages' __all__ ---------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_typehints = "none"  # types and units are in the numpydoc Parameters and Returns sections
autodoc_member_order = "bysource"
autodoc_class_signature = "mixed"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = True
numpydoc_xref_ignore = "all"  # only the aliases below become links; free words (shape, of, rad) do not
numpydoc_xref_aliases = lubberline_docs.XREF_ALIASES

# -- Cross-references: every reference must resolve (nitpicky), offline --------------------------------------
nitpicky = True
intersphinx_mapping = lubberline_docs.intersphinx_mapping(
    HERE / "_build" / "inventories", online=os.environ.get("LUBBERLINE_DOCS_ONLINE") == "1"
)
intersphinx_timeout = 10
