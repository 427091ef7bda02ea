"""Parameter sensitivities of the stability measures by CasADi's automatic differentiation
(beyond the paper). One concept, so one module (~530 lines): both measures share the symbolic
parameter vector, the derivative of a maximum and the checks against differences, and the
jump terms of the force-length corners exist only for the spectral radius's derivative.

Two measures, each differentiated with respect to any of the model's parameters:

``stability_sensitivities``: the largest real part of the frozen-time eigenvalues over the
    trajectory samples (Eq. 12), ``max_i Re lambda_1(t_i)``, for the minimal activations
    (Eq. 15-16 with ``stiffness_margin``: they depend on the parameters and are
    differentiated with them) or for prescribed activations ``Ee``, ``Ef`` (held fixed).
``floquet_sensitivities``: the spectral radius rho of the monodromy matrix of the motion
    from ``x0`` over one period with periodic activations (``kneestab.dynamics.cycle_floquet``);
    the activations and ``x0`` are held fixed.

Both differentiate the generated kernels themselves (their ``.casadi`` forms with the
parameters symbolic, through the prepare kernel's derived constants and the in-kernel Newton
inversion), not difference quotients; the tests check them against central differences.
``Sensitivity.relative`` gives elasticities, comparable across parameters of different units.

**The maximum over samples** is not smooth. Where one sample attains it, its derivative is
that sample's (Danskin's theorem), and only that sample is differentiated. The result names
the sample and its gap to the runner-up: the derivative predicts the maximum only for
parameter changes too small to let another sample overtake, and at a tie it does not exist
(``differentiable`` False). Neighbouring samples of one peak differ only by the sampling; a
*different* peak close to the maximum (``competitor``, ``competitor_gap``) is what makes the
maximum of the underlying continuous curve switch between parts of the cycle.

**The spectral radius** is differentiated through the eigen-decomposition of the monodromy
matrix Phi: for the multiplier mu of largest modulus with right and left eigenvectors v, w,
``d mu = w^H dPhi v / (w^H v)`` and ``d rho = Re(conj(mu) d mu) / |mu|``. A complex pair has
one modulus and either member gives the same d rho. A repeated leading multiplier, or two
real multipliers of equal modulus and opposite sign, leave rho without a derivative
(``differentiable`` False, gradient NaN).

dPhi/dp: the variational equations Phi' = A(t) Phi (A = d(Eq. 10)/dx) are integrated by
CVODES beside Eq. 10 with the parameters symbolic, and CasADi's adjoint sensitivities of
that integration give dPhi(T)/dp, 4 backward directions whatever the number of parameters
(3-8 s for MCR-bi). That alone is not the whole derivative: the force-length trapezoid
(Eq. 8) is only continuous at its corners, so A jumps wherever a muscle length crosses one,
and the crossing times move with the parameters. ``monodromy_jump_terms`` adds the term each
crossing contributes; without it dPhi/dp is off by 2-10 % on the default knee bend.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kneestab._files import jsonable
from kneestab._protocol import Reported
from kneestab.dynamics import Activations, cvodes, cycle_floquet, equation_of_motion
from kneestab.dynamics.corners import MUSCLES, force_length_corners, has_trapezoid
from kneestab.dynamics.cvodes import forward_jacobian
from kneestab.errors import InputError, IntegrationError, ParameterError
from kneestab.kernels import load_function

#: two samples closer than this, relative to the maximum, tie: no derivative of the maximum
TIE_TOLERANCE = 1e-12
#: leading multipliers closer than this (relative to rho) count as one repeated multiplier:
#: eigenvalues of a defective matrix are only computed to about sqrt(machine epsilon)
REPEATED_MULTIPLIER = 1e-6
#: multipliers whose moduli agree to this (relative) share the spectral radius
EQUAL_MODULUS = 1e-9


@dataclass(frozen=True, repr=False)
class Sensitivity(Reported):
    """A stability measure and its derivatives with respect to model parameters.

    ``gradient[p]`` = d value / d p in the units of the value per SI unit of ``p``;
    ``relative`` the dimensionless elasticities. ``differentiable`` False (with ``note``
    saying why) means the derivative does not exist there; the gradient is then NaN or, for
    a tie of samples, that of one of the tied samples.
    """
    measure: str
    value: float
    gradient: dict[str, float]
    parameters: dict[str, float]       # values of the differentiated parameters
    differentiable: bool = True
    note: str = ""

    @property
    def relative(self) -> dict[str, float]:
        """Elasticities ``p / |value| * d value / d p``: the relative change of the measure per
        relative change of the parameter, comparable across units. The ``|value|`` keeps the
        sign the direction of change (a negative max Re lambda that grows has a positive
        elasticity). NaN if the value is 0."""
        scale = abs(self.value)
        return {n: (self.parameters[n] * g / scale if scale > 0 else float("nan"))
                for n, g in self.gradient.items()}

    def ranked(self, n: int | None = None) -> list[tuple[str, float]]:
        """(parameter, elasticity), largest magnitude first; NaNs last."""
        rel = self.relative
        order = sorted(rel, key=lambda k: -abs(rel[k]) if math.isfinite(rel[k]) else math.inf)
        return [(k, rel[k]) for k in order[:n]]

    def summary(self, n: int = 6) -> dict:
        """The measure, its value, whether it is differentiable, the ``n`` largest
        elasticities."""
        return {"measure": self.measure, "value": self.value,
                "differentiable": self.differentiable, "note": self.note,
                "largest_elasticities": {k: e for k, e in self.ranked(n)}}

    def to_dict(self) -> dict:
        """The summary with every derivative and parameter value, JSON-ready."""
        return jsonable({**self.summary(), "gradient": self.gradient,
                         "parameters": self.parameters})

    def table(self, n: int | None = 10) -> str:
        """Plain-text table of the ``n`` largest elasticities with the absolute derivatives."""
        lines = [f"{self.measure} = {self.value:.6g}"
                 + ("" if self.differentiable else f"  (not differentiable: {self.note})"),
                 f"{'parameter':<24} {'value':>12} {'d/dp':>13} {'elasticity':>11}"]
        for name, rel in self.ranked(n):
            lines.append(f"{name:<24} {self.parameters[name]:>12.5g} "
                         f"{self.gradient[name]:>13.5g} {rel:>11.4g}")
        return "\n".join(lines)


@dataclass(frozen=True, repr=False)
class StabilitySensitivity(Sensitivity):
    """``max_i Re lambda_1(t_i)`` over the samples and its derivatives.

    ``argmax``: the maximising sample (``time`` its t if t was given, ``X`` its leg
    extension, ``eigenvalue`` its critical eigenvalue); ``runner_up``/``gap``: the next
    largest sample and ``value`` minus its value; ``competitor``/``competitor_gap``: the
    highest local maximum of the samples outside the argmax's own hill (None if there is
    none; without ``cyclic`` the first and last samples count as peaks when not below their
    one neighbour). ``prescribed``: Ee, Ef were given (else the minimal activations).
    """
    argmax: int = 0
    time: float | None = None
    X: float = float("nan")
    eigenvalue: complex = complex("nan")
    runner_up: int | None = None
    gap: float = float("inf")
    competitor: int | None = None
    competitor_gap: float = float("inf")
    prescribed: bool = False


@dataclass(frozen=True, repr=False)
class FloquetSensitivity(Sensitivity):
    """Spectral radius rho of the monodromy matrix and its derivatives.

    ``multipliers`` sorted by decreasing modulus, ``monodromy`` Phi (from ``cycle_floquet``),
    ``monodromy_gradient[p]`` = dPhi/dp (2x2), ``multiplier_gradient[p]`` = d mu_1/dp
    (complex) of the leading multiplier, ``period`` T (s), ``closure`` x(T) - x0,
    ``crossings`` (t, which corner) where a muscle length crosses a force-length corner.
    """
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(2, complex))
    monodromy: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    monodromy_gradient: dict = field(default_factory=dict)
    multiplier_gradient: dict = field(default_factory=dict)
    period: float = float("nan")
    closure: np.ndarray = field(default_factory=lambda: np.zeros(2))
    crossings: list = field(default_factory=list)


# --- helpers --------------------------------------------------------------------------------
def parameter_names(model, parameters=None) -> list[str]:
    """The parameters to differentiate: all of the model's (``None``), one name, or an
    iterable of names (duplicates dropped, order kept). Unknown names raise
    ``ParameterError`` naming them."""
    if parameters is None:
        return list(model.params)
    if isinstance(parameters, str):
        parameters = [parameters]
    try:
        names = list(dict.fromkeys(parameters))
    except TypeError:
        raise ParameterError(f"parameters must be a name or an iterable of names, got "
                             f"{parameters!r}") from None
    if not names:
        raise ParameterError("no parameters given to differentiate with respect to")
    for name in names:
        if not isinstance(name, str):
            raise ParameterError(f"parameter names must be strings, got {name!r}")
    # Model's own check: unknown names raise with the list of known ones; the known ones
    # are passed at their current (valid) values
    model.checked_parameters({n: model.params.get(n, 0.0) for n in names})
    return names


def _symbolic_parameters(model, names: list[str]):
    """(P, full, p0): P an MX column of the chosen parameters, full the model's whole
    parameter vector (metadata order) with those entries replaced by P and the rest
    constant, p0 the chosen parameters' values."""
    import casadi as ca
    order = list(model.params)
    P = ca.MX.sym("p", len(names))
    entries = [ca.MX(float(v)) for v in model.parameter_vector]
    for j, name in enumerate(names):
        entries[order.index(name)] = P[j]
    return P, ca.vertcat(*entries), np.array([model.params[n] for n in names], dtype=float)


