"""Eq. 1, 10-16: Jacobian entries, eigenvalues, Table 1 and the minimal activations."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kneestab
from tests.conftest import random_states


def _rhs(model, X, V, Ee, Ef):
    """dV/dt (Eq. 10) from the kernel's own forces with prescribed activations."""
    res = model.evaluate(X, V, np.zeros_like(X), Ee=Ee, Ef=Ef)
    return res.FG_model / model.params["m"] - model.params["g"], res


def _away_from_switches(model, X, V, h):
    """Keep finite differences off the force-length corners and the v = 0 switch."""
    res = model.evaluate(X, V, np.full_like(X, 700.0))
    p = model.params
    ok = np.abs(V) > 10 * h
    for s, l in (("e", res.lme), ("f", res.lmf)):
        for c in (p[f"lmin_{s}"], p[f"lopt_{s}"] - p[f"dlopt_{s}"] / 2,
                  p[f"lopt_{s}"] + p[f"dlopt_{s}"] / 2, p[f"lmax_{s}"]):
            ok &= np.abs(l - c) > 10 * h
    return ok


def test_jacobian_entries_equal_finite_differences(model, rng):
    X, V, _ = random_states(model, rng, 400)
    Ee, Ef = rng.uniform(0, 1, X.size), rng.uniform(0, 1, X.size)
    h = 1e-6
    ok = _away_from_switches(model, X, V, h)
    X, V, Ee, Ef = X[ok], V[ok], Ee[ok], Ef[ok]
    f0, res = _rhs(model, X, V, Ee, Ef)
    fxp, rxp = _rhs(model, X + h, V, Ee, Ef)
    fxm, rxm = _rhs(model, X - h, V, Ee, Ef)
    fvp, _ = _rhs(model, X, V + h, Ee, Ef)
    fvm, _ = _rhs(model, X, V - h, Ee, Ef)
    a2_fd, a1_fd = (fxp - fxm) / (2 * h), (fvp - fvm) / (2 * h)
    np.testing.assert_allclose(res.a2, a2_fd, rtol=1e-5, atol=1e-4 * np.abs(a2_fd).max())
    np.testing.assert_allclose(res.a1, a1_fd, rtol=1e-5, atol=1e-6 * np.abs(a1_fd).max())
    S_fd = (rxp.Ge * rxp.fme - rxm.Ge * rxm.fme) / (2 * h)
    B_fd = (rxp.Gf * rxp.fmf - rxm.Gf * rxm.fmf) / (2 * h)
    np.testing.assert_allclose(res.S, S_fd, rtol=1e-5, atol=1e-5 * np.abs(S_fd).max())
    np.testing.assert_allclose(res.B, B_fd, rtol=1e-5, atol=1e-5 * np.abs(B_fd).max())
    np.testing.assert_allclose(res.a2, (Ee * res.S - Ef * res.B) / model.params["m"], rtol=1e-12)


