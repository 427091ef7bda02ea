"""The report of a parameter-space study (``kneestab explore``): explore.md, .html, .json and
its figures, written beside the study's rows.

Figures: the distribution of the fraction of the cycle stable and feasible per variant
(``fraction_figure``), the plausibility tiers of the screened sets and of the successes
(``tier_figure``), what the successes share (``shared_figure``: each telling coordinate's
position in its range among the successes against all screened sets), and the Sobol or Morris
indices (``sensitivity_figure``).
"""
from __future__ import annotations

import numpy as np

from kneestab.core.parameter_space import BOX, DEG, DERIVED_BANDS
from kneestab.core.plausibility import BANDS
from kneestab.report import style
from kneestab.report.bundle import FORMATS, document, write_bundle
from kneestab.report.escape import figure_text, markdown_text
from kneestab.report.figures import subplots
from kneestab.studies.explore.analysis import label
from kneestab.studies.explore.screen import STATUS, TIER_CODES

FIGURES = ("explore_fractions", "explore_tiers", "explore_shared", "explore_sensitivity")
FILES = ("explore.json", "explore.md", "explore.html",
         *(f"{name}.{fmt}" for name in FIGURES for fmt in FORMATS))
_COLOURS = dict(zip(("hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi"), style.CYCLE))


def _colour(variant: str, i: int) -> str:
    return _COLOURS.get(variant, style.CYCLE[i % len(style.CYCLE)])


@style.styled
def fraction_figure(analysis):
    """Histogram per variant of the fraction of the cycle stable and feasible, over the
    screened sets of the study's tier; the whole-cycle share in the legend."""
    rows, study = analysis.rows, analysis.study
    fig, ax = subplots(figsize=(style.DOUBLE, 0.45 * style.DOUBLE))
    need = TIER_CODES[study.tier]
    bins = np.linspace(0, 1, 41)
    for i, (variant, s) in enumerate(analysis.variants.items()):
        mine = ((rows["variant"] == variant) & (rows["status"] == "ok")
                & (rows["tier"] >= need))
        if not mine.any():
            continue
        ax.hist(rows["fraction_stable_and_feasible"][mine], bins=bins, histtype="step",
                lw=1.2, color=_colour(variant, i),
                label=f"{label(variant)}: whole cycle {s['whole_cycle_share']:.1%} of "
                      f"{s['screened']}")
    ax.set_xlabel("fraction of the cycle stable and feasible (1)")
    ax.set_ylabel("parameter sets")
    ax.set_title(f"{figure_text(study.name)}: {analysis.sets} sets, tier {study.tier} and above")
    ax.legend(loc="upper right", frameon=False)
    return fig


@style.styled
def tier_figure(analysis):
    """Stacked bars per variant: the screened sets by the highest plausibility tier they meet,
    and the whole-cycle successes by tier."""
    rows = analysis.rows
    fig, axes = subplots(1, 2, figsize=(style.DOUBLE, 0.4 * style.DOUBLE))
    variants = list(analysis.variants)
    names = ["none", "A", "B", "C"]
    shades = ["0.8", style.CYCLE[5], style.CYCLE[0], style.CYCLE[2]]
    for ax, only_wins, title in ((axes[0], False, "screened sets"),
                                 (axes[1], True, "whole-cycle successes")):
        bottom = np.zeros(len(variants))
        for code, (name, shade) in enumerate(zip(names, shades)):
            counts = []
            for v in variants:
                mine = (rows["variant"] == v) & (rows["status"] == "ok") & (rows["tier"] == code)
                if only_wins:
                    mine &= rows["whole_cycle"] == 1.0
                counts.append(int(mine.sum()))
            ax.bar(range(len(variants)), counts, bottom=bottom, color=shade,
                   label=f"tier {name}" if name != "none" else "outside tier A")
            bottom += counts
        ax.set_xticks(range(len(variants)), [label(v) for v in variants])
        ax.set_title(title)
        ax.set_ylabel("sets")
    style.figure_legend(fig, ncols=4)
    return fig


def _coordinate_label(name: str) -> str:
    c = BOX.get(name)
    if c is None:
        return name
    return f"{name} ({c.description})"