def _derived(model, full):
    prep = model.metadata["prepare"]
    return load_function(prep["function"])(full)[:len(prep["derived"])]


def _neighbours(k: int, n: int, cyclic: bool) -> list[int]:
    out = []
    if k > 0 or cyclic:
        out.append((k - 1) % n)
    if k < n - 1 or cyclic:
        out.append((k + 1) % n)
    return [j for j in out if j != k]


def _competitor(values: np.ndarray, i: int, cyclic: bool) -> int | None:
    """The highest local maximum of the samples outside the hill around sample i (the
    samples reached from i by non-increasing steps), or None."""
    v = np.where(np.isfinite(values), values, -np.inf)
    n = v.size
    hill, stack = {i}, [i]
    while stack:                               # flood the hill downhill from the maximum
        k = stack.pop()
        for j in _neighbours(k, n, cyclic):
            if j not in hill and v[j] <= v[k]:
                hill.add(j)
                stack.append(j)
    peaks = [k for k in range(n) if k not in hill and np.isfinite(v[k])
             and all(v[k] >= v[j] for j in _neighbours(k, n, cyclic))]
    return max(peaks, key=lambda k: v[k]) if peaks else None


# --- max Re lambda --------------------------------------------------------------------------
def stability_sensitivities(model, X, V, FG, *, Ee=None, Ef=None, t=None, parameters=None,
                            cyclic: bool = False) -> StabilitySensitivity:
    """Derivatives of ``max_i Re lambda_1`` over the samples of a trajectory with respect to
    model parameters.

    ``X``, ``V``, ``FG`` (and ``Ee``, ``Ef``, ``t``) as for ``Model.evaluate``. Without
    ``Ee``/``Ef`` the minimal activations are used and differentiated along with the rest
    (through ``stiffness_margin`` too); with them the activations are held fixed.
    ``parameters``: names to differentiate with respect to (default all). ``cyclic``: the
    samples are one cycle without its end point (as ``knee_bend`` returns them), so the last
    and the first are neighbours when looking for a competing peak. Only the
    maximising sample is differentiated (Danskin; see the module docstring for when that is
    the derivative of the maximum).
    """
    import casadi as ca
    names = parameter_names(model, parameters)
    res = model.evaluate(X, V, FG, Ee=Ee, Ef=Ef, t=t)
    re = res.max_real_eig
    finite = np.isfinite(re)
    if not finite.any():
        raise InputError("no sample has eigenvalues: no activation reproduces FG anywhere on "
                         "the trajectory")
    masked = np.where(finite, re, -np.inf)
    order = np.argsort(-masked, kind="stable")
    i = int(order[0])
    value = float(re[i])
    scale = max(abs(value), 1e-300)
    runner = int(order[1]) if finite.sum() > 1 else None
    gap = value - float(re[runner]) if runner is not None else math.inf
    competitor = _competitor(re, i, cyclic)
    competitor_gap = value - float(re[competitor]) if competitor is not None else math.inf

    # the maximising sample through the sample kernel with symbolic parameters
    meta = model.metadata["sample"]
    P, full, p0 = _symbolic_parameters(model, names)
    prescribed = res.prescribed
    given = (float(res.Ee[i]), float(res.Ef[i]), 1.0) if prescribed else (0.0, 0.0, 0.0)
    inputs = ca.DM([float(res.X[i]), float(res.V[i]), float(res.FG[i]), *given])
    out = load_function(meta["function"])(inputs, full, _derived(model, full))
    y = out[meta["outputs"].index("eig1_re")]
    fn = ca.Function("kneestab_max_real_eig_sensitivity", [P], [y, forward_jacobian(y, P)])
    y_num, jac = fn(p0)
    grad = np.asarray(jac.full(), dtype=float).ravel()

    notes, differentiable = [], True
    if gap <= TIE_TOLERANCE * scale:
        differentiable = False
        notes.append(f"samples {i} and {runner} tie for the maximum: the derivative of the "
                     "maximum is not defined (the gradient is sample "
                     f"{i}'s; the other side's may differ)")
    a1, a2 = float(res.a1[i]), float(res.a2[i])
    disc = a1 * a1 / 4 + a2
    if abs(disc) <= 1e-9 * (a1 * a1 / 4 + abs(a2)):
        differentiable = False
        notes.append("the maximising sample has a (near) double eigenvalue: Re lambda_1 has "
                     "a square-root singularity there")
    if abs(float(y_num) - value) > 1e-8 * max(1.0, scale):
        notes.append(f"the .casadi kernel gives {float(y_num):.12g} at the maximising sample, "
                     f"the model's kernel {value:.12g}")
    return StabilitySensitivity(
        measure="max Re lambda (1/s)", value=value,
        gradient=dict(zip(names, grad.tolist())), parameters=dict(zip(names, p0.tolist())),
        differentiable=differentiable, note="; ".join(notes), argmax=i,
        time=None if res.t is None else float(res.t[i]), X=float(res.X[i]),
        eigenvalue=complex(res.eig[i, 0]), runner_up=runner, gap=gap, competitor=competitor,
        competitor_gap=competitor_gap, prescribed=prescribed)


