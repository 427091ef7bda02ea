"""The report of a leg-press fit (``kneestab.legpress``): parameters.toml for ``kneestab
analyze --params``, fit.json, fit.md and fit.png (measured against simulated courses)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from kneestab.data import write_params
from kneestab.legpress import parameter_info
from kneestab.report import style
from kneestab.report.bundle import write_bundle
from kneestab.report.figures import subplots
from kneestab.report.style import styled


@styled
def legpress_figure(fit, title: str | None = None):
    """Measured vs simulated force and leg extension per trial (one row per trial)."""
    n = max(len(fit.trials), 1)
    fig, axes = subplots(n, 2, figsize=(style.DOUBLE, 1.7 * n + 1.1), squeeze=False)
    for row, tr in zip(axes, fit.trials):
        ax = row[0]
        ax.plot(tr.t, tr.F, ".", ms=1.5, color=style.MEASURED, label="measured")
        ax.plot(tr.t, tr.F_sim, "-", color=style.CYCLE[0], lw=1.2, label="model")
        ax.set_ylabel("F (N)")
        ax.set_title(f"{tr.name}: F, rms {tr.rms_F:.3g} N, R² {tr.r2_F:.4f}")
        ax = row[1]
        ax.plot(tr.t, tr.X, ".", ms=1.5, color=style.MEASURED)
        ax.plot(tr.t, tr.X_sim, "-", color=style.CYCLE[0], lw=1.2,
                label="model" if tr.kind == "concentric" else "held (not fitted)")
        ax.set_ylabel("X (m)")
        quality = (f"rms {tr.rms_X * 1000:.3g} mm, R² {tr.r2_X:.4f}"
                   if tr.kind == "concentric" else "isometric")
        ax.set_title(f"{tr.name}: X, {quality}")
    for ax in axes.ravel():
        ax.set_xlabel("t (s)")
    style.figure_legend(fig)
    info = parameter_info()
    est = ", ".join(f"{k} = {v:.5g} {info[k]['unit'] if k in info else ''}".rstrip()
                    for k, v in fit.params.items())
    fig.suptitle(title or (f"Leg-press fit ({'converged' if fit.converged else 'NOT converged'}"
                           f")\n{est}"))
    return fig


#: the files write_report may write (the CLI's --out check and --overwrite use them)
FILES = ("parameters.toml", "fit.json", "fit.md", "fit.png")


def write_report(fit, out, subject: Mapping | None = None,
                 source: str = "kneestab fit") -> dict:
    """parameters.toml (``subject``'s values with the estimates of fiso_e, vmax_e, pmax_e in
    [parameters], activation_rate in [legpress]; readable by ``kneestab analyze --params``,
    which warns if the fit did not converge or held parameters: [provenance] ``converged``
    and ``held``), fit.json, fit.md and fit.png into ``out`` (atomic writes); returns their
    paths. A fit that failed (no finite estimates) writes no parameters.toml."""
    out = Path(out)
    paths = {}
    estimated = all(math.isfinite(v) for v in fit.params.values())
    if estimated:
        muscle = {k: v for k, v in fit.params.items() if k != "activation_rate"}
        comment = ([] if fit.converged else
                   ["the fit did NOT converge: these values are not a solution"])
        if fit.held:
            comment.append(f"{', '.join(fit.held)}: not estimated (the trials carry no "
                           "information on them), held at their start values")
        # intervals only where they are finite (TOML has no null)
        ci = {f"ci_{k}": list(v) for k, v in fit.ci.items() if all(map(math.isfinite, v))}
        paths["parameters"] = write_params(
            out / "parameters.toml", {**dict(subject or {}), **muscle},
            legpress={"activation_rate": fit.params["activation_rate"]},
            provenance={"source": source, "trials": [t.name for t in fit.trials],
                        "converged": fit.converged, "confidence": fit.confidence, **ci,
                        "not_identifiable": fit.not_identifiable, "held": list(fit.held)},
            comment="\n".join(comment) or None)
    where = ("The estimates are in parameters.toml, readable by `kneestab analyze --params`."
             if estimated else "The fit failed: no parameters.toml is written.")
    text = "\n".join(
        ["# kneestab fit: leg-press identification", "", "```", fit.table(), "```", "",
         f"Figure: fit.png (measured vs simulated force and position per trial). {where}", ""])
    bundle = write_bundle(out, "fit", fit.to_dict(), text, {"fit": legpress_figure(fit)})
    return {**paths, "json": bundle["json"], "markdown": bundle["markdown"],
            "figure": bundle["fit"]}
