"""Leg-press identification of the extensor's parameters (Sust et al. 1997; paper Sect. 2.1, 3).

The model (derived in ``derivations/legpress.py``; re-implemented after
github.com/haripen/KneeExt), for a sledge of mass ``m_load`` on a rail inclined by ``incl``
pushed by a massless leg with the project's hinge knee (geometry ``lo, lu, ko, ku, r`` known):

    dX/dt = V,   dV/dt = -g sin(incl) + F/m_load,   F = G(X) A(t) fl fH(G(X) V)

``G`` is the extensor's geometric function Ge (Eq. 3, by virtual work), ``fH(v) = c/(v+b) - a``
the concentric Hill curve with (a, b, c) from ``fiso_e, vmax_e, pmax_e``, ``fl`` the
force-length factor (only with ``force_length=1``; off by default), and
``A(t) = 1 - exp(-S_act (t - tau)) = 1 - (1 - A0) exp(-S_act t)``: a concentric trial starts
from the load held at rest (V(0) = 0, A0 = m_load g sin(incl) / (G(X0) fl fiso_e)), an
isometric trial from rest (A0 = 0) at a fixed X, where F(t) = G(X) fl fiso_e (1 - exp(-S_act t)).

``fit_legpress(trials)`` estimates ``fiso_e, vmax_e, pmax_e, activation_rate`` from 1-8 trials
at once by weighted least squares on force and position (``scipy.optimize.least_squares``,
trust-region reflective, with the exact Jacobian from CVODES forward sensitivities through
CasADi), with approximate confidence intervals, identifiability diagnostics, per-trial fit
quality and a figure. ``simulate_legpress`` makes synthetic trials of the same model.

Why SciPy's least_squares and not an NLP: the problem is a small (4 unknowns) nonlinear
least-squares problem by single shooting; least_squares is a Gauss-Newton trust-region
method that needs only residuals and their Jacobian (which CVODES gives exactly by forward
sensitivities), returns the Jacobian at the solution for the covariance, reports convergence
by status, and shrinks its trust region when a trial step cannot be simulated (non-finite
residuals), where IPOPT would need second-order sensitivities or a quasi-Newton Hessian.

Weighting: each residual is divided by the noise level of its channel, ``noise=(sd_F, sd_X)``
in N and m if given, else estimated from the data themselves (robust: the median absolute
second difference of each trial, pooled per channel; a smooth signal's second differences are
far below its noise at the usual sampling rates), floored at 1e-4 of the channel's scale
(peak |F|; the X range) so noise-free data still weigh both channels. That is the maximum-
likelihood weighting for independent Gaussian noise, and makes the weighted residual variance
about 1 when the model fits. Isometric trials contribute force only (X is held, not modelled).

Parametrisation: the optimiser works on unconstrained u with
fiso = fiso_min + exp(u0) (fiso_min: the least fiso that lifts every concentric load from its
X(0), so A0 < 1 always), vmax = exp(u1), pmax = fiso vmax / 4 / (1 + exp(-u2)) (the Hill curve
exists: pmax < fiso vmax / 4), S_act = exp(u3). Estimates, covariance and intervals are
reported in the physical parameters (Jacobian with respect to them at the solution).
"""
from __future__ import annotations

from kneestab.errors import LegPressFitWarning

import functools
import math
import time as _time
import warnings
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from kneestab.kernels import artefacts
from kneestab.errors import InputError, ParameterError, RangeError
from kneestab._validate import finite, in_domain, known_name
from kneestab.errors import IntegrationError
from kneestab.data.trials import KINDS, LegPressTrial

#: at most this many trials are fitted at once (paper: up to eight)
MAX_TRIALS = 8
#: fewest samples a trial must have
MIN_SAMPLES = 5
#: most samples a simulated trial may have (1000 s at 1 kHz): beyond, duration * rate is a
#: mistake, and the simulation would not end in reasonable time or memory
MAX_SAMPLES = 1_000_000
#: an isometric trial's X may vary by at most this much (m): it is held at its mean
ISOMETRIC_X_TOLERANCE = 0.01
#: CVODES tolerances for fitting and simulating (far below any measurement noise)
_TOLERANCES = {"abstol": 1e-10, "reltol": 1e-10}
_QUIET = {"show_eval_warnings": False, "disable_internal_warnings": True}
#: default end of a concentric push: this fraction of the straight leg lo + lu [A]
DEFAULT_END_FRACTION = 0.97
#: confidence level of the reported intervals
CONFIDENCE = 0.95
#: identifiability flags: a parameter's sensitivity explained to more than 99 % by the other
#: parameters' (variance inflation factor above this; a property of the trial design) ...
COLLINEAR_VIF = 100.0
#: ... or its interval half-width above this fraction of the estimate (too noisy)
WIDE_INTERVAL = 0.5
#: estimate correlations beyond this are listed in ``collinear_pairs``
COLLINEAR_CORRELATION = 0.99
#: noise floors (fraction of peak |F|, of the X range) when estimating the noise from data
_NOISE_FLOOR = 1e-4


# --- generated kernels ------------------------------------------------------------------------

def _meta() -> dict:
    try:
        return artefacts().kernels["legpress"]
    except KeyError:
        from kneestab.errors import ArtefactError
        raise ArtefactError("generated/ has no leg-press kernel (legpress.json); run "
                            "`make derive`") from None


@functools.lru_cache(maxsize=None)
def _function(key: str):
    import casadi as ca
    name = _meta()[key]["function"]
    return ca.Function.deserialize(artefacts().bytes(f"{name}.casadi").decode())


def parameter_info() -> dict[str, dict]:
    """name -> {default, unit, description, source, domain} of every leg-press parameter,
    in the kernels' order."""
    return {p["name"]: dict(p) for p in _meta()["parameters"]}


def _names() -> list[str]:
    return [p["name"] for p in _meta()["parameters"]]


def fitted_names() -> list[str]:
    """The estimated parameters, in order: fiso_e (N), vmax_e (m/s), pmax_e (W),
    activation_rate (1/s)."""
    return list(_meta()["fitted"])


#: parameters that belong to a trial, not to the subject: never passed in ``params``
TRIAL_PARAMETERS = ("load_mass", "inclination", "initial_activation")


def _subject_values(params: Mapping | None, what: str = "params") -> dict[str, float]:
    """Defaults updated by ``params`` (subject parameters only), checked."""
    info = parameter_info()
    values = {n: float(p["default"]) for n, p in info.items()}
    for name, value in dict(params or {}).items():
        if name in TRIAL_PARAMETERS:
            raise ParameterError(f"{name} is a property of the trial, not of the subject: "
                                 f"not accepted in {what}")
        known_name(name, [n for n in info if n not in TRIAL_PARAMETERS], "leg-press parameter")
        values[name] = finite(f"parameter {name}", value, ParameterError)
    for name, x in values.items():
        in_domain(name, x, info[name]["domain"], info[name]["unit"])
    if values["force_length"] not in (0.0, 1.0):
        raise ParameterError(f"force_length is a switch: 0 or 1, got {values['force_length']}")
    return values


