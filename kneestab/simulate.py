"""Forward simulation of Eq. 10 with given activation time courses (beyond the paper).

dX/dt = V, dV/dt = (Ge Ee fme - Gf Ef fmf + F_ext)/m - g, with Ee(t), Ef(t) interpolated by
cubic B-splines through samples on a time grid, periodically when the trajectory is a cycle.
The right-hand side is the variant's compiled ``<variant>_dynamics`` library (Eq. 10 with its
Jacobian and forward derivatives, loaded by ``casadi.external``); CVODES integrates it and its
sensitivities, whose derivative of the end state with respect to the start state over one
period is the monodromy matrix of the cycle. ``F_ext`` is an external vertical force on the
mass, zero except during an impulse perturbation.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import backend as _backend
from .errors import InputError, positive
from .floquet import FloquetResult, IntegrationError
from .trajectories import cycle_duration

_PAD = 3  # samples wrapped around each end of a periodic activation grid
#: CVODES tolerances: far below the spline's own error, so the kernel decides the result
_TOLERANCES = {"abstol": 1e-10, "reltol": 1e-10}
#: failures are reported as IntegrationError, not printed by SUNDIALS and CasADi
_QUIET = {"show_eval_warnings": False, "disable_internal_warnings": True}
#: a cycle's wrap-around step may be this many times its largest interior step
PERIODIC_JUMP = 3.0


@dataclass(frozen=True)
class Simulation:
    t: np.ndarray
    X: np.ndarray
    V: np.ndarray


def check_periodic(name: str, a: np.ndarray) -> None:
    """Samples of one cycle without its end point: the step from the last sample back to the
    first must look like the steps inside the cycle, or the data are not periodic."""
    steps = np.abs(np.diff(a))
    jump = abs(a[0] - a[-1])
    scale = max(float(steps.max(initial=0.0)), 1e-12 * max(1.0, float(np.abs(a).max())))
    if jump > PERIODIC_JUMP * scale:
        raise InputError(f"{name} is not periodic: it jumps by {jump:.3g} from its last sample "
                         f"back to its first, against at most {steps.max(initial=0):.3g} "
                         "between neighbours; pass one whole cycle without its end point, "
                         "or periodic=False")


class Activations:
    """Ee(t), Ef(t) through samples on a grid: cubic B-splines, repeated with the grid's
    period (``cycle_duration``) when ``periodic``."""

    def __init__(self, t, Ee, Ef, periodic: bool = True):
        arrays = {"t": t, "Ee": Ee, "Ef": Ef}
        try:
            t, Ee, Ef = (np.asarray(a, dtype=float) for a in arrays.values())
        except (TypeError, ValueError):
            raise InputError("t, Ee and Ef must be 1-D arrays of numbers") from None
        for name, a in zip(arrays, (t, Ee, Ef)):
            if a.ndim != 1 or a.size != t.size or not np.isfinite(a).all():
                raise InputError(f"{name} must be a finite 1-D array of the length of t")
        if t.size < 4 or not np.all(np.diff(t) > 0):
            raise InputError("t must increase strictly and have at least 4 samples")
        for name, a in (("Ee", Ee), ("Ef", Ef)):
            if a.min() < 0 or a.max() > 1:
                i = int(np.argmax((a < 0) | (a > 1)))
                raise InputError(f"{name}[{i}] = {a[i]:g} is outside [0, 1]")
        if periodic:
            check_periodic("Ee", Ee)
            check_periodic("Ef", Ef)
        self.t, self.Ee, self.Ef, self.periodic = t, Ee, Ef, periodic
        self.t0 = float(t[0])
        self.period = cycle_duration(t) if periodic else None

    @property
    def grid(self) -> np.ndarray:
        if not self.periodic:
            return self.t
        # wrap a few samples around both ends so the spline is periodic
        return np.r_[self.t[-_PAD:] - self.period, self.t, self.t[:_PAD] + self.period]

    def wrap(self, values):
        """Sample values on ``t`` -> values on ``grid`` (NumPy or CasADi column)."""
        if not self.periodic:
            return values
        if isinstance(values, np.ndarray):
            return np.r_[values[-_PAD:], values, values[:_PAD]]
        import casadi as ca
        n = values.numel()
        return ca.vertcat(values[n - _PAD:], values, values[:_PAD])

    def at(self, time, Ee=None, Ef=None):
        """(Ee, Ef) at CasADi time ``time``; ``Ee``/``Ef`` replace the sample values (CasADi
        symbols allowed: the splines are linear in them).

        Symbolic values go through numeric basis splines (one per sample) combined linearly:
        CasADi 3.8.2's B-spline with parametric values gives correct values but zero
        derivatives with respect to them."""
        import casadi as ca
        tau = self.t0 + ca.fmod(time - self.t0, self.period) if self.periodic else time
        out = []
        for name, given, values in (("Ee", Ee, self.Ee), ("Ef", Ef, self.Ef)):
            if given is None:
                out.append(ca.interpolant(name, "bspline", [self.grid], self.wrap(values))(tau))
            else:
                out.append(ca.dot(self._basis()(tau), ca.vec(given)))
        return out

    def _basis(self):
        """B-splines of the sample indicator vectors: spline(values) = basis . values."""
        import casadi as ca
        if not hasattr(self, "_basis_fn"):
            unit = self.wrap(np.eye(self.t.size))
            self._basis_fn = ca.interpolant("kneestab_activation_basis", "bspline",
                                            [self.grid], unit.ravel())
        return self._basis_fn


def equation_of_motion(model, x, time, activations: Activations, F_ext=0.0, *,
                       Ee=None, Ef=None, params=None, compiled: bool = True):
    """dx/dt of Eq. 10 as a CasADi expression.

    ``params`` (a CasADi column of the model's parameter vector) makes the parameters symbolic,
    for derivatives with respect to them; the derived quantities then come from the prepare
    kernel. ``compiled=False`` uses the ``.casadi`` form, which CasADi differentiates to any
    order (the compiled library carries the derivatives simulation and sensitivities need).
    """
    import casadi as ca
    name = model._meta["dynamics"]["function"]
    art = _backend.artefacts()
    if compiled and params is None:
        f = _backend.dynamics_for(model.variant)
    else:
        f = ca.Function.deserialize(art.bytes(f"{name}.casadi").decode())
    if params is None:
        p, d = model._vector, model._derived
    else:
        prep = model._meta["prepare"]
        prepare = ca.Function.deserialize(art.bytes(f"{prep['function']}.casadi").decode())
        p, d = params, prepare(params)[:len(prep["derived"])]
    Ee_t, Ef_t = activations.at(time, Ee, Ef)
    return f(x, ca.vertcat(Ee_t, Ef_t, F_ext), p, d)


class _Segments:
    """One CVODES integrator over a fixed relative grid, reused from any start time: the
    DAE's time is t_start + s with t_start a parameter, and F_ext the other parameter."""

    def __init__(self, model, activations: Activations, grid: np.ndarray):
        import casadi as ca
        x, s, par = ca.MX.sym("x", 2), ca.MX.sym("s"), ca.MX.sym("p", 2)
        ode = equation_of_motion(model, x, par[0] + s, activations, par[1])
        self.grid, self.range = grid, model.valid_range
        self.integrator = ca.integrator("kneestab_segment", "cvodes",
                                        {"x": x, "t": s, "p": par, "ode": ode}, 0.0, grid,
                                        {**_TOLERANCES, **_QUIET, "max_num_steps": 100000})

    def run(self, start: float, x0: np.ndarray, F_ext: float = 0.0) -> np.ndarray:
        """States (2, len(grid)) after start + grid; raises IntegrationError if CVODES fails
        or X leaves the knee's range (where the model is not defined)."""
        try:
            xf = self.integrator(x0=x0, p=[start, F_ext])["xf"].full()
        except RuntimeError as exc:
            raise IntegrationError(f"CVODES failed after t = {start:.4g} s "
                                   f"({_cvodes_status(exc)}; did X leave the knee's "
                                   "range?)") from None
        lo, hi = self.range
        outside = ~((xf[0] >= lo) & (xf[0] <= hi) & np.isfinite(xf).all(axis=0))
        if outside.any():
            i = int(np.argmax(outside))
            raise IntegrationError(f"X = {xf[0, i]:.4g} m left the knee's range [{lo:.4g}, "
                                   f"{hi:.4g}] m at t = {start + self.grid[i]:.4g} s")
        return xf


def _cvodes_status(exc: Exception) -> str:
    """CVODES's status name (e.g. CV_TOO_MUCH_WORK) from CasADi's error text."""
    import re
    found = re.findall(r'returned "(\w+)"', str(exc))
    return found[-1] if found else str(exc).strip().splitlines()[-1][-120:]


def _state(x0) -> np.ndarray:
    if np.iscomplexobj(x0):
        raise InputError(f"x0 must be two finite real numbers (X, V), got {x0!r}")
    try:
        x0 = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"x0 must be two finite numbers (X, V), got {x0!r}") from None
    if x0.shape != (2,) or not np.isfinite(x0).all():
        raise InputError(f"x0 must be two finite numbers (X, V), got {x0!r}")
    return x0


