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

from dataclasses import dataclass

import numpy as np

from kneestab._protocol import Reported
from kneestab._validate import positive, state
from kneestab.dynamics import cvodes
from kneestab.dynamics.activations import Activations
from kneestab.errors import InputError, IntegrationError
from kneestab.kernels import dynamics_for, load_function


@dataclass(frozen=True, repr=False)
class Simulation(Reported):
    """A simulated motion: states (X, V) at the times t."""
    t: np.ndarray
    X: np.ndarray
    V: np.ndarray

    def summary(self) -> dict:
        """States, time span and the ranges of X and V."""
        return {"states": int(self.t.size), "t_start": float(self.t[0]),
                "t_end": float(self.t[-1]), "X_range": [float(self.X.min()), float(self.X.max())],
                "V_range": [float(self.V.min()), float(self.V.max())]}


def equation_of_motion(model, x, time, activations: Activations, F_ext=0.0, *,
                       Ee=None, Ef=None, params=None, compiled: bool = True):
    """dx/dt of Eq. 10 as a CasADi expression.

    ``params`` (a CasADi column of the model's parameter vector) makes the parameters symbolic,
    for derivatives with respect to them; the derived quantities then come from the prepare
    kernel. ``compiled=False`` uses the ``.casadi`` form, which CasADi differentiates to any
    order (the compiled library carries the derivatives simulation and sensitivities need).
    """
    import casadi as ca
    if compiled and params is None:
        f = dynamics_for(model.variant)
    else:
        f = load_function(model.metadata["dynamics"]["function"])
    if params is None:
        p, d = model.parameter_vector, model.derived_values
    else:
        prep = model.metadata["prepare"]
        p, d = params, load_function(prep["function"])(params)[:len(prep["derived"])]
    Ee_t, Ef_t = activations.at(time, Ee, Ef)
    given = {"Ee": Ee_t, "Ef": Ef_t, "F_ext": F_ext}
    inputs = ca.vertcat(*[given[n] for n in model.metadata["dynamics"]["inputs"]])
    return f(x, inputs, p, d)


class Segments:
    """One CVODES integrator over a fixed relative grid, reused from any start time: the
    DAE's time is t_start + s with t_start a parameter, and F_ext the other parameter."""

    def __init__(self, model, activations: Activations, grid: np.ndarray):
        import casadi as ca
        x, s, par = ca.MX.sym("x", 2), ca.MX.sym("s"), ca.MX.sym("p", 2)
        ode = equation_of_motion(model, x, par[0] + s, activations, par[1])
        self.grid, self.range = grid, model.valid_range
        self.integrator = cvodes.integrator("kneestab_segment",
                                            {"x": x, "t": s, "p": par, "ode": ode}, 0.0, grid)

    def run(self, start: float, x0: np.ndarray, F_ext: float = 0.0) -> np.ndarray:
        """States (2, len(grid)) after start + grid; raises IntegrationError if CVODES fails
        or X leaves the knee's range (where the model is not defined)."""
        try:
            xf = self.integrator(x0=x0, p=[start, F_ext])["xf"].full()
        except RuntimeError as exc:
            raise IntegrationError(f"CVODES failed after t = {start:.4g} s "
                                   f"({cvodes.status(exc)}; did X leave the knee's "
                                   "range?)") from None
        lo, hi = self.range
        outside = ~((xf[0] >= lo) & (xf[0] <= hi) & np.isfinite(xf).all(axis=0))
        if outside.any():
            i = int(np.argmax(outside))
            raise IntegrationError(f"X = {xf[0, i]:.4g} m left the knee's range [{lo:.4g}, "
                                   f"{hi:.4g}] m at t = {start + self.grid[i]:.4g} s")
        return xf


def simulate(model, t, Ee, Ef, x0, duration: float, *, periodic: bool = True,
             samples: int = 400, t0: float | None = None) -> Simulation:
    """Simulate Eq. 10 from ``x0 = (X, V)`` for ``duration`` seconds with the activations
    ``Ee``, ``Ef`` given on the grid ``t`` (periodic repetition when ``periodic``); returns
    ``samples`` + 1 states equally spaced in time, the first one ``x0``."""
    duration = positive("duration", duration)
    x0 = state(x0)
    if int(samples) < 1:
        raise InputError(f"samples must be >= 1, got {samples}")
    act = Activations(t, Ee, Ef, periodic)
    start = act.t0 if t0 is None else float(t0)
    if not periodic and not (act.t[0] <= start and start + duration <= act.t[-1]):
        raise InputError(f"non-periodic activations are given for t in [{act.t[0]:g}, "
                         f"{act.t[-1]:g}] s; the simulation would run from {start:g} to "
                         f"{start + duration:g} s")
    grid = np.linspace(0, duration, int(samples) + 1)[1:]
    xf = Segments(model, act, grid).run(start, x0)
    return Simulation(np.r_[start, start + grid], np.r_[x0[0], xf[0]], np.r_[x0[1], xf[1]])
