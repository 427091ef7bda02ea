"""Eq. 1 solved for the extensor: which Ee reproduces the ground reaction force for a given Ef.

``FG = Ge Ee fme - Gf Ef fmf`` (Eq. 1) is affine in both activations, so with the flexor's
chosen, the extensor's follows:

    Ee(Ef) = p + q Ef,   p = FG / (Ge fme),   q = Gf fmf / (Ge fme)   (Ge fme > 0, Gf fmf > 0).

Both activations lie in [0, 1] exactly for Ef in [max(0, -p/q), min(1, (1 - p)/q)], the
*reproducing interval* (empty where the lower end exceeds the upper: no activations in [0, 1]
reproduce FG there). This module is the one home of both facts; the activation region, the
cycle study, the optimal co-activation and the comparison's co-activation sweep use it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ExtensorForFlexor:
    """Eq. 1 at each sample of a ``Result``: ``Ee = p + q Ef``; ``forces`` says where both
    muscles can produce force (``Ge fme > 0`` and ``Gf fmf > 0``), elsewhere p and q are not
    finite."""
    p: np.ndarray
    q: np.ndarray
    forces: np.ndarray

    def extensor(self, Ef) -> np.ndarray:
        """Ee reproducing FG with the flexor activation ``Ef`` (Eq. 1)."""
        return self.p + self.q * np.asarray(Ef, dtype=float)

    def interval(self) -> tuple[np.ndarray, np.ndarray]:
        """(Ef_low, Ef_high): the flexor activations with both activations in [0, 1]; NaN
        where a muscle has no force, low > high where the interval is empty."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            low = np.maximum(0.0, -self.p / self.q)
            high = np.minimum(1.0, (1.0 - self.p) / self.q)
        return np.where(self.forces, low, np.nan), np.where(self.forces, high, np.nan)

    def reproducible(self) -> np.ndarray:
        """Samples where some activations in [0, 1] reproduce FG."""
        low, high = self.interval()
        return self.forces & (low <= high)


def extensor_for_flexor(res) -> ExtensorForFlexor:
    """Eq. 1 solved for Ee along a ``Result`` (any activations it was evaluated with)."""
    ge, gf = res.Ge * res.fme, res.Gf * res.fmf
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return ExtensorForFlexor(res.FG / ge, gf / ge, (ge > 0) & (gf > 0))
