"""Prescribed trajectories (README: Parameters)."""
from __future__ import annotations

import numpy as np

from kneestab.errors import InputError


def cycle_duration(t) -> float:
    """Duration of a cycle sampled without repeating its end point: t[-1] - t[0] + dt."""
    t = np.asarray(t, dtype=float)
    return float(t[-1] - t[0] + (t[1] - t[0])) if t.size > 1 else 0.0


def knee_bend(samples: int = 400, cycles: float = 1.0, mean: float = 0.76,
              amplitude: float = 0.09, frequency: float = 1.5, m: float = 75.0,
              g: float = 9.81):
    """The default cyclic knee bend X = mean - amplitude*cos(2*pi*frequency*t).

    Returns ``t, X, V, FG`` with V = dX/dt and FG = m*(d2X/dt2 + g) (massless leg, Eq. 10).
    Defaults: 1.5 Hz and 0.18 m peak-to-peak [P: about 0.2 m, 1.5 Hz], centre 0.76 m [A].
    The period is sampled without repeating its end point.
    """
    if samples < 1 or not np.isfinite([cycles, mean, amplitude, frequency, m, g]).all():
        raise InputError("knee_bend needs samples >= 1 and finite arguments")
    if cycles <= 0 or frequency <= 0:
        raise InputError("knee_bend needs cycles > 0 and frequency > 0")
    t = np.arange(samples) * (cycles / frequency / samples)
    w = 2 * np.pi * frequency
    X = mean - amplitude * np.cos(w * t)
    V = amplitude * w * np.sin(w * t)
    FG = m * (amplitude * w**2 * np.cos(w * t) + g)
    return t, X, V, FG
