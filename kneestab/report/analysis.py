"""The report of one measured trial (``kneestab.studies.analysis``): analysis.md,
analysis.html, analysis.json and the figures (trajectory and stability, force consistency, EMG against the
predicted activations)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from kneestab.core import Model
from kneestab.core.plausibility import Plausibility
from kneestab.report import style
from kneestab.report.bundle import FORMATS, document, values_table, write_bundle
from kneestab.report.escape import figure_text, markdown_text
from kneestab.report.figures import activation_axes, plot_activation, subplots, trajectory_figure
from kneestab.report.samples import write_samples_csv
from kneestab.report.style import styled

#: the readers' choices (``trial.source.details``) as the report names them
READ_AS = {"hip": "hip marker", "ankle": "ankle marker", "point_rate": "marker rate (Hz)",
           "analog_rate": "analog rate (Hz)", "part": "part of the recording",
           "mass": "body mass from", "vertical": "vertical axis",
           "horizontal": "horizontal axis", "plane": "sagittal plane", "force": "vertical force",
           "force_sign": "sign applied to the force", "emg": "EMG channels (muscle=label)",
           "gaps_filled": "marker gaps filled by spline", "rate": "time base"}


def markdown(analysis, *, command: str | None = None, formats=None) -> str:
    """analysis.md: the verdict, inputs, force consistency, stability per cycle, EMG
    agreement, figures, parameters and what made it (:func:`~kneestab.report.bundle.document`)."""
    return _markdown(analysis.to_dict(), command=command, formats=formats)


def _figures(d: dict) -> dict[str, str]:
    """The report's figures (name -> caption), as write_report draws them."""
    out = {"trajectory": "X, V, FG, the moment arms G, the minimal activations and Re λ over "
                         "the trial (unstable spans shaded)",
           "force_consistency": "Measured FG against m(Ẍ + g) from the markers"}
    if d["emg"]["agreement"]:
        out["emg"] = "Predicted activations against the normalised EMG"
    return out


def _knee(d: dict) -> str:
    """"; with this knee: tier C met" (Plausibility.short), or "" for a report without it."""
    plaus = d.get("plausibility")
    return "" if plaus is None else f"; {Plausibility.from_dict(plaus).short()}"


def plausibility_markdown(plaus: dict | None) -> list[str]:
    """The section on the knee's plausibility (``Plausibility.to_dict()``): the verdict and
    the table of its quantities beside their bands."""
    if plaus is None:
        return []
    p = Plausibility.from_dict(plaus)
    return ["## Is this knee plausible?", "",
            f"The knee's kinematics over the trial beside their published bands ({p.short()}; "
            "tier A: parameters inside the box, B: and the kinematic bands, C: and the "
            "extensor's force-length factor at the top of the bend):", "",
            *p.markdown_rows(), ""]


def _verdict(d: dict) -> str:
    s, cyc = d["stability"], d["cycles"]["count"]
    warned = len(d["warnings"])
    return (f"Stable and feasible over {s['fraction_stable_and_feasible']:.0%} of the trial "
            f"{markdown_text(d['inputs']['trial'])} (minimal activations, knee={d['model']['knee']}, "
            f"flexor={d['model']['flexor']}; max Re λ {s['max_real_eigenvalue']:.3g} 1/s"
            f"{_knee(d)}); {cyc} cycle{'s' if cyc != 1 else ''}, {warned} "
            f"warning{'s' if warned != 1 else ''}.")


def _markdown(d: dict, *, command: str | None = None, formats=None) -> str:
    s, inp = d["stability"], d["inputs"]
    lines = [f"Model: knee={d['model']['knee']}, flexor={d['model']['flexor']}; "
             f"{inp['samples']} samples over {inp['duration_s']:.3g} s at {inp['rate_hz']:.4g} Hz; "
             f"body mass {inp['mass_kg']:g} kg; low-pass {inp['cutoff_markers_hz']:g} Hz "
             f"(markers), {inp['cutoff_force_hz']:g} Hz (force).", ""]
    if inp.get("read_as"):
        lines += ["How the trial was read:", ""]
        lines += [f"- {markdown_text(READ_AS.get(k, k))}: {markdown_text(v)}"
                  for k, v in inp["read_as"].items()
                  if v not in ("", None)]
        lines.append("")
    if d["warnings"]:
        lines += ["## Warnings", ""] + [f"- {markdown_text(w)}" for w in d["warnings"]] + [""]
    fc = d["force_consistency"]
    lines += ["## Inputs", "",
              f"FG against m(Ẍ + g): RMS {fc['rms']:.3g} N ({100 * fc['relative']:.2g} % of body "
              f"weight), r = {fc['correlation']:.3f}, weight ratio {fc['weight_ratio']:.3f}, "
              f"lag {1000 * fc['lag']:.0f} ms — {fc['message']}", "",
              "## Stability (minimal activations, Eq. 15-16)", "",
              "| measure | whole trial |", "|---|---:|",
              f"| stable (a1 < 0, a2 < 0) | {s['fraction_stable']:.0%} |",
              f"| feasible (activations in [0, 1]) | {s['fraction_feasible']:.0%} |",
              f"| stable and feasible | {s['fraction_stable_and_feasible']:.0%} |",
              f"| max Re λ (1/s) | {s['max_real_eigenvalue']:.3g} |", ""]
    lines += plausibility_markdown(d.get("plausibility"))
    cyc = d["cycles"]
    if cyc["count"]:
        lines += [f"{cyc['count']} cycles (between successive deepest points), mean ± SD:", "",
                  "| quantity | mean | SD | n |", "|---|---:|---:|---:|"]
        for name, ms in cyc["mean_sd"].items():
            lines.append(f"| {markdown_text(name)} | {ms['mean']:.4g} | {ms['sd']:.2g} | {ms['n']} |")
        lines.append("")
    if d["emg"]["agreement"]:
        lines += ["## Predicted activation vs EMG", "",
                  "| muscle | group | normalised as | samples used | r | RMS difference | "
                  "best lag (ms) | r at best lag |", "|---|---|---|---:|---:|---:|---:|---:|"]
        for a in d["emg"]["agreement"]:
            lines.append(f"| {markdown_text(a['muscle'])} | {markdown_text(a['group'])} | "
                         f"{markdown_text(d['emg']['normalisation'][a['muscle']])} | "
                         f"{a['fraction_defined']:.0%} | {a['pearson_r']:.2f} | "
                         f"{a['rms_difference']:.3f} | {1000 * a['best_lag']:.0f} | "
                         f"{a['r_at_best_lag']:.2f} |")
        lines += ["", "A positive lag means the EMG leads the prediction (electromechanical "
                  "delay).", ""]
    lines += ["Per-sample results (with units and the cycle number): samples.csv.", ""]
    knee, flexor = d["model"]["knee"], d["model"]["flexor"]
    table = values_table({"value": d["model"]["parameters"]},
                         Model(knee, flexor).parameter_info)
    return document(f"kneestab analyze: {markdown_text(inp['trial'])}", _verdict(d), "\n".join(lines),
                    _figures(d), table, command=command, formats=formats)


