"""The leg-press fit: ``fit_legpress`` estimates ``fiso_e, vmax_e, pmax_e, activation_rate``
from 1-8 trials at once by weighted least squares on force and position.

``_Problem`` is the model of all trials as CasADi Functions of the fitted parameters and the
start positions (single shooting with CVODES, the exact Jacobian by forward sensitivities),
``_Transform`` the unconstrained parametrisation the optimiser works on; the statistics are in
``kneestab.legpress.identifiability``, the per-trial fit quality is ``_trial_fits``.
"""
from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Mapping, Sequence
from types import MappingProxyType

import numpy as np

from kneestab._progress import Steps, checked
from kneestab._validate import finite
from kneestab.data import KINDS, LegPressTrial
from kneestab.dynamics import cvodes
from kneestab.errors import InputError, IntegrationError, LegPressFitWarning, ParameterError
from kneestab.legpress.identifiability import (
    CONFIDENCE,
    covariance,
    estimated_noise,
    identifiability,
)
from kneestab.legpress.model import (
    MIN_SAMPLES,
    START_UNIT,
    TRIAL_PARAMETERS,
    check_constraints,
    check_range,
    fitted_names,
    function,
    metadata,
    newton_hint,
    noise_pair,
    parameter_names,
    parameter_vector,
    range_of,
    sample,
    subject_values,
    trial_arguments,
)
from kneestab.legpress.result import LegPressFit, TrialFit

#: at most this many trials are fitted at once (paper: up to eight)
MAX_TRIALS = 8
#: an isometric trial's X may vary by at most this much (m): it is held at its mean
ISOMETRIC_X_TOLERANCE = 0.01
#: a concentric trial's load_mass may differ from the load its force and leg extension imply
#: by at most this factor: far beyond the error of the massless-leg model, far below 9.81
#: (a load in N given as kg)
LOAD_TOLERANCE = 3.0


def implied_load(trial: LegPressTrial, g: float) -> float:
    """The load (kg) a concentric trial's force and leg extension imply: the sledge's motion
    from rest at t[0], ``m dV/dt = F - m g sin(incl)``, integrated twice to the end T,
    ``m (X(T) - X(0) + g sin(incl) T^2 / 2) = integral of (T - t) F dt``; no derivative of
    the measured X is needed."""
    t = np.asarray(trial.t, float) - float(trial.t[0])
    X, F = np.asarray(trial.X, float), np.asarray(trial.F, float)
    w = (t[-1] - t) * F
    moment = float(np.sum(np.diff(t) * (w[1:] + w[:-1]) / 2))
    return moment / (X[-1] - X[0] + g * math.sin(trial.inclination) * t[-1] ** 2 / 2)


def _check_load(trial: LegPressTrial, label: str, g: float) -> None:
    implied = implied_load(trial, g)
    ratio = trial.load_mass / implied if implied > 0 else math.inf
    if 1 / LOAD_TOLERANCE <= ratio <= LOAD_TOLERANCE:
        return
    hint = (newton_hint(trial.load_mass, g) if abs(math.log(ratio / g)) < math.log(2) else
            "check load_mass (kg), the force (N) and inclination_deg")
    raise InputError(f"{label}: load_mass = {trial.load_mass:g} kg does not fit its force "
                     f"and leg extension, which imply {implied:.3g} kg (the sledge moving "
                     f"from rest at t[0]); {hint}")


