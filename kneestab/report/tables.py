"""Tables as Markdown: the parameters of a variant with their units and sources."""
from __future__ import annotations

from kneestab.core import Model


def parameter_table(knee: str = "hinge", flexor: str = "mono") -> str:
    """Markdown table of every parameter: name, default, unit, meaning, source."""
    rows = ["| name | default | unit | meaning | source |", "|---|---|---|---|---|"]
    for info in Model(knee, flexor).parameter_info.values():
        rows.append(f"| `{info.name}` | {info.default:.6g} | {info.unit} | {info.description} "
                    f"| {info.source} |")
    return "\n".join(rows)
