"""The paper's four-variant comparison and its research questions (Wagner & Blickhan 2003).

Knee = hinge (HJ) or moving centre of rotation (MCR); flexor = monoarticular or biarticular.
The paper reports that only MCR + biarticular has negative eigenvalues over the whole cycle.
``compare`` evaluates all four on one trajectory, says whether that headline holds with the
parameters in use, and if not which term of S/B breaks it where; it also answers (a) the
influence of co-activation. ``trial_cycle`` takes the trajectory from a measured knee bend.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from kneestab import config
from kneestab._progress import Steps, checked
from kneestab._protocol import Reported
from kneestab.core import (
    Model,
    biarticular_condition,
    cycle_duration,
    extensor_for_flexor,
    finite_range,
    knee_bend,
    runs,
)
from kneestab.data.processing import (
    CUTOFF_FORCE,
    CUTOFF_MARKERS,
    detect_cycles,
    knee_bend_kinematics,
)
from kneestab.errors import InputError, NoCycleError, ParameterError
from kneestab.kernels import artefacts
from kneestab.studies.workers import in_workers

PAPER_VARIANTS = [("hinge", "mono"), ("hinge", "bi"), ("mcr", "mono"), ("mcr", "bi")]
LABELS = {("hinge", "mono"): "HJ mono", ("hinge", "bi"): "HJ bi", ("mcr", "mono"): "MCR mono",
          ("mcr", "bi"): "MCR bi", ("hinge", "bi_geometric"): "HJ bi (geometric path)",
          ("mcr", "bi_geometric"): "MCR bi (geometric path)"}
REASONS = {
    "flexor_destabilises": "B <= 0 while S > 0 (Table 1 case 3): no flexor activation can "
                           "stabilise",
    "coactivation_cannot_help": "stabilising co-activation would cost more ground force than "
                                "the extensor can add (Ge fme - Gf fmf S/B <= 0)",
    "activation_above_one": "the stabilising activations exceed full activation",
    "extensor_alone_unstable": "S > 0 with B <= 0 or no co-activation in force (case 4)",
    "other": "other",
}
#: measured cost in seconds of the steps of :func:`compare` per variant (``kneestab compare``,
#: default knee bend, 600 samples, 2-core machine; the cycle study's: ``cycle.COST``, the
#: optima's: ``optimal.effort_steps``), the progress weights
COST = {"evaluate": 0.2, "sweeps": 0.2, "sensitivities": 0.3, "checks": 0.1}


@dataclass(repr=False)
class VariantComparison(Reported):
    """One variant of the comparison: its result on the trajectory and the studies of it."""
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
        """Samples stable (the three-way verdict, not marginal) with feasible activations."""
        return (self.result.verdict_code == 2) & self.result.feasible

    @property
    def whole_cycle(self) -> bool:
        return bool(self.ok.all())

    @cached_property
    def plausibility(self):
        """The knee's plausibility over the compared trajectory (``Model.plausibility``):
        what a stability verdict of this variant holds for ("with this knee: tier C met")."""
        return self.model.plausibility(X=self.result.X)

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
        parts = artefacts().names["terms"]   # S = geometry + force_length + force_velocity
        terms = np.stack([getattr(r, f"S_{t}") for t in parts])
        dominant = np.array(parts)[np.argmax(terms, axis=0)]
        out = {}
        for key in REASONS:
            mask = reason == key
            if mask.any():
                out[key] = {
                    "fraction_of_cycle": float(mask.mean()),
                    "explanation": REASONS[key],
                    "dominant_positive_S_term": {t: float((dominant[mask] == t).mean())
                                                 for t in parts},
                    "mean_S_terms_N_per_m": {t: float(getattr(r, f"S_{t}")[mask].mean())
                                             for t in parts},
                    "mean_B_terms_N_per_m": {t: float(getattr(r, f"B_{t}")[mask].mean())
                                             for t in parts},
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
            "fraction_stable_and_feasible": float(self.ok.mean()),
            "fraction_marginal": s["fraction_marginal"],
            # the biarticular flexor's analytic condition (derivations: bi_condition): where
            # it fails no flexor strength gives a stabilising co-activation
            "fraction_bi_condition": (float(biarticular_condition(self.result).mean())
                                      if self.flexor == "bi" else None),
            "whole_cycle_stable_and_feasible": self.whole_cycle,
            "plausibility": self.plausibility.to_dict(),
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


@dataclass(repr=False)
class Comparison(Reported):
    """The four variants (and the geometric biarticular check) on one trajectory."""
    t: np.ndarray
    X: np.ndarray
    V: np.ndarray
    FG: np.ndarray
    variants: list[VariantComparison]
    checks: list[VariantComparison]  # the geometric biarticular path beside the approximation

    def headline(self) -> dict:
        """The paper's claim (of the four variants only MCR bi is stable with feasible
        activations over the whole cycle) against this comparison; ``reproduced`` is None
        when only some of the four variants were compared."""
        whole = sorted(v.label for v in self.variants if v.whole_cycle)
        knee = {v.label: v.plausibility.short() for v in self.variants}   # "with this knee"
        listing = ", ".join(f"{label} ({knee[label]})" for label in whole) if whole else "none"
        best = max(self.variants, key=lambda v: v.ok.mean())
        best_text = (f"The best is {best.label}, stable and feasible over {best.ok.mean():.0%} "
                     f"of the cycle ({knee[best.label]}).")
        if len(self.variants) < len(PAPER_VARIANTS):
            reproduced = None
            text = (f"Of the variants compared ({', '.join(v.label for v in self.variants)}), "
                    f"stable over the whole cycle: {listing} (the paper, of all four: only MCR "
                    f"bi). {best_text}")
        elif whole == ["MCR bi"]:
            reproduced = True
            text = ("Reproduced: only MCR + biarticular flexor is stable with feasible "
                    f"activations over the whole cycle ({knee['MCR bi']}), as the paper "
                    "reports.")
        else:
            reproduced = False
            text = (f"Not reproduced with these parameters: variants stable over the whole cycle: "
                    f"{listing} (the paper: only MCR bi). {best_text}")
        margins = sorted({float(v.model.params["stiffness_margin"]) for v in self.variants})
        zero = self.zero_margin
        text += (f" Stiffness margin k = {' / '.join(f'{k:g}' for k in margins)} N/m (the net "
                 "restoring stiffness asked of the minimal activations; k = 0 is the paper's "
                 "Eq. 15-16 exactly). " + zero["statement"])
        return {"reproduced": reproduced, "whole_cycle_stable": whole, "statement": text,
                "plausibility": knee,
                "stiffness_margin_N_per_m": margins[0] if len(margins) == 1 else margins,
                "zero_margin": zero}

    @cached_property
    def zero_margin(self) -> dict:
        """The paper's exact minimal activations (``stiffness_margin`` k = 0, Eq. 15-16) on
        the same trajectory, each variant re-evaluated: the fractions of the cycle stable,
        feasible, stable and feasible, and on the stability boundary; which variants are
        stable and feasible over the whole cycle, and whether the paper's headline holds.

        At k = 0 a co-activating minimal solution lies on the boundary itself: m a2 =
        Ee S - Ef B = 0, one zero eigenvalue, which the strict test a2 < 0 calls unstable
        or stable by rounding alone. Those instants are the result's "marginal" verdict
        (``Result.verdict``); they are counted as the paper counts them, stable (Re λ <= 0),
        and their fraction is given: they have no margin at all."""
        per, whole = {}, []
        for v in self.variants:
            r = v.model.with_params(stiffness_margin=0.0).evaluate(
                self.X, self.V, self.FG, t=self.t)
            boundary = r.marginal & r.feasible
            ok = r.feasible & (r.verdict_code > 0)
            per[v.label] = {"fraction_stable": float((r.verdict_code > 0).mean()),
                            "fraction_feasible": float(r.feasible.mean()),
                            "fraction_stable_and_feasible": float(ok.mean()),
                            "fraction_on_boundary": float(boundary.mean()),
                            "whole_cycle_stable_and_feasible": bool(ok.all())}
            if ok.all():
                whole.append(v.label)
        whole.sort()
        reproduced = None if len(self.variants) < len(PAPER_VARIANTS) else whole == ["MCR bi"]
        fractions = ", ".join(f"{label} {x['fraction_stable_and_feasible']:.0%}"
                              for label, x in per.items())
        holds = {True: "the paper's headline holds at k = 0",
                 False: "the paper's headline does not hold at k = 0",
                 None: "(not all four variants compared)"}[reproduced]
        statement = (f"At k = 0: stable and feasible {fractions} of the cycle (instants "
                     "marginal, on the stability boundary a2 = 0, counted as stable); over the whole cycle: "
                     f"{', '.join(whole) or 'none'}; {holds}.")
        return {"stiffness_margin_N_per_m": 0.0, "variants": per, "whole_cycle_stable": whole,
                "reproduced": reproduced, "statement": statement}

    def plot(self, kind: str = "eigenvalues"):
        """A figure of the comparison: ``"eigenvalues"`` (Re and Im of lambda over the cycle
        for each variant, cf. the paper's Fig. 6; ``kneestab.report.eigenvalue_figure``),
        ``"activations"`` (the minimal Ee, Ef; ``activation_figure``) or ``"regions"``
        (the stabilising activation regions; ``regions_figure``).

        A notebook convenience: kneestab.report is imported only when it is called (the one
        exception of the layering test), so importing this module loads no matplotlib.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from kneestab.report.compare_figures import (
            activation_figure,
            eigenvalue_figure,
            regions_figure,
        )
        figures = {"eigenvalues": eigenvalue_figure, "activations": activation_figure,
                   "regions": regions_figure}
        if kind not in figures:
            raise InputError(f"Comparison.plot draws {', '.join(map(repr, figures))}, not "
                             f"{kind!r}")
        return figures[kind](self)

    def summary(self) -> dict:
        """The headline and, per variant, the fraction stable and feasible."""
        return {"reproduced": self.headline()["reproduced"], "samples": int(self.X.size),
                **{v.label: float(v.ok.mean()) for v in self.variants}}

    def to_dict(self) -> dict:
        """Everything the report holds (compare.json), JSON-ready."""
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
    out, eq1 = {}, extensor_for_flexor(res)
    for c in levels:
        Ef = res.Ef + c
        Ee = eq1.extensor(Ef)
        r = model.evaluate(res.X, res.V, res.FG, Ee=Ee, Ef=Ef, t=res.t)
        out[f"{c:g}"] = {"fraction_stable": float(r.stable.mean()),
                         "fraction_stable_and_feasible": float((r.stable & r.feasible).mean()),
                         "max_real_eigenvalue_per_s": float(np.nanmax(r.eig[:, 0].real))}
    return out


def steps(names, *, sweeps: bool = True, dynamics: bool = True, optimum: bool = True,
          checks: int = 2) -> list[tuple[str, float]]:
    """The steps of :func:`compare` of the variants ``names`` (labels) and their measured
    cost in seconds (:data:`COST` and the cycle study's), in the order run."""
    from kneestab.studies import cycle
    out = [("evaluate", COST["evaluate"] * len(names))]
    variant = {label: f"{k}_{f}" for (k, f), label in LABELS.items()}
    for name in names:
        out += [(f"{name} sweeps", COST["sweeps"])] if sweeps else []
        out += [(f"{name} cycle", sum(w for _, w in cycle.steps(optimum, variant[name]))),
                (f"{name} sensitivities", COST["sensitivities"])] if dynamics else []
    out += [("checks", COST["checks"] * checks)] if sweeps and checks else []
    return out


def cost(*, sweeps: bool = True, dynamics: bool = True, optimum: bool = True) -> float:
    """The measured time in seconds of :func:`compare` of the four variants (its progress
    weight in a larger job)."""
    return sum(w for _, w in steps([LABELS[k] for k in PAPER_VARIANTS], sweeps=sweeps,
                                   dynamics=dynamics, optimum=optimum))


def compare(t=None, X=None, V=None, FG=None, *, params: dict | None = None,
            coactivation=(0.0, 0.02, 0.05, 0.1, 0.2), samples: int = 600,
            sweeps: bool = True, dynamics: bool = True, optimum: bool = True,
            knee: str | None = None, flexor: str | None = None,
            progress=None, workers: int | None = 1) -> Comparison:
    """Evaluate the four variants (and the geometric biarticular check) on one trajectory.

    Without a trajectory the default knee bend is used (``samples`` over one cycle).
    ``knee`` ("hinge"/"mcr") and ``flexor`` ("mono"/"bi") restrict the comparison to the
    variants with that knee or flexor (the geometric check runs with the biarticular ones).
    ``params`` overrides parameters wherever a variant has them (e.g. ``m``, ``fiso_e``).
    ``sweeps``: also research question (d), the force-length slopes and plateau width, and
    1-D sweeps of the most uncertain assumed parameters (``kneestab.studies.sweeps``), per variant;
    ``dynamics``: also the activation region, the Floquet multipliers of the simulated cycle
    and its recovery from perturbations (``kneestab.studies.cycle.study``; needs ``t``), and the
    parameter sensitivities of max Re lambda (``kneestab.studies.sensitivity``); with ``optimum``
    also the effort of the minimal solution, the frozen-time and the Floquet optimum
    (``kneestab.studies.optimal``, IPOPT; measured at 600 samples on 2 cores: 8-18 s per
    variant) and the Floquet optimum's perturbation responses.
    ``progress(done, total, message)`` hears of every step, naming the variant and the step
    (``"MCR bi (4/4): Floquet optimum (IPOPT)"``), ``total`` known up front and the steps
    weighted by their measured cost (:data:`COST`, ``cycle.COST``, ``optimal.COST``), so
    that ``done / total`` estimates the fraction of the time spent; IPOPT's iterations are
    details of their step (the same ``done``).
    ``workers``: processes that study the variants side by side (sweeps, cycle study,
    sensitivities; the variants are independent), the costliest first; None: one per core,
    at most one per variant (one without ``dynamics``); the default 1 is this process. The
    results are the same as in one process: each worker (spawned, so a script calling this
    needs the ``if __name__ == "__main__":`` guard) rebuilds its variant from the knee,
    flexor and parameters and runs the same code on the same numbers. ``kneestab compare``
    and ``kneestab demo`` use one per core.
    """
    chosen = [k for k in PAPER_VARIANTS if knee in (None, k[0]) and flexor in (None, k[1])]
    if not chosen:
        raise InputError(f"no variant of the paper has knee={knee!r} and flexor={flexor!r}; "
                         f"the variants: {', '.join('/'.join(k) for k in PAPER_VARIANTS)}")
    geometric = [(k, "bi_geometric") for k, f in chosen if f == "bi"]
    models = _models(params, chosen + geometric)
    if X is None:
        if V is not None or FG is not None:
            raise InputError("give X, V and FG together (or none for the default knee bend)")
        m = models[chosen[0]].params
        t, X, V, FG = knee_bend(samples, m=m["m"], g=m["g"])
    elif V is None or FG is None:
        raise InputError("give X, V and FG together (or none for the default knee bend)")
    X = np.asarray(X, dtype=float)
    if t is None:
        if dynamics:
            raise InputError("the dynamic study (Floquet multipliers, perturbations) needs the "
                             "time t of the trajectory; pass t or dynamics=False")
        t = np.arange(X.size, dtype=float)

    from kneestab.studies import sweeps as sw  # lazy: matplotlib-free until a report is written
    names = [LABELS[k] for k in chosen]
    plan = Steps(checked(progress), steps(names, sweeps=sweeps, dynamics=dynamics,
                                          optimum=optimum, checks=len(geometric)))

    def run(key):
        model = models[key]
        return VariantComparison(*key, model, model.evaluate(X, V, FG, t=t))

    plan.start("evaluate", "minimal activations and eigenvalues of "
               + ", ".join(names) + "; co-activation")
    variants = [run(key) for key in chosen]
    for v in variants:
        v.coactivation = coactivation_study(v.model, v.result, coactivation)
    jobs = [(f"{v.label} ({i}/{len(variants)})", v) for i, v in enumerate(variants, 1)]
    if workers is None:
        workers = min(len(variants), config.CORES) if dynamics else 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers must be a positive integer or None, got {workers!r}")
    if workers > 1 and len(variants) > 1:
        in_workers(_variant_studies, jobs, workers, plan, t, X, V, FG, sweeps=sweeps,
                   dynamics=dynamics, optimum=optimum)
    else:
        for which, v in jobs:
            v.sweeps, v.cycle, v.sensitivity = _variant_studies(
                v.model, v.result, which, plan, t, X, V, FG, sweeps=sweeps, dynamics=dynamics,
                optimum=optimum)
    checks = [run(key) for key in geometric]
    if sweeps and checks:  # how much the biarticular result depends on the hip:knee ratio
        plan.start("checks", "geometric biarticular path: hip:knee ratio sweep")
        for v in checks:
            v.sweeps = {"hip_knee_ratio": sw.sweep(v.model, {"hip_knee_ratio":
                                                            np.linspace(1.0, 3.0, 9)}, X, V, FG)}
    plan.finish("done")
    first = variants[0].result
    return Comparison(first.t, first.X, first.V, first.FG, variants, checks)


def _variant_studies(model, result, which: str, plan: Steps, t, X, V, FG, *, sweeps: bool,
                     dynamics: bool, optimum: bool) -> tuple:
    """One variant's sweeps, cycle study and sensitivities (the steps ``"<label> sweeps"``,
    ``"<label> cycle"`` and ``"<label> sensitivities"`` of ``plan``)."""
    from kneestab.studies import cycle
    from kneestab.studies import sweeps as sw
    from kneestab.studies.sensitivity import stability_sensitivities
    label = LABELS[(model.knee, model.flexor)]
    found, study, sensitivity = {}, None, None
    if sweeps:
        plan.start(f"{label} sweeps", f"{which}: sweeps (force-length, plateau, "
                   "uncertain parameters)")
        found = {"force_length_extensor": sw.force_length_sweep(model, X, V, FG),
                 "plateau_extensor": sw.plateau_sweep(model, X, V, FG),
                 **sw.uncertain_parameter_sweeps(model, X, V, FG)}
    if dynamics:
        study = cycle.study(model, result, optimum=optimum,
                            progress=plan.within(f"{label} cycle", f"{which}: "))
        plan.start(f"{label} sensitivities", f"{which}: sensitivities of max Re lambda")
        sensitivity = stability_sensitivities(model, X, V, FG, t=t, cyclic=True)
    return found, study, sensitivity


class TrialCycle(NamedTuple):
    """One cycle of a measured knee bend, ready for :func:`compare`: t (from 0), X, V, FG
    (filtered, without the cycle's end point), the body mass, and which cycle and why."""
    t: np.ndarray
    X: np.ndarray
    V: np.ndarray
    FG: np.ndarray
    mass: float
    description: str


def trial_cycle(trial, cycle="median", *, cutoff_markers: float = CUTOFF_MARKERS,
                cutoff_force: float = CUTOFF_FORCE, g: float = 9.81) -> TrialCycle:
    """The cycle of ``trial`` to compare: processed as the trial analysis does
    (:func:`~kneestab.data.processing.knee_bend_kinematics`, cycles between deepest points),
    then ``cycle`` - a number (1, 2, ...) or "median", the cycle of median duration: a
    typical bend that the subject really made, where a mean cycle would average bends of
    different durations into one no bend followed."""
    kin = knee_bend_kinematics(trial, cutoff_markers, cutoff_force, g=g)
    cycles = detect_cycles(kin.t, kin.X)
    if not cycles:
        raise NoCycleError(f"trial {trial.name!r}: no complete knee-bend cycle found; the "
                           "comparison needs one")
    durations = [float(kin.t[b] - kin.t[a]) for a, b in cycles]
    if cycle == "median":
        k = int(np.argsort(durations)[(len(cycles) - 1) // 2])
        why = "the cycle of median duration"
    else:
        if isinstance(cycle, bool) or not isinstance(cycle, (int, np.integer)):
            raise InputError(f"cycle must be a number (1, 2, ...) or 'median', got {cycle!r}")
        k = int(cycle) - 1
        if not 0 <= k < len(cycles):
            raise InputError(f"cycle {cycle}: trial {trial.name!r} has {len(cycles)} cycle(s), "
                             "numbered from 1")
        why = "as asked"
    a, b = cycles[k]
    source = getattr(trial, "source", None)
    mass_from = source.details.get("mass", "the trial") if source is not None else "the trial"
    text = (f"{trial.name}: cycle {k + 1} of {len(cycles)} ({why}), {kin.t[a]:.3g}-"
            f"{kin.t[b]:.3g} s, {durations[k]:.3g} s long; body mass {kin.mass:g} kg "
            f"({mass_from})")
    sl = slice(a, b)            # one cycle without its end point
    return TrialCycle(kin.t[sl] - kin.t[a], kin.X[sl], kin.V[sl], kin.FG[sl], kin.mass, text)
