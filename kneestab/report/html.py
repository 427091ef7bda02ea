"""The HTML of a report: its Markdown turned into one self-contained page.

Every report is written once, as Markdown (``kneestab.report.bundle.document``); the HTML is
that Markdown converted, with each image line ``![caption](name.png)`` replaced by the figure
itself as a ``data:`` URI, a small inline style sheet, and nothing fetched from elsewhere:
the page can be mailed, archived or attached as a supplement and still shows everything.

Why not a Markdown package: kneestab writes a small, fixed subset of Markdown (headings,
paragraphs, ``- `` lists, pipe tables with alignment, fenced code, ``**bold**``, ``*em*``,
```code```, image lines), and a converter of exactly that subset is a page of code that adds
no dependency; anything else in the text is shown as text, escaped, never as markup.
"""
from __future__ import annotations

import html
import re
from collections.abc import Mapping

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 62rem;
       margin: 2rem auto; padding: 0 1rem; line-height: 1.45; color: #1a1a1a; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2rem; } h3 { font-size: 1.05rem; }
.verdict { font-size: 1.1rem; padding: 0.7rem 1rem; background: #f3f6fa;
           border-left: 4px solid #0072b2; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.5rem; vertical-align: top; }
th { background: #f0f0f0; }
code { font-size: 0.9em; background: #f5f5f5; padding: 0 0.2em; }
pre { background: #f5f5f5; padding: 0.6rem; overflow-x: auto; }
figure { margin: 1.2rem 0; } figure img { max-width: 100%; height: auto; }
figcaption { font-size: 0.9rem; color: #444; }
"""

_IMAGE = re.compile(r"^!\[(?P<alt>[^\]]*)\]\((?P<src>[^)\s]+)\)$")
_HEADING = re.compile(r"^(#{1,6})\s+(.*)$")
_ALIGN = {"left": "", "right": ' style="text-align:right"', "center": ' style="text-align:center"'}


#: a backslash escape (any ASCII punctuation, as CommonMark) or a code span
_TOKEN = re.compile(r"\\([!-/:-@\[-`{-~])|`([^`]+)`")
_HOLE = re.compile("\x00(\\d+)\x00")


def inline(text: str) -> str:
    """One line of Markdown as HTML: escaped, with ```code```, ``**bold**``, ``*em*`` and
    backslash escapes (``\\X`` shows X as text, never as markup: what
    ``kneestab.report.escape.markdown_text`` writes)."""
    pieces: list[str] = []

    def hole(match) -> str:
        char, code = match.group(1), match.group(2)
        pieces.append(html.escape(char) if char is not None
                      else f"<code>{html.escape(code)}</code>")
        return f"\x00{len(pieces) - 1}\x00"

    s = _TOKEN.sub(hole, text.replace("\x00", "\ufffd"))
    s = html.escape(s)
    s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
    s = re.sub(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])", r"<em>\1</em>", s)
    return _HOLE.sub(lambda m: pieces[int(m.group(1))], s)


def unescape(text: str) -> str:
    """The text a line of Markdown shows, without markup (an image's ``alt``): backslash
    escapes resolved, code spans' backticks dropped."""
    return _TOKEN.sub(lambda m: m.group(1) if m.group(1) is not None else m.group(2), text)


def _cells(line: str) -> list[str]:
    """The cells of a pipe-table row: split at each bar not escaped by a backslash (``\\|``
    is a literal bar inside a cell; ``\\\\`` a literal backslash)."""
    body = line.strip()
    cells, cell, i, closed = [], [], 0, False
    while i < len(body):
        char = body[i]
        closed = char == "|"
        if char == "\\" and i + 1 < len(body):
            cell.append(body[i:i + 2])
            i += 2
            continue
        if closed:
            cells.append("".join(cell))
            cell = []
        else:
            cell.append(char)
        i += 1
    if not closed:
        cells.append("".join(cell))
    if body.startswith("|"):
        cells = cells[1:]
    return [c.strip() for c in cells]


def _alignment(cell: str) -> str:
    cell = cell.strip()
    if cell.startswith(":") and cell.endswith(":"):
        return "center"
    return "right" if cell.endswith(":") else "left"


def _table(lines: list[str]) -> str:
    head = _cells(lines[0])
    aligns = [_alignment(c) for c in _cells(lines[1])] if len(lines) > 1 else []
    aligns += ["left"] * (len(head) - len(aligns))
    rows = ["<table>", "<thead><tr>" + "".join(
        f"<th{_ALIGN[a]}>{inline(c)}</th>" for c, a in zip(head, aligns)) + "</tr></thead>",
        "<tbody>"]
    for line in lines[2:]:
        rows.append("<tr>" + "".join(f"<td{_ALIGN[a]}>{inline(c)}</td>"
                                     for c, a in zip(_cells(line), aligns)) + "</tr>")
    return "\n".join(rows + ["</tbody></table>"])


def slug(text: str) -> str:
    """An anchor for a heading: lower case, words joined by '-'."""
    return re.sub(r"[^\w]+", "-", text.lower()).strip("-") or "section"


def markdown_to_html(markdown: str, images: Mapping[str, str] | None = None, *,
                     title: str = "kneestab report") -> str:
    """A self-contained HTML page of ``markdown`` (the subset of the module docstring).

    ``images`` maps an image line's file name (``trajectory.png``) to the ``src`` to use
    instead (a ``data:`` URI); an image line whose file has none is kept as its caption
    only, so the page never refers to a file beside it. The first paragraph after the
    title, when it is all bold (the report's verdict), is set off as the verdict.
    """
    images = dict(images or {})
    lines = markdown.splitlines()
    body: list[str] = []
    paragraph: list[str] = []
    seen_anchors: set[str] = set()

    def flush():
        if paragraph:
            text = " ".join(s.strip() for s in paragraph)
            verdict = (not any(b.startswith("<p") or b.startswith("<h2") for b in body)
                       and re.fullmatch(r"\*\*.+\*\*", text) is not None)
            cls = ' class="verdict"' if verdict else ""
            body.append(f"<p{cls}>{inline(text)}</p>")
            paragraph.clear()

    i = 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            j = i + 1
            while j < len(lines) and not lines[j].strip().startswith("```"):
                j += 1
            body.append("<pre><code>" + html.escape("\n".join(lines[i + 1:j])) + "</code></pre>")
            i = j + 1
            continue
        if (m := _HEADING.match(stripped)):
            flush()
            level, text = len(m.group(1)), m.group(2)
            anchor = slug(text)
            while anchor in seen_anchors:
                anchor += "-"
            seen_anchors.add(anchor)
            body.append(f'<h{level} id="{anchor}">{inline(text)}</h{level}>')
        elif stripped.startswith("|"):
            flush()
            j = i
            while j < len(lines) and lines[j].strip().startswith("|"):
                j += 1
            body.append(_table(lines[i:j]))
            i = j
            continue
        elif stripped.startswith("- "):
            flush()
            items = []
            while i < len(lines) and lines[i].strip().startswith("- "):
                items.append(f"<li>{inline(lines[i].strip()[2:])}</li>")
                i += 1
            body.append("<ul>\n" + "\n".join(items) + "\n</ul>")
            continue
        elif (m := _IMAGE.match(stripped)):
            flush()
            alt, src = m.group("alt"), m.group("src")
            img = (f'<img src="{html.escape(images[src], quote=True)}" '
                   f'alt="{html.escape(unescape(alt), quote=True)}">' if src in images else "")
            body.append(f"<figure>{img}<figcaption>{inline(alt)}</figcaption></figure>")
        elif not stripped:
            flush()
        else:
            paragraph.append(line)
        i += 1
    flush()
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
            + "\n".join(body) + "\n</body>\n</html>\n")
