"""The frozen-time screen of one chunk of parameter sets: one row per set and variant.

Per set, one knee bend (``parameter_space.knee_bend_of``: the same X(t) for every variant);
per variant one ``Model.evaluate_many`` over the chunk's sets (the minimal stabilising
activations, Eq. 15-16 with the study's stiffness margin), the three-way verdict per sample
(``Result.verdict``) reduced to the fractions below, and the knee's plausibility
(``Model.plausibility``: the tier met and its key numbers). A set whose geometry is impossible,
whose bend leaves the knee's range or lifts the feet off the ground gets a row with that
``status`` and no metrics (NaN), so every set is accounted for.

Optionally, for the candidates the screen passes (stable and feasible over the whole cycle),
the Floquet spectral radius of the simulated cycle (``dynamics.cycle_floquet``): whether the
frozen-time verdict survives the time variation.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from kneestab.core import Model, biarticular_condition
from kneestab.core import parameter_space as space
from kneestab.core.plausibility import for_other_flexor
from kneestab.dynamics import cycle_floquet
from kneestab.errors import KernelError, KneestabError, ParameterError, RangeError
from kneestab.studies.explore.study import Study, changes_for

#: what a row's status says
STATUS = {"ok": "screened",
          "impossible_geometry": "with_params refused the parameters (the knee cannot close, "
                                 "a range is empty, ...)",
          "outside_range": "the knee bend leaves the variant's valid range of X",
          "feet_leave_ground": "the bend's downward acceleration exceeds g: no knee bend",
          "kernel_error": "the kernels' inversion of X(q) did not converge for these "
                          "parameters (KernelError)",
          "floquet_failed": "screened; the Floquet computation of the candidate failed"}

#: metric column -> (unit, meaning); NaN where status is not "ok"
METRICS = {
    "fraction_stable_and_feasible": ("1", "fraction of the cycle stable (not marginal) with "
                                          "activations in [0, 1]"),
    "fraction_stable": ("1", "fraction of the cycle stable (a1 < 0, a2 < -tol)"),
    "fraction_marginal": ("1", "fraction of the cycle on the stability boundary |a2| <= tol"),
    "fraction_feasible": ("1", "fraction of the cycle with the minimal activations in [0, 1]"),
    "whole_cycle": ("", "stable and feasible at every sample (1) or not (0)"),
    "max_real_eigenvalue": ("1/s", "largest real part of the eigenvalues over the cycle"),
    "max_Ee": ("1", "largest minimal extensor activation"),
    "max_Ef": ("1", "largest minimal flexor activation"),
    "fraction_bi_condition": ("1", "biarticular flexor: fraction of the cycle where a "
                                   "stabilising co-activation can exist at all, d ln(Ge fme)/dX"
                                   " < d ln Gf/dX (core.biarticular_condition); NaN for mono"),
    "fraction_stable_and_feasible_k0": ("1", "[metrics] zero_margin: at the paper's exact "
                                             "minimum (k = 0), the fraction of the cycle stable "
                                             "or marginal with feasible activations"),
    "whole_cycle_k0": ("", "[metrics] zero_margin: 1 if that holds at every sample"),
    "floquet_radius": ("1", "Floquet spectral radius of the simulated cycle (candidates "
                            "with [metrics] floquet = true; NaN otherwise)"),
}
#: the plausibility tier met, as a number for the store: 0 none, 1 A, 2 B, 3 C
TIER_CODES = {None: 0, "A": 1, "B": 2, "C": 3}

_BASE: dict[str, Model] = {}   # per worker process: the variants' default models


def _base(variant: str) -> Model:
    if variant not in _BASE:
        knee, flexor = variant.split("_", 1)
        _BASE[variant] = Model(knee=knee, flexor=flexor)
    return _BASE[variant]


def plausibility_columns(variants) -> list[str]:
    """Names of the plausibility numbers stored per row (the union over the variants; NaN
    where a variant has none, e.g. the hinge's ligament lengths)."""
    names: list[str] = []
    t, X, V, FG = space.knee_bend_of({}, 64)
    for variant in variants:
        for name in _base(variant).plausibility(X=X).values():
            if name not in names:
                names.append(name)
    return names


def columns(study: Study, plausibility: list[str]) -> list[str]:
    """The store's columns in order: set, variant, status, the study's coordinates, the
    metrics, the tier and the plausibility numbers."""
    return (["set", "variant", "status"] + [r.name for r in study.ranges] + list(METRICS)
            + ["tier"] + [f"plaus_{n}" for n in plausibility])


def screen(study: Study, first: int, unit: np.ndarray, plausibility: list[str]) -> dict:
    """Rows (column -> array) of the sets ``first``, ``first + 1``, ... at the unit-cube
    points ``unit`` (one per row of it), every variant of the study each: per variant one
    ``Model.evaluate_many`` over all the chunk's sets (each set its own knee bend)."""
    names = columns(study, plausibility)
    rows: dict[str, list] = {n: [] for n in names}
    coordinates = [r.name for r in study.ranges]
    points = list(study.points(unit))
    bends = [space.knee_bend_of(point, study.samples) for point in points]
    bend = [np.vstack([b[k] for b in bends]) for k in range(4)]   # t, X, V, FG: (sets, N)
    trajectory = [{n: v for n, v in point.items()
                   if n in space.BOX and space.BOX[n].kind == "trajectory"} for point in points]
    lifts = [space.leaves_ground(point) for point in points]
    shared: list[dict] = [{} for _ in points]   # per set: knee -> (plausibility, model)
    screened = {variant: _screen_variant(study, variant, points, trajectory, lifts, bend,
                                         shared) for variant in study.variants}
    for offset, point in enumerate(points):
        for variant in study.variants:
            values = screened[variant][offset]
            rows["set"].append(first + offset)
            rows["variant"].append(variant)
            for name in coordinates:
                rows[name].append(point[name])
            for name in names[3 + len(coordinates):]:
                rows[name].append(values.get(name, math.nan))
            rows["status"].append(values["status"])
    return {n: _array(n, v) for n, v in rows.items()}


def _array(name: str, values: list) -> np.ndarray:
    if name in ("variant", "status"):
        return np.array(values, dtype=object)
    if name in ("set",):
        return np.array(values, dtype=np.int64)
    if name == "tier":
        return np.array(values, dtype=np.int8)
    return np.array(values, dtype=np.float64)


#: the evaluate_many outputs the metrics need; the biarticular condition's on top
_OUTPUTS = ["a1", "a2", "Ee", "Ef", "S", "B", "feasible", "eig1_re"]
_BI_OUTPUTS = ["Ge", "fme", "Gf", "dGf_dX"]


def _screen_variant(study, variant, points, trajectory, lifts, bend, shared) -> list[dict]:
    """One variant's values for every set of the chunk, in the order of ``points``."""
    knee, flexor = variant.split("_", 1)
    base = _base(variant)
    changes = [changes_for(study, point, knee, flexor) for point in points]
    t, X, V, FG = bend
    outputs = _OUTPUTS + (_BI_OUTPUTS if flexor == "bi" else [])
    many = base.evaluate_many(changes, X, V, FG, outputs=outputs)
    found = metrics(many)
    if flexor == "bi":
        found["fraction_bi_condition"] = biarticular_condition(many).mean(axis=-1)
    if study.zero_margin:   # the paper's Eq. 15-16 exactly: on the boundary is "marginal"
        paper = base.evaluate_many([{**c, "stiffness_margin": 0.0} for c in changes],
                                   X, V, FG, outputs=_OUTPUTS)
        ok = (paper.verdict_code > 0) & paper.feasible
        found["fraction_stable_and_feasible_k0"] = np.where(paper.valid, ok.mean(axis=-1),
                                                            math.nan)
        found["whole_cycle_k0"] = np.where(paper.valid, ok.all(axis=-1), math.nan)
    out = []
    for s, failure in enumerate(many.exceptions):
        if isinstance(failure, ParameterError):
            out.append({"status": "impossible_geometry", "tier": 0})
            continue
        if lifts[s]:   # no knee bend: nothing to screen, no plausibility to ask of it
            out.append({"status": "feet_leave_ground", "tier": 0})
            continue
        model = base.with_params(**changes[s])
        try:
            known = shared[s].get(knee)   # the other flexor of this knee, on this set
            plaus = (for_other_flexor(known[0], known[1], model, trajectory[s]) if known
                     else model.plausibility(X=X[s], point=trajectory[s]))
        except KernelError:
            out.append({"status": "kernel_error", "tier": 0})
            continue
        shared[s][knee] = (plaus, model)
        values = {"tier": TIER_CODES[plaus.tier],
                  **{f"plaus_{n}": v for n, v in plaus.values().items()}}
        if failure is not None:
            if not isinstance(failure, (RangeError, KernelError)):
                raise failure
            status = "outside_range" if isinstance(failure, RangeError) else "kernel_error"
            out.append({**values, "status": status})
            continue
        values.update({name: float(column[s]) for name, column in found.items()},
                      status="ok")
        if study.floquet and values["whole_cycle"] == 1.0:
            try:
                fl = cycle_floquet(model, t[s], many.Ee[s], many.Ef[s], (X[s, 0], V[s, 0]))
                values["floquet_radius"] = fl.spectral_radius
            except KneestabError:
                values["status"] = "floquet_failed"
        out.append(values)
    return out


def metrics(res) -> dict[str, np.ndarray]:
    """The frozen-time metrics (``METRICS``; no Floquet) of one evaluated cycle (a ``Result``:
    numbers) or of many (``ManyResults``: one per set, NaN for an invalid set)."""
    code = res.verdict_code
    feasible = res.feasible
    stable = code == 2
    ok = stable & feasible
    n = code.shape[-1]
    found = {"fraction_stable_and_feasible": np.count_nonzero(ok, axis=-1) / n,
             "fraction_stable": np.count_nonzero(stable, axis=-1) / n,
             "fraction_marginal": np.count_nonzero(code == 1, axis=-1) / n,
             "fraction_feasible": np.count_nonzero(feasible, axis=-1) / n,
             "whole_cycle": ok.all(axis=-1).astype(float),
             "max_real_eigenvalue": _largest(res.max_real_eig),
             "max_Ee": _largest(res.Ee), "max_Ef": _largest(res.Ef)}
    valid = getattr(res, "valid", None)
    if valid is not None:
        found = {name: np.where(valid, values, math.nan) for name, values in found.items()}
    return found


def _largest(a: np.ndarray) -> np.ndarray:
    """Largest entry along the last axis, NaN (unsolvable samples) left out; NaN if all are."""
    top = a.max(axis=-1)
    if not np.isnan(top).any():   # no NaN: the plain maximum is nanmax (and 3x faster)
        return top
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # an all-NaN row: NaN, as wanted
        return np.nanmax(a, axis=-1)
