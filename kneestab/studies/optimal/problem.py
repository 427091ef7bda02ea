"""The cycle an optimum is sought on: the checked trajectory with Eq. 1 solved for the
extensor (``Ee = p + q Ef``, ``kneestab.core.activation``), and the checks every solution
gets afterwards (the independent Floquet multipliers, one simulated cycle, the frozen-time
verdict)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from kneestab.core import ExtensorForFlexor, cycle_duration, extensor_for_flexor, runs
from kneestab.dynamics import check_periodic, cycle_floquet, simulate
from kneestab.errors import InfeasibleError, InputError, IntegrationError, OptimisationError

#: activations outside [0, 1] by less than this (IPOPT's bound relaxation) are clipped
_CLIP = 1e-5


@dataclass(frozen=True)
class CycleProblem:
    """One cycle to optimise on: its minimal-activation ``Result``, time step, period and
    Eq. 1 as ``Ee = p + q Ef``."""
    model: Any
    res: Any            # Result with the minimal activations (and S, B, Ge, fme, ...)
    t: np.ndarray
    dt: float
    period: float
    eq1: ExtensorForFlexor    # Ee = p + q Ef (Eq. 1)

    @property
    def p(self) -> np.ndarray:
        return self.eq1.p

    @property
    def q(self) -> np.ndarray:
        return self.eq1.q

    @property
    def x0(self) -> np.ndarray:
        return np.array([self.res.X[0], self.res.V[0]])

    def motion(self, times) -> tuple[np.ndarray, np.ndarray]:
        """(X, V) of the trajectory at ``times``, periodic and linear between the samples (as
        ``collocation.crossing_times`` finds its switches)."""
        ends = np.r_[self.t, self.t[0] + self.period]
        tau = self.t[0] + np.mod(np.asarray(times, dtype=float) - self.t[0], self.period)
        return tuple(np.interp(tau, ends, np.r_[a, a[0]]) for a in (self.res.X, self.res.V))

    @property
    def excursion(self) -> np.ndarray:
        """Ranges of X and V over the cycle (scales of the closure constraint)."""
        return np.array([np.ptp(self.res.X), np.ptp(self.res.V)])


def cycle_problem(model, t, X, V, FG) -> CycleProblem:
    """The trajectory checked for an optimum (one equally spaced, periodic cycle with ``t``)
    with the minimal activations and Eq. 1 solved for Ee; ``InfeasibleError`` where a muscle
    has no force."""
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
    eq1 = extensor_for_flexor(res)
    if not eq1.forces.all():
        i = int(np.argmax(~eq1.forces))
        raise InfeasibleError(f"at t = {t[i]:.4g} s (sample {i}) a muscle produces no force "
                              f"(Ge fme = {res.Ge[i] * res.fme[i]:.3g} N, Gf fmf = "
                              f"{res.Gf[i] * res.fmf[i]:.3g} N): Eq. 1 cannot be solved for Ee")
    period = cycle_duration(t)
    return CycleProblem(model, res, t, period / t.size, period, eq1)


def spans(t: np.ndarray, mask: np.ndarray, limit: int = 4) -> str:
    """The time spans where ``mask`` holds, as text (at most ``limit`` of them)."""
    parts = [f"{t[a]:.3g}-{t[b]:.3g} s" if b > a else f"{t[a]:.3g} s" for a, b in runs(mask)]
    more = f" and {len(parts) - limit} more" if len(parts) > limit else ""
    return ", ".join(parts[:limit]) + more


def clipped(name: str, a: np.ndarray, converged: bool) -> np.ndarray:
    """Clip IPOPT's tiny bound relaxation; a converged solution further outside is a bug."""
    if converged and (a.min() < -_CLIP or a.max() > 1 + _CLIP):
        raise OptimisationError(f"IPOPT reported success but {name} leaves [0, 1] "
                                f"({a.min():.3g} .. {a.max():.3g})")
    return np.clip(a, 0.0, 1.0) if converged else a


def verify_solution(cyc: CycleProblem, Ee, Ef, guess=None) -> tuple[Any, str | None, float | None]:
    """cycle_floquet (its own search for the periodic orbit, from ``guess`` if given) and one
    simulated cycle on that orbit; errors become a message, not a verdict."""
    try:
        flo = cycle_floquet(cyc.model, cyc.t, Ee, Ef, cyc.x0, guess=guess)
        sim = simulate(cyc.model, cyc.t, Ee, Ef, flo.start, cyc.period, samples=cyc.t.size)
    except (InputError, IntegrationError) as exc:
        return None, str(exc), None
    dev = float(np.abs(sim.X - np.r_[cyc.res.X, cyc.res.X[0]]).max())
    return flo, None, dev


def frozen_result(cyc: CycleProblem, Ee, Ef):
    """``model.evaluate`` with the activations prescribed (their frozen-time verdict)."""
    r = cyc.res
    return cyc.model.evaluate(r.X, r.V, r.FG, Ee=Ee, Ef=Ef, t=cyc.t)
