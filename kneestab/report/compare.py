"""The report of the four-variant comparison (``kneestab.studies.compare``): compare.md and
compare.html from the comparison's JSON-ready dictionary (so a report can be rebuilt from
compare.json alone, which holds the parameters of every variant too), compare.json and the
figures. A step that could not be computed (a simulation that left the knee's range, an
integrator that stopped) is said in words (:func:`failure_sentence`)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from kneestab.core import Model
from kneestab.core.plausibility import TIERS, Plausibility
from kneestab.report.bundle import FORMATS, document, values_table, write_bundle
from kneestab.report.compare_figures import (
    activation_figure,
    eigenvalue_figure,
    multiplier_figure,
    perturbation_figure,
    regions_figure,
    uncertain_sweeps_figure,
)
from kneestab.report.figures import (
    fourbar_figure,
    geometric_functions_figure,
    hinge_knee_figure,
)
from kneestab.report.samples import write_samples_csv
from kneestab.report.sweeps import sweep_map_figure


def _plausibility(v: dict) -> Plausibility | None:
    """A variant's plausibility from its summary (None in a report from before it)."""
    plaus = v.get("plausibility")
    return None if plaus is None else Plausibility.from_dict(plaus)


def _knee(v: dict) -> str:
    """" (with this knee: tier C met)" beside a variant's stability verdict ("" without)."""
    p = _plausibility(v)
    return "" if p is None else f" ({p.short()})"


def _tier(v: dict) -> str:
    """The variant's plausibility tier for a table cell: "C", "A (B not met)", "none"."""
    p = _plausibility(v)
    if p is None:
        return "—"
    if p.tier is None:
        return "none (outside the box)"
    above = TIERS[TIERS.index(p.tier) + 1:]
    return p.tier + (f" ({above[0]} not met)" if above else "")


def _plausibility_markdown(d: dict) -> list[str]:
    """Is each variant's knee plausible? Its verdict and its table of quantities and bands."""
    variants = [v for v in d["variants"].values() if v.get("plausibility")]
    if not variants:
        return []
    lines = ["## Is this knee plausible?", "",
             "Every stability verdict above holds for the knee it was computed with. Each "
             "variant's knee over the trajectory, beside the published bands (tier A: the "
             "parameters inside the box; B: and the kinematic bands; C: and the extensor's "
             "force-length factor at the top of the bend):", ""]
    for v in variants:
        p = _plausibility(v)
        lines += [f"**{v['label']}**: {p.short()}.", "", *p.markdown_rows(), ""]
    return lines


def _pct(x: float) -> str:
    return f"{x:.1%}" if 0 < x < 0.01 else f"{x:.0%}"


def _span(r) -> str:
    return "none" if not np.isfinite(r[0]) else f"{r[0]:.2f}-{r[1]:.2f}"


#: CVODES's status names (kneestab.dynamics.cvodes.status) in words
CVODES_STATUS = {"CV_TOO_MUCH_WORK": "too many steps: the motion became too fast or stiff to "
                                     "follow",
                 "CV_CONV_FAILURE": "its corrector did not converge",
                 "CV_ERR_FAILURE": "its error test failed repeatedly",
                 "CV_RHSFUNC_FAIL": "the equation of motion could not be evaluated"}
_LEFT = re.compile(r"X = (?P<X>\S+) m left the knee's range \[(?P<lo>[^,]+), (?P<hi>[^\]]+)\] "
                   r"m at t = (?P<t>[^ ]+) s")
_CVODES = re.compile(r"CVODES failed after t = (?P<t>\S+) s \((?P<status>[^;)]+)")


def failure_sentence(text: str | None, subject: str = "the motion") -> str:
    """A simulation's failure message (``kneestab.dynamics``: a state that left the knee's
    range, CVODES stopping) as words: "the perturbed motion left the knee's valid range at
    t = 2.25 s (X = 0.812 m, outside 0.45-0.8 m)"; "" for no failure. Other messages are
    kept as they are (they are sentences already)."""
    if not text:
        return ""
    if "unperturbed cycle itself" in text:
        subject = "the unperturbed cycle itself"
    if (m := _LEFT.search(text)):
        return (f"{subject} left the knee's valid range at t = {m['t']} s (X = {m['X']} m, "
                f"outside {m['lo']}-{m['hi']} m)")
    if (m := _CVODES.search(text)):
        status = m["status"].strip()
        return (f"{subject} could not be followed after t = {m['t']} s: the integrator "
                f"(CVODES) stopped, {CVODES_STATUS.get(status, status)}")
    return text.strip().rstrip(".")


