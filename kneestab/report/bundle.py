"""One writer for every report: data (JSON), text (Markdown and HTML) and figures into a folder.

A report is one Markdown document (:func:`document`): the title, the verdict first, the
report's own sections, its figures (image lines linking the files beside it), the parameters
in use with their units and sources, and what made it (the command line and the kneestab
version). :func:`write_bundle` writes, for a report ``name``:

- every figure in each requested format (``png`` at :data:`DPI`, ``svg``, ``pdf``);
- ``name.md``, the document, and ``name.html``, the same document as one self-contained page
  (``kneestab.report.html``: figures embedded as ``data:`` URIs, tables as tables);
- ``name.json`` last, with ``made_by`` (version, command line) added.

Each file is written atomically (a temporary file, then a rename), so a report folder never
holds half a file; the figures come first and the JSON last, so a complete JSON means the
report beside it is complete too.
"""
from __future__ import annotations

import base64
import io
from collections.abc import Iterable, Mapping
from pathlib import Path

from kneestab._files import atomic_write_json, atomic_write_text
from kneestab.config import VERSION
from kneestab.errors import InputError
from kneestab.report.escape import markdown_code
from kneestab.report.figures import save_figure
from kneestab.report.html import markdown_to_html, unescape
from kneestab.report.style import DPI  # resolution of report figures (PNG), one home

#: the figure formats a report can be written in; the first is the default
FORMATS = ("png", "svg", "pdf")
#: what the report says made it when no command line is given (the Python API)
NO_COMMAND = "the kneestab Python API (no command line)"
#: the formats a Markdown viewer shows as images, the preferred first
_LINKED = ("png", "svg", "pdf")
_MIME = {"png": "image/png", "svg": "image/svg+xml"}


def figure_formats(formats: str | Iterable[str] | None = None) -> tuple[str, ...]:
    """``formats`` (None: png; ``"png,svg"``; or a sequence of names) as a tuple of
    :data:`FORMATS`, in the order given, each once; an unknown one is an ``InputError``."""
    if formats is None:
        return FORMATS[:1]
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    out: list[str] = []
    for item in items:
        for name in str(item).split(","):
            name = name.strip().lower().lstrip(".")
            if name not in FORMATS:
                raise InputError(f"figure format {name!r}: use {', '.join(FORMATS)}")
            if name not in out:
                out.append(name)
    if not out:
        raise InputError(f"no figure format given: use {', '.join(FORMATS)}")
    return tuple(out)


def figure_file(name: str, formats=None) -> str:
    """The file a report's Markdown links for figure ``name``: PNG if written, else SVG,
    else PDF."""
    written = figure_formats(formats)
    return f"{name}.{next(f for f in _LINKED if f in written)}"


def made_by(command: str | None = None) -> dict:
    """What made a report: the kneestab version and the command line (JSON-ready)."""
    return {"kneestab_version": VERSION, "command": command or NO_COMMAND}


def values_table(values: Mapping[str, Mapping[str, float]], info: Mapping[str, object]) -> str:
    """Markdown table of parameters: name, unit, one value column per item of ``values``
    (label -> name -> value; "—" where that column has no such parameter), meaning, source.
    ``info``: name -> its description (a ``ParameterInfo`` or a dict with ``unit``,
    ``description``, ``source``), in the order of the rows."""
    def field(item, key):
        return item[key] if isinstance(item, Mapping) else getattr(item, key)

    labels = list(values)
    rows = ["| parameter | unit | " + " | ".join(labels) + " | meaning | source |",
            "|---|---|" + "---:|" * len(labels) + "---|---|"]
    for name, item in info.items():
        cells = [f"{values[label][name]:.6g}" if name in values[label] else "—"
                 for label in labels]
        rows.append(f"| `{name}` | {field(item, 'unit') or '1'} | " + " | ".join(cells)
                    + f" | {field(item, 'description')} | {field(item, 'source')} |")
    return "\n".join(rows)


def document(title: str, verdict: str, body: str, figures: Mapping[str, str],
             parameters: str | None, *, command: str | None = None, formats=None,
             parameters_note: str = "") -> str:
    """A report as Markdown: ``# title``, the ``verdict`` (bold, first), ``body`` (the
    report's own sections), ``## Figures`` (``figures``: name -> caption; one image line
    each, linking :func:`figure_file`), ``## Parameters`` (a :func:`values_table`, after
    ``parameters_note``) and ``## Made by`` (:func:`made_by`)."""
    lines = [f"# {title}", "", f"**{verdict.strip()}**", "", body.strip(), ""]
    if figures:
        lines += ["## Figures", ""]
        for name, caption in figures.items():
            lines += [f"![{caption}]({figure_file(name, formats)})", ""]
        linked = figure_file("", formats).lstrip(".")
        other = [f for f in figure_formats(formats) if f != linked]
        if other:
            lines += [f"Each figure is also written as {', '.join(other).upper()} "
                      "beside this file (same name).", ""]
    if parameters:
        lines += ["## Parameters", ""]
        lines += [parameters_note, ""] if parameters_note else []
        lines += [parameters, ""]
    who = made_by(command)
    how = markdown_code(command) if command else who["command"]
    lines += ["## Made by", "", f"{how} with kneestab {who['kneestab_version']}.", ""]
    return "\n".join(lines)


def _data_uri(fig, written: Mapping[str, Path], dpi: int) -> str:
    """The figure for the HTML: the SVG or PNG written, else a PNG rendered in memory."""
    for fmt in ("svg", "png"):
        if fmt in written:
            raw = written[fmt].read_bytes()
            break
    else:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        fmt, raw = "png", buf.getvalue()
    return f"data:{_MIME[fmt]};base64,{base64.b64encode(raw).decode('ascii')}"


def write_bundle(out, name: str, data: dict, markdown: str, figures: dict, *,
                 formats=None, dpi: int = DPI, command: str | None = None,
                 title: str | None = None) -> dict[str, Path]:
    """Write a report into the folder ``out``: every item of ``figures`` (name ->
    ``matplotlib.figure.Figure``) as ``<figure>.<format>`` for each of ``formats``
    (:func:`figure_formats`; PNG at ``dpi``), ``<name>.md`` (``markdown``, best made by
    :func:`document`), ``<name>.html`` (the same, self-contained, figures embedded) and
    ``<name>.json`` (``data`` with ``made_by``, strict JSON) last.

    Returns the paths: ``{"json", "markdown", "html", <figure names>}`` (a figure's path is
    that of its first format) and ``"<figure>.<format>"`` for its other formats."""
    out = Path(out)
    formats = figure_formats(formats)
    figure_paths: dict[str, Path] = {}
    images = {}
    for fig_name, fig in figures.items():
        written = {fmt: save_figure(fig, out / f"{fig_name}.{fmt}",
                                    **({"dpi": dpi} if fmt == "png" else {}))
                   for fmt in formats}
        figure_paths[fig_name] = written[formats[0]]
        figure_paths.update({p.name: p for f, p in written.items() if f != formats[0]})
        images[figure_file(fig_name, formats)] = _data_uri(fig, written, dpi)
    md = atomic_write_text(out / f"{name}.md", markdown)
    first = next((line[2:] for line in markdown.splitlines() if line.startswith("# ")), name)
    page = atomic_write_text(out / f"{name}.html",
                             markdown_to_html(markdown, images, title=title or unescape(first)))
    js = atomic_write_json(out / f"{name}.json", {**data, "made_by": made_by(command)})
    return {"json": js, "markdown": md, "html": page, **figure_paths}