def test_eigenvalues_equal_numpy(model, rng):
    X, V, FG = random_states(model, rng, 300)
    for kwargs in ({}, {"Ee": rng.uniform(0, 1, X.size), "Ef": rng.uniform(0, 1, X.size)}):
        res = model.evaluate(X, V, FG, **kwargs)
        for i in np.flatnonzero(res.solvable):
            J = np.array([[0.0, 1.0], [res.a2[i], res.a1[i]]])
            want = np.linalg.eigvals(J)
            want = want[np.lexsort((-want.imag, -want.real))]
            np.testing.assert_allclose(res.eig[i], want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        assert np.all(res.eig[:, 0].real >= res.eig[:, 1].real)


def test_minimal_activations_reproduce_FG(model, rng):
    t, X, V, FG = kneestab.knee_bend(500)
    X2, V2, FG2 = random_states(model, rng, 500)
    for args in ((X, V, FG), (X2, V2, FG2)):
        res = model.evaluate(*args)
        ok = res.solvable
        assert ok.all()
        np.testing.assert_allclose(res.FG_model, args[2], rtol=1e-10)
        e, f = res.Ee, res.Ef
        np.testing.assert_allclose(res.Ge * e * res.fme - res.Gf * f * res.fmf, args[2], rtol=1e-10)


@pytest.mark.parametrize("margin", [0.0, 100.0, 2500.0])
def test_margin_sets_the_net_stiffness_of_coactivation(model, rng, margin):
    """Co-activated instants sit at m*a2 = -k exactly; k = 0 is the paper's a2 = 0 (Eq. 15-16)."""
    m = model.with_params(stiffness_margin=margin)
    res = m.evaluate(*random_states(m, rng, 3000))
    co = (res.Ef > 0) & res.feasible
    assert co.sum() > 20
    scale = np.abs(res.Ee[co] * res.S[co]).max()
    np.testing.assert_allclose(m.params["m"] * res.a2[co], -margin, atol=1e-12 * scale)
    # extensor-only instants (case 2 or 4) already exceed the margin
    alone = (res.Ef == 0) & res.feasible
    assert np.all(m.params["m"] * res.a2[alone] <= -margin)


def test_case1_minimum_with_zero_margin_has_a_zero_eigenvalue(model, rng):
    m = model.with_params(stiffness_margin=0.0)
    res = m.evaluate(*random_states(m, rng, 3000))
    co = (res.case == 1) & res.feasible
    assert co.sum() > 20
    scale = np.abs(res.Ee[co] * res.S[co]).max() / m.params["m"]
    np.testing.assert_allclose(res.a2[co], 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(res.eig[co, 0], 0.0, atol=1e-10 * scale)
    np.testing.assert_allclose(res.eig[co, 1].real, res.a1[co], rtol=1e-9)


def test_table1_cases_follow_signs_of_S_and_B(model, rng):
    res = model.evaluate(*random_states(model, rng, 5000, v_scale=2.0))
    S, B = res.S, res.B
    want = np.where(S > 0, np.where(B > 0, 1, 3), np.where(B > 0, 2, 4))
    np.testing.assert_array_equal(res.case, want)
    assert set(np.unique(res.case)) == {1, 2, 3, 4}
    # case 3 never has a stabilising minimal solution; without margin case 2 never co-activates
    assert not res.feasible[res.case == 3].any()
    paper = model.with_params(stiffness_margin=0.0).evaluate(res.X, res.V, res.FG)
    assert np.all(paper.Ef[paper.case == 2] == 0)
    assert np.all(paper.Ef[paper.case == 1][paper.feasible[paper.case == 1]] > 0)


def test_stable_flag_is_routh_hurwitz(model, rng):
    res = model.evaluate(*random_states(model, rng, 2000),
                         Ee=rng.uniform(0, 1, 2000), Ef=rng.uniform(0, 1, 2000))
    np.testing.assert_array_equal(res.stable, (res.a1 < 0) & (res.a2 < 0))
    np.testing.assert_array_equal(res.stable, (res.eig.real < 0).all(axis=1))


@settings(max_examples=200, deadline=None)
@given(x=st.floats(0.45, 0.855), v=st.floats(-3.0, 3.0),
       ee=st.floats(0.0, 1.0, allow_subnormal=False), ef=st.floats(0.0, 1.0, allow_subnormal=False))
def test_a1_negative_for_nonnegative_activations(x, v, ee, ef):
    """Force-velocity damping: a1 < 0 whenever some activation acts on a muscle with force.
    (Subnormal activations are excluded: a1 then underflows to -0.)"""
    m = kneestab.Model()
    res = m.evaluate([x], [v], [700.0], Ee=[ee], Ef=[ef])
    damping = ee * res.fle[0] + ef * res.flf[0]
    if damping > 0:
        assert res.a1[0] < 0
    else:
        assert res.a1[0] == 0


def test_eigenvalues_without_cancellation_for_any_sign(model, rng):
    """Also for activations outside [0, 1] (a1 > 0) and for tiny a2: compare with numpy."""
    X, V, FG = random_states(model, rng, 400)
    Ee = rng.uniform(-1, 1, X.size)
    Ef = rng.uniform(-1, 1, X.size)
    Ef[:50] = Ee[:50] * 0  # a2 = Ee*S/m: some tiny by making Ee tiny
    Ee[:50] = rng.uniform(-1e-9, 1e-9, 50)
    res = model.evaluate(X, V, FG, Ee=Ee, Ef=Ef)
    for i in range(X.size):
        want = np.linalg.eigvals(np.array([[0.0, 1.0], [res.a2[i], res.a1[i]]]))
        want = want[np.lexsort((-want.imag, -want.real))]
        # the small root relative to its own size (numpy's own error is ~eps*|a1|)
        np.testing.assert_allclose(res.eig[i].real, want.real, rtol=1e-7,
                                   atol=1e-14 * abs(res.a1[i]))
        assert res.eig[i, 0].real >= res.eig[i, 1].real
    # Vieta: lambda1*lambda2 = -a2 holds to rounding even where a2 is tiny
    np.testing.assert_allclose(res.eig[:, 0] * res.eig[:, 1], -res.a2, rtol=1e-9)