# --- spectral radius of the monodromy matrix ------------------------------------------------
def spectral_radius_derivative(phi, dphi: dict) -> tuple[float, dict, dict, bool, str]:
    """rho of the real square matrix ``phi`` and d rho for each dPhi in ``dphi`` (name ->
    matrix), from the eigen-decomposition. Returns (rho, {name: d rho}, {name: d mu},
    differentiable, note); the derivatives are NaN where rho has none."""
    from scipy.linalg import eig
    phi = np.asarray(phi, dtype=float)
    mu, wl, vr = eig(phi, left=True, right=True)
    k = np.argsort(-np.abs(mu), kind="stable")
    mu, wl, vr = mu[k], wl[:, k], vr[:, k]
    rho = float(abs(mu[0]))
    scale = max(rho, 1e-300)
    note = ""
    if mu.size > 1:
        lead = mu[0]
        same_modulus = [j for j in range(1, mu.size)
                        if abs(abs(mu[j]) - rho) <= EQUAL_MODULUS * scale]
        if any(abs(mu[j] - lead) <= REPEATED_MULTIPLIER * scale for j in range(1, mu.size)):
            note = (f"the leading multiplier {lead:.6g} is (nearly) repeated: its derivative "
                    "is not defined")
        elif any(abs(mu[j] - np.conj(lead)) > EQUAL_MODULUS * scale for j in same_modulus):
            note = ("two multipliers of equal modulus that are not a complex-conjugate pair: "
                    "the spectral radius has a kink, no derivative")
    if rho == 0.0:
        note = "spectral radius 0: |mu| has no derivative there"
    if note:
        nan = float("nan")
        return rho, {n: nan for n in dphi}, {n: complex(nan, nan) for n in dphi}, False, note
    w, v = wl[:, 0], vr[:, 0]
    denom = np.vdot(w, v)                        # w^H v
    dmu = {n: complex(np.vdot(w, np.asarray(d, dtype=float) @ v) / denom)
           for n, d in dphi.items()}
    drho = {n: float((np.conj(mu[0]) * d).real / rho) for n, d in dmu.items()}
    return rho, drho, dmu, True, ""


