"""Text from files, made safe for the format it lands in: Markdown, a code span, a figure.

A report shows strings that a file chose: a trial's name, marker and analog labels, EMG
channel names, C3D parameters, CSV metadata, a study's name, the command line's file names.
Each enters the report's text through one function of this module, at the point where the
Markdown (or the figure's text) is written, never in the data objects, so nothing is escaped
twice and the JSON beside the report keeps the raw strings (``json.dumps`` escapes for JSON):

- :func:`markdown_text`: backslash-escapes the Markdown metacharacters that could turn a
  label into markup (``\\ ` * _ [ ] < > | & ~ $``: emphasis, code, links, raw HTML, table
  cells, entities, strikethrough, math) and turns line breaks into spaces, so a label stays
  one piece of text on its line and one cell of a table. ``kneestab.report.html.inline``
  reads the escapes back (``\\X`` shows X, as text), so the HTML page shows the label as the
  file wrote it, HTML-escaped: no markup or script of a label survives.
- :func:`markdown_code`: the same text as a code span, or escaped text where a backtick or a
  bar would end the span or the table cell.
- :func:`figure_text`: for Matplotlib, which parses a pair of ``$`` as mathtext (and raises
  on bad mathtext): each ``$`` escaped, so the label is drawn as written.

CSV cells are the data layer's (``kneestab.data.csv_files.spreadsheet_cell``): kneestab's CSV
files carry no text cells besides their fixed headers and the ``# key: value`` metadata.
"""
from __future__ import annotations

import re

#: the characters markdown_text escapes with a backslash
MARKDOWN_SPECIAL = "\\`*_[]<>|&~$"
_SPECIAL = re.compile("([" + re.escape(MARKDOWN_SPECIAL) + "])")
_BREAKS = re.compile(r"[\r\n\u2028\u2029\x0b\x0c\x85]+")


def _one_line(text) -> str:
    """``text`` as one line: line breaks (and NUL, which no format wants) become spaces."""
    return _BREAKS.sub(" ", str(text)).replace("\x00", " ")


def markdown_text(text) -> str:
    """``text`` (any object, as ``str``) as Markdown that shows it literally on one line.

    Parameters
    ----------
    text : object
        A string from a file (or anything whose ``str`` is one).

    Returns
    -------
    str
        The text with each of :data:`MARKDOWN_SPECIAL` backslash-escaped and line breaks
        turned into spaces: one table cell stays one cell, ``<script>`` stays text.
    """
    return _SPECIAL.sub(r"\\\1", _one_line(text))


def markdown_code(text) -> str:
    """``text`` as a Markdown code span, or as :func:`markdown_text` where a backtick or a
    bar (which ends a table cell even inside a code span) would break the span."""
    line = _one_line(text)
    if "`" in line or "|" in line or not line.strip():
        return markdown_text(line)
    return f"`{line}`"


def figure_text(text) -> str:
    """``text`` for a Matplotlib title, label or legend entry: each ``$`` escaped (no
    mathtext from a file)."""
    return str(text).replace("$", r"\$")
