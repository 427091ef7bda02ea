"""The protocol every result object follows, so that any of them can be printed, stored and
put in a report the same way.

``summary()``   a dict of the headline numbers (plain Python values, JSON-ready);
``to_dict()``   everything worth keeping, JSON-ready (strict: NaN -> None, arrays -> lists);
                by default the summary;
``to_markdown()`` the summary as a two-column Markdown table;
``repr()``      one line of the summary's scalars, never a whole array;
``_repr_html_()`` the same for notebooks: a small HTML table (what was computed, the verdict
                first, the summary's numbers), built here from ``summary()`` for every class.
"""
from __future__ import annotations

import html

from kneestab._files import jsonable

#: at most this many items in a result's repr
REPR_ITEMS = 6
#: at most this many rows in a result's HTML table (the rest are counted, not shown)
HTML_ROWS = 40
#: summary keys that state a verdict, most telling first; the first present heads the table
VERDICT_KEYS = ("verdict", "statement", "reproduced", "stable", "converged", "returned",
                "whole_cycle_stable_and_feasible", "flagged", "message")


def _scalar(value) -> str | None:
    """A short text of a scalar summary value, None for anything longer (lists, dicts)."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, (int, float)):
        return f"{value:.4g}"
    if isinstance(value, str):
        return repr(value if len(value) <= 40 else value[:37] + "...")
    return None


def _rows(summary: dict, prefix: str = ""):
    for key, value in summary.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _rows(value, f"{name}.")
        elif isinstance(value, (list, tuple)):
            short = [_scalar(v) for v in value]
            yield name, (", ".join(short) if len(value) <= 8 and None not in short
                         else f"{len(value)} items")
        else:
            text = _scalar(value)
            yield name, (text.strip("'") if text is not None else type(value).__name__)


def markdown_table(summary: dict) -> str:
    """A summary dict as a Markdown table (nested dicts flattened to dotted names)."""
    lines = ["| quantity | value |", "|---|---|"]
    lines += [f"| {k} | {str(v).replace('|', '/')} |" for k, v in _rows(summary)]
    return "\n".join(lines)


def _html_value(value) -> str:
    """A summary value as short text for an HTML cell (not yet escaped): numbers to 4
    significant digits, short lists inline, anything long counted instead of shown."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value if len(value) <= 200 else value[:197] + "..."
    if isinstance(value, (list, tuple)):
        if not value:
            return "none"
        if len(value) <= 8 and all(isinstance(v, (int, float, str, type(None))) for v in value):
            inner = ", ".join(_html_value(v) for v in value)
            return f"[{inner}]" if len(value) == 2 and all(
                isinstance(v, (int, float, type(None))) for v in value) else inner
        if len(value) <= 4 and all(isinstance(v, (list, tuple)) and len(v) <= 3 for v in value):
            return "; ".join(_html_value(list(v)) for v in value)
        return f"{len(value)} items"
    if isinstance(value, dict):
        return f"{len(value)} entries"
    return type(value).__name__


def _html_rows(summary: dict, prefix: str = "", depth: int = 0):
    """(name, text) rows, nested dicts flattened to dotted names two levels deep."""
    for key, value in summary.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value and depth < 2:
            yield from _html_rows(value, f"{name}.", depth + 1)
        else:
            yield name, _html_value(value)


def _caption(obj) -> str:
    """What was computed, after the class name: the class's own one-line repr when it has
    one (without the name), else the first sentence of its docstring."""
    cls = type(obj)
    if any("__repr__" in vars(c) for c in cls.__mro__[:cls.__mro__.index(Reported)]):
        return repr(obj).strip("<>").removeprefix(cls.__name__).strip()
    doc = " ".join((cls.__doc__ or "").split()).replace("``", "")
    return doc.split(". ")[0].rstrip(".")


def html_table(obj, summary: dict) -> str:
    """The HTML of a result (``Reported._repr_html_``): caption, verdict row, summary rows."""
    esc = html.escape
    verdict = next((k for k in VERDICT_KEYS if k in summary), None)
    rows = list(_html_rows({k: v for k, v in summary.items() if k != verdict}))
    shown, hidden = rows[:HTML_ROWS], len(rows) - HTML_ROWS
    lines = ['<table class="kneestab-result">',
             f'<caption style="text-align:left"><b>{esc(type(obj).__name__)}</b> '
             f"{esc(_caption(obj))}</caption>",
             "<thead><tr><th>quantity</th><th>value</th></tr></thead>", "<tbody>"]
    if verdict is not None:
        lines.append(f"<tr><th>{esc(verdict)}</th>"
                     f"<td><b>{esc(_html_value(summary[verdict]))}</b></td></tr>")
    elif isinstance(summary.get("fraction_stable_and_feasible"), (int, float)):
        lines.append(f"<tr><th>verdict</th><td><b>stable and feasible at "
                     f"{summary['fraction_stable_and_feasible']:.0%} of the samples</b></td></tr>")
    lines += [f'<tr><td>{esc(k)}</td><td style="text-align:right">{esc(v)}</td></tr>'
              for k, v in shown]
    if hidden > 0:
        lines.append(f"<tr><td colspan=\"2\">… {hidden} more (see summary())</td></tr>")
    lines += ["</tbody>", "</table>"]
    return "\n".join(lines)


class Reported:
    """Mixin of the result protocol (module docstring); a class defines ``summary()``."""

    def summary(self) -> dict:
        raise NotImplementedError

    def to_dict(self) -> dict:
        """Everything worth keeping, JSON-ready (default: the summary)."""
        return jsonable(self.summary())

    def to_markdown(self) -> str:
        """The summary as a Markdown table."""
        return markdown_table(jsonable(self.summary()))

    def _repr_html_(self) -> str:
        """A small HTML table for notebooks: what was computed, the verdict, key numbers."""
        return html_table(self, jsonable(self.summary()))

    def __repr__(self) -> str:
        items = []
        for key, value in jsonable(self.summary()).items():
            text = _scalar(value)
            if text is not None:
                items.append(f"{key}={text}")
            if len(items) == REPR_ITEMS:
                break
        return f"<{type(self).__name__} {', '.join(items)}>"
