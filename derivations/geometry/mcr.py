"""Moving centre of rotation: Menschik's crossed four-bar with a point patella (paper Fig. 2).

Frames: x anterior, y proximal, metres; the femur is fixed; femur and tibia frames coincide
at full extension. Hip at (0, lo) in the femur frame, ankle at (0, -lu) in the tibia frame.

- The cruciate ligaments ACL (A_f -> A_t) and PCL (P_f -> P_t) are inextensible links between
  femur and tibia. For a tibia flexion angle theta (clockwise rotation of the tibia frame) the
  tibial ACL point lies on the circle of radius |ACL| about A_f and, shifted by the rotated
  tibial link, on the circle of radius |PCL| about P_f: the pose is the intersection of two
  circles, on the branch that gives the identity at theta = 0.
- Instantaneous centre of rotation (ICR): the crossing of the two ligament lines.
- Patella: a point on a femur-fixed circle (trochlea), joined to the tibial tuberosity by an
  inextensible tendon (anterior intersection of the two circles); the quadriceps runs from the
  patella to its femoral origin, so l_e = |QP| + L_pt.
- Monoarticular flexor: a straight line from its femoral origin to its tibial insertion.

The knee coordinate is theta itself. X(theta) has no closed-form inverse: Newton in the
hinge-equivalent flexion psi(X) = 2 asin(sqrt(((lo+lu)^2 - X^2)/(4 lo lu))), which stays well
conditioned near full extension where dX/dtheta -> 0, started from a piecewise-linear table of
psi(theta) computed once per parameter set. The valid range is flexion_min..flexion_max.
"""
from __future__ import annotations

import math

import sympy as sp

from ..parameters import ASSUMED, KNEEEXT, Parameter
from ..program import Program, Select
from . import MAX_LENGTH_RATIO, segment_constraints

NAME = "mcr"
MENSCHIK = "[A] inside published ACL 26-38 mm, PCL 37.7+-1.9 mm, link ratio ~1.45"


def _xy(prefix, x, y, description, source=ASSUMED, internal=True):
    label = prefix.replace("_", " ")
    return [Parameter(f"{prefix}_{c}", value, "m", f"{description}, {c} ({side})", source,
                      rf"{c}_{{\text{{{label}}}}}", domain="real", knee_internal=internal)
            for c, value, side in (("x", x, "anterior"), ("y", y, "proximal"))]


PARAMETERS = [
    Parameter("lo", 0.43, "m", "thigh length: hip at (0, lo) in the femur frame", KNEEEXT, "l_o"),
    Parameter("lu", 0.43, "m", "shank length: ankle at (0, -lu) in the tibia frame", KNEEEXT, "l_u"),
    *_xy("acl_femur", -0.012, 0.028, "ACL femoral attachment (femur frame)", MENSCHIK),
    *_xy("acl_tibia", 0.010, 0.000, "ACL tibial attachment (tibia frame)", MENSCHIK),
    *_xy("pcl_femur", 0.008, 0.020, "PCL femoral attachment (femur frame)", MENSCHIK),
    *_xy("pcl_tibia", -0.020, -0.006, "PCL tibial attachment (tibia frame)", MENSCHIK),
    *_xy("trochlea", 0.0, 0.025, "centre of the circle the patella slides on (femur frame)"),
    Parameter("trochlea_radius", 0.045, "m", "radius of the patella's circle", ASSUMED,
              r"R_{pf}", knee_internal=True),
    *_xy("tuberosity", 0.032, -0.028, "tibial tuberosity, patellar-tendon insertion (tibia frame)"),
    Parameter("patellar_tendon_length", 0.070, "m", "patella to tuberosity (inextensible)",
              ASSUMED, r"L_{pt}", knee_internal=True),
    *_xy("quadriceps_origin", 0.020, 0.430, "quadriceps femoral origin (femur frame)",
         internal=False),
    *_xy("flexor_origin", -0.030, 0.430, "flexor femoral origin (femur frame)", internal=False),
    *_xy("flexor_insertion", -0.035, -0.020, "flexor tibial insertion (tibia frame)"),
    Parameter("flexion_min", math.radians(1.0), "rad",
              "start of the valid flexion range: at full extension the ICR lies on the "
              "hip-ankle line, G_e grows without bound and X(theta) is flat", ASSUMED,
              r"\theta_{\min}", domain="nonnegative"),
    Parameter("flexion_max", math.radians(100.0), "rad",
              "end of the valid flexion range (the point patella fails beyond ~100 deg)",
              ASSUMED, r"\theta_{\max}"),
]
P = {p.name: p.symbol for p in PARAMETERS}
lo, lu = P["lo"], P["lu"]

