"""Sphinx configuration of the API reference (built from the docstrings).

Build: ``python -m sphinx -b html docs/api docs/_build/api`` (needs the ``docs`` extra);
``tests/test_api_docs.py`` runs the same build.
"""

project = "ltpda_py"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.autosummary"]
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autosummary_generate = False
html_theme = "alabaster"
exclude_patterns = ["_build"]

