"""Optimal coactivation: the least-effort activations that reproduce a cycle and keep it stable.

Along a periodic trajectory ``t, X, V, FG`` (one cycle sampled without its end point), Eq. 1,
``FG = Ge Ee fme - Gf Ef fmf``, fixes the extensor activation once the flexor activation is
chosen: ``Ee(Ef) = (FG + Gf fmf Ef)/(Ge fme)``. The flexor activation ``Ef(t)`` is the free
choice, and the effort of a choice is

    J = integral over one cycle of (Ee^2 + Ef^2) dt = dt * sum_i (Ee_i^2 + Ef_i^2)

(the trapezoid rule of a periodic integrand on an equally spaced grid is this plain sum).
Two notions of stability give two problems, both solved by IPOPT through ``casadi.nlpsol``:

**Frozen-time** (``frozen_time_optimum``): at every sample both activations lie in [0, 1] and
Eq. 14 holds with the model's stiffness margin k, ``Ee S - Ef B <= -k`` (so that
``m a2 <= -k < 0``; ``a1 < 0`` follows from the force-velocity damping and is checked at the
solution). Every condition is linear in ``Ef`` and the instants decouple: the admissible set
is the interval ``[Ef_low, Ef_high]`` of ``kneestab.core.region.activation_region``. The objective
per instant, ``Ee(Ef)^2 + Ef^2``, is a convex parabola in ``Ef``, so the optimum is the
projection of its vertex ``-p q/(1 + q^2)`` (``p = FG/(Ge fme)``, ``q = Gf fmf/(Ge fme)``) onto
the interval (``frozen_time_closed_form``). The vertex never lies inside: at it
``Ee = p/(1 + q^2)``, so for ``FG >= 0`` it has ``Ef <= 0`` and for ``FG < 0`` it has ``Ee < 0``;
the optimum is therefore always the lower end ``Ef_low``, which is the paper's minimal
solution (Eq. 15-16 with the margin) wherever that is feasible: under frozen-time stability
minimal activation and minimal effort coincide. Where the interval is empty at some instant
no stabilising activation exists there and ``InfeasibleError`` is raised.

**Floquet** (``floquet_optimum``): instead of Eq. 14 at every instant, the cycle as a whole
must be stable: every Floquet multiplier (eigenvalue of the monodromy matrix
``Phi = dx(T)/dx(0)`` of Eq. 10 over one period) has ``|mu| <= bound``, on a periodic orbit:
its state ``s`` at t[0] is a decision variable (within ``ORBIT_OFFSET`` of the trajectory's
``(X[0], V[0])``) constrained by ``x(T; s) = s``. Without that constraint the bound can be met
by the monodromy of a motion that does not close and drifts away.
``Ef`` is parametrised by its values at ``knots`` equally spaced knots (periodic linear
interpolation to the samples; ``0 <= Ef <= 1`` then holds iff it holds at the knots), ``Ee`` by
Eq. 1 with ``0 <= Ee <= 1`` at every sample. ``Phi`` comes from CVODES integrating Eq. 10
(``kneestab.dynamics.simulate.equation_of_motion`` with ``compiled=False``, the ``.casadi`` form) together
with its variational equation ``Phi' = (df/dx) Phi``, ``Phi(0) = I``; the activations are the
cubic B-splines of ``kneestab.dynamics.simulate.Activations`` through the sample values. For a 2x2
``Phi`` the spectral radius is at most ``r`` iff (Jury)

    |det Phi| <= r^2   and   |tr Phi| <= r + det Phi / r,

smooth constraints used instead of the eigenvalues. IPOPT runs with a limited-memory Hessian
(first-order sensitivities of the variational equation, by CVODES adjoints). After the solve the
multipliers are recomputed independently by ``kneestab.dynamics.simulate.cycle_floquet`` and one cycle is
simulated to measure how well the activations reproduce the trajectory (``max_deviation``).

Implementation note: CasADi 3.8's B-spline interpolant with *parametric* values returns
correct values but zero derivatives with respect to them. B-spline interpolation is linear in
the data, so the spline is a fixed combination of numeric splines through basis columns:
``Activations.at`` does this per sample; this module per knot (``_KnotActivations``, K splines
instead of one per sample); the tests check that it equals ``Activations.at`` and that its
derivatives match finite differences.

Cost: a Floquet solve is dominated by CVODES on the variational equation (expanded to SX):
about 0.05 s per evaluation of ``Phi`` and 0.35 s per gradient of the Jury constraints (two
adjoint sweeps) on one core, nearly independent of the number of samples and knots. IPOPT
needs about 10-30 iterations: 5-20 s on ``kneestab.knee_bend(100..600)`` with 20 knots
(``timings`` records build, solve and verification); on the MCR variants it may also stop
without a solution, which is reported. The frozen-time problems take milliseconds.

Errors: bad input raises ``kneestab.InputError``; an empty frozen-time region raises
``InfeasibleError``; a solver that stops without converging returns a result with
``converged=False`` whose ``verdict`` says so and whose ``require_converged()`` raises
``OptimisationError``.

Example (not a doctest: a Floquet solve takes seconds)::

    import kneestab
    from kneestab import optimal
    model = kneestab.Model("mcr", "bi")
    t, X, V, FG = kneestab.knee_bend(200)
    flo = optimal.floquet_optimum(model, t, X, V, FG, bound=0.9, progress=True)
    flo.require_converged().effort, flo.spectral_radius, flo.frozen_stable_fraction
    optimal.frozen_time_optimum(model, t, X, V, FG)   # InfeasibleError on this bend
    print(optimal.effort_comparison(model, t, X, V, FG).to_markdown())
"""
from __future__ import annotations

