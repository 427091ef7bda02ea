"""Is this knee plausible? (kneestab.core.plausibility, Model.plausibility)

The values are checked against hand calculations written out here in NumPy, independent of the
derivations and the kernels: the hinge's Sust pulley (the patella angle beta from the knee
angle by brentq), and the Menschik four-bar in closed form (the tibia's pose from the two
ligament circles, the ICR as the crossing of the ligament lines, the patella on the trochlea
circle joined to the tuberosity by the tendon, Fpt/Fq from the force balance along the
circle's tangent, the moment arms about the ICR)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import kneestab
from kneestab.core import flexion
from kneestab.core import parameter_space as space
from kneestab.core import plausibility as pl
from kneestab.core.plausibility import BANDS, VALUE_KEYS, Plausibility
from kneestab.errors import InputError, ParameterError
from kneestab.kernels import artefacts

DEG = math.pi / 180
#: point values against the hand calculation (relative): the inversion reaches the target
#: flexion to 1e-12 rad
POINT_RTOL = 1e-9
#: interval extrema: the quartic through the five grid values (2.5 deg apart) about the
#: grid's extremum; measured 4e-9 of the value on the defaults (an extremum at an end of the
#: interval is a point value)
EXTREMUM_RTOL = 1e-7


# --- hand calculations -----------------------------------------------------------------------
def _distance(p, a, b):
    """Distance of point p from the line through a and b."""
    d = b - a
    return abs(d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0])) / math.hypot(*d)


def _angle(u, v):
    return math.acos(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)))


def hinge_at(flexion: float, p) -> dict:
    """The hinge knee (Sust et al. 1997) at ``flexion``: K at the origin, the thigh axis
    along +y, the shank axis at the knee angle alpha from it; the patella P at distance r
    from K, where both tendons make the angle beta with PK."""
    r, ko, ku = p["r"], p["ko"], p["ku"]
    alpha = math.pi - flexion

    def residual(b):
        return 2 * b + math.asin(r / ko * math.sin(b)) + math.asin(r / ku * math.sin(b)) - alpha

    beta = brentq(residual, 0.0, math.pi / 2, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    eo, eu = np.array([0.0, 1.0]), np.array([math.sin(alpha), math.cos(alpha)])
    K, O, T = np.zeros(2), ko * eo, ku * eu
    gamma = math.pi - beta - math.asin(r / ko * math.sin(beta))     # angle OKP, away from T
    P = r * np.array([-math.sin(gamma), math.cos(gamma)])
    # the pulley: both tendons at beta to PK (a check of the construction itself)
    assert _angle(O - P, K - P) == pytest.approx(beta, abs=1e-12)
    assert _angle(T - P, K - P) == pytest.approx(beta, abs=1e-12)
    arm = _distance(K, P, T)
    assert arm == pytest.approx(r * math.sin(beta), rel=1e-12)
    F, I = p["kof"] * eo, p["kuf"] * eu
    X = math.sqrt(p["lo"] ** 2 + p["lu"] ** 2 - 2 * p["lo"] * p["lu"] * math.cos(alpha))
    return {"X": X, "patella_force_ratio": 1.0, "effective_extensor_moment_arm": arm,
            "flexor_moment_arm": _distance(K, F, I),
            "le": float(np.linalg.norm(O - P) + np.linalg.norm(T - P))}


def _circles(c1, r1, c2, r2):
    """The two intersections of the circles (c1, r1) and (c2, r2)."""
    d = c2 - c1
    dist = math.hypot(*d)
    a = (r1 * r1 - r2 * r2 + dist * dist) / (2 * dist)
    h = math.sqrt(r1 * r1 - a * a)
    mid, normal = c1 + a * d / dist, np.array([-d[1], d[0]]) / dist
    return mid + h * normal, mid - h * normal


def _cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def mcr_at(flexion: float, p) -> dict:
    """The four-bar knee at tibia flexion ``flexion`` (femur fixed, x anterior, y proximal,
    the tibia frame rotated clockwise by the flexion)."""
    def v(name):
        return np.array([p[f"{name}_x"], p[f"{name}_y"]])
    Af, At, Pf, Pt = v("acl_femur"), v("acl_tibia"), v("pcl_femur"), v("pcl_tibia")
    La, Lp = np.linalg.norm(Af - At), np.linalg.norm(Pf - Pt)
    c, s = math.cos(flexion), math.sin(flexion)
    R = np.array([[c, s], [-s, c]])
    # the tibial ACL point a: |a - Af| = La and |a + R (Pt - At) - Pf| = Lp; the branch is
    # the side of the line between the circles' centres on which At lies at extension
    link = R @ (Pt - At)
    centre = Pf - link
    side = np.sign(_cross(Pf - (Pt - At) - Af, At - Af))
    a = next(q for q in _circles(Af, La, centre, Lp) if np.sign(_cross(centre - Af, q - Af))
             == side)
    shift = a - R @ At

    def tibia(point):
        return R @ point + shift
    pcl = a + link
    hip, ankle = np.array([0.0, p["lo"]]), tibia(np.array([0.0, -p["lu"]]))
    # ICR: Af + u (a - Af) = Pf + w (pcl - Pf)
    u, _ = np.linalg.solve(np.column_stack([a - Af, -(pcl - Pf)]), Pf - Af)
    icr = Af + u * (a - Af)
    tub = tibia(v("tuberosity"))
    C, Q = v("trochlea"), v("quadriceps_origin")
    patella = max(_circles(C, p["trochlea_radius"], tub, p["patellar_tendon_length"]),
                  key=lambda q: q[0])                             # the anterior one
    tangent = np.array([-(patella - C)[1], (patella - C)[0]])
    uq = (Q - patella) / np.linalg.norm(Q - patella)
    ut = (tub - patella) / np.linalg.norm(tub - patella)
    # frictionless patella: Fq uq + Fpt ut + N n = 0, along the tangent
    ratio = -np.dot(uq, tangent) / np.dot(ut, tangent)
    flexor = _distance(icr, v("flexor_origin"), tibia(v("flexor_insertion")))
    return {"X": float(np.linalg.norm(hip - ankle)), "patella_force_ratio": float(ratio),
            "effective_extensor_moment_arm": float(ratio * _distance(icr, patella, tub)),
            "flexor_moment_arm": float(flexor),
            "le": float(np.linalg.norm(Q - patella) + p["patellar_tendon_length"])}


def hand(knee: str):
    return hinge_at if knee == "hinge" else mcr_at


def hand_extremum(knee, p, quantity, a, b, largest):
    """Min or max of a quantity over [a, b] flexion: a 0.5 deg scan, refined by a bounded
    scalar minimisation about the scan's best."""
    sign = -1.0 if largest else 1.0

    def f(x):
        return sign * hand(knee)(x, p)[quantity]
    grid = np.linspace(a, b, int(round((b - a) / (0.5 * DEG))) + 1)
    values = np.array([f(x) for x in grid])
    i = int(np.argmin(values))
    best = values[i]
    if 0 < i < grid.size - 1:
        res = minimize_scalar(f, bounds=(grid[i - 1], grid[i + 1]), method="bounded",
                              options={"xatol": 1e-10})
        best = min(best, res.fun)
    return sign * best


