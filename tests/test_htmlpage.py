"""The report's Markdown renders as CommonMark with tables: a pipe inside a cell stays in its
cell, verdict cells get their classes, headings their ids, raw HTML is shown as text, and
figures embedded as data URIs survive."""

import re

from twr.report.html import table_cell, to_html


def _rows(html: str) -> list[list[str]]:
    return [
        re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", row)
        for row in re.findall(r"<tr>(.*?)</tr>", html, re.S)
    ]


def test_a_pipe_inside_a_cell_keeps_the_table_two_columns():
    choice = "Q = diag(q | rate) on (ẋ − ẋref, θ, θ̇) | R = r"
    html = to_html(f"| what | choice |\n|---|---|\n| LQR weights | {table_cell(choice)} |\n")
    rows = _rows(html)
    assert [len(r) for r in rows] == [2, 2]
    assert rows[1][1] == "Q = diag(q | rate) on (ẋ − ẋref, θ, θ̇) | R = r"


def test_line_breaks_inside_a_cell_are_folded():
    assert table_cell("two\nlines") == "two lines"


def test_verdict_cells_and_heading_ids():
    html = to_html(
        "## Claims of E1\n\n| id | verdict |\n|---|---|\n| a | holds |\n| b | partly |\n"
        "| c | does not hold |\n| d | not tested |\n"
    )
    assert '<h2 id="claims-of-e1">' in html
    assert '<td class="v-holds">holds</td>' in html
    assert '<td class="v-partly">partly</td>' in html
    assert '<td class="v-fails">does not hold</td>' in html
    assert "<td>not tested</td>" in html


def test_raw_html_is_text_and_data_uri_figures_survive():
    html = to_html("<script>alert(1)</script>\n\n![fig](data:image/png;base64,iVBORw0KGgo=)\n")
    assert "<script>" not in html and "&lt;script&gt;" in html
    assert 'src="data:image/png;base64,iVBORw0KGgo="' in html
