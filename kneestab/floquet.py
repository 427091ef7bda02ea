"""Floquet multipliers of a periodic linear system x' = A(t) x.

Negative real parts of the frozen-time eigenvalues at every instant do not make a periodic
time-varying system stable (Markus & Yamabe's example: eigenvalues (-1 +- i sqrt 7)/4 at every
t, yet solutions grow like e^{t/2}). The Floquet multipliers, eigenvalues of the monodromy
matrix Phi(T) (Phi' = A(t) Phi, Phi(0) = I over one period T), decide: the zero solution is
asymptotically stable iff all |mu| < 1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError, KneestabError, finite, positive


class IntegrationError(KneestabError, RuntimeError):
    """The ODE solver did not reach the end of the period: no verdict."""


@dataclass(frozen=True)
class FloquetResult:
    multipliers: np.ndarray     # complex, sorted by decreasing modulus
    monodromy: np.ndarray       # Phi(T)
    period: float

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
