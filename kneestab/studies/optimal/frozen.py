"""The frozen-time problem: least effort with Eq. 14 (and the stiffness margin) at every
instant; its closed form and the IPOPT solution that is tested against it."""
from __future__ import annotations

import time

import numpy as np

from kneestab._progress import checked
from kneestab._validate import unit_interval
from kneestab.core import activation_region
from kneestab.errors import InfeasibleError
from kneestab.studies.optimal.ipopt import ipopt_options, solve, solver_status
from kneestab.studies.optimal.problem import (
    CycleProblem,
    clipped,
    cycle_problem,
    frozen_result,
    spans,
    verify_solution,
)
from kneestab.studies.optimal.results import OptimalActivations, effort


def frozen_region(cyc: CycleProblem):
    """The Eq. 1 / Eq. 14 interval per sample; InfeasibleError naming the empty instants."""
    reg = activation_region(cyc.res)
    empty = ~reg.exists
    if empty.any():
        r, k = cyc.res, cyc.model.params["stiffness_margin"]
        ge = r.Ge * r.fme
        c = r.Gf * r.fmf * r.S / ge - r.B
        no_gain = empty & (c >= 0)
        n = int(empty.sum())
        raise InfeasibleError(
            f"the frozen-time problem is infeasible: no activation satisfies Eq. 1, Eq. 14 "
            f"(stiffness margin {k:g} N/m) and 0 <= Ee, Ef <= 1 at {n} of {empty.size} "
            f"samples ({n / empty.size:.1%} of the cycle; t = {spans(cyc.t, empty)}). "
            f"At {int(no_gain.sum())} of them Gf fmf S/(Ge fme) >= B, so any flexor "
            "activation costs more Eq.-14 stiffness (through the extra Ee of Eq. 1) than it "
            f"adds; at the other {n - int(no_gain.sum())} Eq. 14 needs Ee or Ef > 1. Only the "
            "Floquet problem (floquet_optimum) can answer there")
    return reg


def closed_form(cyc: CycleProblem, reg) -> np.ndarray:
    """argmin of (p + q Ef)^2 + Ef^2 over [Ef_low, Ef_high]: the vertex, projected."""
    return np.clip(-cyc.p * cyc.q / (1.0 + cyc.q**2), reg.Ef_low, reg.Ef_high)


def frozen_time_closed_form(model, t, X, V, FG, *, verify: bool = True) -> OptimalActivations:
    """The frozen-time optimum in closed form.

    Per sample, minimise ``Ee(Ef)^2 + Ef^2`` with ``Ee(Ef)`` from Eq. 1 over the interval of
    ``activation_region`` (0 <= Ee, Ef <= 1 and Eq. 14 with the stiffness margin): the
    projection of the parabola's vertex ``-p q/(1 + q^2)`` onto ``[Ef_low, Ef_high]``, with
    ``p = FG/(Ge fme)``, ``q = Gf fmf/(Ge fme)``.

    Raises ``InfeasibleError`` if the interval is empty at some sample, ``InputError`` on bad
    input (NaN, unequal lengths, non-periodic or unequally spaced data).
    """
    start = time.perf_counter()
    cyc = cycle_problem(model, t, X, V, FG)
    reg = frozen_region(cyc)
    Ef = closed_form(cyc, reg)
    Ee = np.clip(cyc.p + cyc.q * Ef, 0.0, 1.0)  # in [0, 1] up to rounding by construction
    solved = time.perf_counter()
    flo, err, dev = verify_solution(cyc, Ee, Ef) if verify else (None, "not requested", None)
    return OptimalActivations(
        "frozen_time_closed_form", model, cyc.t, Ee, Ef, True, "closed_form", 0,
        effort(cyc.t, Ee, Ef), frozen_result(cyc, Ee, Ef), floquet=flo, verification_error=err,
        max_deviation=dev,
        timings={"build": 0.0, "solve": solved - start, "verify": time.perf_counter() - solved})


def frozen_time_optimum(model, t, X, V, FG, *, start=None, progress=None, options=None,
                        verify: bool = True) -> OptimalActivations:
    """Least-effort activations with strict frozen-time stability, by IPOPT.

    Decision variables: ``Ef`` at every sample, ``0 <= Ef <= 1``. Constraints per sample:
    ``0 <= Ee <= 1`` with ``Ee = (FG + Gf fmf Ef)/(Ge fme)`` (Eq. 1) and Eq. 14 with the
    model's ``stiffness_margin`` k, ``Ee S - Ef B <= -k`` (each row divided by
    ``|S| + |B| + k``). Objective ``J = dt sum(Ee^2 + Ef^2)`` (convex quadratic).

    Parameters
    ----------
    model : Model
    t, X, V, FG : array_like
        One cycle, equally spaced, without its end point (``kneestab.knee_bend``).
    start : float or array_like, optional
        Initial ``Ef`` (default: the closed-form optimum, ``frozen_time_closed_form``).
    progress : callable(done, total, message) or True, optional
        Called once per IPOPT iteration; True prints a line on stderr.
    options : mapping, optional
        IPOPT options (e.g. ``{"max_iter": 1}``), ``ipopt.`` prefix optional.
    verify : bool
        Compute ``cycle_floquet`` of the solution and simulate one cycle.

    Raises ``InfeasibleError`` where the region of Eq. 1 and Eq. 14 is empty (before any
    solve), ``InputError`` on bad input. A non-converged solve returns ``converged=False``.
    """
    import casadi as ca
    t_build = time.perf_counter()
    progress = checked(progress)
    ipopt = {"tol": 1e-10, **ipopt_options(options)}
    cyc = cycle_problem(model, t, X, V, FG)
    reg = frozen_region(cyc)
    n, r, k = cyc.t.size, cyc.res, model.params["stiffness_margin"]
    x0 = (closed_form(cyc, reg) if start is None else unit_interval("start", start, n))
    ef = ca.SX.sym("Ef", n)
    ee = ca.DM(cyc.p) + ca.DM(cyc.q) * ef
    scale = np.abs(r.S) + np.abs(r.B) + k
    stiffness = (ca.DM(r.S / scale) * ee - ca.DM(r.B / scale) * ef)
    nlp = {"x": ef, "f": cyc.dt * (ca.sumsqr(ee) + ca.sumsqr(ef)),
           "g": ca.vertcat(ee, stiffness)}
    lbg = np.r_[np.zeros(n), np.full(n, -np.inf)]
    ubg = np.r_[np.ones(n), -k / scale]
    lbx, ubx = np.zeros(n), np.ones(n)
    build = time.perf_counter() - t_build
    x, f, stats, seconds, history, _ = solve(nlp, x0, lbx, ubx, lbg, ubg, ipopt, progress)
    converged, status, iterations = solver_status(stats)
    Ef = clipped("Ef", x, converged)
    Ee = clipped("Ee", cyc.p + cyc.q * Ef, converged)
    t_verify = time.perf_counter()
    if converged and verify:
        flo, err, dev = verify_solution(cyc, Ee, Ef)
    else:
        flo, err, dev = None, "not requested" if converged else "solver did not converge", None
    return OptimalActivations(
        "frozen_time", model, cyc.t, Ee, Ef, converged, status, iterations, f,
        frozen_result(cyc, Ee, Ef), floquet=flo, verification_error=err, max_deviation=dev,
        timings={"build": build, "solve": seconds, "verify": time.perf_counter() - t_verify},
        history=history)
