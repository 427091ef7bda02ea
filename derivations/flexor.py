"""Flexor arrangements (paper Sect. 2.3): how the flexor force depends on the state.

A flexor module gives the maximal flexor force ``fmf`` as a SymPy expression of the abstract
functions G_f(X) and l_mf(X), so ``B = d(G_f fmf)/dX`` follows by the chain rule.
"""
from __future__ import annotations

from .muscle import ForceLength, HillForceVelocity


class Monoarticular:
    """Straight knee flexor: length from the knee geometry, shortening velocity -G_f V."""
    name = "mono"
    parameters: list = []

    def force(self, Gf, lmf, V, curve_args):
        fl_args, fv_args = curve_args
        return ForceLength(lmf, *fl_args) * HillForceVelocity(-Gf * V, *fv_args)

    def shortening_velocity(self, Gf, V):
        return -Gf * V
