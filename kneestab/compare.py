"""The paper's four-variant comparison and its research questions (Wagner & Blickhan 2003).

Knee = hinge (HJ) or moving centre of rotation (MCR); flexor = monoarticular or biarticular.
The paper reports that only MCR + biarticular has negative eigenvalues over the whole cycle.
``compare`` evaluates all four on one trajectory, says whether that headline holds with the
parameters in use, and if not which term of S/B breaks it where; it also answers (a) the
influence of co-activation. ``write_report`` writes JSON, Markdown and figures.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError, ParameterError
from .model import Model
from .result import finite_range, runs
from .trajectories import cycle_duration, knee_bend

PAPER_VARIANTS = [("hinge", "mono"), ("hinge", "bi"), ("mcr", "mono"), ("mcr", "bi")]
LABELS = {("hinge", "mono"): "HJ mono", ("hinge", "bi"): "HJ bi", ("mcr", "mono"): "MCR mono",
          ("mcr", "bi"): "MCR bi", ("hinge", "bi_geometric"): "HJ bi (geometric path)",
          ("mcr", "bi_geometric"): "MCR bi (geometric path)"}
TERMS = ("geometry", "force_length", "force_velocity")
REASONS = {
    "flexor_destabilises": "B <= 0 while S > 0 (Table 1 case 3): no flexor activation can "
                           "stabilise",
    "coactivation_cannot_help": "stabilising co-activation would cost more ground force than "
                                "the extensor can add (Ge fme - Gf fmf S/B <= 0)",
    "activation_above_one": "the stabilising activations exceed full activation",
    "extensor_alone_unstable": "S > 0 with B <= 0 or no co-activation in force (case 4)",
    "other": "other",
}


@dataclass
class VariantComparison:
    knee: str
    flexor: str
    model: Model
    result: object
    coactivation: dict = field(default_factory=dict)
    sweeps: dict = field(default_factory=dict)   # name -> sweeps.SweepResult (question d)
    cycle: object = None                         # cycle.CycleStudy: Floquet, perturbations
    sensitivity: object = None                   # sensitivity.StabilitySensitivity

    @property
    def label(self) -> str:
        return LABELS[(self.knee, self.flexor)]

    @property
    def ok(self) -> np.ndarray:
        return self.result.stable & self.result.feasible

    @property
    def whole_cycle(self) -> bool:
        return bool(self.ok.all())

    def positive_intervals(self) -> list[tuple[float, float]]:
        """Spans (first, last sample time) where max Re(lambda) > 0."""
        t = self.result.t
        return [(float(t[a]), float(t[b])) for a, b in runs(self.result.eig[:, 0].real > 0)]

    def diagnosis(self) -> dict:
        """Why the samples that are not stable-and-feasible fail, and which term of S makes
        S positive there (geometry, force-length or force-velocity)."""
        r = self.result
        bad = ~self.ok
        reason = np.full(len(r), "", dtype=object)
        reason[bad & (r.case == 3)] = "flexor_destabilises"
        need = bad & (reason == "") & (r.B > 0) & (r.S > 0) & (r.Ef == 0) & ~r.stable
        reason[need] = "coactivation_cannot_help"
        high = bad & (reason == "") & ((r.Ee > 1) | (r.Ef > 1))
        reason[high] = "activation_above_one"
        reason[bad & (reason == "") & (r.case == 4)] = "extensor_alone_unstable"
        reason[bad & (reason == "")] = "other"
        terms = np.stack([getattr(r, f"S_{t}") for t in TERMS])
        dominant = np.array(TERMS)[np.argmax(terms, axis=0)]
        out = {}
        for key in REASONS:
            mask = reason == key
            if mask.any():
                out[key] = {
                    "fraction_of_cycle": float(mask.mean()),
                    "explanation": REASONS[key],
                    "dominant_positive_S_term": {t: float((dominant[mask] == t).mean())
                                                 for t in TERMS},
                    "mean_S_terms_N_per_m": {t: float(getattr(r, f"S_{t}")[mask].mean())
                                             for t in TERMS},
                    "mean_B_terms_N_per_m": {t: float(getattr(r, f"B_{t}")[mask].mean())
                                             for t in TERMS},
                }
        return out

    def summary(self) -> dict:
        s = self.result.summary()
        period = cycle_duration(self.result.t)
        positive = self.positive_intervals()
        return {
            "label": self.label, "knee": self.knee, "flexor": self.flexor,
            "fraction_both_eigenvalues_negative": float((self.result.eig.real < 0).all(1).mean()),
            "fraction_feasible": s["fraction_feasible"],
            "fraction_stable_and_feasible": s["fraction_stable_and_feasible"],
            "whole_cycle_stable_and_feasible": self.whole_cycle,
            "Ee_range": s["Ee_range"], "Ef_range": s["Ef_range"],
            "Ee_range_feasible": finite_range(self.result.Ee[self.result.feasible]),
            "Ef_range_feasible": finite_range(self.result.Ef[self.result.feasible]),
            "fraction_activation_above_one": float(((self.result.Ee > 1)
                                                    | (self.result.Ef > 1)).mean()),
            "max_real_eigenvalue_per_s": s["max_real_eigenvalue"],
            "positive_real_eigenvalue_spans_s": positive,
            "positive_real_eigenvalue_spans_phase": [(a / period, b / period)
                                                     for a, b in positive],
            "fraction_case": s["fraction_case"],
            "why_not": self.diagnosis(),
            "coactivation": self.coactivation,
            "sweeps": {name: _sweep_summary(r) for name, r in self.sweeps.items()},
            "cycle": None if self.cycle is None else self.cycle.summary(),
            "sensitivity": None if self.sensitivity is None else _sensitivity_summary(
                self.sensitivity),
        }


def _sensitivity_summary(sens, n: int = 6) -> dict:
    return {"measure": sens.measure, "value": sens.value, "time_s": sens.time,
            "differentiable": sens.differentiable, "note": sens.note,
            "gap_to_competitor": sens.competitor_gap,
            "largest_elasticities": [{"parameter": k, "elasticity": e,
                                      "derivative": sens.gradient[k]}
                                     for k, e in sens.ranked(n)]}


@dataclass
class Comparison:
    t: np.ndarray
    X: np.ndarray
    V: np.ndarray
    FG: np.ndarray
    variants: list[VariantComparison]
    checks: list[VariantComparison]  # the geometric biarticular path beside the approximation

    def headline(self) -> dict:
        whole = sorted(v.label for v in self.variants if v.whole_cycle)
        reproduced = whole == ["MCR bi"]
        if reproduced:
            text = ("Reproduced: only MCR + biarticular flexor is stable with feasible "
                    "activations over the whole cycle, as the paper reports.")
        else:
            best = max(self.variants, key=lambda v: v.ok.mean())
            text = (f"Not reproduced with these parameters: variants stable over the whole cycle: "
                    f"{', '.join(whole) if whole else 'none'} (the paper: only MCR bi). "
                    f"The best is {best.label}, stable and feasible over "
                    f"{best.ok.mean():.0%} of the cycle.")
        return {"reproduced": reproduced, "whole_cycle_stable": whole, "statement": text}

    def as_dict(self) -> dict:
        return {
            "trajectory": {"samples": int(self.X.size), "duration_s": cycle_duration(self.t),
                           "X_range_m": [float(self.X.min()), float(self.X.max())]},
            "headline": self.headline(),
            "variants": {f"{v.knee}_{v.flexor}": v.summary() for v in self.variants},
            "biarticular_approximation_check": {
                f"{v.knee}_{v.flexor}": {
                    **v.summary(),
                    "flexor_length_change_m": float(np.ptp(v.result.lmf)),
                    "max_flexor_shortening_velocity_m_per_s": float(np.abs(v.result.vmf).max()),
                } for v in self.checks},
        }


def _sweep_summary(result) -> dict:
    """Range of the stable-and-feasible fraction over a sweep, its best set, and (1-D) the
    ranges of the swept value with the whole cycle stable and feasible."""
    frac = result.fraction_stable_and_feasible
    finite = np.isfinite(frac)
    out = {"names": list(result.names), "sets": int(frac.size),
           "impossible_sets": int((~finite).sum())}
    if finite.any():
        best = int(np.nanargmax(frac))
        out.update(fraction_stable_and_feasible_range=(float(np.nanmin(frac)),
                                                       float(np.nanmax(frac))),
                   best={n: float(result.values[n].ravel()[best]) for n in result.names},
                   any_whole_cycle=bool(result.whole_cycle_stable_and_feasible.any()))
    if len(result.names) == 1:
        out["whole_cycle_ranges"] = [list(r) for r in result.stable_ranges(result.names[0])]
    return out


def _pct(x: float) -> str:
    return f"{x:.1%}" if 0 < x < 0.01 else f"{x:.0%}"


def _models(params: dict | None, variants) -> dict:
    params = dict(params or {})
    models = {}
    for knee, flexor in variants:
        base = Model(knee, flexor)
        mine = {k: v for k, v in params.items() if k in base.params}
        models[(knee, flexor)] = base.with_params(**mine) if mine else base
    unused = [k for k in params if not any(k in m.params for m in models.values())]
    if unused:
        raise ParameterError(f"parameters not used by any variant: {', '.join(unused)}")
    return models


def coactivation_study(model: Model, res, levels) -> dict:
    """Research question (a): add co-activation c to the minimal flexor activation, with
    the extensor re-solved from Eq. 1 so FG is still reproduced; fraction of the cycle stable
    and feasible at each level."""
    out = {}
    for c in levels:
        Ef = res.Ef + c
        Ee = (res.FG + res.Gf * res.fmf * Ef) / (res.Ge * res.fme)
        r = model.evaluate(res.X, res.V, res.FG, Ee=Ee, Ef=Ef, t=res.t)
        out[f"{c:g}"] = {"fraction_stable": float(r.stable.mean()),
                         "fraction_stable_and_feasible": float((r.stable & r.feasible).mean()),
                         "max_real_eigenvalue_per_s": float(np.nanmax(r.eig[:, 0].real))}
    return out


def compare(t=None, X=None, V=None, FG=None, *, params: dict | None = None,
            coactivation=(0.0, 0.02, 0.05, 0.1, 0.2), samples: int = 600,
            sweeps: bool = True, dynamics: bool = True, optimum: bool = True,
            progress=None) -> Comparison:
    """Evaluate the four variants (and the geometric biarticular check) on one trajectory.

    Without a trajectory the default knee bend is used (``samples`` over one cycle).
    ``params`` overrides parameters wherever a variant has them (e.g. ``m``, ``fiso_e``).
    ``sweeps``: also research question (d), the force-length slopes and plateau width, and
    1-D sweeps of the most uncertain assumed parameters (``kneestab.sweeps``), per variant;
    ``dynamics``: also the activation region, the Floquet multipliers of the simulated cycle
    and its recovery from perturbations (``kneestab.cycle.study``; needs ``t``), and the
    parameter sensitivities of max Re lambda (``kneestab.sensitivity``); with ``optimum``
    also the effort of the minimal solution, the frozen-time and the Floquet optimum
    (``kneestab.optimal``, IPOPT; about 10-20 s per variant) and the Floquet optimum's
    perturbation responses.
    ``progress(done, total)`` is told about the sweeps and the dynamics, per variant.
    """
    models = _models(params, PAPER_VARIANTS + [("hinge", "bi_geometric"),
                                               ("mcr", "bi_geometric")])
    if X is None:
        if V is not None or FG is not None:
            raise InputError("give X, V and FG together (or none for the default knee bend)")
        m = models[PAPER_VARIANTS[0]].params
        t, X, V, FG = knee_bend(samples, m=m["m"], g=m["g"])
    elif V is None or FG is None:
        raise InputError("give X, V and FG together (or none for the default knee bend)")
    X = np.asarray(X, dtype=float)
    if t is None:
        if dynamics:
            raise InputError("the dynamic study (Floquet multipliers, perturbations) needs the "
                             "time t of the trajectory; pass t or dynamics=False")
        t = np.arange(X.size, dtype=float)

    def run(key):
        model = models[key]
        return VariantComparison(*key, model, model.evaluate(X, V, FG, t=t))

    variants = [run(key) for key in PAPER_VARIANTS]
    for v in variants:
        v.coactivation = coactivation_study(v.model, v.result, coactivation)
    from . import sweeps as sw  # lazy: matplotlib-free until a report is written
    steps = len(variants) * (int(sweeps) + int(dynamics))
    done = 0
    for v in variants:
        if sweeps:
            v.sweeps = {"force_length_extensor": sw.force_length_sweep(v.model, X, V, FG),
                        "plateau_extensor": sw.plateau_sweep(v.model, X, V, FG),
                        **sw.uncertain_parameter_sweeps(v.model, X, V, FG)}
            done += 1
            if progress:
                progress(done, steps)
        if dynamics:
            from . import cycle
            from .sensitivity import stability_sensitivities
            v.cycle = cycle.study(v.model, v.result, optimum=optimum)
            v.sensitivity = stability_sensitivities(v.model, X, V, FG, t=t, cyclic=True)
            done += 1
            if progress:
                progress(done, steps)
    checks = [run(("hinge", "bi_geometric")), run(("mcr", "bi_geometric"))]
    if sweeps:  # how much the biarticular result depends on the hip:knee moment-arm ratio
        for v in checks:
            v.sweeps = {"hip_knee_ratio": sw.sweep(v.model, {"hip_knee_ratio":
                                                            np.linspace(1.0, 3.0, 9)}, X, V, FG)}
    first = variants[0].result
    return Comparison(first.t, first.X, first.V, first.FG, variants, checks)


def _span(r) -> str:
    return "none" if not np.isfinite(r[0]) else f"{r[0]:.2f}-{r[1]:.2f}"


def markdown(comparison: Comparison) -> str:
    """The comparison as a Markdown report."""
    return _markdown(comparison.as_dict())


def _markdown(d: dict) -> str:
    h = d["headline"]
    lines = ["# kneestab compare: four model variants", "",
             f"Trajectory: {d['trajectory']['samples']} samples over "
             f"{d['trajectory']['duration_s']:.3g} s, X from {d['trajectory']['X_range_m'][0]:.3f} "
             f"to {d['trajectory']['X_range_m'][1]:.3f} m.", "",
             f"**{h['statement']}**", "",
             "| variant | both Re(λ) < 0 | feasible | stable and feasible | whole cycle | "
             "Ee range (feasible) | Ef range (feasible) | activation > 1 | max Re(λ) (1/s) |",
             "|---|---:|---:|---:|:-:|---|---|---:|---:|"]
    for v in d["variants"].values():
        lines.append(
            f"| {v['label']} | {v['fraction_both_eigenvalues_negative']:.0%} | "
            f"{v['fraction_feasible']:.0%} | {v['fraction_stable_and_feasible']:.0%} | "
            f"{'yes' if v['whole_cycle_stable_and_feasible'] else 'no'} | "
            f"{_span(v['Ee_range_feasible'])} | {_span(v['Ef_range_feasible'])} | "
            f"{_pct(v['fraction_activation_above_one'])} | "
            f"{v['max_real_eigenvalue_per_s']:.3g} |")
    lines += ["", "## Where and why stability fails", ""]
    for v in d["variants"].values():
        spans = ", ".join(f"{a:.2f}-{b:.2f}" for a, b in v["positive_real_eigenvalue_spans_phase"])
        lines.append(f"**{v['label']}**: Re λ > 0 over phase {spans or 'nowhere'} of the cycle.")
        for key, why in v["why_not"].items():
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
    for key, v in d["biarticular_approximation_check"].items():
        ratio = v["sweeps"].get("hip_knee_ratio")
        spread = ("" if not ratio or "best" not in ratio else
                  "; over hip:knee moment-arm ratios 1-3: {:.0%}-{:.0%}".format(
                      *ratio["fraction_stable_and_feasible_range"]))
        lines.append(f"- {v['label']}: flexor length changes by "
                     f"{1000 * v['flexor_length_change_m']:.1f} mm over the trajectory (max "
                     f"shortening velocity {v['max_flexor_shortening_velocity_m_per_s']:.3f} m/s); "
                     f"stable and feasible {v['fraction_stable_and_feasible']:.0%} of the cycle"
                     f"{spread}.")
    lines += ["", "Figures: eigenvalues.png (cf. paper Fig. 6), activations.png, "
              "geometric_functions.png (Figs. 1-2), fourbar.png, sweep_force_length_*.png, "
              "sweeps_uncertain_parameters.png, activation_regions.png, "
              "floquet_multipliers.png, perturbations.png.", ""]
    return "\n".join(lines)


def _perturbation_rows(label: str, perturbations: list) -> list[str]:
    rows = []
    for p in perturbations:
        factor = p["factor_per_cycle"]
        back = "no" if not p["returned"] else f"{p['time_to_return_s']:.2f} s"
        note = p["failure"].split(": ", 1)[-1] if p["failure"] else ""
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
        verdict = ("no verdict: " + c["errors"].get("floquet", c["errors"].get("course", ""))
                   if flo is None else ("stable" if flo["stable"] else "unstable")
                   + f" (ρ = {flo['spectral_radius']:.3g})")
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


def write_report(comparison: Comparison, out) -> dict:
    """Write compare.json, compare.md and the figures into ``out``; returns their paths."""
    from pathlib import Path

    from . import plots, sweeps
    from .io import atomic_write_json, atomic_write_text, save_figure

    out = Path(out)
    d = comparison.as_dict()
    paths = {"json": atomic_write_json(out / "compare.json", d),
             "markdown": atomic_write_text(out / "compare.md", _markdown(d))}
    mcr = next(v.model for v in comparison.variants if v.knee == "mcr")
    hinge = next(v.model for v in comparison.variants if v.knee == "hinge")
    figures = {
        "eigenvalues": plots.eigenvalue_figure(comparison),
        "activations": plots.activation_figure(comparison),
        "geometric_functions": plots.geometric_functions_figure([hinge, mcr]),
        "fourbar": plots.fourbar_figure(mcr),
    }
    if all(v.cycle is not None for v in comparison.variants):
        studies = {v.label: v.cycle for v in comparison.variants}
        figures["activation_regions"] = plots.regions_figure(comparison)
        figures["floquet_multipliers"] = plots.multiplier_figure(studies)
        figures["perturbations"] = plots.perturbation_figure(studies)
    if all(v.sweeps for v in comparison.variants):
        figures["sweeps_uncertain_parameters"] = plots.uncertain_sweeps_figure(comparison)
    for v in comparison.variants:
        if "force_length_extensor" in v.sweeps:
            figures[f"sweep_force_length_{v.knee}_{v.flexor}"] = sweeps.sweep_map_figure(
                v.sweeps["force_length_extensor"], f"{v.label}: extensor force-length limb widths")
    for name, fig in figures.items():
        paths[name] = save_figure(fig, out / f"{name}.png", dpi=110)
        plots.close(fig)
    return paths
