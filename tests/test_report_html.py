"""camtip.report.html on hand-written Markdown: each block kind, without a calibration."""

from __future__ import annotations

import pytest

from camtip.report.html import markdown_to_html

pytestmark = pytest.mark.unit


def _body(markdown: str) -> list[str]:
    page = markdown_to_html(markdown, ".", "t").splitlines()
    return page[page.index("<body>") + 1:page.index("</body>")]


def test_each_block_kind_and_a_fence_right_after_a_fence():
    markdown = ("# Result\ntext and `x<1` and **bold**\nmore\n\n```\n```\n| a | b |\n|---|---|\n| 1 | 2 |\n"
                "- one\n- two\n```\nkept <as> is\n```\n")
    assert _body(markdown) == [
        "<h1>Result</h1>", "<p>text and <code>x&lt;1</code> and <strong>bold</strong> more</p>",
        "<pre><code></code></pre>",  # an empty code block closes on the very next line
        "<table>", "<tr><th>a</th><th>b</th></tr>", "<tr><td>1</td><td>2</td></tr>", "</table>",
        "<ul>", "<li>one</li>", "<li>two</li>", "</ul>", "<pre><code>kept &lt;as&gt; is</code></pre>"]
