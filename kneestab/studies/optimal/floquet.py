"""The Floquet problem: least effort whose cycle is a periodic orbit with every Floquet
multiplier |mu| <= bound (Jury conditions on the monodromy matrix from the variational
equation in CVODES), Ef at periodic knots, Ee from Eq. 1."""
from __future__ import annotations

import math
import time

import numpy as np

from kneestab._progress import checked
from kneestab._validate import positive, unit_interval
from kneestab.core import activation_region
from kneestab.dynamics import ORBIT_OFFSET, Activations, cvodes, equation_of_motion
from kneestab.errors import InfeasibleError, InputError, KneestabError, OptimisationError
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

#: CVODES tolerances of the monodromy inside the Floquet NLP
ODE_TOLERANCE = 1e-8
#: the Floquet NLP's cycle closes to this fraction of the excursions of X and V
CLOSURE = 1e-7
#: constant flexor activations tried (besides the frozen-time optimum) as Floquet start
_START_CONSTANTS = 9
#: activations outside [0, 1] by less than this (IPOPT's bound relaxation) are clipped
_CLIP = 1e-5
#: IPOPT statuses that only say its restoration phase got stuck where it was: the Floquet
#: problem restarts from there (``restarts``)
_LOCALLY_INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed")
#: IPOPT defaults of the Floquet problem: limited-memory Hessian (an exact one would need
#: second-order adjoints of CVODES). Near the optimum the quasi-Newton iteration stalls with a
#: dual infeasibility of 1e-4..1e-3 while J no longer changes in its 6th digit, so IPOPT may
#: stop at its "acceptable" level (reported as Solved_To_Acceptable_Level): optimality error
#: < 1e-3 for 3 iterations with constraint violation < 1e-6. Different starts then agree on J
#: to ~1e-5 relative (tests/test_optimal.py).
_FLOQUET_IPOPT = {"tol": 1e-6, "acceptable_tol": 1e-3, "acceptable_iter": 3,
                  "acceptable_constr_viol_tol": 1e-6, "hessian_approximation": "limited-memory",
                  "limited_memory_max_history": 25,
                  "max_iter": 200}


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
    period from x0 = (X[0], V[0]), Phi(0) = I."""
    import casadi as ca
    K = P.shape[1]
    w = ca.MX.sym("w", K)
    act = KnotActivations(cyc.t, cyc.p, cyc.q, P, w)
    x, time_ = ca.MX.sym("x", 2), ca.MX.sym("t")
    f = equation_of_motion(cyc.model, x, time_, act, compiled=False)
    state, rhs, _, _ = cvodes.variational_system(f, x, jacobian=ca.jacobian)
    # expanded to SX: CVODES and its adjoints then run 2-3x faster than on the MX graph
    ode = ca.Function("kneestab_variational", [state, time_, w], [rhs]).expand()
    z, ts, ws = ca.SX.sym("z", 6), ca.SX.sym("t"), ca.SX.sym("w", K)
    integ = cvodes.integrator("kneestab_monodromy",
                              {"x": z, "t": ts, "p": ws, "ode": ode(z, ts, ws)},
                              act.t0, act.t0 + act.period, abstol=tolerance, reltol=tolerance)
    zf = integ(x0=ca.DM(np.r_[cyc.x0, cvodes.IDENTITY_2]), p=w)["xf"]
    det, tr = _jury(zf[2:])
    # on the orbit from s: Phi there, and x(T) - s relative to the cycle's excursion (zero
    # on a periodic orbit)
    s = ca.MX.sym("s", 2)
    zs = integ(x0=ca.vertcat(s, ca.DM(cvodes.IDENTITY_2)), p=w)["xf"]
    det_s, tr_s = _jury(zs[2:])
    closure = (zs[:2] - s) / ca.DM(cyc.excursion)
    # few outputs: each costs one CVODES adjoint sweep for the constraints' gradients
    return (ca.Function("kneestab_phi", [w], [zf[2:]]),
            ca.Function("kneestab_det_tr", [w], [ca.vertcat(det, tr)]),
            ca.Function("kneestab_constraints", [w, s], [ca.vertcat(det_s, tr_s, closure)]))


def _jury(phi_vec) -> tuple:
    """(det, tr) of the 2x2 Phi from vec(Phi) (column-major)."""
    det = phi_vec[0] * phi_vec[3] - phi_vec[1] * phi_vec[2]
    return det, phi_vec[0] + phi_vec[3]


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
    interpolation to the samples) and the periodic orbit's start ``s``. Constraints:
    ``0 <= Ee <= 1`` at every sample with ``Ee`` from Eq. 1, ``x(T; s) = s`` (to ``CLOSURE``
    of the excursions), and the Jury conditions on the orbit's monodromy matrix ``Phi``,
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
        IPOPT options (``ipopt.`` prefix optional); defaults ``tol`` 1e-6,
        ``hessian_approximation`` limited-memory, ``max_iter`` 200.
    tolerance : float
        CVODES abstol = reltol for Phi.
    verify : bool
        Recompute the multipliers with ``cycle_floquet`` and simulate one cycle.
    restarts : int
        How often to restart IPOPT from its last iterate when it declares the problem
        infeasible (``Infeasible_Problem_Detected``, ``Restoration_Failed``). That verdict is
        local (the restoration phase got stuck) and the NLP is close to degenerate where
        the bound on |mu| is active: with the default bend (400 samples), hinge-mono's first
        solve stops as infeasible at J = 0.1282 s, the restart converges to 0.1265 s.

    Raises ``InputError`` on bad input, ``InfeasibleError`` if Eq. 1 needs Ee outside [0, 1]
    at some sample whatever Ef in [0, 1] is. A non-converged (or infeasible) solve returns
    ``converged=False``.
    """
    import casadi as ca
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
    Fphi, _, Fcons = monodromy_function(cyc, P, tolerance)
    if w0 is None:
        w0 = _floquet_start(cyc, P, Fphi, bound, lo, hi)
    # decision variables: the knots w and the periodic orbit's state s at t[0], within
    # ORBIT_OFFSET of the trajectory's (as cycle_floquet accepts it)
    w, s = ca.MX.sym("w", K), ca.MX.sym("s", 2)
    Pm = ca.DM(P)
    ef = ca.mtimes(Pm, w)
    ee = ca.DM(cyc.p) + ca.DM(cyc.q) * ef
    cons = Fcons(w, s)
    det, tr, closure = cons[0], cons[1], cons[2:]
    r = bound
    # Jury conditions on Phi of the orbit, which must be periodic: the multipliers of a
    # motion that does not close belong to no cycle
    g = ca.vertcat(ee, det, -det, tr - det / r, -tr - det / r, closure)
    lbg = np.r_[np.zeros(n), np.full(4, -np.inf), -CLOSURE, -CLOSURE]
    ubg = np.r_[np.ones(n), r * r, r * r, r, r, CLOSURE, CLOSURE]
    nlp = {"x": ca.vertcat(w, s), "f": cyc.dt * (ca.sumsqr(ee) + ca.sumsqr(ef)), "g": g}
    reach = 0.9 * ORBIT_OFFSET * cyc.excursion
    lbx, ubx = np.r_[np.zeros(K), cyc.x0 - reach], np.r_[np.ones(K), cyc.x0 + reach]
    build = time.perf_counter() - t_build
    x, seconds, iterations, history = np.r_[w0, cyc.x0], 0.0, 0, ()
    for attempt in range(int(restarts) + 1):  # noqa: B007 (attempt: the restarts taken)
        try:
            x, f, stats, took, steps = solve(nlp, np.clip(x, lbx, ubx), lbx, ubx, lbg, ubg,
                                             ipopt, progress)
        except RuntimeError as exc:
            if isinstance(exc, KneestabError):
                raise
            raise OptimisationError(f"the Floquet NLP failed to evaluate: "
                                    f"{str(exc).splitlines()[-1]}") from None
        converged, status, its = solver_status(stats)
        seconds, iterations, history = seconds + took, iterations + its, history + steps
        if status not in _LOCALLY_INFEASIBLE:
            break
    x, orbit = x[:K], x[K:]
    wk = np.clip(x, 0.0, 1.0) if converged else x
    Ef = clipped("Ef", P @ wk, converged)
    Ee = clipped("Ee", cyc.p + cyc.q * Ef, converged)
    try:  # the NLP's own multipliers, on its orbit: roots of mu^2 - tr mu + det
        det_v, tr_v = np.asarray(Fcons(wk, orbit), dtype=float).ravel()[:2]
        mu = np.roots([1.0, -tr_v, det_v])
        mu = mu[np.argsort(-np.abs(mu))]
    except RuntimeError:
        mu = None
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
        restarts=attempt, history=history)