def markdown(comparison, *, command: str | None = None, formats=None) -> str:
    """The comparison as a Markdown report (:func:`~kneestab.report.bundle.document`)."""
    return _markdown(_data(comparison), command=command, formats=formats)


def _data(comparison) -> dict:
    """compare.json: the comparison's dictionary with each variant's parameters."""
    d = comparison.to_dict()
    d["parameters"] = {f"{v.knee}_{v.flexor}": dict(v.model.params)
                       for v in comparison.variants}
    return d


def _figures(d: dict) -> dict[str, str]:
    """The report's figures (name -> caption), as write_report draws them."""
    variants = d["variants"].values()
    out = {"eigenvalues": "Re λ over the cycle for each variant (cf. the paper's Fig. 6)",
           "activations": "Minimal activations Ee, Ef over the cycle",
           "geometric_functions": "Geometric functions of the knee models (cf. Figs. 1-2)"}
    if any(v["knee"] == "hinge" for v in variants):
        out["hinge_knee"] = ("The hinge knee with patella, extensor and flexor paths, drawn "
                             "from the model's kinematics (the paper's Fig. 1)")
    if any(v["knee"] == "mcr" for v in variants):
        out["fourbar"] = ("The four-bar knee with cruciate ligaments, patella, muscles and the "
                          "ICR path (the paper's Fig. 2)")
    if all(v["cycle"] is not None for v in variants):
        out["activation_regions"] = "Stabilising activation regions over the cycle"
        out["floquet_multipliers"] = "Floquet multipliers of the simulated cycles"
        out["perturbations"] = "Responses to small perturbations"
    if all(v["sweeps"] for v in variants):
        out["sweeps_uncertain_parameters"] = "Sweeps of the uncertain parameters"
    for v in variants:
        if "force_length_extensor" in v["sweeps"]:
            out[f"sweep_force_length_{v['knee']}_{v['flexor']}"] = (
                f"{v['label']}: extensor force-length limb widths")
    return out


def _margin_markdown(d: dict) -> list[str]:
    h = d["headline"]
    zero = h["zero_margin"]
    k = h["stiffness_margin_N_per_m"]
    k = " / ".join(f"{x:g}" for x in k) if isinstance(k, list) else f"{k:g}"
    lines = ["## The stiffness margin and the paper's exact k = 0", "",
             f"The minimal activations above ask for a net restoring stiffness −m·a2 ≥ k = {k} "
             "N/m (`stiffness_margin`); the paper's Eq. 15-16 are k = 0, where a co-activating "
             "minimal solution lies on the stability boundary (a2 = 0, one zero eigenvalue). "
             "Each variant re-evaluated on the same trajectory with k = 0:", "",
             f"| variant | stable and feasible, k = {k} N/m | stable and feasible, k = 0 | "
             "feasible, k = 0 | on the boundary a2 = 0, k = 0 | whole cycle, k = 0 |",
             "|---|---:|---:|---:|---:|:-:|"]
    for v in d["variants"].values():
        z = zero["variants"][v["label"]]
        lines.append(f"| {v['label']} | {v['fraction_stable_and_feasible']:.0%} | "
                     f"{z['fraction_stable_and_feasible']:.0%} | {z['fraction_feasible']:.0%} | "
                     f"{_pct(z['fraction_on_boundary'])} | "
                     f"{'yes' if z['whole_cycle_stable_and_feasible'] else 'no'} |")
    return lines + ["", zero["statement"], ""]