@style.styled
def shared_figure(analysis):
    """Per variant with successes: the telling coordinates (largest KS distance), their
    successes' quartiles as a bar inside the range [0, 1], beside all screened sets'."""
    with_wins = [(v, s) for v, s in analysis.shared.items() if s]
    if not with_wins:
        fig, ax = subplots(figsize=(style.DOUBLE, 0.25 * style.DOUBLE))
        ax.axis("off")
        ax.text(0.5, 0.5, "no variant has three or more whole-cycle successes: nothing to "
                "compare", ha="center", va="center")
        return fig
    fig, axes = subplots(len(with_wins), 1, figsize=(style.DOUBLE, 0.3 * style.DOUBLE
                                                      * len(with_wins)), squeeze=False)
    for ax, (variant, shared) in zip(axes[:, 0], with_wins):
        for j, item in enumerate(shared):
            q1, q2, q3 = item["successes_quartiles_in_range"]
            ax.plot([q1, q3], [j, j], lw=5, color=_colour(variant, j), solid_capstyle="butt")
            ax.plot([q2], [j], "k|", ms=8)
        ax.set_yticks(range(len(shared)),
                      [f"{_coordinate_label(d['coordinate'])}  KS {d['ks_distance']:.2f}"
                       for d in shared])
        ax.set_xlim(0, 1)
        ax.invert_yaxis()
        ax.set_title(f"{label(variant)}: successes' interquartile range (median |) in each "
                     "coordinate's range (0 = low end, 1 = high end)")
    axes[-1, 0].set_xlabel("position in the study's range (1)")
    return fig