from kneestab.errors import InfeasibleError, OptimisationError

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from kneestab.errors import InputError, KneestabError
from kneestab._validate import positive
from kneestab.errors import IntegrationError
from kneestab.core.region import activation_region
from kneestab.core.result import runs
from kneestab.dynamics import ORBIT_OFFSET, Activations, check_periodic, cycle_floquet, equation_of_motion, simulate
from kneestab.core.trajectories import cycle_duration

__all__ = ["InfeasibleError", "OptimisationError", "OptimalActivations", "EffortComparison",
           "effort", "frozen_time_closed_form", "frozen_time_optimum", "floquet_optimum",
           "effort_comparison", "knot_matrix", "print_iteration", "DEFAULT_BOUND",
           "DEFAULT_KNOTS"]

#: default bound on the moduli of the Floquet multipliers
DEFAULT_BOUND = 0.9
#: default number of knots of the flexor activation in the Floquet problem
DEFAULT_KNOTS = 20
#: the independent check (``cycle_floquet``) may exceed the bound by this relative amount:
#: the integrator's error in Phi, about 1e-4 at the tolerances used
VERIFY_TOLERANCE = 1e-3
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
#: IPOPT output off unless ``options`` asks for it (``progress`` reports instead)
_IPOPT_QUIET = {"print_level": 0, "sb": "yes"}

ProgressFn = Callable[[int, float, float], None]


def print_iteration(iteration: int, objective: float, infeasibility: float,
                    file=None) -> None:
    """Default text progress printer for ``progress=``: ``optimal: iteration 12, J =
    0.1626 s, infeasibility 3.2e-09`` on one line of stderr, rewritten in place (the solver
    functions end the line when the solve ends)."""
    file = sys.stderr if file is None else file
    print(f"\roptimal: iteration {iteration}, J = {objective:.6g} s, "
          f"infeasibility {infeasibility:.2g}", end="", file=file, flush=True)


def effort(t, Ee, Ef) -> float:
    """J = integral of (Ee^2 + Ef^2) dt over one cycle sampled at equally spaced ``t``
    without its end point: dt * sum(Ee^2 + Ef^2) (s)."""
    t = np.asarray(t, dtype=float)
    Ee, Ef = np.asarray(Ee, dtype=float), np.asarray(Ef, dtype=float)
    return float(cycle_duration(t) / t.size * np.sum(Ee * Ee + Ef * Ef))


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


