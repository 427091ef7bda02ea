"""The protocol every result object follows, so that any of them can be printed, stored and
put in a report the same way.

``summary()``   a dict of the headline numbers (plain Python values, JSON-ready);
``to_dict()``   everything worth keeping, JSON-ready (strict: NaN -> None, arrays -> lists);
                by default the summary;
``to_markdown()`` the summary as a two-column Markdown table;
``repr()``      one line of the summary's scalars, never a whole array.
"""
from __future__ import annotations

from kneestab._files import jsonable

#: at most this many items in a result's repr
REPR_ITEMS = 6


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

    def __repr__(self) -> str:
        items = []
        for key, value in jsonable(self.summary()).items():
            text = _scalar(value)
            if text is not None:
                items.append(f"{key}={text}")
            if len(items) == REPR_ITEMS:
                break
        return f"<{type(self).__name__} {', '.join(items)}>"
