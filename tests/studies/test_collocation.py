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


def test_crossing_times_are_the_switches(cycle):
    """crossing_times finds each corner crossing of a muscle length and each sign change of
    V, where the linear interpolation between the samples meets the corner (or 0); the mesh
    then has a point at each of them."""
    model, res = cycle.model, cycle.res
    found = collocation.crossing_times(model, cycle.t, res.X, res.V)
    assert np.all(np.diff(found) > 0)
    p = model.params
    corners = [(res.lme, p["lopt_e"] + sign * p["dlopt_e"] / 2) for sign in (-1, 1)]
    if model.flexor == "mono":   # the biarticular flexor's length does not change
        corners += [(res.lmf, p["lopt_f"] + sign * p["dlopt_f"] / 2) for sign in (-1, 1)]
    expected = sum(int(np.sum(np.diff(np.sign(length - c)) != 0)) for length, c in corners)
    expected += int(np.sum(np.diff(np.sign(res.V)) != 0))
    assert expected >= 4 and found.size == expected
    hits = [np.interp(found, cycle.t, length) - c for length, c in corners]
    hits.append(np.interp(found, cycle.t, res.V) / np.abs(res.V).max())
    assert np.all(np.min(np.abs(hits), axis=0) < 1e-12)   # each one is a switch
    starts, lengths = collocation.mesh(cycle.t, cycle.dt, found)
    on_sample = np.min(np.abs(found[:, None] - cycle.t[None, :]), axis=1) < 1e-9 * cycle.dt
    assert starts.size == SAMPLES + found.size - on_sample.sum()   # (V = 0 at t = 0, T/2)
    assert lengths.sum() == pytest.approx(cycle.period, rel=1e-12) and np.all(lengths > 0)
    assert np.all(np.min(np.abs(starts[:, None] - found[None, :]), axis=0) < 1e-15)
    np.testing.assert_array_equal(collocation.mesh(cycle.t, cycle.dt, ())[0], cycle.t)


def test_assembled_derivatives_equal_casadis(cycle, rng):
    """jac_g and hess_lag, assembled from the per-point blocks, against CasADi's Jacobian and
    Hessian of the same NLP built with the SX functions."""
    import casadi as ca
    P = knot_matrix(SAMPLES, KNOTS)
    w = rng.uniform(0.02, 0.08, KNOTS)
    prob = collocation.collocation_problem(
        cycle, P, 0.9, 0.009 * cycle.excursion, lambda mesh: mesh.start(cycle.model, cycle, P, w),
        functions=interpreted(cycle.model))
    x, g = prob.nlp["x"], prob.nlp["g"]
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    J_ref = ca.Function("J", [x], [ca.jacobian(g, x)])
    H_ref = ca.Function("H", [x, lam_f, lam_g],
                        [ca.triu(ca.hessian(lam_f * prob.nlp["f"] + ca.dot(lam_g, g), x)[0])])
    x0 = prob.x0 * (1 + 1e-3 * rng.normal(size=prob.x0.size))   # off the start's structure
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


def _fixed_knot_orbit(prob, x0, knots: int, steps: int = 20) -> np.ndarray:
    """The collocated periodic orbit for the knot values in ``x0``: Newton on the equality
    constraints (a square system in everything but the knots)."""
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import spsolve
    rows = np.nonzero(prob.lbg == prob.ubg)[0]
    x = np.array(x0, dtype=float)
    for _ in range(steps):
        g, J = prob.options["jac_g"](x, [])
        r, c = J.sparsity().get_triplet()
        J = csc_matrix((np.array(J.nonzeros()), (r, c)), shape=J.shape).tocsr()[rows][:, knots:]
        residual = np.asarray(g).ravel()[rows]
        if np.abs(residual).max() < 1e-12:
            return x
        x[knots:] -= spsolve(J.tocsc(), residual)
    raise AssertionError(f"Newton did not converge: residual {np.abs(residual).max():.2g}")


def _orbit_on(cycle, P, w, cuts, previous=None):
    """The fixed-knot orbit on the mesh cut at ``cuts``, started (and its modes held) from
    the CVODES motion or from the ``previous`` (problem, solution)."""
    initial = (lambda mesh: mesh.start(cycle.model, cycle, P, w)) if previous is None else \
        (lambda mesh: mesh.warm_start(*previous))
    prob = collocation.collocation_problem(cycle, P, 10.0, 0.009 * cycle.excursion, initial,
                                           cuts=cuts)
    return prob, _fixed_knot_orbit(prob, prob.x0, w.size)


