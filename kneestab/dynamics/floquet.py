"""Floquet multipliers of a periodic linear system x' = A(t) x.

Negative real parts of the frozen-time eigenvalues at every instant do not make a periodic
time-varying system stable (Markus & Yamabe's example: eigenvalues (-1 +- i sqrt 7)/4 at every
t, yet solutions grow like e^{t/2}). The Floquet multipliers, eigenvalues of the monodromy
matrix Phi(T) (Phi' = A(t) Phi, Phi(0) = I over one period T), decide: the zero solution is
asymptotically stable iff all |mu| < 1.

``floquet_multipliers`` does this for any periodic A(t) given as a function (SciPy's DOP853
on the variational equation). ``cycle_floquet`` does it for the knee bend itself: the cycle
that periodic activations produce, simulated with CVODES on the compiled Eq. 10, whose
forward sensitivities over one period are the monodromy matrix; it first finds the periodic
orbit (Newton on x(T) = x(0)), because off a cycle the multipliers decide nothing.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneestab._protocol import Reported
from kneestab._validate import finite, positive, state
from kneestab.dynamics import cvodes
from kneestab.dynamics.activations import Activations
from kneestab.dynamics.simulate import equation_of_motion
from kneestab.errors import InputError, IntegrationError, NoCycleError


@dataclass(frozen=True, repr=False)
class FloquetResult(Reported):
    """Floquet multipliers of a periodic linear system: ``stable`` iff all |mu| < 1."""
    multipliers: np.ndarray     # complex, sorted by decreasing modulus
    monodromy: np.ndarray       # Phi(T)
    period: float

    def summary(self) -> dict:
        """Multipliers ([re, im], by decreasing modulus), spectral radius, verdict, period."""
        return {"stable": self.stable, "spectral_radius": self.spectral_radius,
                "period": float(self.period),
                "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers]}

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.multipliers).max())

    @property
    def stable(self) -> bool:
        """Asymptotically stable: every multiplier strictly inside the unit circle."""
        return self.spectral_radius < 1.0

    @property
    def exponents(self) -> np.ndarray:
        """Floquet exponents log(mu)/T (1/s); real parts are the mean growth rates."""
        return np.log(self.multipliers.astype(complex)) / self.period


#: evaluations of A(t) after which ``monodromy`` gives up (DOP853 takes 12 per step; a stiff
#: A, e.g. an eigenvalue of -1e6 over a period of 1 s, would otherwise run for minutes)
MAX_EVALUATIONS = 200_000


class _TooMuchWork(Exception):
    pass


def _matrix(A, t: float, n: int | None = None) -> np.ndarray:
    value = A(t)
    if np.iscomplexobj(value):
        raise InputError(f"A({t:g}) must be real, got complex values")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"A({t:g}) must be a square 2-D array of numbers, got "
                         f"{type(value).__name__}") from None
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise InputError(f"A({t:g}) must be a square 2-D array, got shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise InputError(f"A({t:g}) has shape {a.shape}, but A(t0) was {n}x{n}")
    if not np.isfinite(a).all():
        raise InputError(f"A({t:g}) is not finite")
    return a


def monodromy(A, period: float, *, t0: float = 0.0, rtol: float = 1e-10,
              atol: float = 1e-12) -> np.ndarray:
    """Phi(t0 + T) for Phi' = A(t) Phi, Phi(t0) = I, by SciPy's DOP853 (8th-order
    Runge-Kutta with error control)."""
    from scipy.integrate import solve_ivp

    period = positive("period", period)
    t0 = finite("t0", t0)
    n = _matrix(A, t0).shape[0]
    calls = [0]

    def rhs(t, y):
        calls[0] += 1
        if calls[0] > MAX_EVALUATIONS:
            raise _TooMuchWork
        return (_matrix(A, t, n) @ y.reshape(n, n)).ravel()

    try:
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported below
            sol = solve_ivp(rhs, (t0, t0 + period), np.eye(n).ravel(), method="DOP853",
                            rtol=rtol, atol=atol)
    except _TooMuchWork:
        raise IntegrationError(f"integrating the variational equation over one period took "
                               f"more than {MAX_EVALUATIONS} evaluations of A(t): the system is "
                               "too stiff (or the period too long) for DOP853") from None
    if sol.status != 0 or not np.isfinite(sol.y[:, -1]).all():
        raise IntegrationError(f"integrating the variational equation over one period failed: "
                               f"{sol.message}")
    return sol.y[:, -1].reshape(n, n)


def floquet_multipliers(A, period: float, *, t0: float = 0.0, rtol: float = 1e-10,
                        atol: float = 1e-12) -> FloquetResult:
    """Floquet multipliers of x' = A(t) x with A of period ``period`` (``A(t)`` returns an
    n x n array). Raises ``IntegrationError`` rather than return a verdict when the solver
    fails."""
    phi = monodromy(A, period, t0=t0, rtol=rtol, atol=atol)
    mu = np.linalg.eigvals(phi)
    return FloquetResult(mu[np.argsort(-np.abs(mu))], phi, positive("period", period))


@dataclass(frozen=True, repr=False)
class CycleFloquet(FloquetResult):
    """Floquet multipliers of a simulated cycle: ``start`` is the state at t[0] on the
    periodic orbit (Newton from the given x0), ``offset`` = start - x0, ``closure`` =
    x(T) - x(0) on it (m, m/s), ``newton_steps`` taken."""
    closure: np.ndarray = field(default_factory=lambda: np.zeros(2))
    start: np.ndarray = field(default_factory=lambda: np.zeros(2))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    newton_steps: int = 0

    def summary(self) -> dict:
        """The multipliers' summary with the orbit: its start, offset and closure."""
        return {**super().summary(), "start": self.start.tolist(),
                "offset": self.offset.tolist(), "closure": self.closure.tolist(),
                "newton_steps": self.newton_steps}


