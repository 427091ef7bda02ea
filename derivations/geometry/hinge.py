"""Hinge knee with a point patella (Sust et al. 1997; paper Fig. 1, Eq. 3-4).

Femur frame: knee centre K at the origin, x anterior, y proximal, hip H = (0, lo).
The knee angle alpha is pi for the straight leg; the shank points along
(-sin alpha, cos alpha), so flexion moves the ankle posteriorly.

The knee coordinate is the patella angle beta, the angle between PK and each tendon
(frictionless pulley: equal angles on both sides). From the triangles OKP and TKP,
alpha(beta) = 2 beta + asin(r/ko sin beta) + asin(r/ku sin beta); beta(alpha) has no closed
form, so the kernel inverts it by Newton in alpha (better conditioned than X near the
straight leg, where dX/dalpha -> 0).
"""
from __future__ import annotations

import math

import sympy as sp

from ..parameters import ASSUMED, KNEEEXT, Parameter
from ..program import Program
from . import segment_constraints

NAME = "hinge"
PARAMETERS = [
    Parameter("lo", 0.43, "m", "thigh length, hip to knee centre", KNEEEXT, r"l_o"),
    Parameter("lu", 0.43, "m", "shank length, knee centre to ankle", KNEEEXT, r"l_u"),
    Parameter("ko", 0.43, "m", "knee centre to the extensor origin along the thigh axis",
              KNEEEXT, r"k_o"),
    Parameter("ku", 0.08, "m", "knee centre to the patellar-tendon insertion along the shank",
              KNEEEXT, r"k_u", knee_internal=True),
    Parameter("r", 0.37 / (2 * math.pi), "m",
              "knee centre to the mid-patella (= 0.37/2π; r ≤ ku, r ≤ ko)", KNEEEXT, r"r",
              knee_internal=True),
    Parameter("kof", 0.43, "m", "knee centre to the flexor origin along the thigh axis",
              ASSUMED, r"k_{of}"),
    Parameter("kuf", 0.04, "m", "knee centre to the flexor insertion along the shank axis",
              ASSUMED, r"k_{uf}", knee_internal=True),
]
lo, lu, ko, ku, r, kof, kuf = (p.symbol for p in PARAMETERS)

#: Newton steps: for beta(pi) from the small-angle guess, and from the interpolated guess.
STEPS_COLD, STEPS_WARM = 8, 3


def knee_angle(beta):
    """alpha(beta) from the two triangles OKP and TKP (sine rule)."""
    return 2 * beta + sp.asin(r / ko * sp.sin(beta)) + sp.asin(r / ku * sp.sin(beta))


def _identity(name, expr):
    return expr


def _distance(p, q):
    d = p - q
    return sp.sqrt(d[0] ** 2 + d[1] ** 2)


def build(beta, let=_identity):
    """All points and path lengths at patella angle beta (femur frame). ``let(name, expr)``
    names intermediate values (program symbols with derivatives) or returns the formula."""
    alpha = knee_angle(beta)
    shank = sp.Matrix([-sp.sin(alpha), sp.cos(alpha)])
    thigh = sp.Matrix([0, 1])
    phi = sp.pi - beta - sp.asin(r / ko * sp.sin(beta))  # angle OKP, opening anteriorly
    pts = {
        "knee": sp.Matrix([0, 0]),
        "hip": lo * thigh,
        "ankle": lu * shank,
        "extensor_origin": ko * thigh,
        "patella": r * sp.Matrix([sp.sin(phi), sp.cos(phi)]),
        "tendon_insertion": ku * shank,
        "flexor_origin": kof * thigh,
        "flexor_insertion": kuf * shank,
    }
    pts["ankle"] = sp.Matrix([let("ankle_x", pts["ankle"][0]), let("ankle_y", pts["ankle"][1])])
    pts["X"] = let("X_q", _distance(pts["hip"], pts["ankle"]))
    # quadriceps + patellar tendon over the patella; straight monoarticular flexor
    pts["le"] = let("le_q", _distance(pts["extensor_origin"], pts["patella"])
                    + _distance(pts["patella"], pts["tendon_insertion"]))
    pts["lf"] = let("lf_q", _distance(pts["flexor_origin"], pts["flexor_insertion"]))
    return pts


def points(beta):
    return build(beta)


def leg_extension(beta):
    """X = |hip - ankle|."""
    return build(beta)["X"]


def extensor_path(beta):
    """Quadriceps + patellar tendon path: |O P| + |P T|."""
    return build(beta)["le"]