def force_length(l, p):
    lmin, lopt, dlopt, lmax = p["lmin_e"], p["lopt_e"], p["dlopt_e"], p["lmax_e"]
    lower, upper = lopt - dlopt / 2, lopt + dlopt / 2
    if l <= lmin or l >= lmax:
        return 0.0
    if l < lower:
        return (l - lmin) / (lower - lmin)
    if l <= upper:
        return 1.0
    return (lmax - l) / (lmax - upper)


def hand_fl_top(knee, p, X_top):
    """The extensor's force-length factor at leg extension X_top (rigid tendon: the muscle
    is lopt long at the optimum flexion)."""
    at = hand(knee)
    top = brentq(lambda x: at(x, p)["X"] - X_top, 1 * DEG, 100 * DEG, xtol=1e-15)
    length = p["lopt_e"] + at(top, p)["le"] - at(p["flexion_opt_e"], p)["le"]
    return force_length(length, p)


# --- the values ------------------------------------------------------------------------------
VARIANTS = [("hinge", "mono"), ("hinge", "bi"), ("mcr", "mono"), ("mcr", "bi")]


@pytest.fixture(scope="module")
def defaults():
    return {v: kneestab.Model(*v).plausibility() for v in VARIANTS}


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
def test_point_values_match_the_hand_calculation(defaults, knee):
    p = kneestab.Model(knee, "bi").params
    values = defaults[(knee, "bi")].values()
    at = hand(knee)
    assert values["fpt_fq_10"] == pytest.approx(at(10 * DEG, p)["patella_force_ratio"],
                                                rel=POINT_RTOL)
    assert values["fpt_fq_70"] == pytest.approx(at(70 * DEG, p)["patella_force_ratio"],
                                                rel=POINT_RTOL)
    assert values["ext_arm_90"] == pytest.approx(
        at(90 * DEG, p)["effective_extensor_moment_arm"], rel=POINT_RTOL)


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
@pytest.mark.parametrize("angle", [10, 45, 70, 90])
def test_kinematics_at_flexion_match_the_hand_calculation(knee, angle):
    """The inversion itself: every quantity at 10, 45, 70 and 90 deg to ~1e-9."""
    model = kneestab.Model(knee, "mono")
    kin, inside, _ = flexion.kinematics_at_flexion(model, np.array([angle * DEG]))
    assert inside.all()
    assert kin["flexion"][0] == pytest.approx(angle * DEG, abs=flexion.FLEXION_TOLERANCE)
    expected = hand(knee)(angle * DEG, model.params)
    for name in ("X", "patella_force_ratio", "effective_extensor_moment_arm",
                 "flexor_moment_arm"):
        assert kin[name][0] == pytest.approx(expected[name], rel=POINT_RTOL), name


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
def test_interval_extrema_match_the_hand_calculation(defaults, knee):
    p = kneestab.Model(knee, "bi").params
    values = defaults[(knee, "bi")].values()
    for key, quantity, (a, b) in (
            ("ext_arm_10_45", "effective_extensor_moment_arm", (10 * DEG, 45 * DEG)),
            ("flexor_arm", "flexor_moment_arm", (10 * DEG, 90 * DEG))):
        for end, largest in (("min", False), ("max", True)):
            expected = hand_extremum(knee, p, quantity, a, b, largest)
            assert values[f"{key}_{end}"] == pytest.approx(expected, rel=EXTREMUM_RTOL), \
                (key, end)


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
def test_force_length_at_the_top_matches_the_hand_calculation(defaults, knee):
    p = kneestab.Model(knee, "bi").params
    top = float(kneestab.knee_bend()[1].max())
    assert defaults[(knee, "bi")].values()["fl_top"] == pytest.approx(
        hand_fl_top(knee, p, top), rel=1e-9)


