"""Processing of measured trials: filtering, differentiation, force consistency, cycles.

Typical use (README: Measured trials)::

    trial = read_trial("bend.csv")
    kin = knee_bend_kinematics(trial)              # filtered X, V, A, FG + consistency report
    print(kin.consistency)                         # FG against m(A + g)
    result = Model().evaluate(kin.X, kin.V, kin.FG, t=kin.t)
    cycles = detect_cycles(kin.t, kin.X)           # [(i0, i1), ...] between deepest points
    stats = mean_sd(cycle_features(kin.t, kin.X, cycles))

Filters are zero-lag: a Butterworth low-pass of ``order`` run forward and backward
(``scipy.signal.sosfiltfilt``). The combined response is |H|^2, i.e. -6 dB (not -3 dB) at
``cutoff`` and of effective order 2 x ``order``; ``cutoff`` is the design cut-off of one pass.

EMG envelopes and MVC normalisation use the same filters (``kneestab.data.emg``). Every bad
input raises :class:`kneestab.InputError` naming the argument.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from kneestab._protocol import Reported
from kneestab._validate import SIGNAL_LIMIT, finite, increasing, measured, positive
from kneestab.errors import InputError

#: Default cut-offs (Hz). Markers 6 Hz: knee bends run at about 1.5 Hz [paper], so X carries
#: its first three harmonics (<= 4.5 Hz) below 6 Hz, the usual cut-off for marker trajectories
#: of gross movements (Winter); the acceleration (the second derivative, which amplifies noise
#: by (2 pi f)^2) needs that low cut-off. Force 20 Hz: the force plate signal is used without
#: differentiation and is far less noisy, so more bandwidth is kept, while mains hum (50 Hz)
#: and plate resonances are removed. EMG envelope 6 Hz: a linear envelope that follows the
#: activation within a 0.7 s bend but averages the rectified carrier.
CUTOFF_MARKERS = 6.0
CUTOFF_FORCE = 20.0
CUTOFF_EMG = 6.0
#: shortest time step (s): a sampling rate of 1 GHz, beyond any marker, force or EMG recording
#: (steps near float64's smallest numbers overflowed 1/step and made a cubic spline singular)
MIN_TIME_STEP = 1e-9
#: smallest cut-off, as a fraction of the Nyquist frequency: below about 1e-8 the Butterworth
#: poles round to 1 in float64 (SciPy's initial conditions are then a singular system, or the
#: gain at 0 Hz is wrong by percent); 1e-6 keeps a factor of 100 (0.5 mHz at 1 kHz)
MIN_CUTOFF_RATIO = 1e-6


def _time(t, n: int | None = None, name: str = "t") -> np.ndarray:
    t = measured(name, t, min_size=2)
    if n is not None and t.size != n:
        raise InputError(f"{name} has length {t.size}, but the signal has length {n}")
    return increasing(name, t, min_step=MIN_TIME_STEP)


def sampling_rate(t, *, tolerance: float = 0.1) -> float:
    """Rate (Hz) of a uniformly sampled time base: (n - 1) / duration.

    Raises InputError if some step differs from the mean step by more than ``tolerance``
    (relative): filters need uniform sampling (use :func:`resample`).
    """
    t = _time(t)
    step = (t[-1] - t[0]) / (t.size - 1)
    dev = np.abs(np.diff(t) - step) / step
    if dev.max() > tolerance:
        i = int(np.argmax(dev))
        raise InputError(f"t is not uniformly sampled: step t[{i + 1}] - t[{i}] = "
                         f"{t[i + 1] - t[i]:g} s differs from the mean step {step:g} s by "
                         f"{100 * dev[i]:.0f} %; resample first (kneestab.data.processing.resample)")
    return 1.0 / step


def resample(t, y, t_new, *, method: str = "linear") -> np.ndarray:
    """``y(t)`` interpolated at ``t_new`` (within [t[0], t[-1]]; no extrapolation).

    ``method="linear"`` (np.interp) or ``"cubic"`` (not-a-knot cubic spline: smooth first and
    second derivatives, for marker trajectories that will be differentiated).
    """
    y = measured("y", y, min_size=2)
    t = _time(t, y.size)
    t_new = measured("t_new", t_new)
    span = t[-1] - t[0]
    if t_new.min() < t[0] - 1e-9 * span or t_new.max() > t[-1] + 1e-9 * span:
        raise InputError(f"t_new spans [{t_new.min():g}, {t_new.max():g}] s, beyond the "
                         f"signal's [{t[0]:g}, {t[-1]:g}] s: resampling does not extrapolate")
    t_new = np.clip(t_new, t[0], t[-1])
    if method == "linear":
        return np.interp(t_new, t, y)
    if method == "cubic":
        from scipy.interpolate import CubicSpline
        if y.size < 4:
            return np.interp(t_new, t, y)
        return CubicSpline(t, y)(t_new)
    raise InputError(f"method must be 'linear' or 'cubic', got {method!r}")


def butterworth(kind: str, rate: float, cutoff: float, order) -> np.ndarray:
    """A Butterworth ``kind`` ("lowpass"/"highpass") filter as second-order sections, with
    the rate, cut-off (below Nyquist) and order (1..12) checked."""
    from scipy.signal import butter
    rate = positive("rate", rate)
    cutoff = positive("cutoff", cutoff)
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= 12:
        raise InputError(f"order must be an integer from 1 to 12, got {order!r}")
    nyquist = rate / 2
    if cutoff >= nyquist:
        raise InputError(f"cutoff {cutoff:g} Hz must be below the Nyquist frequency "
                         f"{nyquist:g} Hz (rate {rate:g} Hz / 2)")
    if cutoff < MIN_CUTOFF_RATIO * nyquist:
        raise InputError(f"cutoff {cutoff:g} Hz is below {MIN_CUTOFF_RATIO:g} x the Nyquist "
                         f"frequency {nyquist:g} Hz (rate {rate:g} Hz / 2): such a filter rounds "
                         "to a singular one; raise the cutoff or resample to a lower rate")
    try:
        return butter(int(order), cutoff, btype=kind, fs=rate, output="sos")
    except ValueError as exc:  # e.g. a denormal cutoff / Nyquist ratio that rounds to 0
        raise InputError(f"cutoff {cutoff:g} Hz at rate {rate:g} Hz gives no filter: "
                         f"{exc}") from None


def zero_lag(sos, x: np.ndarray, rate: float, cutoff: float, name: str) -> np.ndarray:
    """``sos`` run forward and backward over ``x``, padded by three periods of the cut-off."""
    from scipy.signal import sosfiltfilt
    minimum = _min_padding(len(sos))
    if x.size <= minimum:
        raise InputError(f"{name} has {x.size} samples; zero-lag filtering of this order needs "
                         f"more than {minimum}")
    # pad (odd extension) by three periods of the cut-off so that the start-up transient of
    # each pass decays in the padding: SciPy's default (3 x (2 x sections + 1) samples) leaves
    # errors of centimetres in X at the ends of a 1 kHz knee bend
    padlen = min(x.size - 1, max(minimum, int(round(3 * rate / cutoff))))
    return sosfiltfilt(sos, x, padlen=padlen)


def lowpass(x, rate: float, cutoff: float, order: int = 4) -> np.ndarray:
    """Zero-lag Butterworth low-pass of a 1-D signal ``x`` sampled at ``rate`` (Hz).

    ``order`` per pass; run forward and backward (no phase shift, -6 dB at ``cutoff``).
    Errors: ``cutoff`` >= Nyquist (rate/2), a signal too short for the filter, non-finite x.
    """
    x = measured("x", x)
    sos = butterworth("lowpass", rate, cutoff, order)
    return zero_lag(sos, x, float(rate), float(cutoff), "x")


def derivatives(t, X) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives ``V = dX/dt``, ``A = d2X/dt2`` of a (filtered) signal.

    Central differences on the filtered signal: V by ``np.gradient`` (second order, also for
    non-uniform t), A by the three-point second difference (x[i+1] - 2 x[i] + x[i-1]) / h^2
    (its non-uniform form; one-sided second-order differences of V at the two ends).
    Why not Savitzky-Golay: the low-pass filter already sets the bandwidth; a second,
    window-dependent smoothing would make the effective cut-off depend on the sampling rate.
    The truncation error of central differences is about (2 pi f h)^2 / 12 relative, i.e.
    < 1e-3 for content below 6 Hz sampled at >= 200 Hz.
    """
    X = measured("X", X, min_size=3)
    t = _time(t, X.size)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        V = np.gradient(X, t, edge_order=2)
        h1, h2 = np.diff(t)[:-1], np.diff(t)[1:]
        A = np.empty_like(X)
        A[1:-1] = 2.0 * ((X[2:] - X[1:-1]) / h2 - (X[1:-1] - X[:-2]) / h1) / (h1 + h2)
        edge = np.gradient(V, t, edge_order=2)
        A[0], A[-1] = edge[0], edge[-1]
    bad = ~(np.isfinite(V) & np.isfinite(A))
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"the derivatives of X overflow at X[{i}] = {X[i]:g} (t[{i}] = "
                         f"{t[i]:g} s): X or its steps are too large for floating point")
    return V, A