# --- results ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class OptimalActivations:
    """Activation time courses from one of the problems, with their checks.

    Attributes
    ----------
    method : str
        ``"frozen_time"`` (IPOPT), ``"frozen_time_closed_form"`` or ``"floquet"``.
    t, Ee, Ef : ndarray
        Sample times and the activations at them (Ee from Eq. 1).
    converged : bool
        The solver reported success (always True for the closed form).
    status : str
        IPOPT's return status (``"closed_form"`` for the closed form).
    objective : float
        The objective of the last iterate (also when not converged).
    bound : float or None
        Floquet problem: the bound on |mu|.
    knot_times, knot_values : ndarray or None
        Floquet problem: Ef at the knots.
    nlp_multipliers : ndarray or None
        Floquet problem: the multipliers of the Phi inside the NLP at the solution.
    floquet : CycleFloquet or None
        The multipliers of the solution by ``cycle_floquet`` (None if not computed).
    verification_error : str or None
        Why ``floquet`` / ``max_deviation`` could not be computed.
    max_deviation : float or None
        max |X_simulated - X| (m) over one simulated cycle with these activations.
    frozen : Result
        ``model.evaluate`` with these activations prescribed (frozen-time a1, a2, stable).
    timings : dict
        Wall-clock seconds of ``build``, ``solve`` and ``verify``.
    restarts : int
        Floquet problem: how often IPOPT was restarted from its last iterate after declaring
        the problem locally infeasible (see ``floquet_optimum``).
    """
    method: str
    model: Any
    t: np.ndarray
    Ee: np.ndarray
    Ef: np.ndarray
    converged: bool
    status: str
    iterations: int
    objective: float
    frozen: Any
    bound: float | None = None
    knot_times: np.ndarray | None = None
    knot_values: np.ndarray | None = None
    nlp_multipliers: np.ndarray | None = None
    floquet: Any = None
    verification_error: str | None = None
    max_deviation: float | None = None
    timings: dict = field(default_factory=dict)
    restarts: int = 0

    @property
    def effort(self) -> float:
        """J = dt sum(Ee^2 + Ef^2) (s) of a converged solution; NaN if not converged."""
        return effort(self.t, self.Ee, self.Ef) if self.converged else float("nan")

    @property
    def frozen_stable_fraction(self) -> float:
        """Fraction of the samples with a1 < 0 and a2 < 0 (Eq. 13) for these activations."""
        return float(self.frozen.stable.mean())

    @property
    def a1_negative(self) -> bool:
        return bool((self.frozen.a1 < 0).all())

    @property
    def margin_met_fraction(self) -> float:
        """Fraction of the samples with -m a2 >= k (Eq. 14 with the stiffness margin), up to
        1e-6 (|S| + |B| + k): the scale of the constraint row in the NLP."""
        m, k = self.model.params["m"], self.model.params["stiffness_margin"]
        res = self.frozen
        slack = 1e-6 * (np.abs(res.S) + np.abs(res.B) + k)
        return float((-m * res.a2 >= k - slack).mean())

    @property
    def spectral_radius(self) -> float | None:
        """max |mu| by ``cycle_floquet`` (None if not verified)."""
        return None if self.floquet is None else self.floquet.spectral_radius

    @property
    def verdict(self) -> str:
        """One sentence: what this solution shows, or why it shows nothing."""
        if not self.converged:
            return (f"NOT CONVERGED ({self.status} after {self.iterations} iterations): the "
                    "last iterate is no solution and no verdict")
        J = f"J = {self.effort:.4g} s"
        if self.method.startswith("frozen_time"):
            stable, margin = self.frozen_stable_fraction, self.margin_met_fraction
            if stable == 1.0 and margin == 1.0:
                text = f"frozen-time optimum, {J}: Eq. 14 with the margin and a1 < 0 hold at " \
                    "every sample"
            else:
                text = (f"frozen-time optimum, {J}, but CHECK FAILED: a1 < 0 and a2 < 0 at "
                        f"{stable:.1%} of the samples, the Eq. 14 margin met at {margin:.1%}")
        elif self.method == "paper_minimum":
            text = (f"paper's minimal solution (Eq. 15-16), {J}, frozen-time stable at "
                    f"{self.frozen_stable_fraction:.1%} of the samples")
        else:
            text = f"Floquet optimum for |mu| <= {self.bound:g}, {J}"
        if self.floquet is None:
            return text + f"; Floquet check not available ({self.verification_error})"
        rho = self.floquet.spectral_radius
        text += f"; cycle_floquet: max |mu| = {rho:.4g}"
        if self.bound is not None and rho > self.bound * (1 + VERIFY_TOLERANCE):
            text += f" EXCEEDS the bound {self.bound:g}: not verified"
        elif rho < 1:
            text += " (cycle stable)"
        else:
            text += " (cycle UNSTABLE)"
        return text

    def require_converged(self) -> "OptimalActivations":
        """Return self if converged, else raise ``OptimisationError``."""
        if not self.converged:
            raise OptimisationError(f"{self.method}: IPOPT stopped with {self.status} after "
                                    f"{self.iterations} iterations; no solution")
        return self

    raise_if_failed = require_converged

    def summary(self) -> dict:
        """Plain dict (JSON-friendly) of the figures of merit."""
        mu = None if self.floquet is None else [abs(complex(x)) for x in
                                                self.floquet.multipliers]
        return {
            "method": self.method,
            "converged": self.converged,
            "status": self.status,
            "iterations": self.iterations,
            "restarts": self.restarts,
            "effort": None if not self.converged else self.effort,
            "bound": self.bound,
            "frozen_stable_fraction": self.frozen_stable_fraction,
            "margin_met_fraction": self.margin_met_fraction,
            "a1_negative": self.a1_negative,
            "multiplier_moduli": mu,
            "spectral_radius": self.spectral_radius,
            "nlp_multiplier_moduli": (None if self.nlp_multipliers is None
                                      else [float(x) for x in np.abs(self.nlp_multipliers)]),
            "max_deviation_X": self.max_deviation,
            "Ee_range": (float(self.Ee.min()), float(self.Ee.max())),
            "Ef_range": (float(self.Ef.min()), float(self.Ef.max())),
            "timings": dict(self.timings),
            "verdict": self.verdict,
        }

    def __repr__(self):
        return f"<OptimalActivations {self.method} of {self.model!r}: {self.verdict}>"