#: the periodic orbit closes to this fraction of the state's excursion over the cycle (the
#: end state carries ~1e-8 of integration noise)
ORBIT_TOLERANCE = 1e-6
#: ... and starts within this fraction of the excursion of the trajectory's first state;
#: farther off, the activations do not reproduce the trajectory
ORBIT_OFFSET = 0.01
NEWTON_STEPS = 12
#: without the orbit search (orbit=False) the motion must close to this fraction
CLOSURE_TOLERANCE = 0.05


def cycle_floquet(model, t, Ee, Ef, x0, *, orbit: bool = True, guess=None) -> CycleFloquet:
    """Floquet multipliers of the cycle that the periodic activations ``Ee``, ``Ef`` (on the
    grid ``t``) produce near the state ``x0`` at t[0].

    The monodromy matrix Phi = d x(T)/d x(0) comes from CVODES forward sensitivities. Its
    eigenvalues decide stability only on a periodic orbit, so the orbit is found first:
    Newton on x(T) = x(0) with the Jacobian Phi - I, started at ``x0``. ``NoCycleError``
    (an ``InputError``) if there is none nearby, or if it starts farther than
    ``ORBIT_OFFSET`` of the excursion from ``x0`` (the activations then do not reproduce
    the trajectory). ``guess``: where Newton starts instead of ``x0`` (e.g. an optimiser's
    orbit). ``orbit=False``: Phi of the motion from ``x0`` as given (for derivatives at fixed
    x0), which must close to ``CLOSURE_TOLERANCE``.
    ``IntegrationError`` if CVODES fails.
    """
    import casadi as ca
    x0 = state(x0)
    act = Activations(t, Ee, Ef, periodic=True)
    x, time = ca.MX.sym("x", 2), ca.MX.sym("t")
    dae = {"x": x, "t": time, "ode": equation_of_motion(model, x, time, act)}
    grid = act.t0 + act.period * np.arange(1, 65) / 64
    end = cvodes.integrator("kneestab_cycle", dae, act.t0, grid, fsens_err_con=True)
    jac = end.factory("monodromy", ["x0"], ["xf", "jac:xf:x0"])

    def once(start):
        try:
            out = jac(x0=start)
        except RuntimeError as exc:
            raise IntegrationError(f"integrating the sensitivities failed "
                                   f"({cvodes.status(exc)}; did X leave the knee's "
                                   "range?)") from None
        path = out["xf"].full()
        phi = np.asarray(out["jac_xf_x0"].full(), dtype=float)[-2:, :]
        if not (np.isfinite(phi).all() and np.isfinite(path).all()):
            raise IntegrationError("the monodromy matrix is not finite")
        return path, phi

    start = x0 if guess is None or not orbit else state(guess)
    path, phi = once(start)
    scale = np.maximum(np.ptp(np.c_[x0, path], axis=1), 1e-9)  # excursion of X and V
    steps = 0
    closure = path[:, -1] - start
    while orbit and np.any(np.abs(closure) > ORBIT_TOLERANCE * scale):
        if steps == NEWTON_STEPS:
            raise NoCycleError(
                f"no periodic orbit near x0: after {steps} Newton steps on x(T) = x(0) the "
                f"motion still misses its start by {closure[0]:.3g} m in X and "
                f"{closure[1]:.3g} m/s in V; without a cycle the multipliers decide nothing")
        try:
            start = start - np.linalg.solve(phi - np.eye(2), closure)
            path, phi = once(start)
        except (np.linalg.LinAlgError, IntegrationError) as exc:
            raise NoCycleError(f"no periodic orbit near x0: the Newton search for x(T) = x(0) "
                               f"failed after {steps} steps ({exc})") from None
        closure, steps = path[:, -1] - start, steps + 1
    offset = start - x0
    if orbit and np.any(np.abs(offset) > ORBIT_OFFSET * scale):
        raise NoCycleError(f"the periodic orbit of these activations starts at X = "
                           f"{start[0]:.5g} m, V = {start[1]:.4g} m/s, off the given start by "
                           f"{offset[0]:.3g} m and {offset[1]:.3g} m/s: they do not reproduce "
                           "the trajectory")
    if not orbit and np.any(np.abs(closure) > CLOSURE_TOLERANCE * scale):
        raise InputError(f"the motion from x0 does not return after one period (X misses by "
                         f"{closure[0]:.3g} m, V by {closure[1]:.3g} m/s): not a periodic "
                         "orbit, so no Floquet verdict; start on the cycle (x0 from the "
                         "trajectory) with activations that reproduce it")
    mu = np.linalg.eigvals(phi)
    return CycleFloquet(mu[np.argsort(-np.abs(mu))], phi, act.period, closure, start, offset,
                        steps)
