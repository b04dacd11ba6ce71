"""``report.html``: the Markdown of ``report.md`` as one self-contained HTML page.

The page is rendered from the very text of ``report.md`` (one source for both), for the
subset of Markdown the report writes: headings, paragraphs, ``- `` lists, pipe tables,
fenced code blocks, images, inline code and bold. Every image is embedded as a base64
PNG data URI, so the page opens from the disk, moved or mailed, without its folder.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

HTML_NAME = "report.html"

_STYLE = """body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em;line-height:1.4}
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:.2em .5em;text-align:left}
th{background:#eee}pre{background:#f6f6f6;padding:.6em;overflow-x:auto}img{max-width:100%}code{background:#f3f3f3}"""

_IMAGE = re.compile(r"^!\[(?P<alt>[^\]]*)\]\((?P<file>[^)]+)\)$")
_INLINE = re.compile(r"`([^`]+)`|\*\*([^*]+)\*\*")


def _inline(text: str) -> str:
    """Escape ``text`` and render its `code` and **bold** spans."""
    out, end = [], 0
    for match in _INLINE.finditer(text):
        out.append(html.escape(text[end:match.start()]))
        code, bold = match.groups()
        out.append(f"<code>{html.escape(code)}</code>" if code is not None else f"<strong>{_inline(bold)}</strong>")
        end = match.end()
    out.append(html.escape(text[end:]))
    return "".join(out)


def _cells(row: str) -> list[str]:
    return [cell.strip() for cell in row.strip().strip("|").split("|")]


def _table(rows: list[str]) -> list[str]:
    """A pipe table: the first row is the header, the second the ``|---|`` rule."""
    out = ["<table>", "<tr>" + "".join(f"<th>{_inline(c)}</th>" for c in _cells(rows[0])) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in _cells(row)) + "</tr>" for row in rows[2:]]
    return out + ["</table>"]


def _image(alt: str, file: str, folder: Path) -> str:
    data = base64.b64encode((folder / file).read_bytes()).decode("ascii")
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}"></figure>'


def _blocks(lines: list[str]):
    """Split Markdown lines into (kind, lines) blocks: code, table, list, heading, image, paragraph."""
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
        elif line.startswith("```"):
            end = next((k for k in range(i + 1, len(lines)) if lines[k].startswith("```")), len(lines))
            yield "code", lines[i + 1:end]
            i = end + 1
        else:
            kind = _kind(line)
            if kind in ("heading", "image"):
                yield kind, [line]
                i += 1
                continue
            end = i + 1
            while end < len(lines) and lines[end].strip() and not lines[end].startswith(("```", "#")) \
                    and _kind(lines[end]) == kind:
                end += 1
            yield kind, lines[i:end]
            i = end


def _kind(line: str) -> str:
    """The block a non-blank, non-fence line starts or continues: table, list, heading, image or paragraph."""
    return ("table" if line.startswith("|") else "list" if line.startswith("- ") else
            "heading" if line.startswith("#") else "image" if _IMAGE.match(line) else "paragraph")


def markdown_to_html(markdown: str, folder: str | Path, title: str) -> str:
    """The whole page for ``markdown``, its images read from ``folder`` and embedded.

    Parameters
    ----------
    markdown : str
        The text of ``report.md``.
    folder : path
        Where the images that the Markdown names are.
    title : str
        The page's ``<title>``.
    """
    folder = Path(folder)
    body = []
    for kind, block in _blocks(markdown.splitlines()):
        if kind == "code":
            body.append("<pre><code>" + html.escape("\n".join(block)) + "</code></pre>")
        elif kind == "table":
            body += _table(block)
        elif kind == "list":
            body += ["<ul>", *[f"<li>{_inline(line[2:])}</li>" for line in block], "</ul>"]
        elif kind == "heading":
            level = len(block[0]) - len(block[0].lstrip("#"))
            body.append(f"<h{level}>{_inline(block[0][level:].strip())}</h{level}>")
        elif kind == "image":
            match = _IMAGE.match(block[0])
            body.append(_image(match["alt"], match["file"], folder))
        else:
            body.append("<p>" + _inline(" ".join(block)) + "</p>")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
            + "\n".join(body) + "\n</body>\n</html>\n")