#: samples per period of the nominal motion searched for corner crossings
CROSSING_SEARCH_SAMPLES = 2048


def _switching_functions(model, full):
    """g(x, p) = muscle length - corner for every corner of both trapezoids (MX, with the
    parameters symbolic): the surfaces on which the Jacobian of Eq. 10 is discontinuous."""
    import casadi as ca
    order = list(model.params)
    sym = {n: full[order.index(n)] for n in order}
    meta = model.metadata["sample"]
    x = ca.MX.sym("x", 2)
    out = load_function(meta["function"])(ca.vertcat(x[0], x[1], 0, 0, 0, 1), full,
                                             _derived(model, full))
    labels, g = [], []
    for s in MUSCLES:
        if not has_trapezoid(sym, s):
            continue
        length = out[meta["outputs"].index(f"lm{s}")]
        for label, corner in force_length_corners(s):
            labels.append(f"l_m{s} = {label}")
            g.append(length - corner(sym))
    return x, labels, ca.vertcat(*g)


def _crossings(model, act: Activations, x0, g_fn) -> list[tuple[float, int]]:
    """(time, index into g) of every sign change of g along the motion from x0 over one
    period, located on a cubic Hermite interpolant of a dense simulation (error in X about
    dt^4 max|d4X/dt4| / 384 < 1e-15 m). The muscle lengths depend on X only, so V is
    interpolated linearly. A dip across a corner shorter than the sampling is missed; it
    would contribute two nearly cancelling jump terms."""
    from scipy.interpolate import CubicHermiteSpline
    from scipy.optimize import brentq

    from kneestab.dynamics import simulate
    sim = simulate(model, act.t, act.Ee, act.Ef, x0, act.period,
                   samples=CROSSING_SEARCH_SAMPLES)
    g = np.asarray(g_fn(np.vstack([sim.X, sim.V])).full(), dtype=float)   # (n_g, samples)
    Xh = CubicHermiteSpline(sim.t, sim.X, sim.V)
    out = []
    for k in range(g.shape[0]):
        sign = np.sign(g[k])
        for i in np.flatnonzero(sign[:-1] * sign[1:] < 0):
            def gk(tau, k=k):
                state = np.array([Xh(tau), np.interp(tau, sim.t, sim.V)])
                return float(g_fn(state).full()[k, 0])
            out.append((brentq(gk, sim.t[i], sim.t[i + 1], xtol=1e-15), k))
        # a sample exactly on a corner, with its neighbours on opposite sides
        for i in np.flatnonzero(sign[1:-1] == 0) + 1:
            if sign[i - 1] * sign[i + 1] < 0:
                out.append((float(sim.t[i]), k))
    return sorted(out)


