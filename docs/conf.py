"""Sphinx configuration: MyST Markdown pages and autodoc for the API reference."""

project = "hybrid"
author = "the hybrid developers"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon"]
source_suffix = {".md": "markdown"}
myst_enable_extensions = ["deflist"]
exclude_patterns = ["_build"]
html_theme = "alabaster"

# Model listings are fenced as ```ha; show them as plain text (there is no Pygments lexer for the DSL).
from pygments.lexers.special import TextLexer  # noqa: E402
from sphinx.highlighting import lexers  # noqa: E402

lexers["ha"] = TextLexer()