def test_ligaments_are_parameter_space_s():
    model = kneestab.Model("mcr", "bi")
    values = model.plausibility().values()
    for name, value in space.ligament_lengths(model.params).items():
        assert values[name] == value
    assert values["acl_length"] == pytest.approx(0.0356, abs=1e-4)
    assert values["pcl_length"] == pytest.approx(0.0382, abs=1e-4)


# --- the verdicts ----------------------------------------------------------------------------
def test_default_verdicts(defaults):
    """MODEL.md: the MCR defaults give Fpt/Fq 1.12 at 10 deg, 0.62-0.68 at 70-75 deg (0.69
    at 70), an effective extensor arm of 4.1-4.4 cm at 0-45 deg; the hinge's pulley gives
    Fpt/Fq = 1 at every angle, outside the 70 deg band."""
    for flexor in ("mono", "bi"):
        mcr, hinge = defaults[("mcr", flexor)], defaults[("hinge", flexor)]
        v = mcr.values()
        assert v["fpt_fq_10"] == pytest.approx(1.12, abs=0.005)
        assert 0.62 <= v["fpt_fq_70"] <= 0.70
        assert 0.040 <= v["ext_arm_10_45_min"] and v["ext_arm_10_45_max"] <= 0.044
        assert mcr.tier == "C" and mcr.meets("C") and mcr.meets("A") and not mcr.failures()
        assert hinge.tier == "A" and hinge.meets("A") and not hinge.meets("B")
        assert hinge.values()["fpt_fq_70"] == 1.0 == hinge.values()["fpt_fq_10"]
        assert {e.name for e in hinge.failures()} == {"fpt_fq_70", "flexor_arm", "fl_top"}
        assert set(mcr.values()) == set(VALUE_KEYS)
        assert set(hinge.values()) == set(VALUE_KEYS) - set(pl.LIGAMENTS)
    assert defaults[("mcr", "bi")].short() == "with this knee: tier C met"
    text = defaults[("hinge", "mono")].short()
    assert text.startswith("with this knee: tier A met, kinematics outside the bands: ")
    assert "Fpt/Fq at 70° = 1.00 (band 0.5-0.85)" in text