def floquet_sensitivities(model, t, Ee, Ef, x0, *, parameters=None) -> FloquetSensitivity:
    """Derivatives of the spectral radius rho of the monodromy matrix of the motion from
    ``x0`` over one period, activations ``Ee``, ``Ef`` on the grid ``t`` repeated
    periodically (as ``kneestab.dynamics.cycle_floquet``, whose checks apply: the motion must
    close after one period). Activations and ``x0`` are held fixed; ``parameters``: names
    (default all).

    dPhi/dp: adjoint sensitivities of the variational equations (``.casadi`` dynamics,
    parameters symbolic) plus one jump term per crossing of a force-length corner (module
    docstring, ``monodromy_jump_terms``); ``crossings`` lists them. ``value`` and
    ``multipliers`` are ``cycle_floquet(..., orbit=False)``'s: of the motion from the given
    x0 (pass a periodic orbit's start, ``cycle_floquet(...).start``). Raises
    ``IntegrationError`` if CVODES fails and ``InputError`` as ``cycle_floquet`` does.
    """
    import casadi as ca
    names = parameter_names(model, parameters)
    flo = cycle_floquet(model, t, Ee, Ef, x0, orbit=False)  # validates; Phi, mu at x0
    x0 = np.asarray(x0, dtype=float)
    act = Activations(t, Ee, Ef, periodic=True)
    P, full, p0 = _symbolic_parameters(model, names)
    k = len(names)
    x, time = ca.MX.sym("x", 2), ca.MX.sym("t")
    ode = equation_of_motion(model, x, time, act, params=full)

    gx, labels, g = _switching_functions(model, full)
    g_num = ca.Function("g", [gx], [ca.substitute(g, P, ca.DM(p0))]) if labels else None
    crossings = _crossings(model, act, x0, g_num) if labels else []
    t_end = act.t0 + act.period
    grid = [tc for tc, _ in crossings] + [t_end]

    # the variational equations Phi' = A Phi beside Eq. 10, the parameters symbolic
    z, rhs, A, _ = cvodes.variational_system(ode, x)
    variational = cvodes.integrator("kneestab_variational",
                                    {"x": z, "t": time, "p": P, "ode": rhs}, act.t0, grid,
                                    fsens_err_con=True)
    zf = variational(x0=np.r_[x0, cvodes.IDENTITY_2], p=P)["xf"]     # (6, crossings + 1)
    outputs = [zf]
    if crossings:   # d x(t_c)/dp by forward sensitivities, one direction per parameter
        plain = cvodes.integrator("kneestab_state", {"x": x, "t": time, "p": P, "ode": ode},
                                  act.t0, grid[:-1], fsens_err_con=True)
        outputs.append(forward_jacobian(ca.vec(plain(x0=x0, p=P)["xf"]), P))  # (2 n, k)
    end = zf[2:, -1]
    # reverse mode first: 4 backward directions whatever k. Should the adjoint meet a NaN
    # (see cvodes.forward_jacobian), forward mode: one direction per parameter, seconds each
    notes = []
    for mode, dphi in (("reverse", ca.jtimes(end, P, ca.DM.eye(4), True)),
                       ("forward", forward_jacobian(end, P).T)):
        fn = ca.Function("kneestab_monodromy_sensitivity", [P], outputs + [dphi])
        try:
            values = [np.asarray(v.full(), dtype=float) for v in fn(p0)]
        except RuntimeError as exc:
            raise IntegrationError("integrating the second-order sensitivities failed "
                                   f"({cvodes.status(exc)})") from None
        if np.isfinite(values[-1]).all():
            if mode == "forward":
                notes.append("the adjoint sensitivities were not finite; forward mode used")
            break
    dphi_num = values[-1].reshape(k, 4)
    dphi_mats = {n: dphi_num[j].reshape(2, 2, order="F") for j, n in enumerate(names)}
    if crossings:
        z = values[0]
        terms, note = monodromy_jump_terms(
            ca.Function("A", [x, time, P], [A, ode]),
            ca.Function("g", [gx, P], [g, forward_jacobian(g, gx), forward_jacobian(g, P)]),
            p0,
            z[2:, -1].reshape(2, 2, order="F"), crossings, z[:2, :-1].T,
            [z[2:, c].reshape(2, 2, order="F") for c in range(len(crossings))],
            values[1].reshape(len(crossings), 2, k))
        for j, n in enumerate(names):
            dphi_mats[n] = dphi_mats[n] + terms[j]
        if note:
            notes.append(note)
    if not all(np.isfinite(d).all() for d in dphi_mats.values()):
        raise IntegrationError("the derivative of the monodromy matrix is not finite")
    rho, drho, dmu, ok, note = spectral_radius_derivative(flo.monodromy, dphi_mats)
    if note:
        notes.insert(0, note)
    return FloquetSensitivity(
        measure="spectral radius rho", value=rho, gradient=drho,
        parameters=dict(zip(names, p0.tolist())), differentiable=ok, note="; ".join(notes),
        multipliers=flo.multipliers, monodromy=flo.monodromy, monodromy_gradient=dphi_mats,
        multiplier_gradient=dmu, period=flo.period, closure=flo.closure,
        crossings=[(float(tc), labels[i]) for tc, i in crossings])