#: knee depth (anteroposterior, caliper) of the default geometry, for scaling [A]
REFERENCE_KNEE_DEPTH = 0.10
#: nodes of the initial-guess table, of the validity checks; Newton steps
GUESS_NODES, CHECK_NODES, STEPS = 9, 41, 4


def _vec(name):
    return sp.Matrix([P[f"{name}_x"], P[f"{name}_y"]])


def _perp(v):
    return sp.Matrix([-v[1], v[0]])


def _identity(name, expr):
    return expr


def rotation(theta):
    """Tibia frame -> femur frame rotation for flexion theta (clockwise)."""
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, s], [-s, c]])


def ligament_lengths():
    return ((_vec("acl_femur") - _vec("acl_tibia")).norm(),
            (_vec("pcl_femur") - _vec("pcl_tibia")).norm())


def _circle_intersection(c1, r1, c2, r2, sign, let, name):
    """Intersection of circles (c1, r1), (c2, r2): c1 + a D + sign h perp(D), D = c2 - c1.
    Also returns h^2 (> 0 iff the circles cross)."""
    D = c2 - c1
    d2 = let(f"{name}_d2", D.dot(D))
    a = let(f"{name}_a", (r1**2 - r2**2 + d2) / (2 * d2))
    h2 = let(f"{name}_h2", r1**2 / d2 - a**2)
    h = let(f"{name}_h", sp.sqrt(h2))
    p = c1 + a * D + sign * h * _perp(D)
    return sp.Matrix([let(f"{name}_x", p[0]), let(f"{name}_y", p[1])]), h2


def _node(k: int, count: int):
    """k-th of ``count`` equally spaced flexion angles over flexion_min..flexion_max."""
    return P["flexion_min"] + (P["flexion_max"] - P["flexion_min"]) * sp.Rational(k, count - 1)


def branch_sign():
    """The four-bar branch: the side of line c1-c2 on which the tibial ACL point lies at
    full extension (+1 or -1); kept for the whole range."""
    La, Lp = ligament_lengths()
    c1 = _vec("acl_femur")
    c2 = _vec("pcl_femur") - (_vec("pcl_tibia") - _vec("acl_tibia"))
    D, r = c2 - c1, _vec("acl_tibia") - c1
    return sp.sign(D[0] * r[1] - D[1] * r[0])


def build(theta, branch, let=_identity):
    """All points and lengths at flexion theta. ``let(name, expr)`` names intermediate
    values (program symbols with derivatives) or, by default, returns explicit formulas."""
    La, Lp = ligament_lengths()
    R = rotation(theta)
    w = R * (_vec("pcl_tibia") - _vec("acl_tibia"))
    acl_t, fourbar_h2 = _circle_intersection(_vec("acl_femur"), La, _vec("pcl_femur") - w, Lp,
                                             branch, let, "acl_t")
    shift = acl_t - R * _vec("acl_tibia")              # tibia frame origin in the femur frame

    def tibia(v, name):
        p = R * v + shift
        return sp.Matrix([let(f"{name}_x", p[0]), let(f"{name}_y", p[1])])

    pcl_t = acl_t + w
    ankle = tibia(sp.Matrix([0, -lu]), "ankle")
    tub = tibia(_vec("tuberosity"), "tub")
    patella, patella_h2 = _circle_intersection(_vec("trochlea"), P["trochlea_radius"], tub,
                                               P["patellar_tendon_length"], 1, let, "patella")
    flex_ins = tibia(_vec("flexor_insertion"), "flex_ins")
    hip = sp.Matrix([0, lo])
    X2 = let("X2", (hip - ankle).dot(hip - ankle))
    quad = _vec("quadriceps_origin") - patella
    flex = _vec("flexor_origin") - flex_ins
    return {
        "hip": hip, "ankle": ankle, "acl_tibia": acl_t, "pcl_tibia": pcl_t, "tuberosity": tub,
        "patella": patella, "flexor_insertion": flex_ins, "X2": X2,
        "X": let("X_q", sp.sqrt(X2)),
        "le": let("le_q", sp.sqrt(quad.dot(quad)) + P["patellar_tendon_length"]),
        "lf": let("lf_q", sp.sqrt(flex.dot(flex))),
        "fourbar_h2": fourbar_h2, "patella_h2": patella_h2, "rotation": R, "shift": shift,
    }


