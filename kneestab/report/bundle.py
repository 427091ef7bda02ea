"""One writer for every report: data (JSON), text (Markdown) and figures (PNG) into a folder.

Each file is written atomically (a temporary file, then a rename), so a report folder never
holds half a file; the figures come first and the JSON last, so a complete JSON means the
report beside it is complete too.
"""
from __future__ import annotations

from pathlib import Path

from kneestab._files import atomic_write_json, atomic_write_text
from kneestab.report.figures import save_figure

#: resolution of report figures
DPI = 110


def write_bundle(out, name: str, data: dict, markdown: str, figures: dict, *,
                 dpi: int = DPI) -> dict[str, Path]:
    """``<name>.json`` (``data``, strict JSON), ``<name>.md`` and ``<figure>.png`` for every
    item of ``figures`` (name -> ``matplotlib.figure.Figure``) into the folder ``out``;
    returns the paths: ``{"json", "markdown", <figure names>}``."""
    out = Path(out)
    paths = {}
    for fig_name, fig in figures.items():
        paths[fig_name] = save_figure(fig, out / f"{fig_name}.png", dpi=dpi)
    paths["markdown"] = atomic_write_text(out / f"{name}.md", markdown)
    paths["json"] = atomic_write_json(out / f"{name}.json", data)
    return {"json": paths.pop("json"), "markdown": paths.pop("markdown"), **paths}