def _markdown(d: dict, *, command: str | None = None, formats=None) -> str:
    h = d["headline"]
    lines = [f"Trajectory: {d['trajectory']['samples']} samples over "
             f"{d['trajectory']['duration_s']:.3g} s, X from {d['trajectory']['X_range_m'][0]:.3f} "
             f"to {d['trajectory']['X_range_m'][1]:.3f} m.", "",
             "| variant | both Re(λ) < 0 | feasible | stable and feasible | whole cycle | "
             "Ee range (feasible) | Ef range (feasible) | activation > 1 | max Re(λ) (1/s) | "
             "knee plausibility tier |",
             "|---|---:|---:|---:|:-:|---|---|---:|---:|---|"]
    for v in d["variants"].values():
        lines.append(
            f"| {v['label']} | {v['fraction_both_eigenvalues_negative']:.0%} | "
            f"{v['fraction_feasible']:.0%} | {v['fraction_stable_and_feasible']:.0%} | "
            f"{'yes' if v['whole_cycle_stable_and_feasible'] else 'no'} | "
            f"{_span(v['Ee_range_feasible'])} | {_span(v['Ef_range_feasible'])} | "
            f"{_pct(v['fraction_activation_above_one'])} | "
            f"{v['max_real_eigenvalue_per_s']:.3g} | {_tier(v)} |")
    lines += [""] + _plausibility_markdown(d) + _margin_markdown(d)
    lines += ["## Where and why stability fails", ""]
    for v in d["variants"].values():
        spans = ", ".join(f"{a:.2f}-{b:.2f}" for a, b in v["positive_real_eigenvalue_spans_phase"])
        lines.append(f"**{v['label']}**: Re λ > 0 over phase {spans or 'nowhere'} of the cycle"
                     f"{_knee(v)}.")
        if v.get("fraction_bi_condition") is not None:
            lines.append(f"- The biarticular condition d ln(Ge fme)/dX < d ln Gf/dX (a "
                         "stabilising co-activation exists only where it holds, whatever the "
                         "flexor's strength; `latex(\"bi_condition\", flexor=\"bi\")`) holds "
                         f"over {_pct(v['fraction_bi_condition'])} of the cycle.")
        for why in v["why_not"].values():
            dom = max(why["dominant_positive_S_term"], key=why["dominant_positive_S_term"].get)
            s_terms = ", ".join(f"{t.replace('_', '-')} {x:.3g}"
                                for t, x in why["mean_S_terms_N_per_m"].items())
            lines.append(f"- {_pct(why['fraction_of_cycle'])} of the cycle: {why['explanation']}; "
                         f"the largest positive term of S there is the {dom.replace('_', '-')} "
                         f"term (mean S terms, N/m: {s_terms}).")
        lines.append("")
    lines += ["## (a) Co-activation added to the minimal flexor activation", "",
              "| variant | " + " | ".join(f"+{c}" for c in next(iter(d["variants"].values()))
                                           ["coactivation"]) + " |",
              "|---|" + "---:|" * len(next(iter(d["variants"].values()))["coactivation"])]
    for v in d["variants"].values():
        lines.append(f"| {v['label']} | " + " | ".join(
            f"{x['fraction_stable_and_feasible']:.0%}" for x in v["coactivation"].values()) + " |")
    lines += ["", "Fractions of the cycle stable and feasible; the extensor is re-solved from "
              "Eq. 1 so that FG is reproduced.", ""]
    if any(v["sweeps"] for v in d["variants"].values()):
        lines += ["## (d) Force-length slopes and the uncertain parameters", "",
                  "Range of the fraction of the cycle stable and feasible over each sweep, the "
                  "best value, and whether any value makes the whole cycle stable and feasible "
                  "(force-length: limb widths scaled 0.5-2x, slope = 1/width; others "
                  "+-30 % or +-15 deg around the default).", "",
                  "| variant | sweep | fraction range | best | whole cycle anywhere |",
                  "|---|---|---|---|:-:|"]
        for v in d["variants"].values():
            for name, sw in v["sweeps"].items():
                if "best" not in sw:
                    continue
                lo, hi = sw["fraction_stable_and_feasible_range"]
                best = ", ".join(f"{k}={x:.3g}" for k, x in sw["best"].items())
                lines.append(f"| {v['label']} | {name} | {lo:.0%}-{hi:.0%} | {best} | "
                             f"{'yes' if sw['any_whole_cycle'] else 'no'} |")
        lines.append("")
    if any(v["cycle"] for v in d["variants"].values()):
        lines += _cycle_markdown(d)
    lines += [
              "## (c) How good is the biarticular approximation?", ""]
    for v in d["biarticular_approximation_check"].values():
        ratio = v["sweeps"].get("hip_knee_ratio")
        spread = ("" if not ratio or "best" not in ratio else
                  "; over hip:knee moment-arm ratios 1-3: {:.0%}-{:.0%}".format(
                      *ratio["fraction_stable_and_feasible_range"]))
        lines.append(f"- {v['label']}: flexor length changes by "
                     f"{1000 * v['flexor_length_change_m']:.1f} mm over the trajectory (max "
                     f"shortening velocity {v['max_flexor_shortening_velocity_m_per_s']:.3f} m/s); "
                     f"stable and feasible {v['fraction_stable_and_feasible']:.0%} of the cycle"
                     f"{spread}; knee plausibility tier {_tier(v)}.")
    lines.append("")
    keys = list(d["parameters"])
    info = {}
    for key in keys:
        v = d["variants"][key]
        info.update(Model(v["knee"], v["flexor"]).parameter_info)
    table = values_table({d["variants"][key]["label"]: d["parameters"][key] for key in keys},
                         info)
    return document("kneestab compare: four model variants", h["statement"], "\n".join(lines),
                    _figures(d), table, command=command, formats=formats)


