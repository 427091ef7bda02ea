"""What a study's rows say: the answer to the paper's question across the parameter space.

Per variant, over the sets that meet the study's plausibility tier and were screened (status
"ok"): how often the whole cycle is stable and feasible, the best fraction and its set, the
fraction's distribution; per set, over the four variants: how often the paper's headline
holds exactly (only MCR bi over the whole cycle) and how often its ordering does (MCR bi's
fraction the largest); what the successes share (each varied coordinate's distribution among
them against all screened sets: the two-sample Kolmogorov-Smirnov distance, scipy.stats); the
plausibility tiers of the successes; and, for the SALib methods, Sobol or Morris indices of
the continuous metrics (SALib.analyze).

Sets that could not be screened (an impossible geometry, feet leaving the ground, ...) count
as nothing for the statistics, and their numbers are given. For the Sobol indices every point
of Saltelli's scheme needs a value: there such a set's fraction is 0 (no stable cycle of a bend
that cannot be done), and the share of them is reported beside the indices.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kneestab._files import jsonable
from kneestab._protocol import Reported
from kneestab.core.parameter_space import BOX
from kneestab.studies.compare import LABELS
from kneestab.studies.explore.sampling import problem, unit_points
from kneestab.studies.explore.screen import METRICS, STATUS, TIER_CODES
from kneestab.studies.explore.store import read_rows, read_store_study

#: metrics given Sobol / Morris indices
SENSITIVITY_METRICS = ("fraction_stable_and_feasible", "fraction_stable")
#: coordinates listed as "what the successes share", by KS distance
SHARED_TOP = 6


def label(variant: str) -> str:
    """The comparison's label of a variant name ("mcr_bi" -> "MCR bi")."""
    return LABELS.get(tuple(variant.split("_", 1)), variant)


@dataclass(repr=False)
class ExploreAnalysis(Reported):
    """The answer of a stored study (``analyse``): ``variants`` (per variant), ``headline``,
    ``shared`` (per variant: coordinates of the successes), ``sensitivity`` (SALib)."""
    study: object
    rows: dict
    variants: dict = field(default_factory=dict)
    headline: dict = field(default_factory=dict)
    headline_k0: dict = field(default_factory=dict)   # at k = 0 ([metrics] zero_margin)
    shared: dict = field(default_factory=dict)
    sensitivity: dict = field(default_factory=dict)
    statuses: dict = field(default_factory=dict)
    sets: int = 0
    complete: bool = True

    def summary(self) -> dict:
        """Per variant, the headline, the shared coordinates, the indices (JSON-ready)."""
        return jsonable({"study": self.study.name, "method": self.study.method,
                         "sets": self.sets, "complete": self.complete,
                         "tier": self.study.tier, "statuses": self.statuses,
                         "variants": self.variants, "headline": self.headline,
                         "headline_k0": self.headline_k0,
                         "shared": self.shared, "sensitivity": self.sensitivity})

    def to_dict(self) -> dict:
        return {"summary": self.summary()}

    def statement(self) -> str:
        """The answer in a few sentences."""
        parts = []
        for v, s in self.variants.items():
            parts.append(f"{label(v)} {s['whole_cycle_sets']} of {s['screened']} "
                         f"({s['whole_cycle_share']:.1%}), best {s['best_fraction']:.0%}")
        h = self.headline
        text = (f"Stable and feasible over the whole cycle, of the screened sets in tier "
                f"{self.study.tier} and above: " + "; ".join(parts) + ".")
        if h.get("sets"):
            text += (f" The paper's headline (only MCR bi over the whole cycle) holds in "
                     f"{h['exact']} of {h['sets']} sets ({h['exact_share']:.1%}); its "
                     f"ordering (MCR bi the largest fraction) in {h['ordering']} "
                     f"({h['ordering_share']:.1%}).")
        elif h:
            text += f" {h['note']}"
        if self.headline_k0.get("sets"):
            h0 = self.headline_k0
            whole = ", ".join(f"{label(v)} {s['whole_cycle_sets_k0']}"
                              for v, s in self.variants.items())
            text += (f" At the paper's exact minimum (k = 0, marginal instants counted as "
                     f"stable): whole cycle {whole}; the headline holds in {h0['exact']} of "
                     f"{h0['sets']} sets.")
        return text

    def to_markdown(self) -> str:
        """Per-variant table."""
        floquet = self.study.floquet
        lines = ["| variant | screened | whole cycle | share | best fraction | median "
                 "fraction | successes in tier B / C |"
                 + (" Floquet-stable successes |" if floquet else ""),
                 "|---|---:|---:|---:|---:|---:|---:|" + ("---:|" if floquet else "")]
        for v, s in self.variants.items():
            lines.append(f"| {label(v)} | {s['screened']} | {s['whole_cycle_sets']} | "
                         f"{s['whole_cycle_share']:.2%} | {s['best_fraction']:.0%} | "
                         f"{s['median_fraction']:.0%} | {s['successes_tier_B']} / "
                         f"{s['successes_tier_C']} |"
                         + (f" {s.get('floquet_stable_successes', 0)} of "
                            f"{s['whole_cycle_sets']} |" if floquet else ""))
        return "\n".join(lines)

    def __repr__(self):
        return f"<ExploreAnalysis {self.study.name!r}: {self.sets} sets>"


