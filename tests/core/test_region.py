"""The per-instant region of stabilising activations (issue 4, §3)."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab.core import activation_region
from kneestab.report import region_figure, save_figure


@pytest.fixture(scope="module", params=[("hinge", "mono"), ("mcr", "bi"), ("mcr", "mono")])
def case(request):
    m = kneestab.Model(*request.param)
    t, X, V, FG = kneestab.knee_bend(300)
    res = m.evaluate(X, V, FG, t=t)
    return m, res, activation_region(res)


def test_minimal_solution_is_the_lower_end(case):
    m, res, reg = case
    both = res.feasible & reg.exists
    assert both.any()
    np.testing.assert_allclose(res.Ef[both], reg.Ef_low[both], atol=1e-9)
    # where the minimal solution is feasible the region exists, and vice versa
    assert np.array_equal(res.feasible, reg.exists)


def test_points_inside_are_stable_and_feasible_and_outside_not(case):
    rng = np.random.default_rng(7)
    m, res, reg = case
    idx = np.flatnonzero(reg.exists & (reg.width > 1e-6))
    u = rng.uniform(0.01, 0.99, idx.size)
    Ef = reg.Ef_low[idx] + u * reg.width[idx]
    Ee = (res.FG[idx] + res.Gf[idx] * res.fmf[idx] * Ef) / (res.Ge[idx] * res.fme[idx])
    inside = m.evaluate(res.X[idx], res.V[idx], res.FG[idx], Ee=Ee, Ef=Ef)
    assert inside.stable.all() and inside.feasible.all()
    np.testing.assert_allclose(inside.FG_model, res.FG[idx], rtol=1e-9)
    # just above the upper end, one of the constraints breaks
    Ef_out = reg.Ef_high[idx] + 1e-3
    Ee_out = (res.FG[idx] + res.Gf[idx] * res.fmf[idx] * Ef_out) / (res.Ge[idx] * res.fme[idx])
    out = m.evaluate(res.X[idx], res.V[idx], res.FG[idx], Ee=Ee_out, Ef=Ef_out)
    margin_ok = -m.params["m"] * out.a2 >= m.params["stiffness_margin"]
    assert not (out.feasible & margin_ok).any()


def test_region_figure(case, tmp_path):
    m, res, reg = case
    path = save_figure(region_figure(res, reg), tmp_path / "region.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