@style.styled
def sensitivity_figure(analysis, metric: str = "fraction_stable_and_feasible", top: int = 10):
    """Bars of the Sobol first-order and total indices (or Morris mu*) per variant, the
    ``top`` coordinates by total index."""
    sens = analysis.sensitivity
    cols = min(2, max(1, len(sens)))
    rows = -(-max(1, len(sens)) // cols)
    fig, axes = subplots(rows, cols, figsize=(style.DOUBLE, 0.36 * style.DOUBLE * rows),
                         squeeze=False)
    for ax in axes.flat[len(sens):]:
        ax.axis("off")
    for ax, (variant, per) in zip(axes.flat, sens.items()):
        indices = per[metric]
        key = "ST" if "ST" in next(iter(indices.values())) else "mu_star"
        ranked = sorted(indices, key=lambda n: -indices[n][key])[:top]
        y = np.arange(len(ranked))
        if key == "ST":
            ax.barh(y - 0.2, [indices[n]["S1"] for n in ranked], 0.4, label="first order S1",
                    color=style.CYCLE[0])
            ax.barh(y + 0.2, [indices[n]["ST"] for n in ranked], 0.4, label="total ST",
                    color=style.CYCLE[1])
        else:
            ax.barh(y, [indices[n]["mu_star"] for n in ranked], 0.6, label="Morris mu*",
                    color=style.CYCLE[0])
        ax.set_yticks(y, ranked)
        ax.invert_yaxis()
        ax.set_title(f"{label(variant)}: {per['unscreened_share']:.0%} of the points "
                     "unscreened")
    style.figure_legend(fig, ncols=2)
    return fig


def _band_of(key: str) -> tuple[float | None, float | None]:
    """(low, high) SI of a ``Plausibility.values()`` key (an interval's ``_min``/``_max`` share
    their band), or (None, None)."""
    spec = BANDS.get(key.rsplit("_", 1)[0] if key.endswith(("_min", "_max")) else key)
    if spec is not None:
        return spec.low, spec.high
    return DERIVED_BANDS[key][:2] if key in DERIVED_BANDS else (None, None)


def _band_text(low, high) -> str:
    if low is None:
        return ""
    return f"{low:g}-{high:g}" if high < float("inf") else f">= {low:g}"


def _value(name: str, value: float) -> str:
    c = BOX.get(name)
    if c is not None and c.unit == "rad":
        return f"{value / DEG:.3g} deg"
    if c is not None and c.unit == "1":
        return f"{value:.4g}"
    unit = c.unit if c is not None else ""
    return f"{value:.4g} {unit}".strip()


def _markdown(analysis, command) -> str:
    study = analysis.study
    lines = ["## The study", "",
             f"{study.method} sampling of {len(study.varied)} coordinates, {analysis.sets} "
             f"parameter sets x {len(study.variants)} variants, {study.samples} samples per "
             f"cycle, seed {study.seed}"
             + ("" if analysis.complete else " (incomplete: resume with the same command)")
             + ".", "",
             "| status | rows | meaning |", "|---|---:|---|"]
    lines += [f"| {s} | {n} | {STATUS[s]} |" for s, n in analysis.statuses.items()]
    lines += ["", "## Per variant", "", analysis.to_markdown(), ""]
    best = {v: s for v, s in analysis.variants.items() if s.get("best_point")}
    if best:
        lines += ["", "The best set of each variant (the largest fraction of the cycle stable "
                  "and feasible; coordinates a variant lacks are blank):", "",
                  "| coordinate | " + " | ".join(f"{label(v)} (set {s['best_set']}, "
                                                 f"{s['best_fraction']:.0%})"
                                                 for v, s in best.items()) + " |",
                  "|---|" + "---:|" * len(best)]
        names = list(dict.fromkeys(n for s in best.values() for n in s["best_point"]))
        for name in names:
            cells = [_value(name, s["best_point"][name]) if name in s["best_point"] else ""
                     for s in best.values()]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    bi = {v: s for v, s in analysis.variants.items() if "bi_condition_whole_cycle_sets" in s}
    if bi:
        lines += ["", "## The analytic reason (biarticular flexor)", "",
                  "With the biarticular flexor (dfmf/dX = 0) a stabilising co-activation that "
                  "reproduces FG exists only where $d\\ln(G_e f_{me})/dX < d\\ln G_f/dX$, "
                  "whatever the flexor's strength (`kneestab.latex(\"bi_condition\", "
                  "flexor=\"bi\")`, derived in `derivations/variant.py`). Where it fails at "
                  "some instant, no flexor makes the whole cycle stable.", ""]
        lines += [f"- {label(v)}: the condition holds over the whole cycle in "
                  f"{s['bi_condition_whole_cycle_sets']} of {s['screened']} screened sets "
                  f"(on average over {s['bi_condition_mean_fraction']:.0%} of the cycle); "
                  f"{s['whole_cycle_sets_where_bi_condition_holds']} of them are stable and "
                  "feasible over the whole cycle." for v, s in bi.items()]
    h = analysis.headline
    lines += ["", "## The paper's headline", ""]
    if h.get("sets"):
        lines += [f"Of {h['sets']} sets screened by all four variants within tier "
                  f"{study.tier}: only MCR bi stable over the whole cycle in {h['exact']} "
                  f"({h['exact_share']:.2%}); some variant over the whole cycle in "
                  f"{h['any_whole_cycle']}; MCR bi with the largest fraction in "
                  f"{h['ordering']} ({h['ordering_share']:.1%}).", ""]
    else:
        lines += [h.get("note", ""), ""]
    h0 = analysis.headline_k0
    if h0.get("sets"):
        whole = ", ".join(f"{label(v)} {s['whole_cycle_sets_k0']} (best "
                          f"{s['best_fraction_k0']:.0%})" for v, s in analysis.variants.items())
        lines += [f"At the paper's exact minimum, stiffness margin k = 0 (instants on the "
                  f"boundary a2 = 0 are marginal, counted as stable as the paper counts them): "
                  f"sets stable and feasible over the whole cycle {whole}; only MCR bi in "
                  f"{h0['exact']} of {h0['sets']}, MCR bi the largest fraction in "
                  f"{h0['ordering']} ({h0['ordering_share']:.1%}).", ""]
    lines += ["## What the successes share", ""]
    for variant, shared in analysis.shared.items():
        if not shared:
            continue
        lines += [f"**{label(variant)}** (KS distance of the successes' distribution from "
                  "all screened sets', largest first):", "",
                  "| coordinate | KS | p | successes' quartiles |", "|---|---:|---:|---|"]
        lines += [f"| {d['coordinate']} | {d['ks_distance']:.2f} | {d['p_value']:.2g} | "
                  + ", ".join(_value(d["coordinate"], q) for q in d["successes_quartiles"])
                  + " |" for d in shared]
        lines += [""]
    if not any(analysis.shared.values()):
        lines += ["No variant has three or more whole-cycle successes.", ""]
    won = {v: s for v, s in analysis.variants.items() if s["whole_cycle_sets"]}
    if won:
        lines += ["## The successes' knees", "",
                  "Median of each plausibility number among the whole-cycle successes "
                  "(and among all screened sets) beside its band (`Model.plausibility`):", "",
                  "| quantity | band | " + " | ".join(label(v) for v in won) + " |",
                  "|---|---|" + "---:|" * len(won)]
        keys = list(dict.fromkeys(k for s in won.values() for k in s["plausibility_medians"]))
        for key in keys:
            band = _band_text(*_band_of(key))
            cells = []
            for s in won.values():
                m = s["plausibility_medians"].get(key, {})
                a, b = m.get("successes", float("nan")), m.get("screened", float("nan"))
                cells.append("" if a != a else f"{a:.3g} ({b:.3g})")
            lines.append(f"| {key} | {band} | " + " | ".join(cells) + " |")
        lines += [""]
    if analysis.sensitivity:
        lines += ["## Sensitivity (SALib)", ""]
        for variant, per in analysis.sensitivity.items():
            indices = per["fraction_stable_and_feasible"]
            key = "ST" if "ST" in next(iter(indices.values())) else "mu_star"
            ranked = sorted(indices, key=lambda n: -indices[n][key])[:8]
            lines += [f"**{label(variant)}**, fraction stable and feasible "
                      f"({per['unscreened_share']:.0%} of the points unscreened, counted 0): "
                      + ", ".join(f"{n} {indices[n][key]:.2f}" for n in ranked), ""]
    return document(f"Parameter-space study: {markdown_text(study.name)}", analysis.statement(),
                    "\n".join(lines), _captions(analysis), None, command=command)


def _captions(analysis) -> dict:
    captions = {"explore_fractions": "fraction of the cycle stable and feasible per variant",
                "explore_tiers": "plausibility tiers of the screened sets and the successes",
                "explore_shared": "what the whole-cycle successes share"}
    if analysis.sensitivity:
        captions["explore_sensitivity"] = "Sobol / Morris indices"
    return captions


def write_report(analysis, out, *, formats=None, command: str | None = None) -> dict:
    """Write explore.json, explore.md, explore.html and the figures into ``out``."""
    figures = {"explore_fractions": fraction_figure(analysis),
               "explore_tiers": tier_figure(analysis),
               "explore_shared": shared_figure(analysis)}
    if analysis.sensitivity:
        figures["explore_sensitivity"] = sensitivity_figure(analysis)
    return write_bundle(out, "explore", analysis.to_dict(), _markdown(analysis, command),
                        figures, formats=formats, command=command)


OPTIMUM_FIGURES = ("optimum_convergence",)
_TIER_NAMES = {code: name or "none" for name, code in TIER_CODES.items()}
OPTIMUM_FILES = ("optimum.json", "optimum.md", "optimum.html",
                 *(f"{name}.{fmt}" for name in OPTIMUM_FIGURES for fmt in FORMATS))


@style.styled
def convergence_figure(optimum):
    """Differential evolution's best score per generation (negative: the fraction of the
    cycle stable and feasible of a set inside the tier; above 0: no set inside it yet)."""
    fig, ax = subplots(figsize=(style.SINGLE, 0.7 * style.SINGLE))
    history = optimum.history or [float("nan")]
    ax.plot(np.arange(1, len(history) + 1), [-h for h in history], color=style.CYCLE[0])
    ax.set_xlabel("generation")
    ax.set_ylabel("best fraction stable and feasible (1)")
    ax.set_title(f"{label(optimum.variant)} in tier {optimum.tier}")
    return fig


def write_optimum_report(optimum, out, *, formats=None, command: str | None = None) -> dict:
    """Write optimum.json, optimum.md, optimum.html and the convergence figure into ``out``."""
    row = optimum.row
    plaus = {k[len("plaus_"):]: v for k, v in row.items() if k.startswith("plaus_")}
    body = ["## The best set", "", "| coordinate | value | range of the study |",
            "|---|---:|---|"]
    ranges = {r.name: r for r in optimum.study.ranges}
    body += [f"| {n} | {_value(n, v)} | {_value(n, ranges[n].low)} - "
             f"{_value(n, ranges[n].high)} |" for n, v in optimum.point.items()]
    body += ["", "## Its screen", "", "| metric | value |", "|---|---:|"]
    body += [f"| {k} | {row[k]:.4g} |" for k in ("fraction_stable_and_feasible",
                                                 "fraction_stable", "fraction_marginal",
                                                 "fraction_feasible", "max_real_eigenvalue",
                                                 "max_Ee", "max_Ef", "fraction_bi_condition",
                                                 "floquet_radius")
             if k in row and isinstance(row[k], float) and row[k] == row[k]]
    body += ["", f"## Its knee's kinematics (tier met: {_TIER_NAMES[int(row['tier'])]})", "",
             "| quantity | value | band | met |", "|---|---:|---|:-:|"]
    for key, value in plaus.items():
        if value != value:
            continue
        low, high = _band_of(key)
        met = "" if low is None else ("yes" if low <= value <= high else "**no**")
        body.append(f"| {key} | {value:.4g} | {_band_text(low, high)} | {met} |")
    text = document(f"Best {label(optimum.variant)} set inside tier {optimum.tier}",
                    optimum.statement(), "\n".join(body),
                    {"optimum_convergence": "best score per generation"}, None,
                    command=command)
    return write_bundle(out, "optimum", optimum.to_dict(), text,
                        {"optimum_convergence": convergence_figure(optimum)},
                        formats=formats, command=command)
