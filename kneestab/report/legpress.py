"""The report of a leg-press fit (``kneestab.legpress``): parameters.toml for ``kneestab
analyze --params``, fit.json, fit.md and fit.png (measured against simulated courses)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from kneestab.data import write_params
from kneestab.report.bundle import write_bundle
from kneestab.report.figures import subplots


def legpress_figure(fit, title: str | None = None):
    """Measured vs simulated force and leg extension per trial (one row per trial)."""
    n = max(len(fit.trials), 1)
    fig, axes = subplots(n, 2, figsize=(11, 2.4 * n + 0.8), squeeze=False)
    for row, tr in zip(axes, fit.trials):
        ax = row[0]
        ax.plot(tr.t, tr.F, ".", ms=2, color="0.55", label="measured")
        ax.plot(tr.t, tr.F_sim, "-", color="tab:red", lw=1.4, label="model")
        ax.set_ylabel("F (N)")
        ax.set_title(f"{tr.name}: force, rms {tr.rms_F:.3g} N, R² {tr.r2_F:.4f}", fontsize=9)
        ax.legend(loc="lower right", fontsize=8)
        ax = row[1]
        ax.plot(tr.t, tr.X, ".", ms=2, color="0.55", label="measured")
        ax.plot(tr.t, tr.X_sim, "-", color="tab:blue", lw=1.4,
                label="model" if tr.kind == "concentric" else "held (not fitted)")
        ax.set_ylabel("X (m)")
        quality = (f"rms {tr.rms_X * 1000:.3g} mm, R² {tr.r2_X:.4f}"
                   if tr.kind == "concentric" else "isometric")
        ax.set_title(f"{tr.name}: leg extension, {quality}", fontsize=9)
        ax.legend(loc="lower right", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    est = ", ".join(f"{k} = {v:.5g}" for k, v in fit.params.items())
    fig.suptitle(title or (f"leg-press fit ({'converged' if fit.converged else 'NOT converged'}"
                           f"): {est}"), fontsize=10)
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
