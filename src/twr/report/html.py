"""Markdown of the report and the errata to HTML, with markdown-it-py (CommonMark plus pipe
tables), the escaping that text needs before it goes into a Markdown table cell, and the
page's style sheet.

The report colours verdict cells and gives headings ids that links can target; both are done
on markdown-it's token stream, so everything else is standard CommonMark.
"""

from __future__ import annotations

import re

from markdown_it import MarkdownIt

__all__ = ["to_html", "table_cell", "VERDICT_CLASSES", "CSS"]

#: CSS class of a table cell whose whole text is a verdict.
VERDICT_CLASSES = {"holds": "v-holds", "partly": "v-partly", "does not hold": "v-fails"}

# Raw HTML in the input is shown as text, not passed through: the report's text comes from
# metrics and user-given names (robot files, scenario files) as well as from this package.
_MD = MarkdownIt("commonmark", {"html": False}).enable("table")


def table_cell(text: object) -> str:
    """``text`` as one Markdown table cell: pipes escaped (a bare ``|`` would split the cell)
    and line breaks folded to spaces (a cell is one line)."""
    return " ".join(str(text).replace("|", "\\|").split())


def _anchor(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def to_html(markdown: str) -> str:
    """HTML of ``markdown``: headings with ids made from their text, verdict cells with the
    classes of :data:`VERDICT_CLASSES`, images kept as written (data URIs included)."""
    tokens = _MD.parse(markdown)
    for opening, inline in zip(tokens, tokens[1:], strict=False):
        if opening.type == "heading_open":
            opening.attrSet("id", _anchor(inline.content))
        elif opening.type == "td_open" and inline.content.strip() in VERDICT_CLASSES:
            opening.attrSet("class", VERDICT_CLASSES[inline.content.strip()])
    return _MD.renderer.render(tokens, _MD.options, {})


#: Style sheet of the report page (img{max-width} keeps embedded figures inside the page).
CSS = """body{font-family:system-ui,sans-serif;max-width:1180px;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:.9em}
td,th{border:1px solid #ccc;padding:.3em .5em;vertical-align:top;text-align:left}
th{background:#f0f0f0}img{max-width:100%}figure{margin:1em 0}code{background:#f4f4f4;
padding:0 .2em}.v-holds{background:#d9f2d9}.v-partly{background:#fff2cc}
.v-fails{background:#f8d0d0}h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}"""
