"""Perturbations of the cycle: "a stone or a pothole" (the paper's introduction), simulated.

A step in X (m) or V (m/s), or a short vertical force impulse (N s, spread evenly over
``width`` seconds) at a chosen phase of the cycle. The perturbed motion and the unperturbed
one run side by side with the same activations (preflexes only: no neural response), and the
deviation between them says whether and how fast the motion returns.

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
from kneestab.dynamics.activations import Activations
from kneestab.dynamics.simulate import Segments
from kneestab.errors import InputError, IntegrationError

KINDS = ("X", "V", "impulse")
UNITS = {"X": "m", "V": "m/s", "impulse": "N s"}
SEGMENTS_PER_CYCLE = 8
#: default return tolerance: this fraction of the peak deviation
RETURN_FRACTION = 0.05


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
        """Geometric-mean ratio of successive cycle peaks after the first cycle (least
        squares on their logarithms); < 1 decays. NaN with fewer than three whole cycles."""
        peaks = self.cycle_peaks()[1:]
        peaks = peaks[peaks > 0]
        if peaks.size < 2:
            return math.nan
        slope = np.polyfit(np.arange(peaks.size), np.log(peaks), 1)[0]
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
    pert = ref.copy()
    times, X, V, Xr, Vr = [0.0], [pert[0]], [pert[1]], [ref[0]], [ref[1]]

    def record(start, grid, xs, xs_ref):
        times.extend(start - tp + grid)
        X.extend(xs[0]), V.extend(xs[1]), Xr.extend(xs_ref[0]), Vr.extend(xs_ref[1])

    failure = None
    start = tp
    if perturbation.kind == "impulse":
        grid = np.linspace(0, perturbation.width, 9)[1:]
        seg = Segments(model, act, grid)
        force = perturbation.size / perturbation.width
        try:
            xs = seg.run(start, pert, force)
        except IntegrationError as exc:
            failure = str(exc)
        else:
            xs_ref = _reference(seg, start, ref)
            record(start, grid, xs, xs_ref)
            pert, ref, start = xs[:, -1], xs_ref[:, -1], start + perturbation.width
    else:
        pert = pert + (np.array([perturbation.size, 0.0]) if perturbation.kind == "X"
                       else np.array([0.0, perturbation.size]))
        X[0], V[0] = pert
    # short segments, so that a motion which leaves the range loses little of its record
    per_segment = max(1, int(samples_per_cycle) // SEGMENTS_PER_CYCLE)
    grid = T / SEGMENTS_PER_CYCLE * np.arange(1, per_segment + 1) / per_segment
    seg = Segments(model, act, grid)
    for _ in range(int(cycles) * SEGMENTS_PER_CYCLE if failure is None else 0):
        try:
            xs = seg.run(start, pert)
        except IntegrationError as exc:
            failure = f"the perturbed motion could not be followed: {exc}"
            break
        xs_ref = _reference(seg, start, ref)
        record(start, grid, xs, xs_ref)
        pert, ref, start = xs[:, -1], xs_ref[:, -1], start + T / SEGMENTS_PER_CYCLE
    arrays = [np.asarray(a) for a in (times, X, V, Xr, Vr)]
    w = 2 * np.pi / T
    peak = float(np.hypot(arrays[1] - arrays[3], (arrays[2] - arrays[4]) / w).max())
    tol = RETURN_FRACTION * peak if tolerance is None else float(tolerance)
    return Response(perturbation, *arrays, T, tol if tol > 0 else math.inf, failure)
