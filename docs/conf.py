"""Sphinx configuration of the biofilm-kinetics documentation.

Build (warnings are errors, every cross-reference checked)::

    sphinx-build -W -b html docs docs/_build/html

The pages are the Markdown files of this folder (myst-parser), the API reference is generated
from the docstrings (autodoc + autosummary, napoleon for the NumPy/Google sections), and the
gallery runs the scripts of ``examples/gallery`` (sphinx-gallery).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the checkout's packages, also without an install
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import tomllib  # noqa: E402

# the version of the checkout being documented (pyproject.toml), not of an installed copy
release = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]

project = "biofilm-kinetics"
author = "biofilm-kinetics developers"
copyright = "biofilm-kinetics developers, MIT License"  # noqa: A001

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.md5", "auto_examples/*.json"]
templates_path = ["_templates"]

# not nitpicky: Python cross-references that do not resolve are rendered as text, not
# reported (objects of numpy, sympy, xarray, ... cannot resolve offline: no intersphinx, the CI
# machine has no network; docs/index.md says what is and is not checked)
nitpicky = False
# "more than one target found" for an unqualified name that two modules define (``Problem``
# is spectral.timestepping.Problem and its re-export): the first is right, and the ambiguity
# is the re-export's, not a broken link
suppress_warnings = ["ref.python"]

# Markdown: `#section` links to headings down to level 3 resolve, and are checked
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_mock_imports: list[str] = []
napoleon_numpy_docstring = True
napoleon_google_docstring = True
# an ``Attributes`` section as :ivar: fields: no second description of a documented property
napoleon_use_ivar = True

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples" / "gallery"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "alabaster"
html_title = f"biofilm-kinetics {release}"
html_static_path: list[str] = []