# --- force consistency ------------------------------------------------------------------------
@dataclass(repr=False)
class ForceConsistency(Reported):
    """Measured vertical force FG against the model's m (A + g) (massless leg, Eq. 10).

    Computed on ``[t0 + trim, t1 - trim]`` (filter edges excluded), with both sides at the
    same bandwidth. ``rms`` (N) of FG - m(A + g); ``relative`` = rms / (m g) (fraction of body
    weight); ``correlation`` (Pearson); ``max_abs`` (N); ``weight_ratio`` = mean(FG - m A) / (m g)
    (1 if the whole body weight is on the plate and the mass is right; independent of
    where the window cuts the cycles); ``lag`` (s) that maximises the cross-correlation
    of the dynamic parts (> 0: the force lags the kinematics). ``flagged`` if ``relative`` >
    ``max_relative`` or ``correlation`` < ``min_correlation`` (the correlation is skipped when
    the movement is nearly static); ``message`` says which, and why that may be.
    """
    rms: float
    relative: float
    correlation: float
    max_abs: float
    weight_ratio: float
    lag: float
    max_relative: float
    min_correlation: float
    flagged: bool
    message: str

    def summary(self) -> dict:
        """Every figure of the check."""
        return dict(self.__dict__)

    def __str__(self):
        return (f"FG vs m(A+g): RMS {self.rms:.4g} N ({100 * self.relative:.3g} % body weight), "
                f"r = {self.correlation:.4f}, max |diff| {self.max_abs:.4g} N, (FG - mA) / mg = "
                f"{self.weight_ratio:.4f}, lag {1000 * self.lag:.3g} ms: {self.message}")


