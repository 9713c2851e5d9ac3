"""Sphinx configuration of the consensus-certify documentation.

Build with ``python -m sphinx -b html docs docs/_build/html``; the test suite builds it with
``-W`` (warnings are errors).  No notebook is executed: the notebooks are not part of the site.
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # document the checkout, installed or not
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

project = "consensus-certify"
author = "consensus-certify contributors"
copyright = "2024, consensus-certify contributors"
release = version = "0.1.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "registry_tables",  # docs/_ext: the errata and checks, read from proofs_check
]

exclude_patterns = ["_build"]
root_doc = "index"
language = "en"

# API reference: every module is listed explicitly in api/*.rst (no import-time discovery,
# no generated stub files).
autosummary_generate = False
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
suppress_warnings = ["ref.citation"]  # numpydoc References entries need not be cited in the text

# numpydoc: render the docstrings, do not audit them (the docstrings are the project's own
# reading of the thesis; validation is not part of the build).
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks = set()
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = "consensus-certify"
html_static_path = []