def _settled_orbit(cycle, P, w):
    """The fixed-knot orbit on the mesh cut at its own switches (twice re-cut, as
    floquet_optimum does)."""
    prob, x = _orbit_on(cycle, P, w, collocation.crossing_times(
        cycle.model, cycle.t, cycle.res.X, cycle.res.V))
    for _ in range(2):
        prob, x = _orbit_on(cycle, P, w, prob.switch_times(cycle.model, x), (prob, x))
    return prob, x


def test_collocated_monodromy_is_cvodes(cycle):
    """Phi(T) of the collocated orbit equals cycle_floquet's on the same orbit to 1e-5
    (measured: 1e-6, CVODES's own accuracy) when the mesh has a point at each of the orbit's
    switches; with the sample intervals alone (intervals across jumps of A) it is far off."""
    w = np.full(KNOTS, 0.05)
    P = knot_matrix(SAMPLES, KNOTS)
    Ef = P @ w
    prob, x = _settled_orbit(cycle, P, w)
    _, orbit, phi = prob.unpack(x)
    ref = cycle_floquet(cycle.model, cycle.t, cycle.p + cycle.q * Ef, Ef, cycle.x0, guess=orbit)
    assert np.abs(ref.start - orbit).max() < 1e-7 * np.abs(orbit).max()
    scale = np.abs(ref.monodromy).max()
    err = np.abs(phi - ref.monodromy).max() / scale
    assert err < 1e-5
    np.testing.assert_allclose(np.abs(np.linalg.eigvals(phi)), np.abs(ref.multipliers),
                               rtol=1e-6)
    prob, x = _orbit_on(cycle, P, w, ())
    coarse = prob.unpack(x)[2]
    assert np.abs(coarse - ref.monodromy).max() / scale > 100 * err


def test_warm_start_is_the_solution_on_another_mesh(cycle):
    """warm_start evaluates a solution's collocation polynomials: on its own mesh it is the
    solution; on a mesh with a point more in every sample interval it is that mesh's
    solution to the discretisation error."""
    w = np.full(KNOTS, 0.05)
    P = knot_matrix(SAMPLES, KNOTS)
    coarse, x = _settled_orbit(cycle, P, w)
    np.testing.assert_allclose(coarse.warm_start(coarse, x), x, rtol=1e-12, atol=1e-12)
    cuts = np.r_[coarse.switch_times(cycle.model, x), cycle.t + 0.3 * cycle.dt]
    fine = collocation.collocation_problem(cycle, P, 10.0, 0.009 * cycle.excursion,
                                           lambda mesh: mesh.warm_start(coarse, x), cuts=cuts)
    y = fine.x0
    assert y.size > x.size
    np.testing.assert_array_equal(y[:KNOTS + 2], x[:KNOTS + 2])
    newton = _fixed_knot_orbit(fine, y, KNOTS)
    assert 0 < np.abs(newton - y).max() < 1e-5 * np.abs(y).max()   # measured: 1e-6


def test_carried_multipliers_follow_their_intervals(cycle, rng):
    """On its own mesh carried() returns the multipliers as they are (but the periodicity's,
    which a warm start does not carry); on a mesh with one cut more, each interval takes those
    of the interval it lies in."""
    w = np.full(KNOTS, 0.05)
    P = knot_matrix(SAMPLES, KNOTS)
    prob, x = _orbit_on(cycle, P, w, ())
    lam = rng.normal(size=prob.lbg.size), rng.normal(size=prob.lbx.size)
    g, xx = prob.carried(prob, lam)
    periodic = np.arange(prob.lbg.size - collocation.JURY - 2, prob.lbg.size - collocation.JURY)
    np.testing.assert_array_equal(np.delete(g, periodic), np.delete(lam[0], periodic))
    assert np.all(g[periodic] == 0)
    np.testing.assert_array_equal(xx, lam[1])
    cut = cycle.t[7] + 0.4 * cycle.dt
    split = collocation.collocation_problem(cycle, P, 10.0, 0.009 * cycle.excursion,
                                            lambda mesh: mesh.warm_start(prob, x), cuts=[cut])
    g, xx = split.carried(prob, lam)
    for new, old in ((6, 6), (7, 7), (8, 7), (9, 8)):   # interval 7 is split in two
        (rows, entries), = split._rows(np.array([new]))
        (old_rows, old_entries), = prob._rows(np.array([old]))
        np.testing.assert_array_equal(g[rows], lam[0][old_rows])
        np.testing.assert_array_equal(xx[entries], lam[1][old_entries])