def _check_trials(trials, lo: float, hi: float, g: float) -> list[LegPressTrial]:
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
        where = f", {tr.source.path}" if tr.source is not None else ""
        label = f"trial {i} ({tr.name!r}{where})"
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
            trial_arguments(tr.load_mass, tr.inclination, tr.kind)
        check_range(f"{label}: X", X, lo, hi)
        if tr.kind == "isometric" and np.ptp(X) > ISOMETRIC_X_TOLERANCE:
            raise InputError(f"{label} is called isometric but X varies by {np.ptp(X):.3g} m "
                             f"(> {ISOMETRIC_X_TOLERANCE} m)")
        if tr.kind == "concentric" and not X[-1] > X[0]:
            raise InputError(f"{label} is concentric but X does not increase "
                             f"({X[0]:.4g} -> {X[-1]:.4g} m)")
        if tr.kind == "concentric":
            _check_load(tr, label, g)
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
        self.X_cap = X_top + 0.5 * (range_of(values)[1] - X_top)
        n_start = sum(tr.kind == "concentric" for tr in trials)
        theta = ca.MX.sym("theta", len(self.names))
        starts = ca.MX.sym("X0", n_start)
        blocks, self.layout = [], []
        self.fiso_min = 0.0
        self.X0_measured = []
        hold = metadata()["sample"]["outputs"].index("holding_activation")
        for tr in trials:
            t = np.asarray(tr.t, float) - float(tr.t[0])
            X = np.asarray(tr.X, float)
            if tr.kind == "isometric":
                Xh = float(np.mean(X))
                p = self._params(theta, tr, 0.0)
                force = function("force").map(t.size)
                F = force(ca.DM(np.vstack([np.full(t.size, Xh), np.zeros(t.size)])),
                          ca.DM(t[None, :]), ca.repmat(p, 1, t.size))
                blocks.append(F.T)
                self.layout.append(("isometric", t.size, Xh))
                continue
            X0_meas = float(X[0])
            vec = parameter_vector(values, load_mass=tr.load_mass, inclination=tr.inclination,
                                   initial_activation=0.0)
            # the least fiso that holds this load at X0 with A0 < 1 (A0 is 1/fiso)
            A0_ref = float(sample(X0_meas, 0.0, 0.0, vec)["holding_activation"][0])
            self.fiso_min = max(self.fiso_min, A0_ref * values["fiso_e"])
            # A0(theta, X0) enters the integrator as a fifth parameter: the holding activation
            # is then computed once per trajectory, not at every right-hand-side evaluation
            sym = ca.MX.sym("th", len(self.names) + 1)
            x, s = ca.MX.sym("x", 2), ca.MX.sym("s")
            capped = ca.vertcat(ca.fmin(x[0], self.X_cap), x[1])
            ode = function("dynamics")(capped, s, self._params(sym[:-1], tr, sym[-1]))
            integ = cvodes.integrator(f"kneestab_legpress_{len(blocks)}",
                                      {"x": x, "t": s, "p": sym, "ode": ode}, 0.0, t[1:],
                                      max_num_steps=200000, fsens_err_con=True, expand=True)
            x0 = ca.vertcat(starts[len(self.X0_measured)], 0.0)
            A0 = function("sample")(x0, 0.0, self._params(theta, tr, 0.0))[hold]
            xs = integ(x0=x0, p=ca.vertcat(theta, A0))["xf"]
            states = ca.horzcat(x0, xs)
            capped = ca.vertcat(ca.fmin(states[0, :], self.X_cap), states[1, :])
            F = function("force").map(t.size)(capped, ca.DM(t[None, :]),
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
        vec = parameter_vector(self.values,
                               load_mass=tr.load_mass if tr.kind == "concentric" else 1.0,
                               inclination=tr.inclination if tr.kind == "concentric" else 0.0,
                               initial_activation=0.0)
        parts = [ca.DM(v) for v in vec]
        names = parameter_names()
        for k, n in enumerate(self.names):
            parts[names.index(n)] = theta[k]
        parts[names.index("initial_activation")] = A0
        return ca.vertcat(*parts)

    def simulate(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(self.model(z)).ravel()

    def simulate_with_jacobian(self, z: np.ndarray):
        y, J = self.jacobian(z)
        return np.asarray(y).ravel(), np.asarray(J)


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
        return np.r_[self.theta(u), self.X0 + START_UNIT * u[self.free.sum():]]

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
        out[4:, self.free.sum():] = START_UNIT * np.eye(n)
        return out


def fit_legpress(trials: Sequence[LegPressTrial], *, start: Mapping | None = None,
                 fixed: Mapping | None = None, noise=None, max_iterations: int = 100,
                 confidence: float = CONFIDENCE, tolerance: float = 1e-10,
                 verbose: bool = False, progress=None) -> LegPressFit:
    """Fit ``fiso_e, vmax_e, pmax_e, activation_rate`` to 1-8 leg-press trials at once.

    ``trials``: ``LegPressTrial`` (concentric pushes against one or several loads, each
    starting at rest at t[0], the onset of the push; isometric trials from rest at a fixed
    X). ``fixed``: the known subject parameters (hinge geometry ``lo, lu, ko, ku, r``, ``g``,
    ``force_length`` with the extensor's force-length parameters; defaults otherwise).
    ``start``: starting values of the fitted parameters (defaults: ``parameter_info()``).
    ``noise=(sd_F, sd_X)`` (N, m) sets the residual weights; by default they are estimated
    from the data (``kneestab.legpress`` doc). ``max_iterations`` bounds the residual
    evaluations of the optimiser (``scipy.optimize.least_squares`` ``max_nfev``). The start
    position X(0) of each concentric trial is estimated along (nuisance parameter,
    ``TrialFit.X0``).

    Returns a ``LegPressFit``; ``converged`` False (and a ``LegPressFitWarning``) when the
    optimiser stopped without meeting its tolerances; non-identifiable parameters are flagged
    (also with a warning). Without concentric trials vmax_e and pmax_e have no influence:
    they are held at their start values and flagged (``LegPressFit.held``). Bad trials raise
    ``InputError``/``RangeError`` (a concentric trial's load_mass more than
    ``LOAD_TOLERANCE`` off the load its force and leg extension imply, e.g. a load in N, among
    them), impossible parameters ``ParameterError``, a start that cannot be simulated
    ``IntegrationError``. ``progress(done, total, message)`` hears of the fit's start, of
    each iteration (a Jacobian, as a detail: their number is not known up front) and of its
    end.
    """
    from scipy.optimize import least_squares
    from scipy.stats import t as student_t

    plan = Steps(checked(progress), [("fit", 1)])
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
    values = subject_values({**fixed, **start}, "start/fixed")
    if isinstance(max_iterations, bool) or not (
            isinstance(max_iterations, (int, np.integer)) and max_iterations >= 1):
        raise InputError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    confidence = finite("confidence", confidence, InputError)
    if not 0 < confidence < 1:
        raise InputError(f"confidence must be in (0, 1), got {confidence}")
    sd_given = noise_pair(noise)
    if sd_given is not None and not all(x > 0 for x in sd_given):
        raise InputError("noise sds must be > 0 to be used as weights")
    lo, hi = range_of(values)
    trials = _check_trials(trials, lo, hi, values["g"])
    # Start values outside the model's domain are moved into it (and said so): a Hill curve
    # needs pmax < fiso vmax / 4, a concentric trial needs fiso to hold its load (A0 < 1).
    notes: list[str] = []
    limit = values["fiso_e"] * values["vmax_e"] / 4
    if not values["pmax_e"] < limit:
        notes.append(f"start pmax_e = {values['pmax_e']:.5g} W has no Hill curve with the "
                     f"start fiso_e, vmax_e (needs < {limit:.5g} W): started at "
                     f"{limit / 2:.5g} W = fiso_e vmax_e / 8 instead")
        values["pmax_e"] = limit / 2
    check_constraints(parameter_vector(values, load_mass=1.0, inclination=0.0,
                                       initial_activation=0.0))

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
    sd = sd_given if sd_given is not None else estimated_noise(trials)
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

    iteration = plan.start("fit", f"leg-press fit of {len(trials)} trial(s)", advance=False)
    jacobians = [0]

    def jacobian(u):
        jacobians[0] += 1
        if iteration is not None:
            iteration(jacobians[0], max_iterations, f"iteration {jacobians[0]}")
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
        plan.finish("leg-press fit failed")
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
    cov_f, cond, more, singular, weakest, vif_f = covariance(Jw, z[keep], int(free.sum()),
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
    identifiable, pairs, more = identifiability(theta, se, q, corr, vif, names,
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
        confidence=confidence, held=tuple(n for n, f in zip(names, free) if not f))
    if not converged:
        warnings.warn(f"leg-press fit did not converge: {message}", LegPressFitWarning,
                      stacklevel=2)
    elif fit.not_identifiable:
        warnings.warn(f"leg-press fit: not identifiable from these trials: "
                      f"{', '.join(fit.not_identifiable)} (see LegPressFit.notes)",
                      LegPressFitWarning, stacklevel=2)
    plan.finish("leg-press fit done")
    return fit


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
            vec = parameter_vector(subject, load_mass=tr.load_mass, inclination=tr.inclination,
                                   initial_activation=0.0)
            A0 = float(sample(X0, 0.0, 0.0, vec)["holding_activation"][0])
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
