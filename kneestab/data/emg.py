"""EMG: linear envelopes, MVC normalisation, and the predicted activations beside them (the
paper's §2.1 and Fig. 7, extended).

The model predicts the extensor and flexor activations Ee, Ef (fractions of full activation)
from mechanics alone; the EMG envelope (full-wave rectified, zero-lag low-pass) normalised to a
maximum voluntary contraction (%MVC) measures them. Agreement per muscle: Pearson's r, the RMS
difference (in activation units, %MVC / 100) and the lag that maximises the correlation. EMG
precedes the force it causes by the electromechanical delay, so a positive lag (EMG leading
the prediction) estimates that delay.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneestab._protocol import Reported
from kneestab._validate import finite, increasing, measured, positive
from kneestab.data.processing import CUTOFF_EMG, butterworth, sampling_rate, zero_lag
from kneestab.errors import InputError

#: EMG channel names that belong to the knee extensor or flexor (substring, lower case)
EXTENSOR_NAMES = ("vastus", "rectus", "quadriceps", "vl", "vm", "rf")
FLEXOR_NAMES = ("biceps", "semitend", "semimem", "hamstring", "bf", "st", "sm")
#: lags searched for the best correlation (s); electromechanical delays are 30-150 ms
MAX_LAG = 0.2
#: fewer defined samples than this make no agreement
MIN_SAMPLES = 10


@dataclass(frozen=True, repr=False)
class Agreement(Reported):
    """Predicted activation vs normalised EMG of one muscle."""
    muscle: str
    group: str                  # "extensor" or "flexor"
    samples: int                # samples where both are defined
    fraction_defined: float     # of the trial's samples
    pearson_r: float            # at zero lag
    rms_difference: float       # activation units (1 = 100 % MVC), zero lag
    best_lag: float             # s, > 0: EMG leads the prediction
    r_at_best_lag: float

    def summary(self) -> dict:
        """Every figure of the agreement."""
        return dict(self.__dict__)

    def __str__(self):
        """``r = 0.35 at 0 ms, 0.90 at 48 ms``: Pearson's r at zero lag and at the best lag
        (the one wording of the agreement on the console, in reports and figures)."""
        return (f"r = {self.pearson_r:.2f} at 0 ms, {self.r_at_best_lag:.2f} at "
                f"{1000 * self.best_lag:.0f} ms")


def group_of(muscle: str) -> str | None:
    """"extensor", "flexor" or None from a channel's muscle name."""
    name = muscle.lower()
    words = name.replace("-", "_").split("_")
    for group, names in (("extensor", EXTENSOR_NAMES), ("flexor", FLEXOR_NAMES)):
        if any(n in words or (len(n) > 3 and n in name) for n in names):
            return group
    return None


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    if a.std() == 0 or b.std() == 0:
        return float("nan")  # a constant signal correlates with nothing
    return float(np.corrcoef(a, b)[0, 1])


