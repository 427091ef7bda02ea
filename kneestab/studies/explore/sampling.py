"""Where a study looks: points of the unit cube, from well-kept libraries.

``sobol`` and ``lhs`` are ``scipy.stats.qmc`` (scrambled Sobol', Latin hypercube), seeded;
``sobol_indices`` and ``morris`` are SALib's sampling schemes for its analyses (Saltelli's
extension of Sobol' for first-order and total indices: N (D + 2) points; Morris trajectories:
N (D + 1) points on a grid of ``levels``). Points are drawn once, on the caller's side, so the
same seed gives the same rows whatever runs them.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import qmc


def problem(study) -> dict:
    """SALib's problem of a study: its varied coordinates on the unit cube."""
    names = [r.name for r in study.varied]
    return {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}


def unit_points(study) -> np.ndarray:
    """(n, D) points in [0, 1]^D of the study's method and seed (D = varied coordinates)."""
    d = len(study.varied)
    if study.method in ("sobol", "optimise"):
        # the first n of the 2^m scrambled Sobol' points: balanced when n is a power of 2,
        # without SciPy's warning (and its different points) otherwise
        m = max(0, math.ceil(math.log2(study.sets)))
        return qmc.Sobol(d, scramble=True, seed=study.seed).random_base2(m)[:study.sets]
    if study.method == "lhs":
        return qmc.LatinHypercube(d, seed=study.seed).random(study.sets)
    if study.method == "sobol_indices":
        from SALib.sample import sobol
        return sobol.sample(problem(study), study.sets, calc_second_order=False,
                            seed=study.seed)
    if study.method == "morris":
        from SALib.sample import morris
        return morris.sample(problem(study), study.sets, num_levels=study.morris_levels,
                             seed=study.seed)
    raise ValueError(f"no sampling for method {study.method!r}")  # read_study checked it
