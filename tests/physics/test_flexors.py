"""Biarticular flexor: the paper's approximation and the geometric path it stands for."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab


@pytest.mark.parametrize("knee", kneestab.KNEES)
def test_biarticular_approximation_has_constant_force(knee):
    """fmf = fl(lopt) fH(0) = fiso_f, dfmf/dX = dfmf/dV = 0, B = dGf/dX fmf (paper Sect. 2.3)."""
    m = kneestab.Model(knee, "bi")
    t, X, V, FG = kneestab.knee_bend(200)
    res = m.evaluate(X, V, FG)
    np.testing.assert_allclose(res.fmf, m.params["fiso_f"], rtol=1e-12)
    assert np.all(res.vmf == 0) and np.all(res.lmf == m.params["lopt_f"])
    h = 1e-6
    up = m.evaluate(X + h, V + h, FG, Ee=res.Ee, Ef=res.Ef)
    np.testing.assert_allclose(up.fmf, res.fmf, rtol=1e-14)        # no X or V dependence
    np.testing.assert_allclose(res.B, res.dGf_dX * res.fmf, rtol=1e-12)
    # same knee, same extensor: Ge and S do not depend on the flexor model
    mono = kneestab.Model(knee, "mono").evaluate(X, V, FG)
    np.testing.assert_allclose(res.Ge, mono.Ge, rtol=1e-14)
    np.testing.assert_allclose(res.S, mono.S, rtol=1e-12)


@pytest.mark.parametrize("knee", kneestab.KNEES)
def test_geometric_biarticular_length_barely_changes(knee):
    """With the hip moment arm twice the knee's, the flexor length over the default knee bend
    changes by a few millimetres, against centimetres for the monoarticular flexor."""
    t, X, V, FG = kneestab.knee_bend(400)
    geo = kneestab.Model(knee, "bi_geometric").evaluate(X, V, FG)
    mono = kneestab.Model(knee, "mono").evaluate(X, V, FG)
    change, mono_change = np.ptp(geo.lmf), np.ptp(mono.lmf)
    assert change < 0.01 and change < 0.25 * mono_change
    assert np.abs(geo.vmf).max() < 0.3 * np.abs(mono.vmf).max()
    # the flexor still pulls with the knee geometric function
    np.testing.assert_allclose(geo.Gf, mono.Gf, rtol=1e-12)


def test_hip_knee_ratio_zero_is_monoarticular():
    t, X, V, FG = kneestab.knee_bend(100)
    geo = kneestab.Model("hinge", "bi_geometric", hip_knee_ratio=1e-300).evaluate(X, V, FG)
    mono = kneestab.Model("hinge", "mono").evaluate(X, V, FG)
    np.testing.assert_allclose(geo.fmf, mono.fmf, rtol=1e-12)
    np.testing.assert_allclose(geo.B, mono.B, rtol=1e-9)


@pytest.mark.parametrize("knee", kneestab.KNEES)
def test_geometric_bi_B_equals_finite_difference(knee, rng):
    m = kneestab.Model(knee, "bi_geometric")
    t, X, V, FG = kneestab.knee_bend(100)
    Ee, Ef = np.full(100, 0.4), np.full(100, 0.2)
    h = 1e-6
    p = m.evaluate(X + h, V, FG, Ee=Ee, Ef=Ef)
    q = m.evaluate(X - h, V, FG, Ee=Ee, Ef=Ef)
    r = m.evaluate(X, V, FG, Ee=Ee, Ef=Ef)
    B_fd = (p.Gf * p.fmf - q.Gf * q.fmf) / (2 * h)
    p_ = m.params
    corners = [p_["lmin_f"], p_["lopt_f"] - p_["dlopt_f"] / 2, p_["lopt_f"] + p_["dlopt_f"] / 2,
               p_["lmax_f"]]
    ok = np.all([np.abs(r.lmf - c) > 1e-4 for c in corners], axis=0)  # off the corners
    assert ok.sum() > 90
    np.testing.assert_allclose(r.B[ok], B_fd[ok], rtol=1e-5, atol=1e-5 * np.abs(B_fd).max())
