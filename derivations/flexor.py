"""Flexor arrangements (paper Sect. 2.3): how the flexor's length and force follow the state.

Every flexor pulls with the knee geometric function G_f (its contribution to FG is through the
knee, Eq. 1). They differ in the muscle path that sets its length and shortening velocity:

- ``mono``: the straight knee flexor of the geometry; l_mf' = G_f, v_mf = -G_f V.
- ``bi`` (the paper's approximation): the hamstrings' hip moment arm is about twice the knee
  moment arm and in a vertical knee bend the hip flexes about half as much as the knee, so the
  length is constant: l_mf = lopt_f, v_mf = 0, fmf = fl(lopt_f) fH(0) and
  dfmf/dX = dfmf/dV = 0.
- ``bi_geometric``: the knee path plus hip moment arm x hip flexion angle, with the hip moment
  arm = hip_knee_ratio x the knee moment arm at the flexor's optimum angle: the geometry the
  approximation stands for, so the approximation can be checked.
"""
from __future__ import annotations

import sympy as sp

from .muscle import ForceLength, HillForceVelocity
from .parameters import Parameter
from .program import Jets


def hip_flexion(pts):
    """Hip flexion with the trunk along the hip-ankle line: angle between the thigh axis
    (hip -> knee, -y in the femur frame) and the hip -> ankle direction."""
    hip, ankle = pts["hip"], pts["ankle"]
    return sp.atan2(hip[0] - ankle[0], hip[1] - ankle[1])


class Monoarticular:
    name = "mono"
    parameters: list = []

    def force(self, Gf, lmf, V, curve_args):
        fl_args, fv_args = curve_args
        return ForceLength(lmf, *fl_args) * HillForceVelocity(-Gf * V, *fv_args)

    def prepare(self, prog, geometry, q_opt, derived):
        return {}

    def path(self, pts, derived, let):
        return pts["lf"]


class BiarticularApproximation:
    name = "bi"
    parameters: list = []

    def force(self, Gf, lmf, V, curve_args):
        (lmin, lopt, dlopt, lmax), fv_args = curve_args
        return ForceLength(lopt, lmin, lopt, dlopt, lmax) * HillForceVelocity(0, *fv_args)

    def prepare(self, prog, geometry, q_opt, derived):
        return {}

    def path(self, pts, derived, let):
        return None  # constant length


class BiarticularGeometric:
    name = "bi_geometric"
    parameters = [Parameter("hip_knee_ratio", 2.0, "1",
                            "hamstrings' hip moment arm / knee moment arm (bi_geometric)",
                            "[P] Günther 1997, as cited in the paper", r"\rho_{hk}")]

    def force(self, Gf, lmf, V, curve_args):
        fl_args, fv_args = curve_args
        X = sp.Symbol("X", real=True)
        return ForceLength(lmf, *fl_args) * HillForceVelocity(-sp.diff(lmf, X) * V, *fv_args)

    def prepare(self, prog, geometry, q_opt, derived):
        """Hip moment arm from the knee moment arm |dl_f/dflexion| at the optimum angle."""
        jets = Jets(prog, q_opt, prefix="hiparm_")
        pts = geometry.build(q_opt, derived, jets.assign)
        flexion = jets.assign("flexion", geometry.flexion(q_opt))
        arm = prog.assign("knee_flexor_arm_opt", sp.Abs(jets.d(pts["lf"]) / jets.d(flexion)))
        ratio = sp.Symbol("hip_knee_ratio", positive=True)
        return {"hip_moment_arm": prog.assign("hip_moment_arm", ratio * arm)}

    def path(self, pts, derived, let):
        return let("lf_total", pts["lf"] + derived["hip_moment_arm"] * hip_flexion(pts))


FLEXORS = {cls.name: cls for cls in (Monoarticular, BiarticularApproximation, BiarticularGeometric)}
