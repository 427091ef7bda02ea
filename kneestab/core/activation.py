"""Eq. 1 solved for the extensor: which Ee reproduces the ground reaction force for a given Ef.

``FG = Ge Ee fme - Gf Ef fmf`` (Eq. 1) is affine in both activations, so with the flexor's
chosen, the extensor's follows (``ge = Ge fme > 0``, ``gf = Gf fmf > 0``):

    Ee(Ef) = (FG + gf Ef) / ge = p + q Ef,   p = FG / ge,   q = gf / ge.

Both activations lie in [0, 1] exactly for Ef in [max(0, -FG/gf), min(1, (ge - FG)/gf)],
the *reproducing interval* (empty where the lower end exceeds the upper: no activations in
[0, 1] reproduce FG there). This module is the one home of both facts; the activation region,
the cycle study, the optimal co-activation (which needs the affine form p + q Ef inside its
NLP) and the comparison's co-activation sweep use it.

It is also the home of what Eq. 1 says about co-activation for the biarticular flexor
(``biarticular_condition``): with the stabilising flexor of Eq. 15 substituted, Eq. 1 can
reproduce FG > 0 only where ``d ln(Ge fme)/dX < d ln Gf/dX``, whatever the flexor's strength.
"""
from __future__ import annotations

import numpy as np

from kneestab.core.latex import unavailable_message
from kneestab.errors import InputError

#: the condition's name in the generated metadata (``kneestab.latex`` prints it)
BI_CONDITION = "bi_condition"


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


def biarticular_condition(res) -> np.ndarray:
    """Where a stabilising co-activation can exist with the biarticular flexor: the samples
    of ``res`` (a ``Result`` of a ``flexor="bi"`` model) where

        d ln(Ge fme)/dX < d ln Gf/dX,   i.e.   S/(Ge fme) < (dGf/dX)/Gf,

    the analytic reason behind the biarticular variants' unstable stretches
    (``kneestab.latex("bi_condition", flexor="bi")``).

    Derivation (``derivations/variant.py``, ``biarticular_condition``, checked symbolically
    on the kernels' own expressions by ``make derive``): a flexor must co-activate where the
    extensor alone violates Eq. 14 (Ee S + k > 0, k the stiffness margin >= 0); Eq. 14 then
    needs B > 0 and Ef >= (Ee S + k)/B, and Eq. 1, FG = Ee Ge fme - Ef Gf fmf, gives

        Ee (Ge fme - Gf fmf S/B) >= FG + Gf fmf k/B > 0    for FG > 0,

    so Eq. 15's case-1 denominator must be positive. The biarticular flexor's force is
    constant (dfmf/dX = dfmf/dV = 0), so B = fmf dGf/dX and fmf cancels:

        (Ge fme - Gf fmf S/B)/(Ge fme) = 1 - (Gf/(dGf/dX)) S/(Ge fme),

    positive exactly where the condition holds (Ge fme > 0, Gf > 0, dGf/dX > 0). It does
    not depend on the flexor's strength (fiso_f, vmax_f, pmax_f, its force-length factor)
    nor on the stiffness margin: where it fails (with FG > 0 and S > 0) no activations,
    however strong the flexor, reproduce FG and satisfy Eq. 14. It is necessary, not
    sufficient: where it holds, the strength decides whether Ee and Ef stay <= 1. Where
    S <= 0 and dGf/dX > 0 it holds trivially (the extensor alone is stable).

    Parameters
    ----------
    res : Result
        A result of a model whose flexor has constant force (``flexor="bi"``).

    Returns
    -------
    numpy.ndarray
        Bool per sample: the condition holds. False where Ge fme <= 0 or Gf <= 0 (no
        extensor force or a flexor pulling the wrong way: the logarithms do not exist) and
        where an input is NaN.

    Raises
    ------
    InputError
        For a model whose flexor's force varies with X or V (``mono``, ``bi_geometric``):
        its strength does not cancel, and the message says why (the generated metadata's
        reason).
    """
    model = res.model
    if BI_CONDITION in model.metadata["conditions_unavailable"]:
        raise InputError(unavailable_message(BI_CONDITION, model.knee, model.flexor,
                                             "biarticular_condition"))
    ge, Gf = res.Ge * res.fme, res.Gf
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        holds = res.S / ge < res.dGf_dX / Gf
    return holds & (ge > 0) & (Gf > 0)