def _vector(values: Mapping[str, float], **trial: float) -> np.ndarray:
    merged = {**values, **trial}
    return np.array([merged[n] for n in _names()], dtype=float)


def _check_constraints(vector: np.ndarray) -> None:
    meta = _meta()["checks"]
    checks = np.asarray(_function("checks")(vector)).ravel()
    names = _names()
    for value, check in zip(checks, meta["constraints"]):
        if not (value > 0 if check["strict"] else value >= 0):
            shown = ", ".join(f"{n}={vector[names.index(n)]:g}" for n in check["parameters"])
            raise ParameterError(f"impossible parameters: {check['message']} is violated "
                                 f"({shown})")


def _sample(X, V, t, vector: np.ndarray) -> dict[str, np.ndarray]:
    """All outputs of the sample kernel at states (X, V) and times t (arrays of one length)."""
    X, V, t = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in (X, V, t)))
    fn = _function("sample")
    n = X.size
    out = np.asarray(fn.map(n)(np.vstack([X, V]), t[None, :], np.repeat(vector[:, None], n, 1)))
    return dict(zip(_meta()["sample"]["outputs"], out))


def valid_range(params: Mapping | None = None) -> tuple[float, float]:
    """Open interval (X_min, X_max) of leg extension in which the hinge geometry is defined."""
    return _range_of(_subject_values(params))


def _range_of(values: dict[str, float]) -> tuple[float, float]:
    out = _sample(0.5, 0.0, 0.0, _vector(values, load_mass=1.0, inclination=0.0,
                                          initial_activation=0.0))
    return float(out["X_min"][0]), float(out["X_max"][0])


def _check_range(name: str, X: np.ndarray, lo: float, hi: float) -> None:
    bad = ~((X > lo) & (X < hi))
    if bad.any():
        i = int(np.argmax(bad))
        raise RangeError(f"{name}[{i}] = {X[i]:.6g} m is outside the hinge knee's range "
                         f"({lo:.6g}, {hi:.6g}) m (X must be below the straight leg lo + lu)")


def geometric_function(X, params: Mapping | None = None) -> np.ndarray:
    """G(X) = Ge of Eq. 3 (the extensor's geometric function, by virtual work) at leg
    extensions X (m) for the hinge geometry in ``params`` (defaults otherwise)."""
    values = _subject_values(params)
    X = np.atleast_1d(np.asarray(X, dtype=float))
    if not np.isfinite(X).all():
        raise InputError("X must be finite")
    vector = _vector(values, load_mass=1.0, inclination=0.0, initial_activation=0.0)
    _check_range("X", X, *_range_of(values))
    return _sample(X, 0.0, 0.0, vector)["G"]


def holding_activation(X0: float, load_mass: float, inclination: float,
                       params: Mapping | None = None) -> float:
    """A0 = m_load g sin(incl) / (G(X0) fl fiso_e): the activation that holds the load at
    rest at X0 (> 1: too heavy to lift)."""
    values = _subject_values(params)
    vector = _vector(values, load_mass=load_mass, inclination=inclination,
                     initial_activation=0.0)
    return float(_sample(X0, 0.0, 0.0, vector)["holding_activation"][0])


# --- simulator ----------------------------------------------------------------------------------

def _trial_arguments(load_mass, inclination, kind):
    if kind not in KINDS:
        raise InputError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    load_mass = finite("load_mass", load_mass, InputError)
    if load_mass <= 0:
        raise InputError(f"load_mass must be > 0 kg, got {load_mass}")
    inclination = finite("inclination", inclination, InputError)
    if not 0 <= inclination <= math.pi / 2:
        raise InputError(f"inclination must be in [0, pi/2] rad (0 horizontal, pi/2 vertical), "
                         f"got {inclination:g} rad; give radians, not degrees")
    return load_mass, inclination


def _noise_pair(noise) -> tuple[float, float] | None:
    if noise is None:
        return None
    try:
        sd = tuple(float(x) for x in noise)
    except TypeError:
        raise InputError("noise must be None or a pair (sd_F in N, sd_X in m)") from None
    if len(sd) != 2 or not all(math.isfinite(x) and x >= 0 for x in sd):
        raise InputError(f"noise must be a pair of finite standard deviations >= 0 "
                         f"(sd_F in N, sd_X in m), got {noise!r}")
    return sd


@functools.lru_cache(maxsize=16)
def _chunk_integrator(dt: float, steps: int):
    """CVODES over ``steps`` samples dt apart from any start time: p = (t_start, params)."""
    import casadi as ca
    n = len(_names())
    x, s, par = ca.MX.sym("x", 2), ca.MX.sym("s"), ca.MX.sym("p", 1 + n)
    ode = _function("dynamics")(x, par[0] + s, par[1:])
    grid = dt * np.arange(1, steps + 1)
    return ca.integrator("kneestab_legpress_chunk", "cvodes",
                         {"x": x, "t": s, "p": par, "ode": ode}, 0.0, grid,
                         {**_TOLERANCES, **_QUIET, "max_num_steps": 100000, "expand": True})