def simulate(model, t, Ee, Ef, x0, duration: float, *, periodic: bool = True,
             samples: int = 400, t0: float | None = None) -> Simulation:
    """Simulate Eq. 10 from ``x0 = (X, V)`` for ``duration`` seconds with the activations
    ``Ee``, ``Ef`` given on the grid ``t`` (periodic repetition when ``periodic``); returns
    ``samples`` + 1 states equally spaced in time, the first one ``x0``."""
    duration = positive("duration", duration)
    x0 = _state(x0)
    if int(samples) < 1:
        raise InputError(f"samples must be >= 1, got {samples}")
    act = Activations(t, Ee, Ef, periodic)
    start = act.t0 if t0 is None else float(t0)
    if not periodic and not (act.t[0] <= start and start + duration <= act.t[-1]):
        raise InputError(f"non-periodic activations are given for t in [{act.t[0]:g}, "
                         f"{act.t[-1]:g}] s; the simulation would run from {start:g} to "
                         f"{start + duration:g} s")
    grid = np.linspace(0, duration, int(samples) + 1)[1:]
    xf = _Segments(model, act, grid).run(start, x0)
    return Simulation(np.r_[start, start + grid], np.r_[x0[0], xf[0]], np.r_[x0[1], xf[1]])


@dataclass(frozen=True)
class CycleFloquet(FloquetResult):
    """Floquet multipliers of a simulated cycle: ``start`` is the state at t[0] on the
    periodic orbit (Newton from the given x0), ``offset`` = start - x0, ``closure`` =
    x(T) - x(0) on it (m, m/s), ``newton_steps`` taken."""
    closure: np.ndarray = field(default_factory=lambda: np.zeros(2))
    start: np.ndarray = field(default_factory=lambda: np.zeros(2))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    newton_steps: int = 0


