"""Predicted activations beside measured EMG (the paper's §2.1 and Fig. 7, extended).

The model predicts the extensor and flexor activations Ee, Ef (fractions of full activation)
from mechanics alone; the EMG envelope normalised to a maximum voluntary contraction (%MVC,
``kneestab.data.processing``) measures them. Agreement per muscle: Pearson's r, the RMS
difference (in activation units, %MVC / 100) and the lag that maximises the correlation. EMG
precedes the force it causes by the electromechanical delay, so a positive lag (EMG leading
the prediction) estimates that delay.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneestab._protocol import Reported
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
    k_max = min(int(round(max_lag / step)), t.size // 4)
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