def simulate_legpress(params: Mapping | None, load_mass: float, inclination: float,
                      X0: float, duration: float, rate: float, *, kind: str = "concentric",
                      X_end: float | None = None, noise=None, seed=None,
                      name: str | None = None) -> LegPressTrial:
    """A synthetic leg-press trial of the identification model.

    ``params``: subject parameters (``fiso_e``, ``vmax_e``, ``pmax_e``, ``activation_rate``,
    hinge geometry ``lo, lu, ko, ku, r``, ``g``, ``force_length`` and the extensor's
    force-length parameters); missing ones take their defaults (``parameter_info()``).
    ``load_mass`` (kg) on a rail inclined by ``inclination`` (rad), start at ``X0`` (m), sampled
    at ``rate`` Hz for at most ``duration`` s.

    ``kind="concentric"``: a maximal push from the load held at rest at X0; the trial ends at
    the last sample before X reaches ``X_end`` (default 0.97 (lo + lu), the sledge's end stop)
    or the force at the feet vanishes (the muscle at vmax_e: the sledge leaves the feet;
    ``metadata["ended_by"]``), at the latest at ``duration``. ``kind="isometric"``: X held at
    X0, force from rest (A0 = 0).

    ``noise=(sd_F, sd_X)`` adds independent Gaussian noise (N, m) with ``numpy`` generator
    ``seed``; the exact curves and the truth are kept in ``metadata``.
    Raises ``ParameterError`` for impossible parameters or a load too heavy to lift
    (A0 >= 1), ``RangeError`` for X0 or X_end outside the knee's range, ``InputError`` for
    other bad arguments, ``IntegrationError`` if CVODES fails.
    """
    load_mass, inclination = _trial_arguments(load_mass, inclination, kind)
    values = _subject_values(params)
    duration = finite("duration", duration, InputError)
    rate = finite("rate", rate, InputError)
    X0 = finite("X0", X0, InputError)
    if duration <= 0 or rate <= 0:
        raise InputError(f"duration and rate must be > 0, got {duration}, {rate}")
    if not duration * rate < MAX_SAMPLES:
        raise InputError(f"duration * rate = {duration:g} s * {rate:g} Hz gives more than "
                         f"{MAX_SAMPLES} samples (MAX_SAMPLES)")
    n = int(math.floor(duration * rate + 1e-9)) + 1
    if n < MIN_SAMPLES:
        raise InputError(f"duration * rate gives {n} samples; need at least {MIN_SAMPLES}")
    sd = _noise_pair(noise)
    lo, hi = _range_of(values)
    _check_range("X0", np.array([X0]), lo, hi)
    if X_end is None:
        X_end = DEFAULT_END_FRACTION * hi
    X_end = finite("X_end", X_end, InputError)
    if kind == "concentric":
        _check_range("X_end", np.array([X_end]), lo, hi)
        if X_end <= X0:
            raise InputError(f"X_end = {X_end:g} m must exceed X0 = {X0:g} m (the push extends)")
    base = _vector(values, load_mass=load_mass, inclination=inclination, initial_activation=0.0)
    _check_constraints(base)
    t = np.arange(n) / rate
    if kind == "isometric":
        A0 = 0.0
        X = np.full(n, X0)
        F = _sample(X, 0.0, t, base)["F"]
        reached, ended = False, None
    else:
        A0 = float(_sample(X0, 0.0, 0.0, base)["holding_activation"][0])
        if not A0 < 1:
            raise ParameterError(f"the load is too heavy to lift: holding {load_mass:g} kg at "
                                 f"X0 = {X0:g} m needs activation A0 = {A0:.3g} >= 1 "
                                 f"(fiso_e = {values['fiso_e']:g} N)")
        vec = _vector(values, load_mass=load_mass, inclination=inclination,
                      initial_activation=A0)
        steps = max(1, min(n - 1, int(round(0.02 * rate))))  # chunks of ~20 ms
        integ = _chunk_integrator(1.0 / rate, steps)
        states = [np.array([X0, 0.0])]
        k, reached, ended = 0, False, None
        while k < n - 1:
            try:
                xf = np.asarray(integ(x0=states[-1], p=np.r_[t[k], vec])["xf"])
            except RuntimeError as exc:
                raise IntegrationError(f"CVODES failed after t = {t[k]:.4g} s: "
                                       f"{str(exc).splitlines()[-1]}") from None
            take = xf[:, : n - 1 - k]
            if not np.isfinite(take).all():
                raise IntegrationError(f"the simulation became non-finite after t = {t[k]:.4g} s")
            force = _sample(take[0], take[1], t[k + 1:k + 1 + take.shape[1]], vec)["F"]
            # the push ends at the sledge's end stop, or when the muscle would shorten faster
            # than vmax_e (F <= 0: the sledge leaves the feet; KneeExt stops there too)
            stop = np.flatnonzero(~(take[0] < X_end) | ~(force > 0))
            if stop.size:
                states += list(take[:, : stop[0]].T)
                reached = True
                ended = "X_end" if not take[0, stop[0]] < X_end else "force zero"
                break
            states += list(take.T)
            k += take.shape[1]
        x = np.array(states).T
        n = x.shape[1]
        if n < MIN_SAMPLES:
            raise InputError(f"the push ends ({ended}) after only {n} samples: raise the rate "
                             "or lower X0")
        t, X = t[:n], x[0]
        F = _sample(X, x[1], t, vec)["F"]
    meta = {"truth": {n_: values[n_] for n_ in fitted_names()},
            "params": {k_: v for k_, v in values.items() if k_ not in TRIAL_PARAMETERS},
            "initial_activation": A0, "X_exact": X.copy(), "F_exact": F.copy(),
            "noise": sd, "seed": seed, "synthetic": True,
            "X_end": X_end if kind == "concentric" else None, "reached_end": reached,
            "ended_by": ended if kind == "concentric" else None}
    if kind == "concentric":
        meta["V_exact"] = x[1].copy()
    if sd is not None:
        rng = np.random.default_rng(seed)
        F = F + rng.normal(0.0, sd[0], F.size)
        X = X + rng.normal(0.0, sd[1], X.size)
    label = name or (f"concentric {load_mass:g} kg" if kind == "concentric"
                     else f"isometric X={X0:.3g} m")
    return LegPressTrial(name=label, t=t, X=np.asarray(X, float), F=np.asarray(F, float),
                         load_mass=load_mass, inclination=inclination, kind=kind, metadata=meta)


# --- fitting ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TrialFit:
    """One trial's measured and simulated courses at the estimates, and the fit quality."""
    name: str
    kind: str
    t: np.ndarray
    F: np.ndarray
    X: np.ndarray
    F_sim: np.ndarray
    X_sim: np.ndarray
    load_mass: float
    inclination: float
    initial_activation: float       # A0 of the model at the estimates (0: isometric)
    X0: float                       # start (concentric: estimated with the fit) or held X (m)
    rms_F: float                    # N
    rms_X: float                    # m (0 for isometric trials: X is not fitted)
    r2_F: float
    r2_X: float                     # NaN for isometric trials
    nrmse_F: float                  # rms / range of the measured force
    nrmse_X: float                  # rms / range of the measured X (NaN: isometric)

    @property
    def F_residual(self) -> np.ndarray:
        """Simulated minus measured force (N)."""
        return self.F_sim - self.F

    @property
    def X_residual(self) -> np.ndarray:
        """Simulated minus measured leg extension (m); zero for isometric trials."""
        return self.X_sim - self.X if self.kind == "concentric" else np.zeros_like(self.X)