def _perturbation_rows(label: str, perturbations: list) -> list[str]:
    rows = []
    for p in perturbations:
        factor = p["factor_per_cycle"]
        back = ("no" if not p["returned"] else f"{p['time_to_return_s']:.2f} s")
        note = failure_sentence(p["failure"], "the perturbed motion")
        back = "no (simulation stopped)" if note else back
        factor = "—" if factor is None or factor != factor else f"{factor:.3g}"  # None: JSON
        rows.append(f"| {label} | {p['perturbation']} | {1000 * p['peak_deviation_m']:.3g} | "
                    f"{factor} | {back} | {note} |")
    return rows


def _effort_markdown(d: dict) -> list[str]:
    lines = ["", "### Optimal co-activation: effort J = ∫ Ee² + Ef² dt over the cycle", "",
             "(a) the paper's minimal solution (a valid course only if feasible and stable at "
             "every instant), (b) the least-effort course that is frozen-time stable at every "
             "instant (Eq. 1, Eq. 14 with the margin), (c) the least-effort course whose cycle "
             "is a periodic orbit with all |μ| ≤ 0.9 (IPOPT; Ef at 20 knots, Ee from Eq. 1). "
             "An effort is shown only for a valid, converged and independently verified "
             "solution.", "",
             "| variant | (a) minimal | (b) frozen-time optimum | (c) Floquet optimum | "
             "(c): max abs(μ), frozen-time stable |", "|---|---|---|---|---|"]
    for v in d["variants"].values():
        rows = (v["cycle"] or {}).get("effort_comparison")
        if not rows:
            continue

        def cell(row):
            if row["valid"]:
                return f"{row['effort']:.4g} s"
            if "infeasible" in (row["reason"] or "") and row["converged"] is None:
                why = "infeasible"
            elif row["converged"] is None:
                why = "not valid"
            elif row["converged"]:
                why = "not verified"
            else:
                why = f"not converged: {row['status']}"
            return f"— ({why})"
        flo = rows["floquet"]
        extra = (f"{flo['spectral_radius']:.3g}, {flo['frozen_stable_fraction']:.0%}"
                 if flo["valid"] else (flo["reason"] or "").replace("|", "\\|"))
        lines.append(f"| {v['label']} | {cell(rows['paper_minimum'])} | "
                     f"{cell(rows['frozen_time'])} | {cell(flo)} | {extra} |")
    optimal = [(v["label"], v["cycle"]["optimal_perturbations"]) for v in d["variants"].values()
               if (v["cycle"] or {}).get("optimal_perturbations")]
    if optimal:
        lines += ["", "Perturbations of the Floquet-optimal cycles:", "",
                  "| variant | perturbation | peak d (mm) | factor per cycle | returned after | "
                  "note |", "|---|---|---:|---:|---|---|"]
        for label, perturbations in optimal:
            lines += _perturbation_rows(label, perturbations)
    return lines


