"""Sphinx configuration of the impedance_synth documentation (built by ``make docs``).

The notebooks of ``notebooks/`` (seen through the git-ignored link ``docs/notebooks``) are
executed by myst-nb when they change (a new output folder executes them all): their outputs on
the site come from that execution only, never from stored files.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")


def _link_notebooks() -> None:
    """Make ``docs/notebooks`` a link to ``notebooks/`` (Sphinx reads only below its source folder).

    A link rather than a copy: the notebooks run in their own folder, where their relative paths
    (``../problems``) hold.
    """
    link = DOCS / "notebooks"
    if not link.is_symlink():
        link.symlink_to(Path("..") / "notebooks", target_is_directory=True)


_link_notebooks()

project = "impedance_synth"
author = "the impedance_synth authors"
copyright = "the impedance_synth authors"
release = version = "0.1.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_nb",
    "cli_reference",
    "docstrings",
    "spec_reference",
    "api_modules",
]

exclude_patterns = ["_build", "**.ipynb_checkpoints", "_ext"]
default_role = "py:obj"  # `name` in a docstring links to the object when it can
root_doc = "index"

# autodoc + numpydoc
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"         # numpydoc sections say the types, shapes and units
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()   # numpydoc's own style validation is off
numpydoc_xref_param_type = False

# myst-nb: execute every notebook at build time; a failing cell fails the build
nb_execution_mode = "force"        # every build executes every notebook: outputs always come from this code
nb_execution_timeout = 600         # s per cell
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
myst_enable_extensions = ["dollarmath", "amsmath"]

html_theme = "pydata_sphinx_theme"
html_title = "impedance_synth"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}
html_static_path: list[str] = []
