"""MkDocs hooks: the configuration reference is rendered from the pydantic models at build time."""

from __future__ import annotations

MARKER = "<!-- config-reference -->"


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Replace the marker in ``configuration.md`` with ``asyncmsn.config.reference.render()``."""
    if MARKER not in markdown:
        return markdown
    from asyncmsn.config.reference import render

    return markdown.replace(MARKER, render())
