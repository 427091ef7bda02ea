"""The region of stabilising activations at each instant (beyond the paper's minimum).

With the extensor activation eliminated by Eq. 1, Ee(Ef) = (FG + Gf fmf Ef)/(Ge fme)
(``kneestab.core.activation``), every condition is linear in Ef:

- 0 <= Ef <= 1 and 0 <= Ee(Ef) <= 1 (Eq. 1's reproducing interval);
- Eq. 14 with the stiffness margin k: Ee S - Ef B <= -k, i.e.
  Ef (Gf fmf S/(Ge fme) - B) <= -k - FG S/(Ge fme).

So the admissible flexor activations form one interval [Ef_low, Ef_high] per instant (empty
where low > high). The minimal solution of Eq. 15-16 is its lower end wherever it exists.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneestab._protocol import Reported
from kneestab.core.activation import extensor_for_flexor


@dataclass(frozen=True, repr=False)
class ActivationRegion(Reported):
    """Per sample, the interval [Ef_low, Ef_high] of stabilising flexor activations and the
    extensor activations at its ends (Eq. 1); NaN where no activation stabilises."""
    t: np.ndarray | None
    Ef_low: np.ndarray        # NaN where the region is empty
    Ef_high: np.ndarray
    Ee_low: np.ndarray        # Ee at Ef_low and Ef_high (Eq. 1)
    Ee_high: np.ndarray

    @property
    def exists(self) -> np.ndarray:
        return np.isfinite(self.Ef_low)

    def summary(self) -> dict:
        """Samples, the fraction with a stabilising activation, the widest interval."""
        width = self.width
        return {"samples": int(self.Ef_low.size), "fraction_exists": float(self.exists.mean()),
                "max_width": float(width.max()) if width.size else 0.0}

    @property
    def width(self) -> np.ndarray:
        """Ef_high - Ef_low (0 where the region is a point or empty)."""
        return np.where(self.exists, self.Ef_high - self.Ef_low, 0.0)


def activation_region(res) -> ActivationRegion:
    """The interval of Ef (with Ee from Eq. 1) that reproduces FG, keeps both activations in
    [0, 1] and satisfies Eq. 14 with the model's stiffness margin, at every sample of ``res``
    (a ``Result``; the activations it was evaluated with do not matter)."""
    k = res.model.params["stiffness_margin"]
    eq1 = extensor_for_flexor(res)
    low, high = eq1.interval()          # both activations in [0, 1]
    ge, gf, FG = eq1.ge, eq1.gf, eq1.FG
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # Eq. 14 with margin, Ee S - Ef B <= -k with Ee = (FG + gf Ef)/ge: c Ef <= d
        c = gf * res.S / ge - res.B
        d = -k - FG * res.S / ge
        high = np.where(c > 0, np.minimum(high, d / c), high)
        low = np.where(c < 0, np.maximum(low, d / c), low)
        # a huge FG overflows d/c to inf or NaN: only NaN needs saying (inf empties the region)
        empty = ~eq1.forces | (low > high) | ((c == 0) & (d < 0)) | np.isnan(low) \
            | np.isnan(high)
    low = np.where(empty, np.nan, low)
    high = np.where(empty, np.nan, high)
    return ActivationRegion(res.t, low, high, eq1.extensor(low), eq1.extensor(high))