def equivalent_flexion(X2):
    """Hinge-equivalent flexion psi of a leg extension (from X^2): 0 at X = lo + lu.
    (Abs: rounding may make the difference -0 at full extension; its derivative is sign.)"""
    return 2 * sp.asin(sp.sqrt(sp.Abs((lo + lu) ** 2 - X2) / (4 * lo * lu)))


def icr(pts):
    """Crossing of the ligament lines A_f-A_t and P_f-P_t, and the line parameters s, u
    (0 < s, u < 1: the crossing lies between the attachments, the ligaments are crossed)."""
    Af, Pf = _vec("acl_femur"), _vec("pcl_femur")
    d1, d2 = pts["acl_tibia"] - Af, pts["pcl_tibia"] - Pf
    rhs = Pf - Af
    det = d1[0] * (-d2[1]) - (-d2[0]) * d1[1]
    s = (rhs[0] * (-d2[1]) - (-d2[0]) * rhs[1]) / det
    u = (d1[0] * rhs[1] - d1[1] * rhs[0]) / det
    return Af + s * d1, s, u


def _line_distance(p, a, b):
    d = b - a
    return (sp.Abs(d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0]), evaluate=False)
            / sp.sqrt(d.dot(d)))


class Geometry:
    """Hooks the pipeline needs from a knee: see ``derivations.variant``."""
    name = NAME
    parameters = PARAMETERS
    coordinate_name = "theta"
    reference_knee_depth = REFERENCE_KNEE_DEPTH
    valid_range = {"closed": True, "note": "flexion between flexion_min and flexion_max"}

    def prepare(self, prog: Program):
        branch = prog.assign("fourbar_branch", branch_sign())
        derived = {"fourbar_branch": branch}
        for k in range(GUESS_NODES):
            X2 = build(_node(k, GUESS_NODES), branch, prog.namer(f"guess{k}"))["X2"]
            derived[f"psi_node_{k}"] = prog.assign(f"psi_node_{k}", equivalent_flexion(X2))
        self._branch = branch
        return derived

    def extension_range(self, prog: Program):
        """Closed interval X(flexion_max) <= X <= X(flexion_min)."""
        return (build(P["flexion_max"], self._branch, prog.namer("range_lo"))["X"],
                build(P["flexion_min"], self._branch, prog.namer("range_hi"))["X"])

    def coordinate_from_flexion(self, prog: Program, name: str, flexion, derived):
        return prog.assign(name, flexion)

    def coordinate_from_extension(self, prog: Program, X, derived):
        """theta from X: Newton on psi(X(theta)) = psi(X), started on the table."""
        psi = prog.assign("psi_measured", equivalent_flexion(X**2))
        nodes = [derived[f"psi_node_{k}"] for k in range(GUESS_NODES)]
        step = (P["flexion_max"] - P["flexion_min"]) / (GUESS_NODES - 1)
        guess = sp.Integer(0)
        for k in reversed(range(GUESS_NODES - 1)):  # piecewise linear in psi
            segment = P["flexion_min"] + step * (k + (psi - nodes[k]) / (nodes[k + 1] - nodes[k]))
            guess = segment if k == GUESS_NODES - 2 else Select(psi < nodes[k + 1], segment,
                                                                 guess)
        branch = derived["fourbar_branch"]
        return prog.newton("theta", lambda t: equivalent_flexion(build(t, branch)["X2"]) - psi,
                           guess, STEPS)

    def flexion(self, q):
        return q

    def build(self, q, derived, let=_identity):
        return build(q, derived["fourbar_branch"], let)

    def constraints(self, prog: Program):
        """Validity over flexion_min..flexion_max, checked at CHECK_NODES angles."""
        nodes = [build(_node(k, CHECK_NODES), self._branch, prog.namer(f"check{k}"))
                 for k in range(CHECK_NODES)]
        crossing = []
        for k, pts in enumerate(nodes):
            _, s, u = icr(pts)
            s, u = prog.assign(f"check{k}_s", s), prog.assign(f"check{k}_u", u)
            crossing += [s, 1 - s, u, 1 - u]
        falling = [nodes[k]["X2"] - nodes[k + 1]["X2"] for k in range(CHECK_NODES - 1)]

        def smallest(name, items):  # pairwise, as program steps: a 164-argument Min is slow
            while len(items) > 1:
                items = [prog.assign(f"{name}{len(items)}_{i}", sp.Min(*items[i:i + 2]))
                         for i in range(0, len(items), 2)]
            return items[0]

        shortest = prog.assign("shortest_ligament", sp.Min(*ligament_lengths()))
        r = MAX_LENGTH_RATIO
        return [
            *segment_constraints(lo, lu),
            (r * shortest - (lo + lu), "lo + lu <= 1e6*(shorter cruciate ligament) (leg "
             "per knee size; beyond it X(theta) rounds away the four-bar's motion)", False),
            (sp.pi - P["flexion_max"], "flexion_max < pi", True),
            (P["flexion_max"] - P["flexion_min"], "flexion_min < flexion_max", True),
            (smallest("min_fourbar", [p["fourbar_h2"] for p in nodes]),
             "the four-bar closes over the flexion range (ligaments long enough to connect)", True),
            (smallest("min_crossing", crossing),
             "the cruciate ligaments stay crossed over the flexion range", True),
            (smallest("min_patella", [p["patella_h2"] for p in nodes]),
             "the patella circle and the patellar tendon meet over the flexion range", True),
            (smallest("min_falling", falling),
             "X decreases monotonically with flexion over the flexion range", True),
        ]

    def kinematics(self, q, derived, let=_identity):
        """Moment arms about the ICR and the patella force ratio (femur frame)."""
        pts = self.build(q, derived, let)
        centre, _, _ = icr(pts)
        patella, tub = pts["patella"], pts["tuberosity"]
        u_q = _vec("quadriceps_origin") - patella
        u_t = tub - patella
        n = patella - _vec("trochlea")

        def cross(a, b):
            return a[0] * b[1] - a[1] * b[0]

        # force balance at the patella: Fq u_q + Fpt u_t + N n = 0 (unit vectors); cross with n
        ratio = -(cross(u_q, n) / sp.sqrt(u_q.dot(u_q))) / (cross(u_t, n) / sp.sqrt(u_t.dot(u_t)))
        on_tibia = pts["rotation"].T * (centre - pts["shift"])
        drawn = {f"{name}_{c}": pts[key][i] for name, key in (
            ("acl_tibia_pos", "acl_tibia"), ("pcl_tibia_pos", "pcl_tibia"),
            ("patella", "patella"), ("tuberosity", "tuberosity"), ("ankle", "ankle"))
            for i, c in enumerate("xy")}
        return {**drawn,
            "icr_x": centre[0], "icr_y": centre[1],
            "icr_tibia_x": on_tibia[0], "icr_tibia_y": on_tibia[1],
            "tendon_moment_arm": _line_distance(centre, patella, tub),
            "flexor_moment_arm": _line_distance(centre, _vec("flexor_origin"),
                                                pts["flexor_insertion"]),
            "grf_moment_arm": _line_distance(centre, pts["hip"], pts["ankle"]),
            "patella_force_ratio": ratio,
        }