#: (knee, flexor, parameter changes, the entries they flip, the tier then met): each band
#: broken by a change of the default; the change that breaks Fpt/Fq at 10 deg moves the
#: tuberosity out of the box (no geometry inside it breaks that band alone), so the box
#: entry flips with it
BREAKS = [
    ("mcr", "bi", {"m": 100.0}, {"box"}, None),
    ("mcr", "bi", {"acl_femur_y": 0.031}, {"acl_length"}, None),
    ("mcr", "bi", {"pcl_tibia_y": -0.012}, {"pcl_length"}, None),
    ("mcr", "bi", {"pcl_femur_x": 0.002}, {"link_ratio"}, None),
    ("mcr", "bi", {"trochlea_y": 0.0225, "tuberosity_x": 0.009}, {"fpt_fq_10", "box"}, None),
    ("mcr", "bi", {"tuberosity_y": -0.02}, {"fpt_fq_70"}, "A"),
    ("hinge", "mono", {"r": 0.065}, {"ext_arm_10_45"}, "A"),
    ("mcr", "bi", {"trochlea_x": 0.004}, {"ext_arm_90"}, "A"),
    ("mcr", "bi", {"flexor_insertion_x": -0.05}, {"flexor_arm"}, "A"),
    ("mcr", "bi", {"flexion_opt_e": 100 * DEG}, {"fl_top"}, "B"),
]


@pytest.mark.parametrize("knee, flexor, changes, flipped, tier", BREAKS,
                         ids=["+".join(sorted(b[3])) for b in BREAKS])
def test_breaking_a_band_flips_that_entry(defaults, knee, flexor, changes, flipped, tier):
    before = defaults[(knee, flexor)]
    after = kneestab.Model(knee, flexor, **changes).plausibility()
    changed = {e.name for e in after.entries if e.met != before.entry(e.name).met}
    assert changed == flipped
    assert after.tier == tier


def test_cumulative_tiers():
    """C needs B needs A: a knee outside the box meets no tier whatever its kinematics."""
    out = kneestab.Model("mcr", "bi", m=100.0).plausibility()
    assert out.tier is None and not out.meets("A") and not out.meets("C")
    assert all(e.met for e in out.entries if e.tier in "BC")
    assert out.short().startswith("with this knee: parameters outside the box: m = 100")
    assert "tier C met" not in out.short()
    with pytest.raises(InputError, match="tier"):
        out.meets("D")


def test_a_flexion_outside_the_valid_range_is_not_met_with_a_note():
    p = kneestab.Model("mcr", "bi", flexion_max=85 * DEG).plausibility()
    by = {e.name: e for e in p.entries}
    assert not by["ext_arm_90"].met and math.isnan(by["ext_arm_90"].value)
    assert "90° flexion is outside the mcr knee's valid range (it ends at 85°)" \
        in by["ext_arm_90"].note
    assert not by["flexor_arm"].met and "87.5°-90°" in by["flexor_arm"].note
    assert by["fpt_fq_70"].met and by["ext_arm_10_45"].met
    assert math.isnan(p.values()["ext_arm_90"]) and math.isnan(p.values()["flexor_arm_min"])
    assert p.tier == "A" and "outside the mcr knee's valid range" in p.short()
    json.dumps(p.to_dict(), allow_nan=False)
    low = kneestab.Model("mcr", "bi", flexion_min=15 * DEG).plausibility()
    assert "it starts at 15°" in low.entry("fpt_fq_10").note
    assert not low.entry("ext_arm_10_45").met


def test_the_trajectory_and_the_point():
    """Only X matters, its largest value the top of the bend; a point's trajectory
    coordinates are checked by tier A and give the bend when there is no X."""
    model = kneestab.Model("mcr", "bi")
    t, X, V, FG = kneestab.knee_bend(300)
    assert model.plausibility(t, X, V, FG).values() == model.plausibility().values()
    deeper = model.plausibility(X=X - 0.05)
    assert deeper.top == pytest.approx(X.max() - 0.05)
    assert deeper.values()["fl_top"] != model.plausibility().values()["fl_top"]
    point = {"top_flexion": 30 * DEG}
    p = model.plausibility(point=point)
    assert p.tier is None and "top_flexion" in p.entry("box").note
    assert p.top == pytest.approx(float(space.knee_bend_of(
        {"lo": 0.43, "lu": 0.43, **point}, 2)[1].max()))
    assert model.plausibility(X=X, point={"top_flexion": 20 * DEG}).top == X.max()
    with pytest.raises(ParameterError, match="did you mean 'top_flexion'"):
        model.plausibility(point={"top_flexon": 0.3})
    too_high = model.plausibility(X=[0.70, 0.87])    # beyond the four-bar's range
    entry = too_high.entry("fl_top")
    assert not entry.met and "outside" in entry.note and math.isnan(entry.value)