def lagged_correlation(t, emg, predicted, max_lag: float = MAX_LAG) -> tuple[float, float]:
    """(lag, r): the shift of ``emg`` against ``predicted`` (s, > 0: EMG earlier) that
    maximises Pearson's r over the overlapping, defined samples."""
    t, emg, predicted = (np.asarray(a, dtype=float) for a in (t, emg, predicted))
    step = float(np.median(np.diff(t)))
    k_max = int(round(min(max_lag / step, t.size // 4)))  # bounded before int(): may be inf
    best = (0.0, -np.inf)
    for k in range(-k_max, k_max + 1):
        # EMG at t pairs with the prediction at t + k*step
        a, b = (emg[:t.size - k], predicted[k:]) if k >= 0 else (emg[-k:], predicted[:k])
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.sum() < MIN_SAMPLES:
            continue
        r = _pearson(a[ok], b[ok])
        if np.isfinite(r) and r > best[1]:
            best = (k * step, r)
    return best


def agreement(t, predicted, percent_mvc, muscle: str, group: str,
              max_lag: float = MAX_LAG) -> Agreement:
    """Agreement of one muscle's predicted activation (fraction) with its EMG (%MVC)."""
    t, pred, emg = (np.asarray(a, dtype=float) for a in (t, predicted, percent_mvc))
    if not (t.shape == pred.shape == emg.shape) or t.ndim != 1:
        raise InputError(f"{muscle}: t, prediction and EMG must be 1-D arrays of one length, "
                         f"got {t.shape}, {pred.shape}, {emg.shape}")
    t = increasing("t", measured("t", t))  # the lags are steps of t
    max_lag = finite("max_lag", max_lag)
    emg = emg / 100.0
    ok = np.isfinite(pred) & np.isfinite(emg)
    if ok.sum() < MIN_SAMPLES:
        raise InputError(f"{muscle}: only {int(ok.sum())} samples have both a predicted "
                         f"activation and EMG; no agreement can be measured")
    lag, r_lag = lagged_correlation(t, emg, pred, max_lag)
    return Agreement(muscle, group, int(ok.sum()), float(ok.mean()),
                     _pearson(pred[ok], emg[ok]),
                     float(np.sqrt(np.mean((pred[ok] - emg[ok]) ** 2))), lag, r_lag)


def compare_emg(result, percent_mvc: dict, groups: dict | None = None,
                max_lag: float = MAX_LAG) -> list[Agreement]:
    """Agreement of every EMG channel with the predicted activation of its muscle group.

    ``result``: a ``Result`` with ``t``; ``percent_mvc``: {muscle: %MVC on result.t};
    ``groups``: {muscle: "extensor" | "flexor"} where the name does not say it
    (``group_of``). Predictions are used where they are feasible (activations in [0, 1]).
    """
    if result.t is None:
        raise InputError("the EMG comparison needs the result's time t")
    groups = dict(groups or {})
    out = []
    for muscle, emg in percent_mvc.items():
        group = groups.get(muscle) or group_of(muscle)
        if group not in ("extensor", "flexor"):
            raise InputError(f"EMG channel {muscle!r}: cannot tell whether it is an extensor "
                             "or a flexor; name it (e.g. vastus_lateralis, biceps_femoris) or "
                             "give its group")
        pred = np.where(result.feasible, result.Ee if group == "extensor" else result.Ef,
                        np.nan)
        out.append(agreement(result.t, pred, emg, muscle, group, max_lag))
    return out


# --- envelopes and MVC normalisation --------------------------------------------------------------------------------
def emg_envelope(emg, rate: float, cutoff: float = CUTOFF_EMG, *, order: int = 4,
                 highpass: float | None = None) -> np.ndarray:
    """Linear envelope of raw EMG (V): remove the mean, optionally high-pass at ``highpass``
    Hz (zero-lag, removes movement artefacts; e.g. 20), full-wave rectify, zero-lag low-pass
    at ``cutoff`` Hz. For a zero-mean carrier of standard deviation s(t) with Gaussian
    amplitude distribution the envelope is s(t) * sqrt(2 / pi). Not clipped at 0.
    """
    x = measured("emg", emg)
    x = x - x.mean()
    if highpass is not None:
        sos = butterworth("highpass", rate, highpass, order)
        x = zero_lag(sos, x, float(rate), float(highpass), "emg")
    sos = butterworth("lowpass", rate, cutoff, order)
    return zero_lag(sos, np.abs(x), float(rate), float(cutoff), "emg")


def best_interval(envelope, rate: float, duration: float, *, t0: float = 0.0
                  ) -> tuple[float, float]:
    """The window (start, stop) in s of length ``duration`` with the highest mean envelope
    (the plateau of a maximum voluntary contraction)."""
    env = measured("envelope", envelope)
    rate, duration = positive("rate", rate), positive("duration", duration)
    samples = duration * rate  # compared as a float first: round(1e300 s x 1 kHz) is inf
    if samples > env.size or round(samples) + 1 > env.size:
        raise InputError(f"duration {duration:g} s is longer than the recording "
                         f"({(env.size - 1) / rate:g} s)")
    w = round(samples) + 1
    c = np.concatenate([[0.0], np.cumsum(env)])
    means = (c[w:] - c[:-w]) / w
    i = int(np.argmax(means))
    return (t0 + i / rate, t0 + (i + w - 1) / rate)


def mvc_amplitude(mvc_emg, rate: float, interval, *, cutoff: float = CUTOFF_EMG,
                  order: int = 4, highpass: float | None = None, t0: float = 0.0) -> float:
    """Mean amplitude (V) of a maximum-voluntary-contraction recording over an interval, as the
    paper normalises EMG: the envelope (:func:`emg_envelope`, same options as for the trial)
    averaged over ``interval`` - the integral of the rectified signal over the interval
    divided by its duration, up to the envelope's smoothing at the interval's ends.

    ``interval``: ``(start, stop)`` in s on the recording's time base (sample k at
    ``t0 + k / rate``), or a duration in s: then the window of that length with the highest
    mean (:func:`best_interval`).
    """
    env = emg_envelope(mvc_emg, rate, cutoff, order=order, highpass=highpass)
    rate, t0 = float(rate), finite("t0", t0)
    if np.isscalar(interval):
        interval = best_interval(env, rate, interval, t0=t0)
    try:
        if np.iscomplexobj(interval):  # float() of a NumPy complex only warns
            raise TypeError
        start, stop = (float(v) for v in interval)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"interval must be (start, stop) in s or a duration, got {interval!r}"
                         ) from None
    times = t0 + np.arange(env.size) / rate
    if not (start < stop and start >= times[0] - 0.5 / rate and stop <= times[-1] + 0.5 / rate):
        raise InputError(f"interval ({start:g}, {stop:g}) s must be increasing and lie within "
                         f"the recording [{times[0]:g}, {times[-1]:g}] s")
    keep = (times >= start - 1e-9) & (times <= stop + 1e-9)
    if keep.sum() < 2:
        raise InputError(f"interval ({start:g}, {stop:g}) s holds fewer than two samples")
    amplitude = float(env[keep].mean())
    if not amplitude > 0:
        raise InputError("the MVC recording has no amplitude in the interval")
    return amplitude


def normalise_emg(envelope, mvc_amplitude: float) -> np.ndarray:
    """EMG envelope as **percent** of the MVC amplitude (%MVC): 100 * envelope / mvc.

    Use the same envelope options (cut-off, high-pass) for the trial and the MVC recording.
    """
    env = measured("envelope", envelope)
    mvc = positive("mvc_amplitude", mvc_amplitude)
    with np.errstate(over="ignore"):
        out = 100.0 * env / mvc
    if not np.isfinite(out).all():
        raise InputError(f"mvc_amplitude = {mvc:g} V is too small for the envelope (up to "
                         f"{np.abs(env).max():g} V): the %MVC overflows")
    return out


def percent_mvc(trial, mvc: dict, *, cutoff: float = CUTOFF_EMG, order: int = 4,
                highpass: float | None = None) -> dict[str, np.ndarray]:
    """%MVC envelope of every EMG channel of ``trial``, ``mvc`` = {muscle: MVC amplitude (V)}
    from :func:`mvc_amplitude`."""
    rate = sampling_rate(trial.t)
    missing = [m for m in trial.emg if m not in mvc]
    if missing:
        raise InputError(f"no MVC amplitude for muscle(s) {', '.join(missing)}; "
                         f"given: {', '.join(mvc) or '(none)'}")
    return {m: normalise_emg(emg_envelope(x, rate, cutoff, order=order, highpass=highpass),
                             mvc[m]) for m, x in trial.emg.items()}