def _cycle_markdown(d: dict) -> list[str]:
    lines = ["## Is the cycle really stable? Floquet multipliers and perturbations", "",
             "Activation course simulated: the minimal solution where it is a valid activation, "
             "elsewhere the nearest activation in [0, 1] that reproduces FG (Eq. 1). The cycle "
             "is simulated from the trajectory's first state (CVODES, the compiled Eq. 10); "
             "its Floquet multipliers come from the sensitivities over one period "
             "(|μ| < 1: asymptotically stable).", "",
             "| variant | region exists | course = minimal | frozen-time stable | "
             "Floquet multipliers | verdict | verdicts disagree |",
             "|---|---:|---:|---:|---|---|:-:|"]
    for v in d["variants"].values():
        c = v["cycle"]
        if c is None:
            continue
        flo = c.get("floquet")
        mus = ("—" if flo is None else
               ", ".join(f"{complex(a, b):.3g}".strip("()") for a, b in flo["multipliers"]))
        verdict = ("no verdict: " + failure_sentence(c["errors"].get(
                       "floquet", c["errors"].get("course", "")), "the cycle")
                   if flo is None else ("stable" if flo["stable"] else "unstable")
                   + f" (ρ = {flo['spectral_radius']:.3g})")
        verdict += f"; knee plausibility tier {_tier(v)}" if flo is not None else ""
        minimal = c["course_minimal_fraction"]
        lines.append(f"| {v['label']} | {c['region_fraction']:.0%} | "
                     f"{'—' if minimal is None else f'{minimal:.0%}'} | "
                     f"{c['frozen_time_stable_fraction']:.0%} | {mus} | {verdict} | "
                     f"{'—' if flo is None else ('yes' if c['verdicts_disagree'] else 'no')} |")
    lines += ["", "Perturbations (deviation d = √(ΔX² + (ΔV/ω)²) from the unperturbed cycle; "
              "factor per cycle from the peaks after the first cycle; return: d stays below "
              "5 % of its peak):", "",
              "| variant | perturbation | peak d (mm) | factor per cycle | returned after | "
              "note |", "|---|---|---:|---:|---|---|"]
    for v in d["variants"].values():
        lines += _perturbation_rows(v["label"], (v["cycle"] or {}).get("perturbations", []))
    failed = [(v["label"], step, why) for v in d["variants"].values()
              for step, why in ((v["cycle"] or {}).get("errors") or {}).items()]
    if failed:
        lines += ["", "Not computed:", ""]
        lines += [f"- {label}, {step}: {failure_sentence(why, 'the simulation')}."
                  for label, step, why in failed]
    if any((v["cycle"] or {}).get("effort_comparison") for v in d["variants"].values()):
        lines += _effort_markdown(d)
    lines += ["", "Parameter sensitivities of the largest real eigenvalue over the cycle (minimal "
              "activations; CasADi AD through the kernels, derivative of the maximising "
              "instant): the six largest elasticities (p / |max Re λ| · ∂ max Re λ / ∂p).", "",
              "| variant | max Re λ (1/s) at t | largest elasticities |", "|---|---|---|"]
    for v in d["variants"].values():
        sens = v.get("sensitivity")
        if sens is None:
            continue
        top = ", ".join(f"`{e['parameter']}` {e['elasticity']:+.2f}"
                        for e in sens["largest_elasticities"])
        note = "" if sens["differentiable"] else f" (not differentiable: {sens['note']})"
        lines.append(f"| {v['label']} | {sens['value']:.3g} at {sens['time_s']:.3f} s | "
                     f"{top}{note} |")
    return lines + [""]


#: the files write_report may write (the CLI's --out check and --overwrite use them)
FILES = ("compare.json", "compare.md", "compare.html", "samples_*.csv",
         *(f"{name}.{fmt}" for name in (
             "eigenvalues", "activations", "geometric_functions", "hinge_knee", "fourbar",
             "activation_regions", "floquet_multipliers", "perturbations",
             "sweeps_uncertain_parameters", "sweep_force_length_*") for fmt in FORMATS))


def write_report(comparison, out, *, formats=None, command: str | None = None) -> dict:
    """Write compare.json, compare.md, compare.html, the per-variant samples and the figures
    in ``formats`` (png, svg, pdf; default png) into ``out``; returns their paths.
    ``command``: the command line that made the report, said in it."""
    d = _data(comparison)
    knees = {v.knee: v.model for v in comparison.variants}    # one model per knee
    figures = {
        "eigenvalues": eigenvalue_figure(comparison),
        "activations": activation_figure(comparison),
        "geometric_functions": geometric_functions_figure(list(knees.values())),
    }
    if "hinge" in knees:
        figures["hinge_knee"] = hinge_knee_figure(knees["hinge"])
    if "mcr" in knees:
        figures["fourbar"] = fourbar_figure(knees["mcr"])
    if all(v.cycle is not None for v in comparison.variants):
        studies = {v.label: v.cycle for v in comparison.variants}
        figures["activation_regions"] = regions_figure(comparison)
        figures["floquet_multipliers"] = multiplier_figure(studies)
        figures["perturbations"] = perturbation_figure(studies)
    if all(v.sweeps for v in comparison.variants):
        figures["sweeps_uncertain_parameters"] = uncertain_sweeps_figure(comparison)
    for v in comparison.variants:
        if "force_length_extensor" in v.sweeps:
            figures[f"sweep_force_length_{v.knee}_{v.flexor}"] = sweep_map_figure(
                v.sweeps["force_length_extensor"], f"{v.label}: extensor force-length limb widths")
    samples = {f"samples_{v.knee}_{v.flexor}": write_samples_csv(
        v.result, Path(out) / f"samples_{v.knee}_{v.flexor}.csv")
        for v in comparison.variants + comparison.checks}
    text = _markdown(d, command=command, formats=formats)
    return {**samples, **write_bundle(out, "compare", d, text, figures, formats=formats,
                                      command=command)}
