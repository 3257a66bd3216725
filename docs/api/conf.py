"""Sphinx configuration of the API reference, generated from the docstrings.

Built in the tests (``tests/test_docs.py``) with warnings as errors:
``python -m sphinx -W -b html docs/api build/api``.
"""
import chainsplit

project = "chainsplit"
author = "the chainsplit developers"
release = version = chainsplit.__version__
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
autosummary_generate = True
# "ignore-module-all": a package documents what it defines, not the names it re-exports
autodoc_default_options = {"members": True, "show-inheritance": False, "ignore-module-all": True}
autodoc_typehints = "description"
autodoc_mock_imports = []
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
# numba's compiled dispatchers and dataclass fields are documented by their docstrings only
# ref.python: a class re-exported by its package (numerics.SplitLaw and numerics.laws.SplitLaw)
# is one class found under two names in the type hints
suppress_warnings = ["autosummary.import_cycle", "ref.python"]
nitpicky = False
html_theme = "alabaster"
exclude_patterns = ["_build"]
