"""Activation time courses: Ee(t), Ef(t) as cubic B-splines through samples on a time grid,
repeated with the grid's period when the trajectory is one cycle.

The splines are CasADi interpolants, evaluated inside the integrators of Eq. 10. CasADi 3.8's
B-spline with *parametric* values gives correct values but zero derivatives with respect to
them; B-spline interpolation is linear in the data, so ``Activations.at`` combines numeric
splines of the sample indicator vectors instead when the values are symbols.
"""
from __future__ import annotations

import numpy as np

from kneestab.core import cycle_duration
from kneestab.errors import InputError

_PAD = 3  # samples wrapped around each end of a periodic activation grid
#: a cycle's wrap-around step may be this many times its largest interior step
PERIODIC_JUMP = 3.0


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

    def basis_at(self, times) -> np.ndarray:
        """(len(times), samples) weights of the spline: its value at ``times[i]`` is
        ``basis_at(times)[i] @ values`` for sample values ``values`` (it is linear in them)."""
        import casadi as ca
        times = np.asarray(times, dtype=float).ravel()
        tau = self.t0 + np.mod(times - self.t0, self.period) if self.periodic else times
        weights = np.array(self._basis().map(tau.size)(ca.DM(tau).T)).T
        weights[np.abs(weights) < 1e-15] = 0.0  # rounding in the B-spline's zero weights
        return weights

    def _basis(self):
        """B-splines of the sample indicator vectors: spline(values) = basis . values."""
        import casadi as ca
        if not hasattr(self, "_basis_fn"):
            unit = self.wrap(np.eye(self.t.size))
            self._basis_fn = ca.interpolant("kneestab_activation_basis", "bspline",
                                            [self.grid], unit.ravel())
        return self._basis_fn