def force_consistency(t, FG, A, mass: float, *, g: float = 9.81, trim: float = 0.3,
                      max_relative: float = 0.1, min_correlation: float = 0.9,
                      max_lag: float = 0.2) -> ForceConsistency:
    """Compare a measured force ``FG`` (N) with ``mass * (A + g)`` (see ForceConsistency)."""
    FG = measured("FG", FG, min_size=3)
    A = measured("A", A, min_size=3)
    t = _time(t, FG.size)
    if A.size != FG.size:
        raise InputError(f"A has length {A.size}, but FG has length {FG.size}")
    # bounded like the signals: m (A + g) and its square must not overflow
    mass = positive("mass", mass, at_most=SIGNAL_LIMIT)
    g = positive("g", g, at_most=SIGNAL_LIMIT)
    trim, max_lag = finite("trim", trim), finite("max_lag", max_lag)
    if trim < 0:
        raise InputError(f"trim must be >= 0 s, got {trim!r}")
    keep = (t >= t[0] + trim) & (t <= t[-1] - trim)
    if keep.sum() < 3:
        raise InputError(f"the trial ({t[-1] - t[0]:g} s) is too short for trim={trim:g} s at "
                         "both ends")
    weight = mass * g
    f, fm = FG[keep], mass * (A[keep] + g)
    diff = f - fm
    rms = float(np.sqrt(np.mean(diff ** 2)))
    relative = rms / weight
    dynamic = np.std(fm) > 0.02 * weight and np.std(f) > 0
    corr = float(np.corrcoef(f, fm)[0, 1]) if dynamic else float("nan")
    lag = _lag(t[keep], f - f.mean(), fm - fm.mean(), max_lag) if dynamic else 0.0
    problems = []
    if relative > max_relative:
        problems.append(f"RMS difference {100 * relative:.3g} % of body weight > "
                        f"{100 * max_relative:.3g} %")
    if dynamic and not corr >= min_correlation:
        problems.append(f"correlation {corr:.3f} < {min_correlation:.3g}")
    if problems:
        message = ("INCONSISTENT: " + "; ".join(problems) + ". Check the mass, the force's "
                   "sign and units, that the markers are at hip and ankle, and the time "
                   "alignment of force and markers")
    else:
        message = "consistent"
    return ForceConsistency(rms, relative, corr, float(np.max(np.abs(diff))),
                            float(np.mean(f - mass * A[keep]) / weight), lag, float(max_relative),
                            float(min_correlation), bool(problems), message)