@styled
def emg_figure(result, percent_mvc: dict, agreements: list, title=None):
    """Predicted activations and normalised EMG over the trial, one panel per group, on the
    activations' range [0, 1] (values beyond 1, e.g. EMG above the MVC, marked on the top
    edge with their maximum in the legend)."""
    fig, axes = subplots(2, 1, figsize=(style.DOUBLE, 4.2), sharex=True)
    t = result.t
    for ax, group, name in ((axes[0], "extensor", "Ee"), (axes[1], "flexor", "Ef")):
        pred = getattr(result, name)
        activation_axes(ax, f"{group} activation (1)")
        plot_activation(ax, t, np.where(result.feasible, pred, np.nan), color="k", lw=1.4,
                        label=f"predicted {name} (minimal, feasible)")
        for a, colour in zip((a for a in agreements if a.group == group), style.CYCLE):
            plot_activation(ax, t, percent_mvc[a.muscle] / 100, color=colour, lw=0.8,
                            label=figure_text(f"EMG {a.muscle} (1 = 100 % MVC): {a}"))
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0)
    axes[1].set_xlabel("t (s)")
    fig.suptitle(figure_text(title) if title else "Predicted activation vs normalised EMG")
    return fig


@styled
def consistency_figure(kin, title: str | None = None):
    """Measured FG against m (Xddot + g) from the markers (the consistency check)."""
    fig, ax = subplots(figsize=(style.DOUBLE, 2.4))
    ax.plot(kin.t, kin.FG, color=style.MEASURED, lw=1, label="FG measured (filtered)")
    ax.plot(kin.t, kin.FG_model, color=style.CYCLE[0], lw=1, label="m (Ẍ + g) from the markers")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("vertical force (N)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0)
    c = kin.consistency
    ax.set_title(title or (f"Force consistency: {'INCONSISTENT' if c.flagged else 'consistent'}"
                           f", RMS {c.rms:.3g} N, r = {c.correlation:.3f}"))
    return fig


#: the files write_report may write (the CLI's --out check and --overwrite use them)
FILES = ("analysis.json", "analysis.md", "analysis.html", "samples.csv",
         *(f"{name}.{fmt}" for name in ("trajectory", "force_consistency", "emg")
           for fmt in FORMATS))


def cycle_numbers(n: int, cycles) -> np.ndarray:
    """Per sample: the number (1, 2, ...) of the cycle it lies in, 0 outside every cycle (a
    cycle's last sample is the next one's first: it counts for the next)."""
    number = np.zeros(n, dtype=np.int64)
    for k, (i0, i1) in enumerate(cycles, start=1):
        number[i0:i1 + 1] = k
    return number


def write_report(analysis, out, *, formats=None, command: str | None = None
                 ) -> dict[str, Path]:
    """analysis.json, analysis.md, analysis.html, samples.csv (every per-sample result with
    its unit and the cycle number, :func:`~kneestab.report.samples.write_samples_csv`) and
    the figures in ``formats`` (png, svg, pdf; default png) into ``out`` (atomic writes);
    ``command``: the command line that made the report, said in it."""
    m = analysis.model
    figures = {"trajectory": trajectory_figure(
                   analysis.result,
                   f"{figure_text(analysis.trial.name)}: knee={m.knee}, flexor={m.flexor}"),
               "force_consistency": consistency_figure(analysis.kinematics)}
    if analysis.agreements:
        figures["emg"] = emg_figure(analysis.result, analysis.emg_percent, analysis.agreements)
    d = analysis.to_dict()
    res = analysis.result
    samples = write_samples_csv(res, Path(out) / "samples.csv", extra={
        "cycle": (cycle_numbers(len(res), analysis.cycles), "")})
    text = _markdown(d, command=command, formats=formats)
    return {"samples": samples, **write_bundle(out, "analysis", d, text, figures,
                                               formats=formats, command=command)}