def test_the_bands_are_one_home_and_name_kernel_outputs():
    """Every band names a kinematics or evaluate output of every variant; the bands are
    PARAMETER_SPACE.md's (tier B and C rows)."""
    for meta in artefacts().variants.values():
        outputs = set(meta["kinematics"]["outputs"]) | set(meta["sample"]["outputs"])
        assert {s.quantity for s in BANDS.values()} <= outputs
    assert (BANDS["fpt_fq_10"].low, BANDS["fpt_fq_10"].high) == (1.0, 1.3)
    assert (BANDS["fpt_fq_70"].low, BANDS["fpt_fq_70"].high) == (0.5, 0.85)
    assert (BANDS["ext_arm_10_45"].low, BANDS["ext_arm_10_45"].high) == (0.030, 0.055)
    assert (BANDS["ext_arm_90"].low, BANDS["ext_arm_90"].high) == (0.015, 0.035)
    assert (BANDS["flexor_arm"].low, BANDS["flexor_arm"].high) == (0.02, 0.05)
    assert BANDS["fl_top"].low == 0.4 and BANDS["fl_top"].high == math.inf
    assert {s.tier for s in BANDS.values()} == {"B", "C"}


def test_the_readme_quotes_the_bands_from_the_module():
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert pl.bands_markdown() in readme
    assert "### Is this knee plausible?" in readme


# --- the protocol ----------------------------------------------------------------------------
def test_protocol(defaults):
    p = defaults[("mcr", "bi")]
    assert isinstance(p, Plausibility)
    d = p.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert json.loads(text)["tier"] == "C"
    assert d["entries"][0]["name"] == "box" and d["entries"][-1]["high"] is None
    assert p.summary()["verdict"] == p.short() == str(p)
    table = p.to_markdown().splitlines()
    assert table[0] == "| quantity | value | band | source | tier | met |"
    assert any(row.startswith("| Fpt/Fq at 70° | 0.689 | 0.5-0.85 | Buff 1988") for row in table)
    assert any("| ACL length | 35.6 mm | 26-38 mm | Cone 2019 | A | yes |" == row
               for row in table)
    shown = repr(defaults[("hinge", "mono")])
    assert shown.startswith("<Plausibility hinge mono: tier A met, kinematics outside")
    assert "\n" not in shown and len(shown) < 400
    assert repr(p) == "<Plausibility mcr bi: tier C met>"
    html = p._repr_html_()
    assert html.startswith("<table") and "tier C met" in html


def test_tier_b_verdict_names_what_c_lacks():
    p = kneestab.Model("mcr", "bi", flexion_opt_e=100 * DEG).plausibility()
    assert p.tier == "B"
    assert repr(p).startswith("<Plausibility mcr bi: tier B met (C not: extensor f_l at the "
                              "top of the bend = 0.")
    assert "(band ≥ 0.4)" in p.short()


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
def test_for_other_flexor_equals_a_fresh_computation(knee):
    """The shortcut a parameter study takes for the second flexor of a knee gives exactly
    the entries a fresh computation gives, at random points of the box (flexor muscles
    differing); a model whose knee differs is computed afresh, not copied."""
    from scipy.stats import qmc

    from kneestab.core import parameter_space as space
    from kneestab.core.plausibility import for_other_flexor
    from kneestab.errors import ParameterError
    coords = space.coordinates_for(knee, "mono")
    unit = qmc.Sobol(len(coords), seed=5).random(32)
    mono0, bi0 = kneestab.Model(knee=knee, flexor="mono"), kneestab.Model(knee=knee, flexor="bi")
    checked = 0
    for row in unit:
        point = {c.name: c.low + u * (c.high - c.low) for c, u in zip(coords, row)}
        trajectory = {n: v for n, v in point.items() if space.BOX[n].kind == "trajectory"}
        try:
            mono = mono0.with_params(**space.parameters_for(point, knee, "mono"))
            bi = bi0.with_params(**space.parameters_for(point, knee, "bi"))
        except ParameterError:
            continue
        X = space.knee_bend_of(point, 50)[1]
        first = mono.plausibility(X=X, point=trajectory)
        assert for_other_flexor(first, mono, bi, trajectory).to_dict() == \
            bi.plausibility(X=X, point=trajectory).to_dict()
        checked += 1
    assert checked >= 8
    other = bi.scaled_to_knee_depth(1.1 * bi.reference_knee_depth)   # another knee
    fresh = other.plausibility(X=[first.top])
    assert for_other_flexor(first, mono, other).to_dict() == fresh.to_dict()
    assert fresh.values() != first.values()