# --- input checks ----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Cycle:
    model: Any
    res: Any            # Result with the minimal activations (and S, B, Ge, fme, ...)
    t: np.ndarray
    dt: float
    period: float
    p: np.ndarray       # Ee = p + q Ef (Eq. 1)
    q: np.ndarray

    @property
    def x0(self) -> np.ndarray:
        return np.array([self.res.X[0], self.res.V[0]])

    @property
    def excursion(self) -> np.ndarray:
        """Ranges of X and V over the cycle (scales of the closure constraint)."""
        return np.array([np.ptp(self.res.X), np.ptp(self.res.V)])


def _cycle(model, t, X, V, FG) -> _Cycle:
    if t is None:
        raise InputError("t is required: the effort is an integral over one cycle")
    res = model.evaluate(X, V, FG, t=t)  # InputError on NaN, lengths, non-increasing t
    t = res.t
    if t.size < 8:
        raise InputError(f"need at least 8 samples of the cycle, got {t.size}")
    steps = np.diff(t)
    if not np.allclose(steps, steps[0], rtol=1e-6, atol=0.0):
        raise InputError("t must be equally spaced (the effort is dt * sum over the cycle)")
    for name, a in (("X", res.X), ("V", res.V), ("FG", res.FG)):
        check_periodic(name, a)
    ge, gf = res.Ge * res.fme, res.Gf * res.fmf
    if not (np.all(ge > 0) and np.all(gf > 0)):
        i = int(np.argmax(~((ge > 0) & (gf > 0))))
        raise InfeasibleError(f"at t = {t[i]:.4g} s (sample {i}) a muscle produces no force "
                              f"(Ge fme = {ge[i]:.3g} N, Gf fmf = {gf[i]:.3g} N): Eq. 1 cannot "
                              "be solved for Ee")
    period = cycle_duration(t)
    return _Cycle(model, res, t, period / t.size, period, res.FG / ge, gf / ge)


def _spans(t: np.ndarray, mask: np.ndarray, limit: int = 4) -> str:
    parts = [f"{t[a]:.3g}-{t[b]:.3g} s" if b > a else f"{t[a]:.3g} s" for a, b in runs(mask)]
    more = f" and {len(parts) - limit} more" if len(parts) > limit else ""
    return ", ".join(parts[:limit]) + more


def _options(options: Mapping | None) -> dict:
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise InputError(f"options must be a mapping of IPOPT options, got {options!r}")
    return {k[6:] if k.startswith("ipopt.") else k: v for k, v in options.items()}


def _progress(progress) -> ProgressFn | None:
    if progress is None or progress is False:
        return None
    if progress is True:
        return print_iteration
    if not callable(progress):
        raise InputError(f"progress must be None, True or callable(iteration, objective, "
                         f"infeasibility), got {progress!r}")
    return progress


