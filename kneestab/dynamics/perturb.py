"""Perturbations of the cycle: "a stone or a pothole" (the paper's introduction), simulated.

A step in X (m) or V (m/s), or a short vertical force impulse (N s, spread evenly over
``width`` seconds) at a chosen phase of the cycle. The perturbed motion and the unperturbed
one run side by side with the same activations (preflexes only: no neural response), and the
deviation between them says whether and how fast the motion returns.

Both run as one CVODES system (``DeviationSegments``): the reference x_r of Eq. 10 and the
deviation e = x_p - x_r itself, de/dt = f(t, x_r + e) - f(t, x_r), with tolerances scaled to
the deviation's size (1e-10 of it, at least 1e-15 m): the peaks of a micrometre step decay at
the spectral radius within 1 % down to ~1e-13 m. Integrated as two separate runs, e was the
difference of two states each accurate to 1e-10 of their own size: a noise floor near 2e-8 m,
where the peaks of a micrometre step on MCR-bi stopped decaying after seven cycles.

The deviation is the state distance d(t) = sqrt(dX^2 + (dV/w)^2), w = 2 pi / T, in metres
(dV/w is the displacement a velocity error of dV sweeps in a radian of the cycle). Per cycle
after the perturbation its peak d_k falls (or grows) by a factor that, for small
perturbations, approaches the spectral radius of the monodromy matrix.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kneestab._protocol import Reported
from kneestab._validate import state
from kneestab.dynamics import cvodes
from kneestab.dynamics.activations import Activations
from kneestab.dynamics.simulate import Segments, equation_of_motion
from kneestab.errors import InputError, IntegrationError

KINDS = ("X", "V", "impulse")
UNITS = {"X": "m", "V": "m/s", "impulse": "N s"}
SEGMENTS_PER_CYCLE = 8
#: default return tolerance: this fraction of the peak deviation
RETURN_FRACTION = 0.05
#: m, the smallest absolute tolerance on the deviation: ~10 rounding steps of X (~0.8 m).
#: Below it CVODES chases the rounding noise of f(x_r + e) - f(x_r) (a tolerance below
#: 1e-21 m took 200 000 steps for an eighth of a cycle)
DEVIATION_FLOOR = 1e-15


@dataclass(frozen=True)
class Perturbation:
    """``kind`` "X" (step in leg extension, m), "V" (step in velocity, m/s) or "impulse"
    (force impulse, N s, over ``width`` s) at ``phase`` in [0, 1) of the cycle."""
    kind: str
    size: float
    phase: float = 0.0
    width: float = 0.01

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"perturbation kind {self.kind!r}: choose one of {', '.join(KINDS)}")
        for name in ("size", "phase", "width"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"perturbation {name} must be a finite number, got {value!r}")
        if not 0 <= self.phase < 1:
            raise InputError(f"perturbation phase must be in [0, 1), got {self.phase}")
        if self.width <= 0:
            raise InputError(f"impulse width must be > 0 s, got {self.width}")

    def __str__(self):
        where = f"at phase {self.phase:.2f}"
        if self.kind == "impulse":
            return f"impulse {self.size:g} N s over {self.width * 1e3:g} ms {where}"
        return f"step {self.size:+g} {UNITS[self.kind]} in {self.kind} {where}"


@dataclass(frozen=True, repr=False)
class Response(Reported):
    """The perturbed and unperturbed motion from the perturbation on, and how it recovers."""
    perturbation: Perturbation
    t: np.ndarray              # s, from the perturbation's start
    X: np.ndarray              # perturbed
    V: np.ndarray
    X_ref: np.ndarray          # unperturbed
    V_ref: np.ndarray
    period: float
    tolerance: float           # m, for time_to_return
    failure: str | None        # why the simulation stopped early (e.g. X left the range)

    @property
    def deviation(self) -> np.ndarray:
        """d(t) = sqrt(dX^2 + (dV T / 2 pi)^2) in m."""
        w = 2 * np.pi / self.period
        return np.hypot(self.X - self.X_ref, (self.V - self.V_ref) / w)

    @property
    def peak_deviation(self) -> float:
        return float(self.deviation.max())

    def cycle_peaks(self) -> np.ndarray:
        """Peak deviation in each whole cycle after the perturbation (its first cycle counts
        from the perturbation's end)."""
        start = self.perturbation.width if self.perturbation.kind == "impulse" else 0.0
        k = np.floor((self.t - start) / self.period + 1e-9).astype(int)
        d = self.deviation
        n_whole = int(np.floor((self.t[-1] - start) / self.period + 1e-9))
        return np.array([d[(k == i) & (self.t >= start)].max() for i in range(n_whole)])

    @property
    def factor_per_cycle(self) -> float:
        """Geometric-mean ratio of successive cycle peaks (least squares on their
        logarithms); < 1 decays. NaN with fewer than three whole cycles.

        The first cycle is left out, and of the peaks after it only the half (at least two)
        where the deviation is smaller: the later half when it decays, the earlier when it
        grows. There the motion is closest to linear, and in a decaying response the
        transient of the smaller Floquet multipliers has died out (on MCR-bi, a fit over the
        cycles 2 to 10 is 4 % high), so the factor estimates the spectral radius.
        """
        peaks = self.cycle_peaks()[1:]
        peaks = peaks[peaks > 0]
        if peaks.size < 2:
            return math.nan
        logs = np.log(peaks)
        half = max(2, (logs.size + 1) // 2)
        window = logs[-half:] if logs[-half:].sum() <= logs[:half].sum() else logs[:half]
        slope = np.polyfit(np.arange(half), window, 1)[0]
        return float(np.exp(slope))

    @property
    def decay_rate(self) -> float:
        """-ln(factor_per_cycle)/T in 1/s: positive decays, negative grows."""
        return -math.log(self.factor_per_cycle) / self.period

    @property
    def time_to_return(self) -> float | None:
        """Time from the perturbation after which the deviation stays within ``tolerance``
        until the end of the simulation; None if it never does (or the simulation failed)."""
        if self.failure is not None:
            return None
        outside = np.flatnonzero(self.deviation > self.tolerance)
        if outside.size == 0:
            return 0.0
        if outside[-1] == self.t.size - 1:
            return None
        return float(self.t[outside[-1] + 1])

    @property
    def returned(self) -> bool:
        return self.time_to_return is not None

    def summary(self) -> dict:
        ttr = self.time_to_return
        return {"perturbation": str(self.perturbation), "peak_deviation_m": self.peak_deviation,
                "factor_per_cycle": self.factor_per_cycle, "decay_rate_per_s": self.decay_rate,
                "tolerance_m": self.tolerance, "returned": self.returned,
                "time_to_return_s": ttr, "simulated_s": float(self.t[-1]),
                "failure": self.failure}


def _reference(seg: Segments, start: float, ref: np.ndarray) -> np.ndarray:
    try:
        return seg.run(start, ref)
    except IntegrationError as exc:
        raise IntegrationError(f"the unperturbed cycle itself cannot be followed, so there is "
                               f"nothing to return to: {exc}") from None


class _Lost(Exception):
    """The perturbed motion could not be followed (the message says why)."""


class DeviationSegments:
    """The unperturbed motion and the deviation of the perturbed one from it as one CVODES
    system over a fixed relative grid, reused from any start time (like ``Segments``).

    State (x_r, u), the deviation e = x_p - x_r = D u with D = (s, s w), w = 2 pi / T:
    dx_r/dt = f(t, x_r, 0) and du/dt = (f(t, x_r + D u, F_ext) - f(t, x_r, 0)) / D, f the
    right-hand side of Eq. 10; an impulse's force F_ext acts on the perturbed motion only.
    ``run`` sets s = max(d, DEVIATION_FLOOR / abstol) at each segment's start, d the state
    distance of the module docstring, so that CVODES's tolerances (``cvodes.TOLERANCES``,
    1e-10 on u) hold e to 1e-10 of itself and to at least DEVIATION_FLOOR (m; times w in
    m/s), as they hold the reference to 1e-10 of its own size.
    """

    def __init__(self, model, activations: Activations, grid: np.ndarray):
        import casadi as ca
        x, u, s = ca.MX.sym("x", 2), ca.MX.sym("u", 2), ca.MX.sym("s")
        par = ca.MX.sym("p", 3)                 # start time, F_ext, scale s
        time = par[0] + s
        D = ca.vertcat(par[2], par[2] * 2 * np.pi / activations.period)
        f_ref = equation_of_motion(model, x, time, activations)
        f_pert = equation_of_motion(model, x + D * u, time, activations, par[1])
        self.integrator = cvodes.integrator(
            "kneestab_deviation", {"x": ca.vertcat(x, u), "t": s, "p": par,
                                   "ode": ca.vertcat(f_ref, (f_pert - f_ref) / D)}, 0.0, grid)
        self.grid, self.range, self.period = grid, model.valid_range, activations.period
        self.model, self.activations, self._alone = model, activations, None

    def run(self, start: float, ref: np.ndarray, dev: np.ndarray, F_ext: float = 0.0,
            scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Reference states and deviations, each (2, len(grid)), after start + grid, from the
        reference state ``ref`` and the deviation ``dev`` at ``start``; ``scale`` (m) stands
        for d when the deviation starts at zero (an impulse). ``_Lost`` if the perturbed
        motion leaves the knee's range or CVODES fails on it, ``IntegrationError`` if the
        reference does.
        """
        w = 2 * np.pi / self.period
        d = float(np.hypot(dev[0], dev[1] / w))
        s = max(d if d > 0 else scale, DEVIATION_FLOOR / cvodes.TOLERANCES["abstol"])
        D = np.array([s, s * w])
        try:
            zf = self.integrator(x0=np.r_[ref, dev / D], p=[start, F_ext, s])["xf"].full()
        except RuntimeError as exc:
            raise self._failed(start, ref, exc) from None
        xs_ref, xs_dev = zf[:2], zf[2:] * D[:, None]
        # the perturbed motion first, as when the two ran separately
        if (where := self._outside(start, xs_ref + xs_dev)) is not None:
            raise _Lost(where)
        if (where := self._outside(start, xs_ref)) is not None:
            raise IntegrationError("the unperturbed cycle itself cannot be followed, so there "
                                   f"is nothing to return to: {where}")
        return xs_ref, xs_dev

    def _outside(self, start, xs) -> str | None:
        """Where X leaves the knee's range (or the state is not finite), in ``Segments.run``'s
        words; None if it does not."""
        lo, hi = self.range
        outside = ~((xs[0] >= lo) & (xs[0] <= hi) & np.isfinite(xs).all(axis=0))
        if not outside.any():
            return None
        i = int(np.argmax(outside))
        return (f"X = {xs[0, i]:.4g} m left the knee's range [{lo:.4g}, {hi:.4g}] m at "
                f"t = {start + self.grid[i]:.4g} s")

    def _failed(self, start, ref, exc) -> _Lost:
        """CVODES failed on the pair: if the reference alone can be followed, it was the
        perturbed motion that could not (said as ``Segments.run`` says it)."""
        if self._alone is None:
            self._alone = Segments(self.model, self.activations, self.grid)
        _reference(self._alone, start, ref)
        return _Lost(f"CVODES failed after t = {start:.4g} s ({cvodes.status(exc)}; did X "
                     "leave the knee's range?)")


def perturbation_response(model, t, Ee, Ef, x0, perturbation: Perturbation, *,
                          cycles: int = 6, samples_per_cycle: int = 200,
                          tolerance: float | None = None) -> Response:
    """Simulate the cycle from ``x0`` at ``t[0]`` with periodic activations ``Ee``, ``Ef`` on the
    grid ``t``, apply ``perturbation`` and follow both motions for ``cycles`` periods.

    ``tolerance`` (m) for ``time_to_return``: default 5 % of the peak deviation. If the
    perturbed motion leaves the knee's range (or CVODES fails), the response ends there
    and ``failure`` says why: it did not return.
    """
    if not isinstance(perturbation, Perturbation):
        raise InputError("perturbation must be a kneestab.dynamics.perturb.Perturbation")
    if int(cycles) < 1 or int(samples_per_cycle) < 4:
        raise InputError("need cycles >= 1 and samples_per_cycle >= 4")
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"tolerance must be finite and > 0 m, got {tolerance}")
    x0 = state(x0)
    act = Activations(t, Ee, Ef, periodic=True)
    T = act.period
    tp = act.t0 + perturbation.phase * T

    ref = x0
    if perturbation.phase > 0:  # unperturbed up to the perturbation
        ref = Segments(model, act, np.array([tp - act.t0])).run(act.t0, x0)[:, -1]
    dev = np.zeros(2)
    times, X, V, Xr, Vr = [0.0], [ref[0]], [ref[1]], [ref[0]], [ref[1]]

    def record(start, grid, xs_ref, xs_dev):
        xs = xs_ref + xs_dev
        times.extend(start - tp + grid)
        X.extend(xs[0]), V.extend(xs[1]), Xr.extend(xs_ref[0]), Vr.extend(xs_ref[1])

    failure = None
    start = tp
    if perturbation.kind == "impulse":
        grid = np.linspace(0, perturbation.width, 9)[1:]
        force = perturbation.size / perturbation.width
        # the deviation starts at zero: scale it by the distance of the momentum change J/m
        scale = abs(perturbation.size) / model.params["m"] * T / (2 * np.pi)
        try:
            xs_ref, xs_dev = DeviationSegments(model, act, grid).run(start, ref, dev, force,
                                                                     scale)
        except _Lost as exc:
            failure = str(exc)
        else:
            record(start, grid, xs_ref, xs_dev)
            ref, dev, start = xs_ref[:, -1], xs_dev[:, -1], start + perturbation.width
    else:
        dev = (np.array([perturbation.size, 0.0]) if perturbation.kind == "X"
               else np.array([0.0, perturbation.size]))
        X[0], V[0] = ref + dev
    # short segments, so that a motion which leaves the range loses little of its record
    per_segment = max(1, int(samples_per_cycle) // SEGMENTS_PER_CYCLE)
    grid = T / SEGMENTS_PER_CYCLE * np.arange(1, per_segment + 1) / per_segment
    segments = DeviationSegments(model, act, grid)
    for _ in range(int(cycles) * SEGMENTS_PER_CYCLE if failure is None else 0):
        try:
            xs_ref, xs_dev = segments.run(start, ref, dev)
        except _Lost as exc:
            failure = f"the perturbed motion could not be followed: {exc}"
            break
        record(start, grid, xs_ref, xs_dev)
        ref, dev, start = xs_ref[:, -1], xs_dev[:, -1], start + T / SEGMENTS_PER_CYCLE
    arrays = [np.asarray(a) for a in (times, X, V, Xr, Vr)]
    w = 2 * np.pi / T
    peak = float(np.hypot(arrays[1] - arrays[3], (arrays[2] - arrays[4]) / w).max())
    tol = RETURN_FRACTION * peak if tolerance is None else float(tolerance)
    return Response(perturbation, *arrays, T, tol if tol > 0 else math.inf, failure)