def rows_as_arrays(out) -> dict:
    """The stored rows as column -> NumPy array (strings as object arrays)."""
    table = read_rows(out)
    out_rows = {}
    for name in table.column_names:
        column = table.column(name)
        if str(column.type).startswith("dictionary") or str(column.type) == "string":
            out_rows[name] = np.array(column.to_pylist(), dtype=object)
        else:
            out_rows[name] = column.to_numpy()
    return out_rows


def analyse(out) -> ExploreAnalysis:
    """The analysis of the study stored at ``out`` (complete or not)."""
    study = read_store_study(out)
    rows = rows_as_arrays(out)
    sets = np.unique(rows["set"]).size
    total = len(unit_points(study))
    result = ExploreAnalysis(study, rows, sets=int(sets), complete=sets == total)
    result.statuses = {str(s): int((rows["status"] == s).sum()) for s in STATUS
                       if (rows["status"] == s).any()}
    need = TIER_CODES[study.tier]
    for variant in study.variants:
        mine = rows["variant"] == variant
        ok = mine & (rows["status"] == "ok")
        chosen = ok & (rows["tier"] >= need)
        frac = rows["fraction_stable_and_feasible"]
        whole = chosen & (rows["whole_cycle"] == 1.0)
        best = int(np.argmax(np.where(chosen, frac, -1.0))) if chosen.any() else None
        s = {"rows": int(mine.sum()), "screened": int(chosen.sum()),
             "screened_any_tier": int(ok.sum()),
             "whole_cycle_sets": int(whole.sum()),
             "whole_cycle_share": float(whole.sum() / chosen.sum()) if chosen.any() else 0.0,
             "best_fraction": float(frac[best]) if best is not None else math.nan,
             "best_set": int(rows["set"][best]) if best is not None else None,
             "median_fraction": float(np.median(frac[chosen])) if chosen.any() else math.nan,
             "mean_fraction": float(np.mean(frac[chosen])) if chosen.any() else math.nan,
             "successes_tier_B": int((whole & (rows["tier"] >= 2)).sum()),
             "successes_tier_C": int((whole & (rows["tier"] >= 3)).sum()),
             "tiers": {t or "none": int((ok & (rows["tier"] == c)).sum())
                       for t, c in TIER_CODES.items()}}
        if study.zero_margin:
            s["whole_cycle_sets_k0"] = int((chosen & (rows["whole_cycle_k0"] == 1.0)).sum())
            s["best_fraction_k0"] = (float(np.max(rows["fraction_stable_and_feasible_k0"]
                                                  [chosen])) if chosen.any() else math.nan)
        if variant.endswith("_bi"):
            # the analytic reason (derivations: bi_condition): where it fails at some
            # instant, no flexor strength stabilises the whole cycle
            holds = chosen & (rows["fraction_bi_condition"] == 1.0)
            s["bi_condition_whole_cycle_sets"] = int(holds.sum())
            s["bi_condition_mean_fraction"] = (float(np.mean(
                rows["fraction_bi_condition"][chosen])) if chosen.any() else math.nan)
            s["whole_cycle_sets_where_bi_condition_holds"] = int((holds & whole).sum())
        if best is not None:
            knee, flexor = variant.split("_", 1)
            s["best_point"] = {r.name: float(rows[r.name][best]) for r in study.varied
                               if r.name not in BOX or BOX[r.name].applies_to(knee, flexor)}
        plaus = [n for n in rows if n.startswith("plaus_")]
        s["plausibility_medians"] = {
            n[len("plaus_"):]: {"successes": _median(rows[n][whole]),
                                "screened": _median(rows[n][chosen])} for n in plaus}
        if "floquet_radius" in rows and study.floquet:
            radius = rows["floquet_radius"][whole]
            s["floquet_stable_successes"] = int((radius < 1).sum())
        result.variants[variant] = s
        result.shared[variant] = _shared(study, rows, ok & (rows["tier"] >= need), whole)
    result.headline = _headline(study, rows, need)
    if study.zero_margin:
        result.headline_k0 = _headline(study, rows, need, "whole_cycle_k0",
                                       "fraction_stable_and_feasible_k0")
    if study.method in ("sobol_indices", "morris") and result.complete:
        result.sensitivity = _sensitivity(study, rows)
    return result


def _median(values: np.ndarray) -> float:
    values = values[~np.isnan(values)]
    return float(np.median(values)) if values.size else math.nan