def _lag(t, a, b, max_lag) -> float:
    step = float(t[-1] - t[0]) / (t.size - 1)
    k_max = int(min(max_lag / step, t.size // 2))  # bounded before int(): max_lag may be huge
    best, best_k = -np.inf, 0
    for k in range(-k_max, k_max + 1):
        if k >= 0:
            c = np.dot(a[k:], b[:a.size - k]) / (a.size - k)
        else:
            c = np.dot(a[:k], b[-k:]) / (a.size + k)
        if c > best:
            best, best_k = c, k
    return best_k * step


@dataclass(repr=False)
class Kinematics(Reported):
    """Filtered knee-bend kinematics on the trial's time base, ready for
    ``Model.evaluate(X, V, FG, t=t)``: X (m), V (m/s), A (m/s^2), FG (N, at
    ``cutoff_force``), ``FG_model`` = m (A + g), and the :class:`ForceConsistency` report.
    The first and last ~``1/cutoff`` s carry filter edge effects."""
    t: np.ndarray
    X: np.ndarray
    V: np.ndarray
    A: np.ndarray
    FG: np.ndarray
    FG_model: np.ndarray
    mass: float
    rate: float
    cutoff_markers: float
    cutoff_force: float
    consistency: ForceConsistency

    def summary(self) -> dict:
        """Samples, rate, mass, cut-offs, the X range and the force check's verdict."""
        return {"samples": int(self.t.size), "rate": self.rate, "mass": self.mass,
                "cutoff_markers": self.cutoff_markers, "cutoff_force": self.cutoff_force,
                "X_range": [float(self.X.min()), float(self.X.max())],
                "force_flagged": self.consistency.flagged}


def knee_bend_kinematics(trial, cutoff_markers: float = CUTOFF_MARKERS,
                         cutoff_force: float = CUTOFF_FORCE, *, order: int = 4,
                         g: float = 9.81, trim: float = 0.3, max_relative: float = 0.1,
                         min_correlation: float = 0.9) -> Kinematics:
    """Low-pass X (``cutoff_markers``, Hz) and FG (``cutoff_force``, Hz), differentiate X
    (:func:`derivatives`) and check FG against m (A + g) (:func:`force_consistency`, with FG
    filtered at ``cutoff_markers`` for the comparison so that both sides share one bandwidth).
    Defaults and their reasons: :data:`CUTOFF_MARKERS`, :data:`CUTOFF_FORCE`.
    ``trial`` is a KneeBendTrial (t, X, FG, mass), uniformly sampled.
    """
    t = _time(trial.t)
    rate = sampling_rate(t)
    X = measured("X", trial.X)
    FG = measured("FG", trial.FG)
    if X.size != t.size or FG.size != t.size:
        raise InputError(f"trial {trial.name!r}: t, X, FG have lengths {t.size}, {X.size}, "
                         f"{FG.size}")
    Xf = lowpass(X, rate, cutoff_markers, order)
    V, A = derivatives(t, Xf)
    FGf = lowpass(FG, rate, cutoff_force, order)
    FG_same_band = lowpass(FG, rate, cutoff_markers, order)
    mass = positive("mass", trial.mass)
    report = force_consistency(t, FG_same_band, A, mass, g=g, trim=trim,
                               max_relative=max_relative, min_correlation=min_correlation)
    return Kinematics(t, Xf, V, A, FGf, mass * (A + g), mass, rate, float(cutoff_markers),
                      float(cutoff_force), report)


# --- cycles -----------------------------------------------------------------------------------
def detect_cycles(t, X, *, at: str = "min", prominence: float | None = None,
                  min_period: float = 0.25) -> list[tuple[int, int]]:
    """Cycles of repeated knee bends: index pairs ``(i0, i1)`` of successive extrema of X.

    ``at="min"`` (default): between successive deepest points (minima of X); ``at="max"``:
    between successive highest points. A cycle is the samples ``i0..i1`` inclusive
    (``slice(i0, i1 + 1)``). Only complete cycles between *interior* extrema are returned, so a
    recording of N bends that starts and ends standing gives N - 1 min-to-min cycles.
    Detection: ``scipy.signal.find_peaks`` with a prominence of at least ``prominence`` (m;
    default 0.3 x the 5-95 % range of X, robust to noise and outliers) and extrema at least
    ``min_period`` (s) apart. Pass the filtered X. Fewer than two extrema -> InputError.
    """
    from scipy.signal import find_peaks
    X = measured("X", X, min_size=3)
    t = _time(t, X.size)
    if at not in ("min", "max"):
        raise InputError(f"at must be 'min' or 'max', got {at!r}")
    lo, hi = np.percentile(X, [5, 95])
    span = hi - lo
    if prominence is None:
        if not span > 0:
            raise InputError("X is constant: no knee bends to detect")
        prominence = 0.3 * span
    prominence = positive("prominence", prominence)
    min_period = positive("min_period", min_period)
    step = float(t[-1] - t[0]) / (t.size - 1)  # a Python float: min_period / step may be inf
    distance = max(1, int(round(min(min_period / step, X.size))))
    peaks, _ = find_peaks(-X if at == "min" else X, prominence=prominence, distance=distance)
    if peaks.size < 2:
        what = "minima" if at == "min" else "maxima"
        raise InputError(f"found {peaks.size} {what} of X with prominence >= {prominence:.3g} m; "
                         "at least two are needed for one complete cycle")
    return [(int(a), int(b)) for a, b in zip(peaks[:-1], peaks[1:])]


def cycle_features(t, X, cycles) -> dict[str, list[float]]:
    """Per-cycle ``duration`` (s), ``frequency`` (Hz), ``X_min``, ``X_max`` and ``amplitude``
    (X_max - X_min, m) of cycles from :func:`detect_cycles`."""
    X = measured("X", X)
    t = _time(t, X.size)
    out = {"duration": [], "frequency": [], "X_min": [], "X_max": [], "amplitude": []}
    for i0, i1 in cycles:
        if not 0 <= i0 < i1 < X.size:
            raise InputError(f"cycle ({i0}, {i1}) is not a valid index range for {X.size} samples")
        seg = X[i0:i1 + 1]
        d = float(t[i1] - t[i0])
        out["duration"].append(d)
        out["frequency"].append(1.0 / d)
        out["X_min"].append(float(seg.min()))
        out["X_max"].append(float(seg.max()))
        out["amplitude"].append(float(seg.max() - seg.min()))
    return out


class MeanSD(NamedTuple):
    """Mean, sample standard deviation (ddof=1; NaN for one cycle) and count."""
    mean: float
    sd: float
    n: int

    def __str__(self):
        return f"{self.mean:.4g} ± {self.sd:.2g} (n={self.n})"


def mean_sd(per_cycle: dict, *, skip_nan: bool = False) -> dict[str, MeanSD]:
    """``{name: [value per cycle]}`` -> ``{name: MeanSD(mean, sd, n)}``.

    A non-finite value raises InputError naming the quantity and cycle, unless ``skip_nan``
    (then it is left out and ``n`` counts the cycles used).
    """
    out = {}
    for name, values in per_cycle.items():
        a = np.asarray(values, dtype=float).ravel()
        if a.size == 0:
            raise InputError(f"{name}: no cycles")
        bad = ~np.isfinite(a)
        if bad.any():
            if not skip_nan:
                i = int(np.argmax(bad))
                raise InputError(f"{name}: value of cycle {i} is {a[i]} (not finite); pass "
                                 "skip_nan=True to leave such cycles out")
            a = a[~bad]
            if a.size == 0:
                raise InputError(f"{name}: no finite value in any cycle")
        # in units of the largest |value|: sums of values near 1e308 must not overflow
        scale = float(np.max(np.abs(a))) or 1.0
        mean = scale * float(np.mean(a / scale))
        sd = scale * float(np.std(a / scale, ddof=1)) if a.size > 1 else float("nan")
        if math.isinf(sd):
            raise InputError(f"{name}: the standard deviation exceeds the float range")
        out[name] = MeanSD(mean, sd, int(a.size))
    return out


# --- gaps and filter length -------------------------------------------------------------------
#: Longest marker gap (frames) :func:`fill_gaps` fills. Knee bends take about 0.7 s [paper]:
#: ten frames at 100 Hz (0.1 s) are an eighth of a bend, where a cubic spline through the
#: neighbouring frames still follows a 1.5 Hz oscillation to about a millimetre.
MAX_GAP_FRAMES = 10


class Gap(NamedTuple):
    """A run of missing samples: indices ``first``..``last`` (inclusive, 0-based)."""
    first: int
    last: int

    @property
    def size(self) -> int:
        """Samples in the gap."""
        return self.last - self.first + 1


def gaps(values) -> list[Gap]:
    """The runs of non-finite entries of a 1-D array."""
    bad = ~np.isfinite(np.asarray(values, dtype=float))
    edges = np.flatnonzero(np.diff(np.r_[0, bad.astype(np.int8), 0]))
    return [Gap(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def fill_gaps(values, max_gap: int = MAX_GAP_FRAMES) -> tuple[np.ndarray, list[Gap]]:
    """``values`` (1-D, uniformly sampled) with interior gaps of at most ``max_gap`` samples
    filled by a cubic spline through every defined sample, and the gaps filled.

    Gaps that are longer, or touch the first or last sample (nothing to interpolate from on
    one side), are left as they are: the caller refuses or cuts them.
    """
    values = np.array(values, dtype=float)
    found = [g for g in gaps(values)
             if g.size <= max_gap and g.first > 0 and g.last < values.size - 1]
    if found:
        from scipy.interpolate import CubicSpline
        ok = np.isfinite(values)
        idx = np.arange(values.size)
        spline = CubicSpline(idx[ok], values[ok]) if ok.sum() >= 4 else None
        for g in found:
            span = idx[g.first:g.last + 1]
            values[span] = (spline(span) if spline is not None
                            else np.interp(span, idx[ok], values[ok]))
    return values, found


def _min_padding(sections: int) -> int:
    """SciPy's sosfiltfilt pads by at least 3 x (2 x sections + 1) samples and needs a signal
    longer than its padding."""
    return 3 * (2 * sections + 1)


def min_filter_samples(order: int = 4) -> int:
    """Fewest samples a zero-lag low-pass of ``order`` (:func:`lowpass`; ceil(order / 2)
    second-order sections) can filter."""
    return _min_padding((int(order) + 1) // 2) + 1
