"""The Floquet problem: least effort whose cycle is a periodic orbit with every Floquet
multiplier |mu| <= bound (Jury conditions on the monodromy matrix of the collocated
variational equation, ``collocation``), Ef at periodic knots, Ee from Eq. 1."""
from __future__ import annotations

import math
import time

import numpy as np

from kneestab._progress import checked
from kneestab._validate import positive, unit_interval
from kneestab.core import activation_region
from kneestab.dynamics import ORBIT_OFFSET, Activations, cvodes, equation_of_motion
from kneestab.errors import InfeasibleError, InputError, KneestabError, OptimisationError
from kneestab.studies.optimal.collocation import collocation_problem, crossing_times
from kneestab.studies.optimal.frozen import closed_form
from kneestab.studies.optimal.ipopt import ipopt_options, solve, solver_status
from kneestab.studies.optimal.problem import (
    CycleProblem,
    clipped,
    cycle_problem,
    frozen_result,
    spans,
    verify_solution,
)
from kneestab.studies.optimal.results import (
    DEFAULT_BOUND,
    DEFAULT_KNOTS,
    OptimalActivations,
    effort,
)

#: CVODES tolerances of the monodromy of the start's candidates
ODE_TOLERANCE = 1e-8
#: constant flexor activations tried (besides the frozen-time optimum) as Floquet start
_START_CONSTANTS = 9
#: IPOPT statuses that only say its restoration phase got stuck where it was: the Floquet
#: problem restarts from there (``restarts``)
_LOCALLY_INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed")
#: times the collocation mesh is cut anew where the solution's orbit switches (a force-length
#: corner crossed, V = 0), each followed by a solve
REMESH = 3
#: the cuts have settled when the orbit's switches move less than this fraction of the
#: period (the error a cut's offset puts into Phi is about the jump of A times the offset)
SETTLED = 1e-5
#: IPOPT on a re-meshed solve: it starts at the previous solution with its multipliers of the
#: constraints both meshes have (``CollocationProblem.carried``), near the optimum; without
#: them IPOPT's least-squares multipliers and a large barrier push it off the active Jury
#: condition (MCR bi, 600 samples: no convergence against 17 iterations)
_WARM_IPOPT = {"warm_start_init_point": "yes", "mu_init": 1e-6,
               "warm_start_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9}
#: IPOPT defaults of the Floquet problem (exact Hessian, collocation.py). MUMPS with the AMD
#: ordering: its automatic choice took 50x longer per factorisation on HJ bi's KKT system
#: (600 samples: 51 s against 1 s for 6 iterations)
_FLOQUET_IPOPT = {"tol": 1e-8, "mu_strategy": "monotone", "max_iter": 200,
                  "mumps_pivot_order": 0}


def _settled(new: np.ndarray, old: np.ndarray, period: float) -> bool:
    """Whether the switch times ``new`` are ``old`` to ``SETTLED`` of the period (on the
    circle: a switch near t[0] may wrap)."""
    if len(new) != len(old):
        return False
    gap = np.abs(np.asarray(new)[:, None] - np.asarray(old)[None, :]) % period
    return bool(np.all(np.minimum(gap, period - gap).min(axis=1) < SETTLED * period))


def knot_matrix(samples: int, knots: int) -> np.ndarray:
    """(samples, knots) matrix of periodic linear interpolation: knot k sits at the fraction
    k/knots of the cycle, sample i at i/samples; each row has two weights summing to 1."""
    s = np.arange(samples) * (knots / samples)
    left = np.floor(s).astype(int)
    frac = s - left
    P = np.zeros((samples, knots))
    rows = np.arange(samples)
    np.add.at(P, (rows, left % knots), 1.0 - frac)
    np.add.at(P, (rows, (left + 1) % knots), frac)
    return P


class KnotActivations(Activations):
    """Activations whose samples are affine in the knot values ``w``: ``Ef = P w`` and
    ``Ee = p + q (P w)`` (Eq. 1). ``at(time)`` returns the same cubic B-splines as
    ``Activations.at(time, Ee=..., Ef=...)``, built as numeric splines through the columns of
    ``[p | diag(q) P | P]`` and combined with ``w`` (differentiable in ``w``, unlike CasADi's
    parametric B-spline)."""

    def __init__(self, t, p, q, P, w):
        import casadi as ca
        Ef0 = P @ np.full(P.shape[1], 0.5)
        super().__init__(t, np.clip(p + q * Ef0, 0, 1), np.clip(Ef0, 0, 1), periodic=True)
        K = P.shape[1]
        columns = np.c_[p, q[:, None] * P, P]
        self._basis = ca.interpolant("kneestab_activation_basis", "bspline", [self.grid],
                                     self.wrap(columns).ravel())
        self._w, self._K = w, K

    def at(self, time, Ee=None, Ef=None):
        import casadi as ca
        if Ee is not None or Ef is not None:
            return super().at(time, Ee, Ef)
        tau = self.t0 + ca.fmod(time - self.t0, self.period)
        b = self._basis(tau)
        K = self._K
        return [b[0] + ca.dot(b[1:K + 1], self._w), ca.dot(b[K + 1:], self._w)]


def monodromy_function(cyc: CycleProblem, P: np.ndarray, tolerance: float):
    """CasADi Function w -> vec(Phi): CVODES on Eq. 10 and Phi' = (df/dx) Phi over one
    period from x0 = (X[0], V[0]), Phi(0) = I (the start's spectral radii)."""
    import casadi as ca
    K = P.shape[1]
    w = ca.MX.sym("w", K)
    act = KnotActivations(cyc.t, cyc.p, cyc.q, P, w)
    x, time_ = ca.MX.sym("x", 2), ca.MX.sym("t")
    f = equation_of_motion(cyc.model, x, time_, act, compiled=False)
    state, rhs, _, _ = cvodes.variational_system(f, x, jacobian=ca.jacobian)
    # expanded to SX: CVODES runs 2-3x faster than on the MX graph
    ode = ca.Function("kneestab_variational", [state, time_, w], [rhs]).expand()
    z, ts, ws = ca.SX.sym("z", 6), ca.SX.sym("t"), ca.SX.sym("w", K)
    integ = cvodes.integrator("kneestab_monodromy",
                              {"x": z, "t": ts, "p": ws, "ode": ode(z, ts, ws)},
                              act.t0, act.t0 + act.period, abstol=tolerance, reltol=tolerance)
    zf = integ(x0=ca.DM(np.r_[cyc.x0, cvodes.IDENTITY_2]), p=w)["xf"]
    return ca.Function("kneestab_phi", [w], [zf[2:]])


def _radius(phi_vec) -> float:
    phi = np.asarray(phi_vec, dtype=float).reshape(2, 2, order="F")
    return float(np.abs(np.linalg.eigvals(phi)).max())


def _floquet_start(cyc, P, Fphi, bound, lo, hi):
    """Knot values to start from: the frozen-time optimum at the knots (if it exists) and
    constant Ef that keep Ee in [0, 1] (a scan, refined around the smallest spectral radius:
    the constants that meet a bound can form a narrow window); the least-effort candidate
    meeting the bound, else the one with the smallest spectral radius."""
    from scipy.optimize import minimize_scalar

    K = P.shape[1]
    knots_at = (np.arange(K) * cyc.t.size) // K

    def radius(w) -> float:
        try:
            rho = _radius(Fphi(w))
        except RuntimeError:  # CVODES failed: treat as useless
            return math.inf
        return rho if math.isfinite(rho) else math.inf

    cands = []  # (w, spectral radius)
    reg = activation_region(cyc.res)
    if reg.exists.all():
        w = np.clip(closed_form(cyc, reg)[knots_at], lo[knots_at], hi[knots_at])
        cands.append((w, radius(w)))
    c_lo, c_hi = float(lo.max()), float(hi.min())
    if c_lo <= c_hi:
        grid = np.linspace(c_lo, c_hi, _START_CONSTANTS)
        rho = np.array([radius(np.full(K, c)) for c in grid])
        cands += [(np.full(K, c), r) for c, r in zip(grid, rho)]
        if not (rho <= bound).any() and np.isfinite(rho).any():
            i = int(np.argmin(rho))
            a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
            opt = minimize_scalar(lambda c: radius(np.full(K, c)), bounds=(a, b),
                                  method="bounded", options={"maxiter": 20, "xatol": 1e-5})
            cands.append((np.full(K, float(opt.x)), float(opt.fun)))
    else:
        w = np.clip(0.5 * (lo + hi)[knots_at], 0, 1)
        cands.append((w, radius(w)))

    def key(cand):
        w, rho = cand
        Ef = np.clip(P @ w, lo, hi)
        return (0, effort(cyc.t, cyc.p + cyc.q * Ef, Ef)) if rho <= bound else (1, rho)

    return min(cands, key=key)[0]


def floquet_optimum(model, t, X, V, FG, *, bound: float = DEFAULT_BOUND,
                    knots: int = DEFAULT_KNOTS, start=None, progress=None, options=None,
                    tolerance: float = ODE_TOLERANCE, verify: bool = True,
                    restarts: int = 1) -> OptimalActivations:
    """Least-effort activations whose cycle has all Floquet multipliers |mu| <= ``bound``.

    Decision variables: ``Ef`` at ``knots`` equally spaced knots in [0, 1] (periodic linear
    interpolation to the samples), the periodic orbit's start ``s`` and, in collocation form
    (``collocation.collocation_problem``), the orbit and its ``Phi`` at every collocation
    point. Constraints: ``0 <= Ee <= 1`` at every sample with ``Ee`` from Eq. 1,
    ``x(T; s) = s``, and the Jury conditions on the orbit's monodromy matrix ``Phi``,
    ``|det Phi| <= r^2``, ``|tr Phi| <= r + det Phi / r`` with ``r = bound`` (equivalent to
    spectral radius <= r for 2x2 ``Phi``). Objective ``J = dt sum(Ee^2 + Ef^2)``. Eq. 14 is
    not imposed: frozen-time instability is allowed where the cycle as a whole is stable.

    Parameters
    ----------
    model : Model
    t, X, V, FG : array_like
        One cycle, equally spaced, without its end point.
    bound : float
        Bound r > 0 on |mu| (< 1 for asymptotic stability).
    knots : int
        Number of knots K (3 <= K <= samples).
    start : float or array_like, optional
        Initial knot values; default: the frozen-time optimum at the knots where it exists,
        or the best of a few constants keeping Ee in [0, 1] (the least-effort one meeting the
        bound, else the one with the smallest spectral radius).
    progress : callable(done, total, message) or True, optional
    options : mapping, optional
        IPOPT options (``ipopt.`` prefix optional) of every solve; defaults ``tol`` 1e-8,
        ``mu_strategy`` monotone (adaptive is faster on the hinge but stalls on the MCR
        variants of the default bend), ``max_iter`` 200, ``mumps_pivot_order`` 0 (AMD), and
        on the re-meshed solves a warm start with the previous multipliers
        (``warm_start_init_point``, ``mu_init`` 1e-6); the exact Hessian.
    tolerance : float
        CVODES abstol = reltol of the monodromy matrices that choose the start.
    verify : bool
        Recompute the multipliers with ``cycle_floquet`` and simulate one cycle.
    restarts : int
        How often to restart IPOPT from its last iterate when it declares the problem
        infeasible (``Infeasible_Problem_Detected``, ``Restoration_Failed``). That verdict is
        local (the restoration phase got stuck where it was).

    Raises ``InputError`` on bad input, ``InfeasibleError`` if Eq. 1 needs Ee outside [0, 1]
    at some sample whatever Ef in [0, 1] is. A non-converged (or infeasible) solve returns
    ``converged=False``.
    """
    t_build = time.perf_counter()
    bound = positive("bound", bound)
    tolerance = positive("tolerance", tolerance)
    progress = checked(progress)
    ipopt = {**_FLOQUET_IPOPT, **ipopt_options(options)}
    cyc = cycle_problem(model, t, X, V, FG)
    n = cyc.t.size
    if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or \
            not 3 <= knots <= n:
        raise InputError(f"knots must be an integer in [3, {n}] (the number of samples), "
                         f"got {knots!r}")
    K = int(knots)
    if isinstance(restarts, bool) or not isinstance(restarts, (int, np.integer)) or restarts < 0:
        raise InputError(f"restarts must be a non-negative integer, got {restarts!r}")
    # 0 <= Ee = p + q Ef <= 1 and 0 <= Ef <= 1 per sample (q > 0)
    lo, hi = cyc.eq1.interval(affine=True)   # as the NLP's 0 <= p + q Ef <= 1 rounds it
    if np.any(lo > hi):
        bad = lo > hi
        raise InfeasibleError(f"Eq. 1 needs Ee > 1 (or < 0) whatever Ef in [0, 1] is at "
                              f"{int(bad.sum())} of {n} samples (t = {spans(cyc.t, bad)}): "
                              "the muscles cannot reproduce FG there")
    w0 = None if start is None else unit_interval("start", start, K)
    P = knot_matrix(n, K)
    if w0 is None:
        w0 = _floquet_start(cyc, P, monodromy_function(cyc, P, tolerance), bound, lo, hi)
    # the orbit's state at t[0] within ORBIT_OFFSET of the trajectory's (as cycle_floquet
    # accepts it)
    reach = 0.9 * ORBIT_OFFSET * cyc.excursion
    cuts = crossing_times(model, cyc.t, cyc.res.X, cyc.res.V)  # where the trajectory switches
    prob = collocation_problem(cyc, P, bound, reach,
                               lambda mesh: mesh.start(model, cyc, P, w0), cuts=cuts,
                               motion=cyc.motion)   # its modes, the cuts' motion
    x, warm, solved = prob.x0, None, None   # solved: the last converged mesh's solution
    build = time.perf_counter() - t_build
    seconds, iterations, history, restarted = 0.0, 0, (), 0
    for remesh in range(REMESH + 1):
        for attempt in range(int(restarts) + 1):
            restarted += attempt > 0
            try:
                x, f, stats, took, steps, lam = solve(
                    prob.nlp, np.clip(x, prob.lbx, prob.ubx), prob.lbx, prob.ubx, prob.lbg,
                    prob.ubg, ipopt if warm is None else {**_WARM_IPOPT, **ipopt}, progress,
                    prob.options, warm)
            except RuntimeError as exc:
                if isinstance(exc, KneestabError):
                    raise
                raise OptimisationError(f"the Floquet NLP failed to evaluate: "
                                        f"{str(exc).splitlines()[-1]}") from None
            converged, status, its = solver_status(stats)
            seconds, iterations, history = seconds + took, iterations + its, history + steps
            if status not in _LOCALLY_INFEASIBLE:
                break
            warm = None   # restarted from the iterate with IPOPT's own multipliers
        if remesh and not converged:   # keep the last mesh's solution (verified below)
            prob, x, f, converged, status = solved
            break
        if remesh == REMESH or not converged:
            break
        solved = prob, x, f, converged, status
        # mesh points where the solution's orbit switches (corners crossed, V = 0)
        new = prob.switch_times(model, x)
        if _settled(new, cuts, cyc.period):
            break
        prob = collocation_problem(cyc, P, bound, reach,
                                   lambda mesh, old=prob, x=x: mesh.warm_start(old, x), cuts=new)
        x, warm, cuts = prob.x0, prob.carried(solved[0], lam), new   # on to the same optimum
    x, orbit, phi = prob.unpack(x)
    wk = np.clip(x, 0.0, 1.0) if converged else x
    Ef = clipped("Ef", P @ wk, converged)
    Ee = clipped("Ee", cyc.p + cyc.q * Ef, converged)
    mu = np.linalg.eigvals(phi)   # the NLP's own multipliers, on its orbit
    mu = mu[np.argsort(-np.abs(mu))] if np.isfinite(mu).all() else None
    t_verify = time.perf_counter()
    if converged and verify:
        flo, err, dev = verify_solution(cyc, Ee, Ef, guess=orbit)
    else:
        flo, err, dev = None, "not requested" if converged else "solver did not converge", None
    return OptimalActivations(
        "floquet", model, cyc.t, Ee, Ef, converged, status, iterations, f, frozen_result(cyc, Ee, Ef),
        bound=bound, knot_times=cyc.t[0] + cyc.period * np.arange(K) / K, knot_values=wk,
        nlp_multipliers=mu, floquet=flo, verification_error=err, max_deviation=dev,
        timings={"build": build, "solve": seconds, "verify": time.perf_counter() - t_verify},
        restarts=restarted, history=history)
