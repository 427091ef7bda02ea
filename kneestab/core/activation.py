"""Eq. 1 solved for the extensor: which Ee reproduces the ground reaction force for a given Ef.

``FG = Ge Ee fme - Gf Ef fmf`` (Eq. 1) is affine in both activations, so with the flexor's
chosen, the extensor's follows (``ge = Ge fme > 0``, ``gf = Gf fmf > 0``):

    Ee(Ef) = (FG + gf Ef) / ge = p + q Ef,   p = FG / ge,   q = gf / ge.

Both activations lie in [0, 1] exactly for Ef in [max(0, -FG/gf), min(1, (ge - FG)/gf)],
the *reproducing interval* (empty where the lower end exceeds the upper: no activations in
[0, 1] reproduce FG there). This module is the one home of both facts; the activation region,
the cycle study, the optimal co-activation (which needs the affine form p + q Ef inside its
NLP) and the comparison's co-activation sweep use it.
"""
from __future__ import annotations

import numpy as np


class ExtensorForFlexor:
    """Eq. 1 at each sample of a ``Result``; ``forces`` says where both muscles can produce
    force (``ge > 0`` and ``gf > 0``), elsewhere the other quantities are not finite."""

    def __init__(self, FG: np.ndarray, ge: np.ndarray, gf: np.ndarray):
        self.FG, self.ge, self.gf = FG, ge, gf
        self.forces = (ge > 0) & (gf > 0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            self.p = FG / ge        # Ee at Ef = 0
            self.q = gf / ge        # dEe/dEf

    def extensor(self, Ef) -> np.ndarray:
        """Ee reproducing FG with the flexor activation ``Ef`` (Eq. 1)."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return (self.FG + self.gf * np.asarray(Ef, dtype=float)) / self.ge

    def interval(self, affine: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(Ef_low, Ef_high): the flexor activations with both activations in [0, 1]; NaN
        where a muscle has no force, low > high where the interval is empty.

        ``affine``: the same interval as the affine form ``0 <= p + q Ef <= 1`` rounds it,
        ``(-p/q, (1 - p)/q)``: the bounds the optimal co-activation's own constraints imply,
        to the last bit. Its IPOPT solve depends on the last bit of its start (one ulp of FG
        moves the MCR-bi Floquet optimum by 3e-6 and can decide whether it converges)."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if affine:
                low = np.maximum(0.0, -self.p / self.q)
                high = np.minimum(1.0, (1.0 - self.p) / self.q)
            else:
                low = np.maximum(0.0, -self.FG / self.gf)
                high = np.minimum(1.0, (self.ge - self.FG) / self.gf)
        return np.where(self.forces, low, np.nan), np.where(self.forces, high, np.nan)


def extensor_for_flexor(res) -> ExtensorForFlexor:
    """Eq. 1 solved for Ee along a ``Result`` (any activations it was evaluated with)."""
    return ExtensorForFlexor(res.FG, res.Ge * res.fme, res.Gf * res.fmf)
