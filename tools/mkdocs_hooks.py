"""mkdocs hooks for the documentation site: the docstrings' Sphinx roles (``:func:`x```) read
as code on the API page, as they would in Sphinx, instead of showing the role's name."""

from __future__ import annotations

import re

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|obj|exc):(?=<code>)")


def on_page_content(html: str, **kwargs) -> str:
    return _ROLE.sub("", html)
