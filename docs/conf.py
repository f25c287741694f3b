"""Sphinx configuration of the ej-drake documentation.

Build (from the repository root, with ``pip install -e ".[docs]"``)::

    sphinx-build -W -b html docs docs/_build/html

The pages are Markdown (MyST); the API reference imports the installed
``ej_drake`` package (autodoc). ``_ext/pydrake_system.py`` renders the port
blocks (``.. pydrake_system::``) of the systems' docstrings.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

import ej_drake  # noqa: E402

project = "ej-drake"
author = "the ej-drake authors"
copyright = "ej-drake authors, BSD-3-Clause"
release = version = ej_drake.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "pydrake_system",
    "repo_files",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build"]
myst_heading_anchors = 3

# Docstrings: the signature's types stay in the signature; members in source order.
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "signature"
napoleon_google_docstring = True
napoleon_numpy_docstring = False

html_theme = "alabaster"
html_static_path = ["_static"]
html_css_files = ["pydrake_system.css"]