def _headline(study, rows, need, whole: str = "whole_cycle",
              fraction: str = "fraction_stable_and_feasible") -> dict:
    """How often, over the sets all four paper variants screened within the tier, only MCR
    bi is stable over the whole cycle, and how often its fraction is the largest (``whole``
    and ``fraction`` name the columns: the study's margin, or k = 0)."""
    paper = ("hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi")
    if not set(paper) <= set(study.variants):
        return {"note": "the headline needs all four variants of the paper"}
    per = {}
    for v in paper:
        mine = rows["variant"] == v
        per[v] = {"set": rows["set"][mine],
                  "ok": (rows["status"][mine] == "ok") & (rows["tier"][mine] >= need),
                  "whole": rows[whole][mine] == 1.0,
                  "fraction": rows[fraction][mine]}
    sets = per["mcr_bi"]["set"]
    if any(not np.array_equal(per[v]["set"], sets) for v in paper):
        return {"note": "the variants' rows do not cover the same sets"}
    valid = np.logical_and.reduce([per[v]["ok"] for v in paper])
    if not valid.any():
        hinge_b = need >= TIER_CODES["B"]
        return {"sets": 0, "note": "no set was screened by all four variants within tier "
                f"{study.tier}" + (" (the hinge knee's point patella has Fpt/Fq = 1 at every "
                                   "angle, outside tier B's band at 70 deg)" if hinge_b else "")}
    others = [v for v in paper if v != "mcr_bi"]
    exact = valid & per["mcr_bi"]["whole"] & ~np.logical_or.reduce(
        [per[v]["whole"] for v in others])
    ordering = valid & np.logical_and.reduce(
        [per["mcr_bi"]["fraction"] > per[v]["fraction"] for v in others])
    any_whole = valid & np.logical_or.reduce([per[v]["whole"] for v in paper])
    n = int(valid.sum())
    return {"sets": n, "exact": int(exact.sum()), "exact_share": float(exact.sum() / n),
            "ordering": int(ordering.sum()), "ordering_share": float(ordering.sum() / n),
            "any_whole_cycle": int(any_whole.sum()),
            "exact_of_any_whole_cycle": float(exact.sum() / any_whole.sum())
            if any_whole.any() else math.nan,
            "exact_sets": [int(s) for s in sets[exact][:20]]}


def _shared(study, rows, screened, whole) -> list[dict]:
    """The varied coordinates that tell the successes from the rest: KS distance between
    their distribution among the successes and among all screened sets, largest first."""
    from scipy.stats import ks_2samp
    if whole.sum() < 3:
        return []
    out = []
    for r in study.varied:
        values = rows[r.name]
        wins, base = values[whole], values[screened]
        test = ks_2samp(wins, base)
        quartiles = np.quantile(wins, [.25, .5, .75])
        out.append({"coordinate": r.name, "ks_distance": float(test.statistic),
                    "p_value": float(test.pvalue),
                    "successes_quartiles": [float(q) for q in quartiles],
                    "successes_quartiles_in_range": [float((q - r.low) / (r.high - r.low))
                                                     for q in quartiles],
                    "low": r.low, "high": r.high})
    out.sort(key=lambda d: -d["ks_distance"])
    return out[:SHARED_TOP]


def _sensitivity(study, rows) -> dict:
    """Sobol (first-order, total) or Morris (mu*, sigma) indices per variant and metric."""
    prob = problem(study)
    unit = unit_points(study)
    out = {}
    for variant in study.variants:
        mine = rows["variant"] == variant
        order = np.argsort(rows["set"][mine])
        status = rows["status"][mine][order]
        per = {"unscreened_share": float((status != "ok").mean())}
        for metric in SENSITIVITY_METRICS:
            y = np.nan_to_num(rows[metric][mine][order], nan=0.0)
            if study.method == "sobol_indices":
                from SALib.analyze import sobol
                res = sobol.analyze(prob, y, calc_second_order=False, seed=study.seed)
                per[metric] = {name: {"S1": float(res["S1"][i]),
                                      "S1_conf": float(res["S1_conf"][i]),
                                      "ST": float(res["ST"][i]),
                                      "ST_conf": float(res["ST_conf"][i])}
                               for i, name in enumerate(prob["names"])}
            else:
                from SALib.analyze import morris
                res = morris.analyze(prob, unit, y, num_levels=study.morris_levels,
                                     seed=study.seed)
                per[metric] = {name: {"mu_star": float(res["mu_star"][i]),
                                      "mu_star_conf": float(res["mu_star_conf"][i]),
                                      "sigma": float(res["sigma"][i])}
                               for i, name in enumerate(prob["names"])}
        out[variant] = per
    return out


__all__ = ["ExploreAnalysis", "analyse", "rows_as_arrays", "METRICS"]