def monodromy_jump_terms(A_fn, g_fn, p0, phi_T, crossings, states, phis, x_p):
    """The part of dPhi(T)/dp that the variational equations miss.

    The force-length trapezoid is only continuous at its corners, so the Jacobian A of Eq. 10
    jumps from A- to A+ where the motion crosses a surface g(x, p) = 0 at t_c. Phi itself is
    continuous there (the right-hand side is), but t_c moves with p, and differentiating
    Phi(T) = Phi(T, t_c) Phi(t_c) adds Phi(T, t_c) (A- - A+) Phi(t_c) dt_c/dp, with
    dt_c/dp = -(g_x x_p + g_p) / (g_x f) from g(x(t_c; p), p) = 0.

    ``A_fn(x, t, p)`` -> (A, f); ``g_fn(x, p)`` -> (g, g_x, g_p); per crossing c (time,
    index of g) in ``crossings``: ``states[c]`` = x(t_c), ``phis[c]`` = Phi(t_c) and
    ``x_p[c]`` = d x(t_c)/dp (2 x k). Returns ([k] 2x2 terms, note).
    A+- come from A on either side of the crossing, at t_c +- tau along the motion, with
    Richardson's extrapolation removing the smooth change of A.
    """
    k = np.shape(x_p)[2]
    terms = [np.zeros((2, 2)) for _ in range(k)]
    note = ""
    for c, (tc, i) in enumerate(crossings):
        xc, phi_c, xp_c = states[c], phis[c], x_p[c]
        _, f = (np.asarray(v.full(), dtype=float) for v in A_fn(xc, tc, p0))
        f = f.ravel()
        _, gx, gp = (np.asarray(v.full(), dtype=float) for v in g_fn(xc, p0))
        gx_i, gp_i = gx[i], gp[i]
        rate = float(gx_i @ f)                       # dg/dt along the motion
        if abs(rate) <= 1e-6 * np.linalg.norm(gx_i) * np.linalg.norm(f):
            note = (f"the motion touches a force-length corner almost tangentially at "
                    f"t = {tc:.6g} s: the derivative is ill-conditioned there")
        dtc = -(gx_i @ xp_c + gp_i) / rate           # (k,)

        def jump(tau, xc=xc, f=f, tc=tc):
            after = np.asarray(A_fn(xc + tau * f, tc + tau, p0)[0].full(), dtype=float)
            before = np.asarray(A_fn(xc - tau * f, tc - tau, p0)[0].full(), dtype=float)
            return after - before
        tau = 1e-7 * max(1.0, abs(tc))
        dA = 2 * jump(tau) - jump(2 * tau)           # A+ - A-
        # Phi(T, t_c) Phi(t_c) = Phi(T): Phi(T, t_c) = Phi(T) Phi(t_c)^-1
        core = phi_T @ np.linalg.solve(phi_c, -dA @ phi_c)
        for j in range(k):
            terms[j] = terms[j] + core * dtc[j]
    return terms, note


# --- finite-difference check ----------------------------------------------------------------
def central_difference(measure, model, name: str, rel_step: float = 1e-6) -> float:
    """(measure(p + h) - measure(p - h)) / 2h for the parameter ``name``, h = rel_step*|p|
    (rel_step itself if p = 0); ``measure`` maps a model to a number, e.g.
    ``lambda m: m.evaluate(X, V, FG).max_real_eig.max()``. For checking the AD gradients."""
    (name,) = parameter_names(model, [name])
    p = model.params[name]
    h = rel_step * abs(p) if p != 0 else rel_step
    up = measure(model.with_params(**{name: p + h}))
    down = measure(model.with_params(**{name: p - h}))
    return (float(up) - float(down)) / (2 * h)
