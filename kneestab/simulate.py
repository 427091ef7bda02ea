"""Forward simulation of Eq. 10 with given activation time courses (beyond the paper).

dX/dt = V, dV/dt = (Ge Ee fme - Gf Ef fmf)/m - g, with Ee(t), Ef(t) interpolated by cubic
B-splines through samples on a time grid, periodically when the trajectory is a cycle. The
right-hand side is the variant's own sample kernel (its CasADi form, so CasADi's automatic
differentiation gives the Jacobian); CVODES integrates it and its sensitivities, whose
derivative of the end state with respect to the start state over one period is the
monodromy matrix of the cycle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import backend as _backend
from .errors import InputError
from .floquet import FloquetResult, IntegrationError
from .trajectories import cycle_duration

_PAD = 3  # samples wrapped around each end of a periodic activation grid


@dataclass(frozen=True)
class Simulation:
    t: np.ndarray
    X: np.ndarray
    V: np.ndarray


class _Dynamics:
    """The CasADi ODE of one model with interpolated activations."""

    def __init__(self, model, t, Ee, Ef, periodic: bool):
        import casadi as ca

        arrays = {"t": t, "Ee": Ee, "Ef": Ef}
        t, Ee, Ef = (np.asarray(a, dtype=float) for a in arrays.values())
        for name, a in zip(arrays, (t, Ee, Ef)):
            if a.ndim != 1 or a.size != t.size or not np.isfinite(a).all():
                raise InputError(f"{name} must be a finite 1-D array of the length of t")
        if t.size < 4 or not np.all(np.diff(t) > 0):
            raise InputError("t must increase strictly and have at least 4 samples")
        for name, a in (("Ee", Ee), ("Ef", Ef)):
            if a.min() < 0 or a.max() > 1:
                i = int(np.argmax((a < 0) | (a > 1)))
                raise InputError(f"{name}[{i}] = {a[i]:g} is outside [0, 1]")
        self.period = cycle_duration(t) if periodic else None
        if periodic:  # wrap a few samples around both ends so the spline is periodic
            grid = np.r_[t[-_PAD:] - self.period, t, t[:_PAD] + self.period]
            Ee, Ef = (np.r_[a[-_PAD:], a, a[:_PAD]] for a in (Ee, Ef))
        else:
            grid = t
        self.t0 = float(t[0])
        sample = ca.Function.deserialize(
            _backend.artefacts().bytes(f"{model.variant}_sample.casadi").decode())
        outputs = model._meta["sample"]["outputs"]
        x, time = ca.MX.sym("x", 2), ca.MX.sym("t")
        tau = self.t0 + ca.fmod(time - self.t0, self.period) if periodic else time
        Ee_t = ca.interpolant("Ee", "bspline", [grid], Ee)(tau)
        Ef_t = ca.interpolant("Ef", "bspline", [grid], Ef)(tau)
        out = sample(ca.vertcat(x[0], x[1], 0, Ee_t, Ef_t, 1), model._vector, model._derived)
        p = model.params
        self.dae = {"x": x, "t": time,
                    "ode": ca.vertcat(x[1], out[outputs.index("FG_model")] / p["m"] - p["g"])}
        self.model = model

    def integrator(self, t0: float, t_out: np.ndarray):
        import casadi as ca
        return ca.integrator("kneestab_sim", "cvodes", self.dae, float(t0), t_out,
                             {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 100000,
                              "fsens_err_con": True})


def simulate(model, t, Ee, Ef, x0, duration: float, *, periodic: bool = True,
             samples: int = 400, t0: float | None = None) -> Simulation:
    """Simulate Eq. 10 from ``x0 = (X, V)`` for ``duration`` seconds with the activations
    ``Ee``, ``Ef`` given on the grid ``t`` (periodic repetition when ``periodic``)."""
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be finite and > 0, got {duration}")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2,) or not np.isfinite(x0).all():
        raise InputError(f"x0 must be two finite numbers (X, V), got {x0!r}")
    dyn = _Dynamics(model, t, Ee, Ef, periodic)
    start = dyn.t0 if t0 is None else float(t0)
    t_out = start + np.linspace(0, duration, samples + 1)[1:]
    try:
        xf = dyn.integrator(start, t_out)(x0=x0)["xf"].full()
    except RuntimeError as exc:
        raise IntegrationError(f"the simulation failed (did X leave the knee's range "
                               f"{model.valid_range}?): {str(exc).splitlines()[-1]}") from None
    if not np.isfinite(xf).all():
        raise IntegrationError("the simulation produced non-finite states")
    return Simulation(np.r_[start, t_out], np.r_[x0[0], xf[0]], np.r_[x0[1], xf[1]])


def cycle_floquet(model, t, Ee, Ef, x0) -> FloquetResult:
    """Floquet multipliers of the periodic motion from ``x0`` with periodic activations:
    the monodromy matrix d x(T)/d x0 from CVODES forward sensitivities."""
    x0 = np.asarray(x0, dtype=float)
    dyn = _Dynamics(model, t, Ee, Ef, periodic=True)
    end = dyn.integrator(dyn.t0, np.array([dyn.t0 + dyn.period]))
    jac = end.factory("monodromy", ["x0"], ["jac:xf:x0"])
    try:
        phi = np.asarray(jac(x0=x0)["jac_xf_x0"].full(), dtype=float)
    except RuntimeError as exc:
        raise IntegrationError(f"integrating the sensitivities failed: "
                               f"{str(exc).splitlines()[-1]}") from None
    if not np.isfinite(phi).all():
        raise IntegrationError("the monodromy matrix is not finite")
    mu = np.linalg.eigvals(phi)
    return FloquetResult(mu[np.argsort(-np.abs(mu))], phi, dyn.period)
