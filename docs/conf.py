"""Sphinx configuration of the brake_mol documentation.

Build: ``pip install -e ".[docs]" && python -m sphinx -W --keep-going -b html docs docs/_build/html``.
The tutorials (``docs/tutorials/*.md``, MyST notebooks) are executed at every build; the API
reference is generated from the numpydoc docstrings, the CLI reference from the argparse
parser, the scene-field table from ``brake_mol.scene.fields`` and the validation pages from
the reports in ``validation/``.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))

import brake_mol  # noqa: E402

project = "brake_mol"
author = "the brake_mol developers"
copyright = "2026, the brake_mol developers"
release = brake_mol.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
    "sphinxarg.ext",
    "brake_mol_docs",  # docs/_ext: the scene-field table and the validation pages
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "jupyter_execute"]

# MyST and the executed tutorials
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "force"  # every tutorial runs at every build: none can drift
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

# API reference
autosummary_generate = True
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()
numpydoc_xref_param_type = False


html_theme = "pydata_sphinx_theme"
html_title = f"brake_mol {release}"
html_theme_options = {
    "navigation_depth": 3,
    "show_toc_level": 2,
    "navbar_align": "left",
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_show_sourcelink = False

suppress_warnings = ["mystnb.unknown_mime_type"]
