"""The collocation form of the Floquet problem (issue 15): the coefficients, the assembled
Jacobian and Hessian against CasADi's own derivatives, and Phi(T) against CVODES."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab.dynamics import cycle_floquet
from kneestab.kernels import artefacts
from kneestab.studies.optimal import collocation, knot_matrix
from kneestab.studies.optimal.problem import cycle_problem

SAMPLES, KNOTS = 120, 6


@pytest.fixture(scope="module", params=[("hinge", "mono"), ("mcr", "bi")],
                ids=["hinge_mono", "mcr_bi"])
def cycle(request):
    model = kneestab.Model(*request.param)
    t, X, V, FG = kneestab.knee_bend(SAMPLES)
    return cycle_problem(model, t, X, V, FG)


def interpreted(model):
    """The per-point functions as SX (the .casadi form), which CasADi differentiates."""
    return tuple(artefacts().function(n)
                 for n in model.metadata["variational"]["functions"])


@pytest.mark.parametrize("degree", [1, 2, 3, 4])
def test_legendre_coefficients_are_exact_for_polynomials(degree, rng):
    tau, C, D = collocation.legendre(degree)
    assert np.all((0 < tau) & (tau < 1)) and np.all(np.diff(tau) > 0)
    nodes = np.r_[0.0, tau]
    for _ in range(3):
        poly = np.poly1d(rng.normal(size=degree + 1))     # degree <= d: exact
        np.testing.assert_allclose(C[:, 1:].T @ poly(nodes), np.polyder(poly)(tau),
                                   atol=1e-12)
        assert D @ poly(nodes) == pytest.approx(poly(1.0), abs=1e-12)


def test_corner_intervals_hold_every_crossing(cycle):
    model, res = cycle.model, cycle.res
    found = collocation.corner_intervals(model, res)
    if model.flexor == "bi":   # the flexor's length is constant: the extensor's 4 crossings
        assert len(found) == 4
    else:
        assert len(found) == 8
    p = model.params
    plateau = (p["lopt_e"] - p["dlopt_e"] / 2, p["lopt_e"] + p["dlopt_e"] / 2)
    for i in found:
        pair = res.lme[[i, (i + 1) % res.lme.size]], res.lmf[[i, (i + 1) % res.lmf.size]]
        assert any((a.min() - c) * (a.max() - c) <= 0 for a in pair for c in plateau) or \
            model.flexor == "mono"
    starts, lengths = collocation.mesh(cycle.t, cycle.dt, found)
    assert lengths.sum() == pytest.approx(cycle.period, rel=1e-12)
    np.testing.assert_allclose(np.diff(starts), lengths[:-1], rtol=1e-9)
    fine = len(found) * (2 * collocation.REFINE_WIDTH + 1)
    assert starts.size == SAMPLES - fine + fine * collocation.REFINE  # crossings apart


def test_assembled_derivatives_equal_casadis(cycle, rng):
    """jac_g and hess_lag, assembled from the per-point blocks, against CasADi's Jacobian and
    Hessian of the same NLP built with the SX functions."""
    import casadi as ca
    P = knot_matrix(SAMPLES, KNOTS)
    prob = collocation.collocation_problem(cycle, P, 0.9, 0.009 * cycle.excursion,
                                           functions=interpreted(cycle.model))
    x, g = prob.nlp["x"], prob.nlp["g"]
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    J_ref = ca.Function("J", [x], [ca.jacobian(g, x)])
    H_ref = ca.Function("H", [x, lam_f, lam_g],
                        [ca.triu(ca.hessian(lam_f * prob.nlp["f"] + ca.dot(lam_g, g), x)[0])])
    x0 = prob.start(cycle.model, cycle, P, rng.uniform(0.02, 0.08, KNOTS))
    x0 = x0 * (1 + 1e-3 * rng.normal(size=x0.size))   # off the start's structure
    lam = rng.normal(size=g.numel())
    g_val, J = prob.options["jac_g"](x0, [])
    H = prob.options["hess_lag"](x0, [], 0.7, lam)
    np.testing.assert_allclose(np.asarray(g_val).ravel(),
                               np.asarray(ca.Function("g", [x], [g])(x0)).ravel(), atol=1e-12)
    for mine, ref in ((J, J_ref(x0)), (H, H_ref(x0, 0.7, lam))):
        mine, ref = np.asarray(ca.DM(mine)), np.asarray(ca.DM(ref))
        scale = np.abs(ref).max()
        assert scale > 0 and np.abs(mine - ref).max() <= 1e-10 * scale
    assert np.abs(np.asarray(ca.DM(H))).max() > 0


def _phi_at(cycle, w, monkeypatch=None):
    """Phi(T) and the orbit of the collocated motion with the knots fixed at w."""
    import casadi as ca
    P = knot_matrix(SAMPLES, w.size)
    prob = collocation.collocation_problem(cycle, P, 10.0, 0.009 * cycle.excursion)
    lbx, ubx = prob.lbx.copy(), prob.ubx.copy()
    lbx[:w.size] = ubx[:w.size] = w
    solver = ca.nlpsol("fixed", "ipopt", prob.nlp, {
        **prob.options, "print_time": False,
        "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-8, "max_iter": 60}})
    out = solver(x0=np.clip(prob.start(cycle.model, cycle, P, w), lbx, ubx), lbx=lbx,
                 ubx=ubx, lbg=prob.lbg, ubg=prob.ubg)
    assert solver.stats()["success"]
    _, orbit, phi = prob.unpack(out["x"])
    return phi, orbit


def test_collocated_monodromy_is_cvodes(cycle, monkeypatch):
    """Phi(T) of the collocated orbit equals cycle_floquet's to 1e-4, on the same orbit;
    without the refinement at the force-length corners it would not (the jump of A)."""
    w = np.full(KNOTS, 0.05)
    P = knot_matrix(SAMPLES, KNOTS)
    Ef = P @ w
    phi, orbit = _phi_at(cycle, w)
    ref = cycle_floquet(cycle.model, cycle.t, cycle.p + cycle.q * Ef, Ef, cycle.x0, guess=orbit)
    assert np.abs(ref.start - orbit).max() < 1e-7 * np.abs(orbit).max()
    err = np.abs(phi - ref.monodromy).max() / np.abs(ref.monodromy).max()
    assert err < 1e-4
    monkeypatch.setattr(collocation, "REFINE", 1)
    coarse, _ = _phi_at(cycle, w)
    assert np.abs(coarse - ref.monodromy).max() / np.abs(ref.monodromy).max() > 10 * err
