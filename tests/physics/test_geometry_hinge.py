"""Hinge knee with patella : virtual work vs the paper's Eq. 3-5 and reference values."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import kneestab
from derivations.geometry import hinge

beta = sp.Symbol("beta", real=True)
DEFAULTS = {p.symbol: p.default for p in hinge.PARAMETERS}
KNEEEXT = {hinge.lo: 0.52, hinge.lu: 0.45, hinge.ko: 0.52, hinge.ku: 0.06, hinge.r: 0.06,
           hinge.kof: 0.52, hinge.kuf: 0.04}


def _num(expr, values):
    return sp.lambdify(beta, expr.subs(values), "numpy")


def _virtual_work(values):
    X = hinge.leg_extension(beta)
    Ge = -sp.diff(hinge.extensor_path(beta), beta) / sp.diff(X, beta)
    Gf = sp.diff(hinge.flexor_path(beta), beta) / sp.diff(X, beta)
    return _num(Ge, values), _num(Gf, values)


def _betas(values, n=400):
    """beta over the range from deep flexion to nearly straight."""
    straight = sp.nsolve((hinge.knee_angle(beta) - sp.pi).subs(values), beta, 1.0)
    return np.linspace(0.15, float(straight) - 1e-3, n)


@pytest.mark.parametrize("values", [DEFAULTS, KNEEEXT], ids=["defaults", "kneeext"])
def test_virtual_work_equals_eq3_eq4(values):
    Ge, Gf = _virtual_work(values)
    paper = hinge.paper_forms(beta)
    Ge3, Gf4 = _num(paper["Ge"], values), _num(paper["Gf"], values)
    b = _betas(values)
    np.testing.assert_allclose(Ge(b), Ge3(b), rtol=1e-12)
    np.testing.assert_allclose(Gf(b), Gf4(b), rtol=1e-12)


@pytest.mark.parametrize("values", [DEFAULTS, KNEEEXT], ids=["defaults", "kneeext"])
def test_virtual_work_equals_moment_arm_ratio(values):
    """G = muscle moment arm / moment arm of FG (the hip-ankle line) about K (paper §2.3)."""
    Ge, Gf = _virtual_work(values)
    pts = {k: sp.lambdify(beta, v.subs(values), "numpy") for k, v in hinge.points(beta).items()}

    def line_distance(p, q, b):  # distance of K = origin from the line through p(b), q(b)
        (px, py), (qx, qy) = np.asarray(p(b), float).reshape(2), np.asarray(q(b), float).reshape(2)
        return abs(px * qy - py * qx) / math.hypot(qx - px, qy - py)

    for b in _betas(values, 25):
        h_F = line_distance(pts["hip"], pts["ankle"], b)
        h_e = line_distance(pts["patella"], pts["tendon_insertion"], b)
        h_f = line_distance(pts["flexor_origin"], pts["flexor_insertion"], b)
        assert Ge(b) == pytest.approx(h_e / h_F, rel=1e-12)
        assert Gf(b) == pytest.approx(h_f / h_F, rel=1e-12)
        # both tendons make the angle beta with PK: the frictionless-pulley point
        P, O, T = (np.asarray(pts[k](b), float).reshape(2)
                   for k in ("patella", "extensor_origin", "tendon_insertion"))
        ang = lambda u, w: math.acos(np.dot(u, w) / np.linalg.norm(u) / np.linalg.norm(w))
        assert ang(-P, O - P) == pytest.approx(b, abs=1e-12)
        assert ang(-P, T - P) == pytest.approx(b, abs=1e-12)


def test_patella_is_stationary_point_of_the_path():
    """The patella position makes |OP| + |PT| stationary along its circle (no friction)."""
    v = DEFAULTS
    phi = sp.Symbol("phi", real=True)
    b0 = 0.8
    alpha = float(hinge.knee_angle(b0).subs(v))
    O = sp.Matrix([0, v[hinge.ko]])
    T = v[hinge.ku] * sp.Matrix([-math.sin(alpha), math.cos(alpha)])
    P = v[hinge.r] * sp.Matrix([sp.sin(phi), sp.cos(phi)])
    path = sp.sqrt((O - P).dot(O - P)) + sp.sqrt((P - T).dot(P - T))
    phi0 = float((sp.pi - b0 - sp.asin(hinge.r / hinge.ko * sp.sin(b0))).subs(v))
    assert abs(float(sp.diff(path, phi).subs(phi, phi0))) < 1e-13


def test_geometric_functions_increase_with_X(model):
    """Eq. 5: dGe/dX > 0 and dGf/dX > 0 over the whole valid range."""
    lo, hi = model.valid_range
    X = np.linspace(0.3, hi - 1e-4, 5000)
    res = model.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))
    assert np.all(np.diff(res.Ge) > 0) and np.all(np.diff(res.Gf) > 0)
    assert np.all(res.dGe_dX > 0) and np.all(res.dGf_dX > 0)


def test_facts_at_60_degrees_flexion(model):
    """At the defaults: beta = 42.45 deg, extensor moment arm 3.97 cm, Ge = 0.185."""
    lo, lu = model.params["lo"], model.params["lu"]
    X = math.sqrt(lo**2 + lu**2 - 2 * lo * lu * math.cos(math.radians(120)))
    res = model.evaluate([X], [0.0], [700.0])
    assert math.degrees(res.knee_coordinate[0]) == pytest.approx(42.45, abs=0.005)
    assert math.degrees(res.flexion[0]) == pytest.approx(60.0, abs=1e-9)
    assert model.params["r"] * math.sin(res.knee_coordinate[0]) == pytest.approx(0.0397, abs=5e-5)
    assert res.Ge[0] == pytest.approx(0.185, abs=5e-4)


def test_kneeext_Ge_at_130_degrees():
    """KneeExt defaults give Ge(alpha = 130 deg) = 0.1965."""
    m = kneestab.Model().with_params(lo=0.52, lu=0.45, ko=0.52, ku=0.06, r=0.06)
    X = math.sqrt(0.52**2 + 0.45**2 - 2 * 0.52 * 0.45 * math.cos(math.radians(130)))
    assert m.evaluate([X], [0.0], [700.0]).Ge[0] == pytest.approx(0.1965, abs=5e-5)


@pytest.mark.parametrize("params", [{}, {"lo": 0.52, "lu": 0.45, "ko": 0.52, "ku": 0.06, "r": 0.06},
                                    {"r": 0.075, "ku": 0.076}, {"lo": 0.40, "lu": 0.47}])
def test_newton_inversion_reaches_machine_precision_over_whole_range(params):
    """3 Newton steps from the chord guess: alpha(beta) = alpha(X) to a few ulp everywhere."""
    m = kneestab.Model().with_params(**params)
    lo, hi = m.valid_range
    X = np.linspace(lo + 1e-6, hi * (1 - 1e-9), 200001)
    res = m.evaluate(X, np.zeros_like(X), np.full_like(X, 500.0))
    p = m.params
    b = res.knee_coordinate
    alpha = 2 * b + np.arcsin(p["r"] / p["ko"] * np.sin(b)) + np.arcsin(p["r"] / p["ku"] * np.sin(b))
    np.testing.assert_allclose(alpha, res.knee_angle, rtol=0, atol=8 * np.finfo(float).eps)
    # X(beta) - X: a few ulp wherever X(alpha) is well conditioned (flexion <= 150 deg; deeper,
    # lo - lu cos(alpha) cancels and the residual itself is only good to eps*lo/X)
    ok = res.flexion <= math.radians(150)
    assert np.abs(res.newton_residual[ok]).max() < 4 * np.finfo(float).eps
    assert np.all(np.abs(res.newton_residual) < 8 * np.finfo(float).eps * (p["lo"] + p["lu"]) / X)