class NoCycleError(InputError):
    """The activations give no periodic orbit near the trajectory: no Floquet verdict."""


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
    x0 = _state(x0)
    act = Activations(t, Ee, Ef, periodic=True)
    x, time = ca.MX.sym("x", 2), ca.MX.sym("t")
    dae = {"x": x, "t": time, "ode": equation_of_motion(model, x, time, act)}
    grid = act.t0 + act.period * np.arange(1, 65) / 64
    end = ca.integrator("kneestab_cycle", "cvodes", dae, act.t0, grid,
                        {**_TOLERANCES, **_QUIET, "max_num_steps": 100000, "fsens_err_con": True})
    jac = end.factory("monodromy", ["x0"], ["xf", "jac:xf:x0"])

    def once(start):
        try:
            out = jac(x0=start)
        except RuntimeError as exc:
            raise IntegrationError(f"integrating the sensitivities failed "
                                   f"({_cvodes_status(exc)}; did X leave the knee's "
                                   "range?)") from None
        path = out["xf"].full()
        phi = np.asarray(out["jac_xf_x0"].full(), dtype=float)[-2:, :]
        if not (np.isfinite(phi).all() and np.isfinite(path).all()):
            raise IntegrationError("the monodromy matrix is not finite")
        return path, phi

    start = x0 if guess is None or not orbit else _state(guess)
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
