"""The frozen-time screen of one chunk of parameter sets: one row per set and variant.

Per set, one knee bend (``parameter_space.knee_bend_of``: the same X(t) for every variant);
per variant one ``Model.with_params`` and one ``Model.evaluate`` (the minimal stabilising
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
    points ``unit`` (one per row of it), every variant of the study each."""
    names = columns(study, plausibility)
    rows: dict[str, list] = {n: [] for n in names}
    coordinates = [r.name for r in study.ranges]
    for offset, point in enumerate(study.points(unit)):
        trajectory = {n: v for n, v in point.items()
                      if n in space.BOX and space.BOX[n].kind == "trajectory"}
        lifts = space.leaves_ground(point)
        t, X, V, FG = space.knee_bend_of(point, study.samples)
        shared: dict = {}
        for variant in study.variants:
            values = _screen_variant(study, variant, point, trajectory, lifts, t, X, V, FG,
                                     shared)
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


def _screen_variant(study, variant, point, trajectory, lifts, t, X, V, FG, shared) -> dict:
    """One row's values; ``shared``: knee -> (plausibility, model) of this set so far."""
    knee, flexor = variant.split("_", 1)
    try:
        model = _base(variant).with_params(**changes_for(study, point, knee, flexor))
    except ParameterError:
        return {"status": "impossible_geometry", "tier": 0}
    if lifts:   # no knee bend: nothing to screen, no plausibility to ask of it
        return {"status": "feet_leave_ground", "tier": 0}
    try:
        known = shared.get(knee)   # the other flexor of this knee, on this set
        plaus = (for_other_flexor(known[0], known[1], model, trajectory) if known
                 else model.plausibility(X=X, point=trajectory))
    except KernelError:
        return {"status": "kernel_error", "tier": 0}
    shared[knee] = (plaus, model)
    out = {"tier": TIER_CODES[plaus.tier],
           **{f"plaus_{n}": v for n, v in plaus.values().items()}}
    try:
        res = model.evaluate(X, V, FG)   # no t: the metrics need none, and t is checked
    except RangeError:
        return {**out, "status": "outside_range"}
    except KernelError:
        return {**out, "status": "kernel_error"}
    out.update(metrics(res), status="ok")
    if flexor == "bi":
        out["fraction_bi_condition"] = float(biarticular_condition(res).mean())
    if study.zero_margin:   # the paper's Eq. 15-16 exactly: on the boundary is "marginal"
        paper = model.with_params(stiffness_margin=0.0).evaluate(X, V, FG)
        ok = (paper.verdict_code > 0) & paper.feasible
        out["fraction_stable_and_feasible_k0"] = float(ok.mean())
        out["whole_cycle_k0"] = float(ok.all())
    if study.floquet and out["whole_cycle"] == 1.0:
        try:
            fl = cycle_floquet(model, t, res.Ee, res.Ef, (X[0], V[0]))
            out["floquet_radius"] = fl.spectral_radius
        except KneestabError:
            out["status"] = "floquet_failed"
    return out


def metrics(res) -> dict[str, float]:
    """The frozen-time metrics of one evaluated cycle (``METRICS``; no Floquet)."""
    code = res.verdict_code
    feasible = res.feasible
    stable = code == 2
    ok = stable & feasible
    n = code.size
    return {"fraction_stable_and_feasible": np.count_nonzero(ok) / n,
            "fraction_stable": np.count_nonzero(stable) / n,
            "fraction_marginal": np.count_nonzero(code == 1) / n,
            "fraction_feasible": np.count_nonzero(feasible) / n,
            "whole_cycle": float(ok.all()),
            "max_real_eigenvalue": _largest(res.max_real_eig),
            "max_Ee": _largest(res.Ee), "max_Ef": _largest(res.Ef)}


def _largest(a: np.ndarray) -> float:
    """Largest entry, NaN (unsolvable samples) left out; NaN if all are."""
    top = a.max()
    if top == top:          # no NaN: the plain maximum is nanmax (and 3x faster)
        return float(top)
    a = a[~np.isnan(a)]
    return float(a.max()) if a.size else math.nan