def flexor_path(beta):
    """Straight monoarticular flexor between its femoral and tibial attachments."""
    return build(beta)["lf"]


def paper_forms(beta):
    """The paper's printed Eq. 3 and Eq. 4, for checking the virtual-work result."""
    alpha = knee_angle(beta)
    X = sp.sqrt(lo**2 + lu**2 - 2 * lo * lu * sp.cos(alpha))
    lf = sp.sqrt(kof**2 + kuf**2 - kof * kuf / (lo * lu) * (lo**2 + lu**2 - X**2))
    return {"Ge": r * sp.sin(beta) * X / (lo * lu * sp.sin(alpha)),
            "Gf": kof * kuf * X / (lo * lu * lf)}


def constraints():
    """(expression, message, strict): expression > 0 (strict) or >= 0 must hold.

    r = ku is allowed (the KneeExt defaults have it): asin(r/ku sin beta) stays defined
    because beta < pi/2 over the whole range."""
    return [(ko - r, "r <= ko (patella within the extensor origin distance)", False),
            (ku - r, "r <= ku (patella within the tendon insertion distance)", False),
            *segment_constraints(lo, lu)]


def angle_from_extension(X):
    """alpha from the measured X (law of cosines), the Newton target."""
    return sp.acos((lo**2 + lu**2 - X**2) / (2 * lo * lu))


class Geometry:
    """Hooks the pipeline needs from a knee: see ``derivations.variant``."""
    name = NAME
    parameters = PARAMETERS
    coordinate_name = "beta"
    reference_knee_depth = 0.10  # [A] knee depth the defaults (r, ku, kuf) stand for
    #: open interval: Ge -> inf at the straight leg
    valid_range = {"closed": False, "note": "the knee must not be fully straight: X < lo + lu"}

    def prepare(self, prog: Program):
        """Parameter-only quantities, computed once per parameter set."""
        beta_straight = prog.newton(
            "beta_straight", lambda b: knee_angle(b) - sp.pi,
            sp.pi / (2 + r / ko + r / ku), STEPS_COLD)
        return {"beta_straight": beta_straight}

    def extension_range(self, prog):
        """Open interval of X: knee angle strictly between 0 and pi (Ge -> inf at pi)."""
        return sp.Abs(lo - lu), lo + lu

    def coordinate_from_flexion(self, prog: Program, name: str, flexion, derived):
        """beta at a given knee flexion angle (pi - alpha)."""
        alpha = sp.pi - flexion
        return prog.newton(name, lambda b: knee_angle(b) - alpha,
                           derived["beta_straight"] * alpha / sp.pi, STEPS_COLD)

    def coordinate_from_extension(self, prog: Program, X, derived):
        """beta from X: Newton on alpha(beta) = alpha(X), started on the chord
        beta = beta_straight * alpha / pi (exact at both ends of the range)."""
        alpha = prog.assign("alpha_measured", angle_from_extension(X))
        return prog.newton("beta", lambda b: knee_angle(b) - alpha,
                           derived["beta_straight"] * alpha / sp.pi, STEPS_WARM)

    def flexion(self, q):
        return sp.pi - knee_angle(q)

    def build(self, q, derived, let=_identity):
        return build(q, let)

    def kinematics(self, q, derived, let=_identity):
        """Moment arms about the knee centre K (the fixed centre of rotation)."""
        pts = build(q, let)
        alpha = knee_angle(q)
        drawn = {f"{name}_{c}": pts[key][i] for name, key in (
            ("acl_tibia_pos", "knee"), ("pcl_tibia_pos", "knee"), ("patella", "patella"),
            ("tuberosity", "tendon_insertion"), ("ankle", "ankle")) for i, c in enumerate("xy")}
        return {**drawn,
            "icr_x": sp.Integer(0), "icr_y": sp.Integer(0),
            "icr_tibia_x": sp.Integer(0), "icr_tibia_y": sp.Integer(0),
            "tendon_moment_arm": r * sp.sin(q),
            "flexor_moment_arm": kof * kuf * sp.sin(alpha) / pts["lf"],
            "grf_moment_arm": lo * lu * sp.sin(alpha) / pts["X"],
            "patella_force_ratio": sp.Integer(1),  # frictionless pulley: equal tensions
        }

    leg_extension = staticmethod(leg_extension)
    def constraints(self, prog):
        return constraints()
    paper_forms = staticmethod(paper_forms)
    knee_angle = staticmethod(knee_angle)
    points = staticmethod(points)
