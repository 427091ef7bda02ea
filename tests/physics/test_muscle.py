"""Hill force-velocity and force-length (Eq. 6-9)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from derivations import muscle as mu


def test_eccentric_branch_continuous_in_value_and_slope():
    A, B, C = mu.eccentric_constants()
    vals = {mu.a: 7920.6, mu.b: 0.352, mu.c: 9124.8, mu.fecc: 1.5}
    conc = mu.concentric(mu.v, mu.a, mu.b, mu.c)
    ecc = mu.eccentric(mu.v, A, B, C)
    assert sp.simplify((ecc - conc).subs(mu.v, 0)) == 0
    assert sp.simplify(sp.diff(ecc - conc, mu.v).subs(mu.v, 0)) == 0
    # the closed forms quoted in the README
    fiso = mu.c / mu.b - mu.a
    assert sp.simplify(B - (mu.fecc * fiso - fiso) * mu.b**2 / mu.c) == 0
    assert sp.simplify(C - (mu.fecc * fiso - fiso) ** 2 * mu.b**2 / mu.c) == 0
    assert float(A.subs(vals)) == pytest.approx(1.5 * (9124.8 / 0.352 - 7920.6))


def test_eccentric_asymptote_and_monotonic():
    A, B, C = mu.eccentric_constants()
    vals = {mu.a: 7920.6, mu.b: 0.352, mu.c: 9124.8, mu.fecc: 1.5}
    f = sp.lambdify(mu.v, mu.HillForceVelocity(mu.v, mu.a, mu.b, mu.c, A, B, C).doit().subs(vals))
    v = np.linspace(-50, 0.8, 2001)
    fv = np.array([f(x) for x in v])
    assert np.all(np.diff(fv) < 0)  # Eq. 6-7 decrease continuously
    assert f(-1e6) == pytest.approx(1.5 * (9124.8 / 0.352 - 7920.6), rel=1e-4)


def test_kneeext_conversions():
    """KneeExt: a=5000 N, b=0.1 m/s, c=4186 W -> 36860 N, 0.7372 m/s, 1792.6 W."""
    f_iso, v_max, p_max = mu.physiological_from_abc()
    vals = {mu.a: 5000, mu.b: 0.1, mu.c: 4186}
    assert float(f_iso.subs(vals)) == pytest.approx(36860.0)
    assert float(v_max.subs(vals)) == pytest.approx(0.7372)
    assert float(p_max.subs(vals)) == pytest.approx(1792.6, abs=0.05)
    # pmax is the maximum of v*fH over the concentric branch
    v = np.linspace(0, 0.7372, 200001)
    assert float(p_max.subs(vals)) == pytest.approx((v * (4186 / (v + 0.1) - 5000)).max(), rel=1e-9)


@pytest.mark.parametrize("fiso,vmax,pmax", [(18000, 0.8, 1825), (6000, 1.0, 760), (36860, 0.7372, 1792.6),
                                            (1000, 2.0, 450.0)])
def test_inverse_conversion_round_trip(fiso, vmax, pmax):
    a, b, c = mu.abc_from_physiological()
    phys = {mu.fiso: fiso, mu.vmax: vmax, mu.pmax: pmax}
    abc = {mu.a: float(a.subs(phys)), mu.b: float(b.subs(phys)), mu.c: float(c.subs(phys))}
    back = [float(e.subs(abc)) for e in mu.physiological_from_abc()]
    assert back == pytest.approx([fiso, vmax, pmax], rel=1e-12)


def test_default_extensor_constants_match_kneeext():
    """KneeExt-Elastic extensor: a = 7920.6, b = 0.3520, c = 9124.8 (rounded in the table)."""
    a, b, c = mu.abc_from_physiological()
    phys = {mu.fiso: 18000, mu.vmax: 0.8, mu.pmax: 1825}
    assert float(a.subs(phys)) == pytest.approx(7920.6, rel=1e-4)
    assert float(b.subs(phys)) == pytest.approx(0.3520, rel=1e-3)
    assert float(c.subs(phys)) == pytest.approx(9124.8, rel=1e-4)


def test_force_length_trapezoid_corners():
    l = sp.Symbol("l", real=True)
    lmin, lopt, dlopt, lmax = 0.0396, 0.09, 0.0108, 0.1404
    fl = sp.lambdify(l, mu.ForceLength(l, lmin, lopt, dlopt, lmax).doit())
    slope = sp.lambdify(l, mu.ForceLengthSlope(l, lmin, lopt, dlopt, lmax).doit())
    lm, lp = lopt - dlopt / 2, lopt + dlopt / 2
    for x, want in [(lmin - 1e-6, 0), (lmin, 0), (lm, 1), (lopt, 1), (lp, 1), (lmax, 0), (0.2, 0)]:
        assert fl(x) == pytest.approx(want, abs=1e-12)
    assert fl((lmin + lm) / 2) == pytest.approx(0.5)
    assert fl((lp + lmax) / 2) == pytest.approx(0.5)
    assert slope((lmin + lm) / 2) == pytest.approx(1 / (lm - lmin))
    assert slope((lp + lmax) / 2) == pytest.approx(-1 / (lmax - lp))
    assert slope(lopt) == 0 and slope(0.01) == 0 and slope(0.2) == 0


def test_slope_functions_are_derivatives():
    args = (7920.6, 0.352, 9124.8, 27000.0, 0.12, 1100.0)
    v = sp.Symbol("v", real=True)
    f = sp.lambdify(v, mu.HillForceVelocity(v, *args).doit())
    df = sp.lambdify(v, mu.HillForceVelocitySlope(v, *args).doit())
    for x in (-0.3, -0.01, 0.01, 0.4):
        h = 1e-6
        assert df(x) == pytest.approx((f(x + h) - f(x - h)) / (2 * h), rel=1e-6)
    assert sp.diff(mu.HillForceVelocity(v ** 2, *args), v) == 2 * v * mu.HillForceVelocitySlope(v ** 2, *args)
    assert math.isclose(df(0.0), -9124.8 / 0.352**2)