# --- IPOPT plumbing --------------------------------------------------------------------------
def _iteration_callback(fn: ProgressFn, nx, ng, lbx, ubx, lbg, ubg):
    """A casadi.Callback for IPOPT's ``iteration_callback``: calls ``fn(iteration, objective,
    infeasibility)`` once per iteration; infeasibility = largest violation of the bounds on
    x and g (unscaled). An exception in ``fn`` stops IPOPT and is re-raised afterwards."""
    import casadi as ca

    class _Callback(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.iteration, self.error = 0, None
            self.construct("kneestab_iteration", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            return ca.Sparsity.dense(0)

        def eval(self, arg):
            x = np.asarray(arg[0]).ravel()
            g = np.asarray(arg[2]).ravel()
            viol = max(float(np.max(lbx - x, initial=0.0)), float(np.max(x - ubx, initial=0.0)),
                       float(np.max(lbg - g, initial=0.0)), float(np.max(g - ubg, initial=0.0)))
            try:
                fn(self.iteration, float(arg[1]), viol)
            except BaseException as exc:  # re-raised by _solve
                self.error = exc
                return [1]
            self.iteration += 1
            return [0]

    return _Callback()


def _solve(nlp: dict, x0, lbx, ubx, lbg, ubg, ipopt: dict, progress: ProgressFn | None):
    """Run IPOPT; returns (x, f, stats, seconds)."""
    import casadi as ca
    nx, ng = nlp["x"].numel(), nlp["g"].numel()
    opts = {"print_time": False, "ipopt": {**_IPOPT_QUIET, **ipopt}}
    callback = None
    if progress is not None:
        callback = _iteration_callback(progress, nx, ng, lbx, ubx, lbg, ubg)
        opts["iteration_callback"] = callback
    solver = ca.nlpsol("kneestab_optimal", "ipopt", nlp, opts)
    start = time.perf_counter()
    try:
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    finally:
        if progress is print_iteration:
            print(file=sys.stderr, flush=True)
    seconds = time.perf_counter() - start
    if callback is not None and callback.error is not None:
        raise callback.error
    return (np.asarray(sol["x"]).ravel(), float(sol["f"]), solver.stats(), seconds)


def _status(stats) -> tuple[bool, str, int]:
    return bool(stats.get("success", False)), str(stats.get("return_status", "unknown")), \
        int(stats.get("iter_count", -1))


def _clipped(name: str, a: np.ndarray, converged: bool) -> np.ndarray:
    """Clip IPOPT's tiny bound relaxation; a converged solution further outside is a bug."""
    if converged and (a.min() < -_CLIP or a.max() > 1 + _CLIP):
        raise OptimisationError(f"IPOPT reported success but {name} leaves [0, 1] "
                                f"({a.min():.3g} .. {a.max():.3g})")
    return np.clip(a, 0.0, 1.0) if converged else a


def _verify(cyc: _Cycle, Ee, Ef, guess=None) -> tuple[Any, str | None, float | None]:
    """cycle_floquet (its own search for the periodic orbit, from ``guess`` if given) and one
    simulated cycle on that orbit; errors become a message, not a verdict."""
    try:
        flo = cycle_floquet(cyc.model, cyc.t, Ee, Ef, cyc.x0, guess=guess)
        sim = simulate(cyc.model, cyc.t, Ee, Ef, flo.start, cyc.period, samples=cyc.t.size)
    except (InputError, IntegrationError) as exc:
        return None, str(exc), None
    dev = float(np.abs(sim.X - np.r_[cyc.res.X, cyc.res.X[0]]).max())
    return flo, None, dev


def _frozen(cyc: _Cycle, Ee, Ef):
    r = cyc.res
    return cyc.model.evaluate(r.X, r.V, r.FG, Ee=Ee, Ef=Ef, t=cyc.t)


# --- frozen-time problem ---------------------------------------------------------------------
def _frozen_region(cyc: _Cycle):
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
            f"samples ({n / empty.size:.1%} of the cycle; t = {_spans(cyc.t, empty)}). "
            f"At {int(no_gain.sum())} of them Gf fmf S/(Ge fme) >= B, so any flexor "
            "activation costs more Eq.-14 stiffness (through the extra Ee of Eq. 1) than it "
            f"adds; at the other {n - int(no_gain.sum())} Eq. 14 needs Ee or Ef > 1. Only the "
            "Floquet problem (floquet_optimum) can answer there")
    return reg


def _closed_form(cyc: _Cycle, reg) -> np.ndarray:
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
    cyc = _cycle(model, t, X, V, FG)
    reg = _frozen_region(cyc)
    Ef = _closed_form(cyc, reg)
    Ee = np.clip(cyc.p + cyc.q * Ef, 0.0, 1.0)  # in [0, 1] up to rounding by construction
    solved = time.perf_counter()
    flo, err, dev = _verify(cyc, Ee, Ef) if verify else (None, "not requested", None)
    return OptimalActivations(
        "frozen_time_closed_form", model, cyc.t, Ee, Ef, True, "closed_form", 0,
        effort(cyc.t, Ee, Ef), _frozen(cyc, Ee, Ef), floquet=flo, verification_error=err,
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
    progress : callable(iteration, objective, infeasibility) or True, optional
        Called once per IPOPT iteration; True prints with ``print_iteration``.
    options : mapping, optional
        IPOPT options (e.g. ``{"max_iter": 1}``), ``ipopt.`` prefix optional.
    verify : bool
        Compute ``cycle_floquet`` of the solution and simulate one cycle.

    Raises ``InfeasibleError`` where the region of Eq. 1 and Eq. 14 is empty (before any
    solve), ``InputError`` on bad input. A non-converged solve returns ``converged=False``.
    """
    import casadi as ca
    t_build = time.perf_counter()
    progress = _progress(progress)
    ipopt = {"tol": 1e-10, **_options(options)}
    cyc = _cycle(model, t, X, V, FG)
    reg = _frozen_region(cyc)
    n, r, k = cyc.t.size, cyc.res, model.params["stiffness_margin"]
    x0 = (_closed_form(cyc, reg) if start is None else _start_values("start", start, n))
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
    x, f, stats, seconds = _solve(nlp, x0, lbx, ubx, lbg, ubg, ipopt, progress)
    converged, status, iterations = _status(stats)
    Ef = _clipped("Ef", x, converged)
    Ee = _clipped("Ee", cyc.p + cyc.q * Ef, converged)
    t_verify = time.perf_counter()
    if converged and verify:
        flo, err, dev = _verify(cyc, Ee, Ef)
    else:
        flo, err, dev = None, "not requested" if converged else "solver did not converge", None
    return OptimalActivations(
        "frozen_time", model, cyc.t, Ee, Ef, converged, status, iterations, f,
        _frozen(cyc, Ee, Ef), floquet=flo, verification_error=err, max_deviation=dev,
        timings={"build": build, "solve": seconds, "verify": time.perf_counter() - t_verify})


def _start_values(name: str, start, n: int) -> np.ndarray:
    try:
        a = np.asarray(start, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number or {n} numbers, got {start!r}") from None
    a = np.full(n, float(a)) if a.ndim == 0 else a
    if a.shape != (n,) or not np.isfinite(a).all():
        raise InputError(f"{name} must be a finite number or {n} finite numbers, got shape "
                         f"{a.shape}")
    if a.min() < 0 or a.max() > 1:
        raise InputError(f"{name} must lie in [0, 1], got {a.min():g} .. {a.max():g}")
    return a


# --- Floquet problem -------------------------------------------------------------------------
class _KnotActivations(Activations):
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


def _monodromy_function(cyc: _Cycle, P: np.ndarray, tolerance: float):
    """CasADi Function w -> vec(Phi): CVODES on Eq. 10 and Phi' = (df/dx) Phi over one
    period from x0 = (X[0], V[0]), Phi(0) = I."""
    import casadi as ca
    K = P.shape[1]
    w = ca.MX.sym("w", K)
    act = _KnotActivations(cyc.t, cyc.p, cyc.q, P, w)
    x, time_ = ca.MX.sym("x", 2), ca.MX.sym("t")
    phi = ca.MX.sym("Phi", 2, 2)
    f = equation_of_motion(cyc.model, x, time_, act, compiled=False)
    ode = ca.vertcat(f, ca.vec(ca.mtimes(ca.jacobian(f, x), phi)))
    # expanded to SX: CVODES and its adjoints then run 2-3x faster than on the MX graph
    ode = ca.Function("kneestab_variational", [ca.vertcat(x, ca.vec(phi)), time_, w],
                      [ode]).expand()
    z, ts, ws = ca.SX.sym("z", 6), ca.SX.sym("t"), ca.SX.sym("w", K)
    integ = ca.integrator("kneestab_monodromy", "cvodes",
                          {"x": z, "t": ts, "p": ws, "ode": ode(z, ts, ws)},
                          act.t0, act.t0 + act.period,
                          {"abstol": tolerance, "reltol": tolerance, "max_num_steps": 100000,
                           "show_eval_warnings": False})
    zf = integ(x0=ca.DM(np.r_[cyc.x0, 1.0, 0.0, 0.0, 1.0]), p=w)["xf"]
    det, tr = _jury(zf[2:])
    # on the orbit from s: Phi there, and x(T) - s relative to the cycle's excursion (zero
    # on a periodic orbit)
    s = ca.MX.sym("s", 2)
    zs = integ(x0=ca.vertcat(s, ca.DM([1.0, 0.0, 0.0, 1.0])), p=w)["xf"]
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
        w = np.clip(_closed_form(cyc, reg)[knots_at], lo[knots_at], hi[knots_at])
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
    progress : callable(iteration, objective, infeasibility) or True, optional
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
    progress = _progress(progress)
    ipopt = {**_FLOQUET_IPOPT, **_options(options)}
    cyc = _cycle(model, t, X, V, FG)
    n = cyc.t.size
    if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or \
            not 3 <= knots <= n:
        raise InputError(f"knots must be an integer in [3, {n}] (the number of samples), "
                         f"got {knots!r}")
    K = int(knots)
    if isinstance(restarts, bool) or not isinstance(restarts, (int, np.integer)) or restarts < 0:
        raise InputError(f"restarts must be a non-negative integer, got {restarts!r}")
    # 0 <= Ee = p + q Ef <= 1 and 0 <= Ef <= 1 per sample (q > 0)
    lo = np.maximum(0.0, -cyc.p / cyc.q)
    hi = np.minimum(1.0, (1.0 - cyc.p) / cyc.q)
    if np.any(lo > hi):
        bad = lo > hi
        raise InfeasibleError(f"Eq. 1 needs Ee > 1 (or < 0) whatever Ef in [0, 1] is at "
                              f"{int(bad.sum())} of {n} samples (t = {_spans(cyc.t, bad)}): "
                              "the muscles cannot reproduce FG there")
    w0 = None if start is None else _start_values("start", start, K)
    P = knot_matrix(n, K)
    Fphi, _, Fcons = _monodromy_function(cyc, P, tolerance)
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
    x, seconds, iterations = np.r_[w0, cyc.x0], 0.0, 0
    for attempt in range(int(restarts) + 1):
        try:
            x, f, stats, took = _solve(nlp, np.clip(x, lbx, ubx), lbx, ubx, lbg, ubg, ipopt,
                                       progress)
        except RuntimeError as exc:
            if isinstance(exc, KneestabError):
                raise
            raise OptimisationError(f"the Floquet NLP failed to evaluate: "
                                    f"{str(exc).splitlines()[-1]}") from None
        converged, status, its = _status(stats)
        seconds, iterations = seconds + took, iterations + its
        if status not in _LOCALLY_INFEASIBLE:
            break
    x, orbit = x[:K], x[K:]
    wk = np.clip(x, 0.0, 1.0) if converged else x
    Ef = _clipped("Ef", P @ wk, converged)
    Ee = _clipped("Ee", cyc.p + cyc.q * Ef, converged)
    try:  # the NLP's own multipliers, on its orbit: roots of mu^2 - tr mu + det
        det_v, tr_v = np.asarray(Fcons(wk, orbit), dtype=float).ravel()[:2]
        mu = np.roots([1.0, -tr_v, det_v])
        mu = mu[np.argsort(-np.abs(mu))]
    except RuntimeError:
        mu = None
    t_verify = time.perf_counter()
    if converged and verify:
        flo, err, dev = _verify(cyc, Ee, Ef, guess=orbit)
    else:
        flo, err, dev = None, "not requested" if converged else "solver did not converge", None
    return OptimalActivations(
        "floquet", model, cyc.t, Ee, Ef, converged, status, iterations, f, _frozen(cyc, Ee, Ef),
        bound=bound, knot_times=cyc.t[0] + cyc.period * np.arange(K) / K, knot_values=wk,
        nlp_multipliers=mu, floquet=flo, verification_error=err, max_deviation=dev,
        timings={"build": build, "solve": seconds, "verify": time.perf_counter() - t_verify},
        restarts=attempt)


# --- comparison ------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class EffortComparison:
    """Effort and stability of (a) the paper's minimal solution, (b) the frozen-time optimum,
    (c) the Floquet optimum on one cycle.

    ``rows[name]`` is a dict with ``valid`` (a solution exists and, for optima, converged),
    ``reason`` (why not), ``effort`` (J in s, None unless valid), ``frozen_stable_fraction``,
    ``multiplier_moduli`` and ``spectral_radius`` (``cycle_floquet``), ``converged``,
    ``status``. ``solutions[name]`` holds the ``OptimalActivations`` (None if none).
    """
    rows: dict
    solutions: dict

    NAMES = ("paper_minimum", "frozen_time", "floquet")
    LABELS = {"paper_minimum": "(a) paper's minimal solution (Eq. 15-16)",
              "frozen_time": "(b) frozen-time optimum (Eq. 1, Eq. 14)",
              "floquet": "(c) Floquet optimum"}

    def as_dict(self) -> dict:
        return {name: dict(row) for name, row in self.rows.items()}

    def to_markdown(self) -> str:
        head = ("| solution | valid | J (s) | frozen-time stable | max abs(mu) | converged | "
                "note |\n|---|---|---|---|---|---|---|")
        lines = [head]
        for name in self.NAMES:
            row = self.rows[name]
            J = "-" if row["effort"] is None else f"{row['effort']:.4g}"
            fs = ("-" if row["frozen_stable_fraction"] is None
                  else f"{row['frozen_stable_fraction']:.1%}")
            rho = "-" if row["spectral_radius"] is None else f"{row['spectral_radius']:.3g}"
            note = (row["reason"] or "").replace("|", "/")
            lines.append(f"| {self.LABELS[name]} | {'yes' if row['valid'] else 'no'} | {J} | "
                         f"{fs} | {rho} | {row['converged']} | {note} |")
        return "\n".join(lines)

    def __repr__(self):
        return "<EffortComparison\n" + self.to_markdown() + "\n>"


def _row(sol: OptimalActivations | None, reason: str | None = None) -> dict:
    if sol is None:
        return {"valid": False, "reason": reason, "effort": None, "frozen_stable_fraction": None,
                "multiplier_moduli": None, "spectral_radius": None, "converged": None,
                "status": None}
    s = sol.summary()
    exceeds = (sol.floquet is not None and sol.bound is not None
               and sol.floquet.spectral_radius > sol.bound * (1 + VERIFY_TOLERANCE))
    valid = sol.converged and sol.floquet is not None and not exceeds
    if not sol.converged:
        reason = sol.verdict
    elif sol.floquet is None:
        reason = f"no Floquet check: {sol.verification_error}"
    elif exceeds:
        reason = (f"the independent check (cycle_floquet) gives max |mu| = "
                  f"{sol.floquet.spectral_radius:.4g} > the bound {sol.bound:g}: not verified")
    return {"valid": valid, "reason": reason, "effort": s["effort"],
            "frozen_stable_fraction": s["frozen_stable_fraction"],
            "multiplier_moduli": s["multiplier_moduli"], "spectral_radius": s["spectral_radius"],
            "converged": sol.converged, "status": sol.status}


def _paper_minimum(cyc: _Cycle) -> tuple[OptimalActivations | None, str | None]:
    r = cyc.res
    ok = r.feasible & r.stable
    if not ok.all():
        bad = ~ok
        return None, (f"not a valid time course: the minimal activations of Eq. 15-16 are "
                      f"infeasible or unstable at {int(bad.sum())} of {bad.size} samples "
                      f"({bad.mean():.1%}; t = {_spans(cyc.t, bad)}), where Table 1 needs "
                      "Ee or Ef outside [0, 1] or no Ef meets Eq. 14")
    start = time.perf_counter()
    Ee, Ef = np.asarray(r.Ee, dtype=float), np.asarray(r.Ef, dtype=float)
    flo, err, dev = _verify(cyc, Ee, Ef)
    sol = OptimalActivations("paper_minimum", cyc.model, cyc.t, Ee, Ef, True, "closed_form", 0,
                             effort(cyc.t, Ee, Ef), _frozen(cyc, Ee, Ef), floquet=flo,
                             verification_error=err, max_deviation=dev,
                             timings={"verify": time.perf_counter() - start})
    return sol, None


def effort_comparison(model, t, X, V, FG, *, bound: float = DEFAULT_BOUND,
                      knots: int = DEFAULT_KNOTS, progress=None, options=None
                      ) -> EffortComparison:
    """Effort J and stability of (a) the paper's minimal solution (``model.evaluate``'s
    Ee, Ef: a valid time course only if feasible and stable at every sample), (b) the
    frozen-time optimum (``frozen_time_optimum``; invalid where its region is empty) and
    (c) the Floquet optimum (``floquet_optimum`` with ``bound`` and ``knots``). ``options``
    and ``progress`` are passed to both solvers. Nothing is reported as an effort unless it
    belongs to a valid, converged solution."""
    cyc = _cycle(model, t, X, V, FG)
    rows, sols = {}, {}
    paper, reason = _paper_minimum(cyc)
    rows["paper_minimum"], sols["paper_minimum"] = _row(paper, reason), paper
    try:
        frozen = frozen_time_optimum(model, t, X, V, FG, progress=progress, options=options)
        rows["frozen_time"], sols["frozen_time"] = _row(frozen), frozen
    except InfeasibleError as exc:
        rows["frozen_time"], sols["frozen_time"] = _row(None, str(exc)), None
    try:  # its default start compares the frozen-time optimum (if any) with constants
        flo = floquet_optimum(model, t, X, V, FG, bound=bound, knots=knots,
                              progress=progress, options=options)
        rows["floquet"], sols["floquet"] = _row(flo), flo
    except InfeasibleError as exc:
        rows["floquet"], sols["floquet"] = _row(None, str(exc)), None
    return EffortComparison(rows, sols)