@dataclass(frozen=True)
class LegPressFit:
    """Estimates of ``fiso_e, vmax_e, pmax_e, activation_rate`` from leg-press trials.

    ``params`` the estimates, ``stderr`` their standard errors and ``ci`` the approximate
    ``confidence`` intervals (linearised: covariance s^2 (J^T J)^-1 of the weighted
    residuals, s^2 their variance, Student t quantile); ``correlation`` of the estimates;
    ``condition_number``, ``variance_inflation`` and ``weakest_direction`` of the Jacobian
    with respect to relative parameter changes (columns scaled to unit length; large =
    nearly collinear; independent of the noise). ``identifiable[name]`` is False when that
    parameter's variance inflation exceeds ``COLLINEAR_VIF`` (the trials cannot separate it
    from the others), its interval is wider than ``WIDE_INTERVAL`` of the estimate, or the
    trials carry no information on it; ``notes`` says why. ``converged`` False (with
    ``message``) means the numbers are not a solution.
    """
    params: Mapping[str, float]
    stderr: Mapping[str, float]
    ci: Mapping[str, tuple[float, float]]
    covariance: np.ndarray
    correlation: np.ndarray
    condition_number: float
    identifiable: Mapping[str, bool]
    collinear_pairs: tuple          # (name, name, correlation) beyond COLLINEAR_CORRELATION
    weakest_direction: Mapping[str, float]  # relative changes that alter the fit least
    variance_inflation: Mapping[str, float]  # VIF per parameter (1: independent of the others)
    notes: tuple
    converged: bool
    message: str
    status: int
    evaluations: int
    jacobian_evaluations: int
    cost: float                     # 1/2 sum of squared weighted residuals
    residual_sd: float              # s: sd of the weighted residuals (about 1 if noise right)
    noise: tuple[float, float]      # (sd_F N, sd_X m) used as weights
    noise_estimated: bool
    start: Mapping[str, float]
    fixed: Mapping[str, float]
    trials: tuple[TrialFit, ...]
    n_residuals: int
    seconds: float
    confidence: float = CONFIDENCE

    @property
    def names(self) -> list[str]:
        return list(self.params)

    @property
    def not_identifiable(self) -> list[str]:
        return [n for n, ok in self.identifiable.items() if not ok]

    def relative_ci_halfwidth(self) -> dict[str, float]:
        return {n: (hi - lo) / 2 / abs(self.params[n]) for n, (lo, hi) in self.ci.items()}

    def summary(self) -> str:
        units = {n: parameter_info()[n]["unit"] for n in self.params}
        head = "converged" if self.converged else "NOT CONVERGED"
        lines = [f"leg-press fit of {len(self.trials)} trial(s), {self.n_residuals} residuals: "
                 f"{head} ({self.message}); {self.evaluations} evaluations, "
                 f"{self.seconds:.1f} s",
                 f"  weights: sd_F = {self.noise[0]:.3g} N, sd_X = "
                 f"{'n/a' if math.isnan(self.noise[1]) else f'{self.noise[1]:.3g} m'} "
                 f"({'estimated from the data' if self.noise_estimated else 'given'}); "
                 f"weighted residual sd {self.residual_sd:.3g}",
                 f"  {'parameter':16s} {'estimate':>12s} {'std err':>10s} {'VIF':>8s}  "
                 f"{int(round(self.confidence * 100))} % interval"]
        for n, v in self.params.items():
            lo, hi = self.ci[n]
            flag = "" if self.identifiable[n] else "   NOT IDENTIFIABLE"
            lines.append(f"  {n:16s} {v:12.5g} {self.stderr[n]:10.3g} "
                         f"{self.variance_inflation[n]:8.3g}  [{lo:.5g}, {hi:.5g}] "
                         f"{units[n]}{flag}")
        lines.append(f"  condition number (relative sensitivities) {self.condition_number:.3g}; "
                     "weakest combination of relative changes: " + ", ".join(
                         f"{w:+.2f} {n}" for n, w in self.weakest_direction.items()))
        for tr in self.trials:
            xq = "" if tr.kind == "isometric" else \
                f", X rms {tr.rms_X * 1000:.3g} mm (R2 {tr.r2_X:.4f})"
            lines.append(f"  {tr.name:24s} {tr.kind:10s} F rms {tr.rms_F:.3g} N "
                         f"(R2 {tr.r2_F:.4f}){xq}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready summary (arrays of the courses not included)."""
        return {
            "params": dict(self.params), "stderr": dict(self.stderr),
            "ci": {n: list(v) for n, v in self.ci.items()}, "confidence": self.confidence,
            "correlation": self.correlation.tolist(), "covariance": self.covariance.tolist(),
            "condition_number": self.condition_number, "identifiable": dict(self.identifiable),
            "collinear_pairs": [list(p) for p in self.collinear_pairs],
            "weakest_direction": dict(self.weakest_direction),
            "variance_inflation": dict(self.variance_inflation), "notes": list(self.notes),
            "converged": self.converged, "message": self.message, "status": self.status,
            "evaluations": self.evaluations, "cost": self.cost,
            "residual_sd": self.residual_sd, "noise": list(self.noise),
            "noise_estimated": self.noise_estimated, "start": dict(self.start),
            "fixed": dict(self.fixed), "seconds": self.seconds,
            "trials": [{"name": t.name, "kind": t.kind, "load_mass": t.load_mass,
                        "inclination": t.inclination, "initial_activation": t.initial_activation,
                        "rms_F": t.rms_F, "rms_X": t.rms_X, "r2_F": t.r2_F, "r2_X": t.r2_X,
                        "nrmse_F": t.nrmse_F, "nrmse_X": t.nrmse_X, "X0": t.X0,
                        "samples": int(t.t.size)}
                       for t in self.trials],
        }


def _robust_noise(y: np.ndarray) -> float:
    """Noise sd from second differences: sd(d2 y) = sqrt(6) sd(y) for white noise; the
    median absolute deviation makes it robust to the signal's own curvature at a few places."""
    d2 = np.diff(y, 2)
    if d2.size == 0:
        return 0.0
    return float(np.median(np.abs(d2 - np.median(d2))) / 0.6744897501960817 / math.sqrt(6))


def _check_trials(trials, lo: float, hi: float) -> list[LegPressTrial]:
    if isinstance(trials, LegPressTrial):
        trials = [trials]
    try:
        trials = list(trials)
    except TypeError:
        raise InputError("trials must be a list of LegPressTrial") from None
    if not trials:
        raise InputError("no trials given: fit_legpress needs 1 to 8 LegPressTrial")
    if len(trials) > MAX_TRIALS:
        raise InputError(f"{len(trials)} trials given: at most {MAX_TRIALS} are fitted at once")
    out = []
    for i, tr in enumerate(trials):
        if not isinstance(tr, LegPressTrial):
            raise InputError(f"trials[{i}] is a {type(tr).__name__}, not a LegPressTrial")
        label = f"trial {i} ({tr.name!r})"
        if tr.kind not in KINDS:
            raise InputError(f"{label}: kind must be one of {', '.join(KINDS)}, got {tr.kind!r}")
        arrays = {}
        for key in ("t", "X", "F"):
            try:
                a = np.asarray(getattr(tr, key), dtype=float)
            except (TypeError, ValueError):
                raise InputError(f"{label}: {key} must be a 1-D array of numbers") from None
            if a.ndim != 1:
                raise InputError(f"{label}: {key} must be 1-D, got shape {a.shape}")
            if not np.isfinite(a).all():
                j = int(np.argmax(~np.isfinite(a)))
                raise InputError(f"{label}: {key}[{j}] = {a[j]} is not finite (NaN or inf)")
            arrays[key] = a
        t, X, F = arrays["t"], arrays["X"], arrays["F"]
        if not (t.size == X.size == F.size):
            raise InputError(f"{label}: t, X and F must have one length, got "
                             f"{t.size}, {X.size}, {F.size}")
        if t.size < MIN_SAMPLES:
            raise InputError(f"{label}: {t.size} samples; need at least {MIN_SAMPLES}")
        if not np.all(np.diff(t) > 0):
            raise InputError(f"{label}: t must increase strictly")
        if tr.kind == "concentric":
            _trial_arguments(tr.load_mass, tr.inclination, tr.kind)
        _check_range(f"{label}: X", X, lo, hi)
        if tr.kind == "isometric" and np.ptp(X) > ISOMETRIC_X_TOLERANCE:
            raise InputError(f"{label} is called isometric but X varies by {np.ptp(X):.3g} m "
                             f"(> {ISOMETRIC_X_TOLERANCE} m)")
        if tr.kind == "concentric" and not X[-1] > X[0]:
            raise InputError(f"{label} is concentric but X does not increase "
                             f"({X[0]:.4g} -> {X[-1]:.4g} m)")
        out.append(tr)
    return out


class _Problem:
    """Simulated force and position of all trials, and their Jacobian, as CasADi Functions of
    z = (theta, X0 of each concentric trial): theta the fitted parameters (physical units),
    the start positions nuisance parameters (X(0) is measured with the same noise as the
    rest of X, and an error in it would shift the whole simulated course)."""

    def __init__(self, trials: list[LegPressTrial], values: dict[str, float]):
        import casadi as ca
        self.names = fitted_names()
        self.values = values
        # The model is undefined beyond the straight leg, which a push simulated with poor
        # parameter values can reach within a trial's duration (then CVODES fails). The
        # kernels are therefore evaluated at min(X, X_cap), X_cap halfway between the largest
        # measured X and the straight leg: no simulation near the data is affected (the fit
        # reports it if its solution reaches X_cap), one far from it stays finite.
        X_top = max(float(np.max(tr.X)) for tr in trials)
        self.X_cap = X_top + 0.5 * (_range_of(values)[1] - X_top)
        n_start = sum(tr.kind == "concentric" for tr in trials)
        theta = ca.MX.sym("theta", len(self.names))
        starts = ca.MX.sym("X0", n_start)
        blocks, self.layout = [], []
        self.fiso_min = 0.0
        self.X0_measured = []
        hold = _meta()["sample"]["outputs"].index("holding_activation")
        for tr in trials:
            t = np.asarray(tr.t, float) - float(tr.t[0])
            X = np.asarray(tr.X, float)
            if tr.kind == "isometric":
                Xh = float(np.mean(X))
                p = self._params(theta, tr, 0.0)
                force = _function("force").map(t.size)
                F = force(ca.DM(np.vstack([np.full(t.size, Xh), np.zeros(t.size)])),
                          ca.DM(t[None, :]), ca.repmat(p, 1, t.size))
                blocks.append(F.T)
                self.layout.append(("isometric", t.size, Xh))
                continue
            X0_meas = float(X[0])
            vec = _vector(values, load_mass=tr.load_mass, inclination=tr.inclination,
                          initial_activation=0.0)
            # the least fiso that holds this load at X0 with A0 < 1 (A0 is 1/fiso)
            A0_ref = float(_sample(X0_meas, 0.0, 0.0, vec)["holding_activation"][0])
            self.fiso_min = max(self.fiso_min, A0_ref * values["fiso_e"])
            # A0(theta, X0) enters the integrator as a fifth parameter: the holding activation
            # is then computed once per trajectory, not at every right-hand-side evaluation
            sym = ca.MX.sym("th", len(self.names) + 1)
            x, s = ca.MX.sym("x", 2), ca.MX.sym("s")
            capped = ca.vertcat(ca.fmin(x[0], self.X_cap), x[1])
            ode = _function("dynamics")(capped, s, self._params(sym[:-1], tr, sym[-1]))
            integ = ca.integrator(f"kneestab_legpress_{len(blocks)}", "cvodes",
                                  {"x": x, "t": s, "p": sym, "ode": ode}, 0.0, t[1:],
                                  {**_TOLERANCES, **_QUIET, "max_num_steps": 200000,
                                   "fsens_err_con": True, "expand": True})
            x0 = ca.vertcat(starts[len(self.X0_measured)], 0.0)
            A0 = _function("sample")(x0, 0.0, self._params(theta, tr, 0.0))[hold]
            xs = integ(x0=x0, p=ca.vertcat(theta, A0))["xf"]
            states = ca.horzcat(x0, xs)
            capped = ca.vertcat(ca.fmin(states[0, :], self.X_cap), states[1, :])
            F = _function("force").map(t.size)(capped, ca.DM(t[None, :]),
                                               ca.repmat(self._params(theta, tr, A0), 1, t.size))
            blocks += [F.T, states[0, :].T]
            self.layout.append(("concentric", t.size, X0_meas))
            self.X0_measured.append(X0_meas)
        y = ca.vertcat(*blocks)
        z = ca.vertcat(theta, starts)
        self.model = ca.Function("kneestab_legpress_model", [z], [y])
        self.jacobian = ca.Function("kneestab_legpress_jacobian", [z],
                                    [y, ca.jacobian(y, z)])
        self.X0_measured = np.array(self.X0_measured)

    def _params(self, theta, tr, A0):
        import casadi as ca
        vec = _vector(self.values, load_mass=tr.load_mass if tr.kind == "concentric" else 1.0,
                      inclination=tr.inclination if tr.kind == "concentric" else 0.0,
                      initial_activation=0.0)
        parts = [ca.DM(v) for v in vec]
        names = _names()
        for k, n in enumerate(self.names):
            parts[names.index(n)] = theta[k]
        parts[names.index("initial_activation")] = A0
        return ca.vertcat(*parts)

    def simulate(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(self.model(z)).ravel()

    def simulate_with_jacobian(self, z: np.ndarray):
        y, J = self.jacobian(z)
        return np.asarray(y).ravel(), np.asarray(J)


#: the optimiser moves the start positions in these units (m): 1 mm, the scale of its steps
_START_UNIT = 1e-3


class _Transform:
    """Unconstrained optimisation variables u <-> z = (theta, start positions).

    fiso = fiso_min + exp(u), vmax = exp(u), pmax = fiso vmax / 4 / (1 + exp(-u)),
    S_act = exp(u), X0 = X0_measured + 1 mm * u. Parameters in ``held`` are not optimised
    (no information on them in the trials) and keep their start values."""

    def __init__(self, theta0: np.ndarray, fiso_min: float, X0_measured: np.ndarray,
                 free: np.ndarray):
        self.theta0, self.fiso_min, self.X0 = np.asarray(theta0, float), fiso_min, X0_measured
        self.free = free
        fiso, vmax, pmax, S = self.theta0
        q = 4 * pmax / (fiso * vmax)
        self.u_full0 = np.array([math.log(fiso - fiso_min), math.log(vmax),
                                 math.log(q / (1 - q)), math.log(S)])

    @property
    def u0(self) -> np.ndarray:
        return np.r_[self.u_full0[self.free], np.zeros(self.X0.size)]

    def _full(self, u):
        full = self.u_full0.copy()
        full[self.free] = u[:self.free.sum()]
        return full

    def theta(self, u) -> np.ndarray:
        held = ~self.free
        e = np.exp(self._full(u))
        fiso = self.theta0[0] if held[0] else self.fiso_min + e[0]
        vmax = self.theta0[1] if held[1] else e[1]
        pmax = self.theta0[2] if held[2] else fiso * vmax / 4 / (1 + 1 / e[2])
        S = self.theta0[3] if held[3] else e[3]
        return np.array([fiso, vmax, pmax, S])

    def z(self, u) -> np.ndarray:
        return np.r_[self.theta(u), self.X0 + _START_UNIT * u[self.free.sum():]]

    def jacobian(self, u) -> np.ndarray:
        """dz/du: (4 + starts) x (free + starts)."""
        full = self._full(u)
        fiso, vmax, _, S = self.theta(u)
        e0, sig = math.exp(full[0]), 1 / (1 + math.exp(-full[2]))
        D = np.zeros((4, 4))
        D[0, 0], D[1, 1], D[3, 3] = e0, vmax, S
        if self.free[2]:
            D[2, 0] = sig / 4 * vmax * e0
            D[2, 1] = sig / 4 * fiso * vmax
            D[2, 2] = fiso * vmax / 4 * sig * (1 - sig)
        D[~self.free, :] = 0.0
        n = self.X0.size
        out = np.zeros((4 + n, self.free.sum() + n))
        out[:4, :self.free.sum()] = D[:, self.free]
        out[4:, self.free.sum():] = _START_UNIT * np.eye(n)
        return out


def fit_legpress(trials: Sequence[LegPressTrial], *, start: Mapping | None = None,
                 fixed: Mapping | None = None, noise=None, max_iterations: int = 100,
                 confidence: float = CONFIDENCE, tolerance: float = 1e-10,
                 verbose: bool = False) -> LegPressFit:
    """Fit ``fiso_e, vmax_e, pmax_e, activation_rate`` to 1-8 leg-press trials at once.

    ``trials``: ``LegPressTrial`` (concentric pushes against one or several loads, each
    starting at rest at t[0], the onset of the push; isometric trials from rest at a fixed
    X). ``fixed``: the known subject parameters (hinge geometry ``lo, lu, ko, ku, r``, ``g``,
    ``force_length`` with the extensor's force-length parameters; defaults otherwise).
    ``start``: starting values of the fitted parameters (defaults: ``parameter_info()``).
    ``noise=(sd_F, sd_X)`` (N, m) sets the residual weights; by default they are estimated
    from the data (module doc). ``max_iterations`` bounds the residual evaluations of the
    optimiser (``scipy.optimize.least_squares`` ``max_nfev``). The start position X(0) of each
    concentric trial is estimated along (nuisance parameter, ``TrialFit.X0``).

    Returns a ``LegPressFit``; ``converged`` False (and a ``LegPressFitWarning``) when the
    optimiser stopped without meeting its tolerances; non-identifiable parameters are flagged
    (also with a warning). Without concentric trials vmax_e and pmax_e have no influence:
    they are held at their start values and flagged. Bad trials raise
    ``InputError``/``RangeError``, impossible parameters ``ParameterError``, a start that
    cannot be simulated ``IntegrationError``.
    """
    from scipy.optimize import least_squares
    from scipy.stats import t as student_t

    clock = _time.perf_counter()
    names = fitted_names()
    fixed = dict(fixed or {})
    for n in names:
        if n in fixed:
            raise ParameterError(f"{n} is fitted: give it in start=, not in fixed=")
    start = dict(start or {})
    for n in start:
        if n not in names:
            raise ParameterError(f"start: {n!r} is not a fitted parameter ({', '.join(names)})")
    values = _subject_values({**fixed, **start}, "start/fixed")
    if isinstance(max_iterations, bool) or not (
            isinstance(max_iterations, (int, np.integer)) and max_iterations >= 1):
        raise InputError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    confidence = finite("confidence", confidence, InputError)
    if not 0 < confidence < 1:
        raise InputError(f"confidence must be in (0, 1), got {confidence}")
    sd_given = _noise_pair(noise)
    if sd_given is not None and not all(x > 0 for x in sd_given):
        raise InputError("noise sds must be > 0 to be used as weights")
    lo, hi = _range_of(values)
    trials = _check_trials(trials, lo, hi)
    # Start values outside the model's domain are moved into it (and said so): a Hill curve
    # needs pmax < fiso vmax / 4, a concentric trial needs fiso to hold its load (A0 < 1).
    notes: list[str] = []
    limit = values["fiso_e"] * values["vmax_e"] / 4
    if not values["pmax_e"] < limit:
        notes.append(f"start pmax_e = {values['pmax_e']:.5g} W has no Hill curve with the "
                     f"start fiso_e, vmax_e (needs < {limit:.5g} W): started at "
                     f"{limit / 2:.5g} W = fiso_e vmax_e / 8 instead")
        values["pmax_e"] = limit / 2
    _check_constraints(_vector(values, load_mass=1.0, inclination=0.0, initial_activation=0.0))

    problem = _Problem(trials, values)
    if not values["fiso_e"] > 1.05 * problem.fiso_min:
        notes.append(f"start fiso_e = {values['fiso_e']:.5g} N cannot lift every load "
                     f"(needs > {problem.fiso_min:.5g} N): started at "
                     f"{2 * problem.fiso_min:.5g} N instead")
        values["fiso_e"] = 2 * problem.fiso_min
    theta0 = np.array([values[n] for n in names])
    free = np.ones(len(names), bool)
    if problem.X0_measured.size == 0:       # isometric only: V = 0, fH(0) = fiso
        free[[names.index("vmax_e"), names.index("pmax_e")]] = False
        notes.append("vmax_e and pmax_e: isometric trials carry no information on them "
                     "(V = 0); held at their start values, not estimated")

    # measured vector and weights
    measured, channel = [], []
    for tr, (kind, n, _) in zip(trials, problem.layout):
        measured.append(np.asarray(tr.F, float))
        channel.append(np.zeros(n, int))
        if kind == "concentric":
            measured.append(np.asarray(tr.X, float))
            channel.append(np.ones(n, int))
    measured, channel = np.concatenate(measured), np.concatenate(channel)
    sd = sd_given if sd_given is not None else _estimated_noise(trials)
    weights = 1.0 / np.where(channel == 0, sd[0], sd[1])

    tf = _Transform(theta0, problem.fiso_min, problem.X0_measured, free)
    cache: dict = {}

    def simulate(u):
        key = u.tobytes()
        if key not in cache:
            try:
                y = problem.simulate(tf.z(u))
            except RuntimeError:  # CVODES failed: non-finite residuals shrink the trust region
                y = np.full(measured.size, np.nan)
            cache.clear()
            cache[key] = y
        return cache[key]

    def residuals(u):
        return (simulate(u) - measured) * weights

    def jacobian(u):
        try:
            _, J = problem.simulate_with_jacobian(tf.z(u))
        except RuntimeError as exc:
            raise IntegrationError(f"the sensitivities could not be integrated at "
                                   f"{dict(zip(names, tf.theta(u)))}: "
                                   f"{str(exc).splitlines()[-1]}") from None
        return (J @ tf.jacobian(u)) * weights[:, None]

    if not np.isfinite(residuals(tf.u0)).all():
        raise IntegrationError("the model cannot be simulated at the start values "
                               f"{dict(zip(names, theta0))}; try other start values")
    try:
        sol = least_squares(residuals, tf.u0, jac=jacobian, method="trf", x_scale=1.0,
                            ftol=tolerance, xtol=tolerance, gtol=tolerance,
                            max_nfev=max_iterations, verbose=2 if verbose else 0)
        z = tf.z(sol.x)
        y, Jz = problem.simulate_with_jacobian(z)
    except (IntegrationError, RuntimeError) as exc:
        return _failed(values, theta0, names, str(exc).splitlines()[-1], clock, sd,
                       sd_given is None, confidence, measured)
    theta = z[:len(names)]
    r = (y - measured) * weights
    keep = np.r_[free, np.ones(z.size - len(names), bool)]
    Jw = Jz[:, keep] * weights[:, None]
    n_res = r.size
    dof = max(n_res - int(keep.sum()), 1)
    s2 = float(r @ r) / dof
    q = float(student_t.ppf(0.5 + confidence / 2, dof))
    free_names = [n for n, f in zip(names, free) if f]
    cov_f, cond, more, singular, weakest, vif_f = _covariance(Jw, z[keep], int(free.sum()),
                                                              s2, free_names)
    vif = {n: vif_f.get(n, math.inf) for n in names}
    notes += more
    cov = np.full((len(names), len(names)), math.nan)
    cov[np.ix_(free, free)] = cov_f
    se = np.sqrt(np.abs(np.diag(cov)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / se[:, None] / se[None, :]
    corr[~np.isfinite(corr)] = math.nan
    np.fill_diagonal(corr, 1.0)
    ci = {n: (float(theta[i] - q * se[i]), float(theta[i] + q * se[i]))
          for i, n in enumerate(names)}
    identifiable, pairs, more = _identifiability(theta, se, q, corr, vif, names,
                                                 singular + [n for n, f in zip(names, free)
                                                             if not f])
    notes += more
    converged = bool(sol.status > 0)
    message = sol.message
    trial_fits = _trial_fits(trials, problem, y, theta, z[len(names):], values)
    for tr in trial_fits:
        if tr.kind == "concentric" and tr.X_sim.max() >= problem.X_cap:
            converged = False
            notes.insert(0, f"{tr.name}: the simulated X reaches {problem.X_cap:.4g} m, far "
                            "beyond the data, towards the straight leg: not a solution")
        if tr.kind == "concentric" and tr.F_sim.min() < 0:
            notes.append(f"{tr.name}: the model force becomes negative (muscle shortening "
                         "faster than vmax_e: the sledge would leave the feet); cut the trial "
                         "where the force ends")
    if sol.status <= 0:
        notes.insert(0, f"the optimiser stopped after {sol.nfev} evaluations without "
                        f"converging ({sol.message}): the numbers are not a solution")
    fit = LegPressFit(
        params=MappingProxyType(dict(zip(names, map(float, theta)))),
        stderr=MappingProxyType(dict(zip(names, map(float, se)))),
        ci=MappingProxyType(ci), covariance=cov, correlation=corr, condition_number=cond,
        identifiable=MappingProxyType(identifiable), collinear_pairs=tuple(pairs),
        weakest_direction=MappingProxyType(weakest),
        variance_inflation=MappingProxyType(vif), notes=tuple(notes), converged=converged,
        message=message, status=int(sol.status),
        evaluations=int(sol.nfev), jacobian_evaluations=int(sol.njev or 0),
        cost=float(0.5 * r @ r), residual_sd=math.sqrt(s2), noise=tuple(map(float, sd)),
        noise_estimated=sd_given is None, start=MappingProxyType(dict(zip(names, theta0))),
        fixed=MappingProxyType({k: v for k, v in values.items()
                                if k not in names and k not in TRIAL_PARAMETERS}),
        trials=tuple(trial_fits), n_residuals=n_res, seconds=_time.perf_counter() - clock,
        confidence=confidence)
    if not converged:
        warnings.warn(f"leg-press fit did not converge: {message}", LegPressFitWarning,
                      stacklevel=2)
    elif fit.not_identifiable:
        warnings.warn(f"leg-press fit: not identifiable from these trials: "
                      f"{', '.join(fit.not_identifiable)} (see LegPressFit.notes)",
                      LegPressFitWarning, stacklevel=2)
    return fit


def _estimated_noise(trials) -> tuple[float, float]:
    """(sd_F, sd_X) from the data: second differences per trial, pooled per channel, floored
    at ``_NOISE_FLOOR`` of the channel's scale (peak |F|, largest X range)."""
    out = []
    for channel in ("F", "X"):
        parts = [np.asarray(getattr(tr, channel), float) for tr in trials
                 if channel == "F" or tr.kind == "concentric"]
        if not parts:
            out.append(math.nan)    # no position residuals (isometric trials only)
            continue
        sd = math.sqrt(float(np.mean([_robust_noise(a) ** 2 for a in parts])))
        scale = (float(max(np.max(np.abs(a)) for a in parts)) if channel == "F"
                 else float(max(np.ptp(a) for a in parts)))
        out.append(max(sd, _NOISE_FLOOR * scale, 1e-300))
    return out[0], out[1]


#: a Jacobian column (unit-scaled) below this fraction of the largest carries no information;
#: a singular value below this fraction of the largest is a direction without information
_NO_INFORMATION = 1e-8


def _covariance(Jw: np.ndarray, z: np.ndarray, n_par: int, s2: float, names: list[str]):
    """Covariance and collinearity diagnostics of the fitted parameters.

    ``Jw``: Jacobian of the weighted residuals with respect to z = (fitted parameters, start
    positions). The covariance s^2 (J^T J)^-1 of the fitted parameters is their block of the
    full inverse (the start positions are nuisance parameters), through the SVD of the Jacobian
    with columns scaled to unit length; a parameter with a component in a direction without
    information gets infinite variance.

    Collinearity, independent of the noise level: the fitted parameters' columns with respect
    to relative changes, the start positions' influence projected out, scaled to unit length:
    their condition number, the weakest direction (combination of relative changes that
    changes the fit least) and each parameter's variance inflation factor
    VIF = 1 / (1 - R^2), R^2 of its column regressed on the others' (1: independent;
    > ``COLLINEAR_VIF``: not separable from the others by these trials)."""
    scale = np.r_[z[:n_par], np.full(z.size - n_par, _START_UNIT)]
    Js = Jw * scale[None, :]
    norms = np.linalg.norm(Js, axis=0)
    notes, singular = [], []
    informative = norms > _NO_INFORMATION * norms.max()
    for i, n in enumerate(names):
        if not informative[i]:
            notes.append(f"{n}: these trials carry no information on it (zero sensitivity)")
            singular.append(n)
    safe = np.where(informative, norms, 1.0)
    Jn = Js / safe[None, :]
    _, sv, Vt = np.linalg.svd(Jn, full_matrices=False)
    keep = sv > _NO_INFORMATION * sv[0]
    cov_n = (Vt[keep].T / sv[keep] ** 2) @ Vt[keep]
    blind = (np.abs(Vt[~keep]).max(axis=0) > 1e-6) if (~keep).any() else \
        np.zeros(z.size, bool)
    blind |= ~informative
    cov_n[blind, :] = np.inf
    cov_n[:, blind] = np.inf
    for i, n in enumerate(names):
        if blind[i] and n not in singular:
            singular.append(n)
    if (~keep).any() and blind[:n_par].any():
        notes.append("the Jacobian is rank deficient: "
                     f"{', '.join(n for i, n in enumerate(names) if blind[i])} cannot be "
                     "determined (separately) from these trials")
    c = (scale / safe)[:n_par]
    with np.errstate(invalid="ignore"):
        cov = s2 * cov_n[:n_par, :n_par] * c[:, None] * c[None, :]

    theta_cols = Js[:, :n_par]
    if z.size > n_par:
        Q, _ = np.linalg.qr(Js[:, n_par:])
        theta_cols = theta_cols - Q @ (Q.T @ theta_cols)
    pnorm = np.linalg.norm(theta_cols, axis=0)
    ok = pnorm > _NO_INFORMATION * max(pnorm.max(), 1e-300)
    cols = theta_cols / np.where(ok, pnorm, 1.0)[None, :]
    _, sv_t, Vt_t = np.linalg.svd(cols, full_matrices=False)
    cond = float(sv_t[0] / sv_t[-1]) if sv_t[-1] > _NO_INFORMATION * sv_t[0] else math.inf
    with np.errstate(divide="ignore"):
        inv = np.where(sv_t > _NO_INFORMATION * sv_t[0], 1 / sv_t ** 2, np.inf)
    with np.errstate(invalid="ignore"):
        vif = np.nansum(np.where(Vt_t ** 2 > 0, Vt_t ** 2 * inv[:, None], 0.0), axis=0)
    vif[~ok] = np.inf
    weakest = Vt_t[-1] * np.sign(Vt_t[-1][np.argmax(np.abs(Vt_t[-1]))])
    return (cov, cond, notes, singular, {n: float(w) for n, w in zip(names, weakest)},
            {n: float(v) for n, v in zip(names, vif)})


def _identifiability(theta, se, q, corr, vif, names, singular):
    """Flags: no information at all, a sensitivity not separable from the others' (variance
    inflation above ``COLLINEAR_VIF``: noise-independent, a property of the trial design), or
    a ``confidence`` interval wider than ``WIDE_INTERVAL`` of the estimate (too noisy).
    ``pairs``: estimate correlations beyond ``COLLINEAR_CORRELATION``."""
    identifiable, pairs, notes = {}, [], []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            c = corr[i, j]
            if np.isfinite(c) and abs(c) > COLLINEAR_CORRELATION:
                pairs.append((names[i], names[j], float(c)))
    for i, n in enumerate(names):
        if n in singular:
            identifiable[n] = False
            continue
        rel = q * se[i] / abs(theta[i]) if np.isfinite(se[i]) else math.inf
        wide = not rel <= WIDE_INTERVAL
        collinear = not vif[n] <= COLLINEAR_VIF
        if collinear:
            others = [j for j in range(len(names)) if j != i and np.isfinite(corr[i, j])]
            partner = max(others, key=lambda j: abs(corr[i, j])) if others else None
            with_ = (f"; most correlated with {names[partner]} (r = {corr[i, partner]:+.4f})"
                     if partner is not None else "")
            notes.append(f"{n}: its sensitivity is {1 - 1 / vif[n]:.2%} explained by the other "
                         f"parameters' (variance inflation {vif[n]:.3g}){with_}: these trials "
                         "do not separate it")
        if wide:
            notes.append(f"{n}: the interval is ±{rel:.0%} of the estimate (not determined "
                         "by these trials)")
        identifiable[n] = not (wide or collinear)
    return identifiable, pairs, notes


def _trial_fits(trials, problem, y, theta, starts, values) -> list[TrialFit]:
    out, k, j = [], 0, 0
    names = fitted_names()
    subject = {**values, **dict(zip(names, theta))}
    for tr, (kind, n, X0) in zip(trials, problem.layout):
        F_sim = y[k:k + n]
        k += n
        F, X = np.asarray(tr.F, float), np.asarray(tr.X, float)
        if kind == "concentric":
            X_sim = y[k:k + n]
            k += n
            X0 = float(starts[j])
            j += 1
            vec = _vector(subject, load_mass=tr.load_mass, inclination=tr.inclination,
                          initial_activation=0.0)
            A0 = float(_sample(X0, 0.0, 0.0, vec)["holding_activation"][0])
        else:
            X_sim, A0 = np.full(n, X0), 0.0
        rF, rX = F_sim - F, X_sim - X

        def r2(res, data):
            tot = float(np.sum((data - data.mean()) ** 2))
            return 1 - float(res @ res) / tot if tot > 0 else math.nan

        rms = lambda res: float(np.sqrt(np.mean(res ** 2)))  # noqa: E731
        iso = kind == "isometric"
        out.append(TrialFit(
            name=tr.name, kind=kind, t=np.asarray(tr.t, float), F=F, X=X, F_sim=F_sim,
            X_sim=X_sim, load_mass=float(tr.load_mass), inclination=float(tr.inclination),
            initial_activation=A0, X0=X0, rms_F=rms(rF), rms_X=0.0 if iso else rms(rX),
            r2_F=r2(rF, F), r2_X=math.nan if iso else r2(rX, X),
            nrmse_F=rms(rF) / max(np.ptp(F), 1e-300),
            nrmse_X=math.nan if iso else rms(rX) / max(np.ptp(X), 1e-300)))
    return out


def _failed(values, theta0, names, message, clock, sd, estimated,
            confidence, measured) -> LegPressFit:
    nan = math.nan
    warnings.warn(f"leg-press fit failed: {message}", LegPressFitWarning, stacklevel=3)
    return LegPressFit(
        params=MappingProxyType({n: nan for n in names}),
        stderr=MappingProxyType({n: nan for n in names}),
        ci=MappingProxyType({n: (nan, nan) for n in names}),
        covariance=np.full((4, 4), nan), correlation=np.full((4, 4), nan),
        condition_number=nan, identifiable=MappingProxyType({n: False for n in names}),
        collinear_pairs=(), weakest_direction=MappingProxyType({}),
        variance_inflation=MappingProxyType({n: nan for n in names}), notes=(message,),
        converged=False, message=message, status=-1,
        evaluations=0, jacobian_evaluations=0, cost=nan, residual_sd=nan,
        noise=tuple(map(float, sd)), noise_estimated=estimated,
        start=MappingProxyType(dict(zip(names, theta0))),
        fixed=MappingProxyType({k: v for k, v in values.items()
                                if k not in names and k not in TRIAL_PARAMETERS}),
        trials=(), n_residuals=int(measured.size), seconds=_time.perf_counter() - clock,
        confidence=confidence)
