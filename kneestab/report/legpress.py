"""The report of a leg-press fit (``kneestab.legpress``): parameters.toml for ``kneestab
analyze --params``, fit.json, fit.md, fit.html and the figure fit (measured against
simulated courses)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from kneestab.data import write_params
from kneestab.legpress import TRIAL_PARAMETERS, parameter_info
from kneestab.report import style
from kneestab.report.bundle import FORMATS, document, values_table, write_bundle
from kneestab.report.escape import figure_text, markdown_text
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
        ax.set_title(f"{figure_text(tr.name)}: F, rms {tr.rms_F:.3g} N, R² {tr.r2_F:.4f}")
        ax = row[1]
        ax.plot(tr.t, tr.X, ".", ms=1.5, color=style.MEASURED)
        ax.plot(tr.t, tr.X_sim, "-", color=style.CYCLE[0], lw=1.2,
                label="model" if tr.kind == "concentric" else "held (not fitted)")
        ax.set_ylabel("X (m)")
        quality = (f"rms {tr.rms_X * 1000:.3g} mm, R² {tr.r2_X:.4f}"
                   if tr.kind == "concentric" else "isometric")
        ax.set_title(f"{figure_text(tr.name)}: X, {quality}")
    for ax in axes.ravel():
        ax.set_xlabel("t (s)")
    style.figure_legend(fig)
    info = parameter_info()
    est = ", ".join(f"{k} = {v:.5g} {info[k]['unit'] if k in info else ''}".rstrip()
                    for k, v in fit.params.items())
    fig.suptitle(figure_text(title) if title else (f"Leg-press fit ({'converged' if fit.converged else 'NOT converged'}"
                           f")\n{est}"))
    return fig


#: the files write_report may write (the CLI's --out check and --overwrite use them)
FILES = ("parameters.toml", "fit.json", "fit.md", "fit.html",
         *(f"fit.{fmt}" for fmt in FORMATS))


def estimates_table(d: dict) -> str:
    """The fit's estimates (``LegPressFit.to_dict()``) as a Markdown table: unit, estimate,
    standard error, the confidence interval, variance inflation and what to make of it
    (identifiable, NOT IDENTIFIABLE, or HELD at its start value)."""
    info = parameter_info()
    level = f"{round(100 * d['confidence'])} % interval"
    rows = [f"| parameter | unit | estimate | standard error | {level} | VIF | status |",
            "|---|---|---:|---:|---|---:|---|"]
    for name, value in d["params"].items():
        lo, hi = d["ci"][name]
        interval = ("—" if lo is None or hi is None or not (math.isfinite(lo)
                                                            and math.isfinite(hi))
                    else f"[{lo:.5g}, {hi:.5g}]")
        status = ("HELD at its start value, not estimated" if name in d["held"] else
                  "identifiable" if d["identifiable"][name] else "NOT IDENTIFIABLE")
        rows.append(f"| `{name}` | {info[name]['unit'] or '1'} | {_num(value, '.5g')} | "
                    f"{_num(d['stderr'][name], '.3g')} | {interval} | "
                    f"{_num(d['variance_inflation'][name], '.3g')} | {status} |")
    return "\n".join(rows)


def _num(x, spec: str) -> str:
    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def _verdict(d: dict) -> str:
    n = len(d["trials"])
    if not all(v is not None and math.isfinite(v) for v in d["params"].values()):
        return (f"The fit of {n} trial(s) failed ({markdown_text(d['message'])}): there are "
                "no estimates.")
    head = (f"Converged: the estimates below fit {n} trial(s)" if d["converged"] else
            f"NOT converged ({markdown_text(d['message'])}): the numbers below are not a solution")
    weak = [k for k, ok in d["identifiable"].items() if not ok and k not in d["held"]]
    return (head + (f"; held at their start values (not estimated): {', '.join(d['held'])}"
                    if d["held"] else "")
            + (f"; not identifiable from these trials: {', '.join(weak)}" if weak else "")
            + ".")


def _markdown(d: dict, estimated: bool, *, command: str | None = None, formats=None) -> str:
    """fit.md: the verdict, the estimates table, the trials' fit quality, the notes, the
    figure, the parameters used and what made it."""
    noise_X = d["noise"][1]
    lines = ["## Estimates", "", estimates_table(d), "",
             f"{d['evaluations']} evaluations, {d['seconds']:.1f} s; weights sd_F = "
             f"{d['noise'][0]:.3g} N, sd_X = "
             + ("n/a" if noise_X is None or not math.isfinite(noise_X) else f"{noise_X:.3g} m")
             + f" ({'estimated from the data' if d['noise_estimated'] else 'given'}); weighted "
             f"residual sd {_num(d['residual_sd'], '.3g')}; condition number (relative "
             f"sensitivities) {_num(d['condition_number'], '.3g')}; weakest combination of "
             "relative changes: " + (", ".join(f"{w:+.2f} {n}" for n, w in
                                               d["weakest_direction"].items()) or "—") + ".",
             "", "## Trials", "",
             "| trial | kind | samples | load (kg) | force RMS (N) | force R² | "
             "position RMS (mm) | position R² |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for t in d["trials"]:
        iso = t["kind"] == "isometric"
        lines.append(f"| {markdown_text(t['name'])} | {markdown_text(t['kind'])} | {t['samples']} | {t['load_mass']:g} | "
                     f"{_num(t['rms_F'], '.3g')} | {_num(t['r2_F'], '.4f')} | "
                     + ("— (held)" if iso else _num(1000 * t["rms_X"], ".3g")) + " | "
                     + ("—" if iso else _num(t["r2_X"], ".4f")) + " |")
    lines.append("")
    if d["notes"]:
        lines += ["## Notes", ""] + [f"- {markdown_text(n)}" for n in d["notes"]] + [""]
    lines += ["The estimates are in parameters.toml, readable by `kneestab analyze --params`."
              if estimated else "The fit failed: no parameters.toml is written.", ""]
    info = {k: v for k, v in parameter_info().items() if k not in TRIAL_PARAMETERS}
    used = {k: float(v["default"]) for k, v in info.items()}
    used.update({k: v for k, v in d["fixed"].items() if k in info})
    used.update({k: v for k, v in d["params"].items() if v is not None and math.isfinite(v)})
    start = {**{k: v for k, v in used.items() if k not in d["params"]}, **d["start"]}
    table = values_table({"start": start, "used (estimate)": used}, info)
    note = ("Start values, and the values of the simulation at the estimates (the estimated "
            "parameters from the table above; the others given with --params, else their "
            "defaults). The load, inclination and initial activation belong to each trial.")
    return document("kneestab fit: leg-press identification", _verdict(d), "\n".join(lines),
                    {"fit": "Measured against simulated force and leg extension per trial"},
                    table, command=command, formats=formats, parameters_note=note)


def write_report(fit, out, subject: Mapping | None = None,
                 source: str = "kneestab fit", *, formats=None,
                 command: str | None = None) -> dict:
    """parameters.toml (``subject``'s values with the estimates of fiso_e, vmax_e, pmax_e in
    [parameters], activation_rate in [legpress], each with its unit as a comment; readable
    by ``kneestab analyze --params``, which warns if the fit did not converge or held
    parameters: [provenance] ``converged`` and ``held``), fit.json, fit.md, fit.html and the
    figure fit in ``formats`` (png, svg, pdf; default png) into ``out`` (atomic writes);
    returns their paths. A fit that failed (no finite estimates) writes no parameters.toml.
    ``command``: the command line that made the report, said in it."""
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
    d = fit.to_dict()
    text = _markdown(d, estimated, command=command, formats=formats)
    bundle = write_bundle(out, "fit", d, text, {"fit": legpress_figure(fit)},
                          formats=formats, command=command)
    bundle["figure"] = bundle.pop("fit")
    return {**paths, **bundle}
