"""Forward simulation of Eq. 10 and the cycle's monodromy matrix (issue 4, §1-2)."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab import InputError
from kneestab.dynamics import cycle_floquet, simulate


@pytest.fixture(scope="module")
def cycle():
    """MCR-bi on the default knee bend with activations that reproduce FG: the minimal ones
    clipped to [0, 1] are not enough, so use a prescribed feasible pair (Ee from Eq. 1)."""
    m = kneestab.Model("mcr", "bi")
    t, X, V, FG = kneestab.knee_bend(400)
    res = m.evaluate(X, V, FG, t=t)
    Ef = np.full_like(X, 0.05)
    Ee = (FG + res.Gf * res.fmf * Ef) / (res.Ge * res.fme)
    assert 0 <= Ee.min() and Ee.max() <= 1
    return m, t, X, V, Ee, Ef


def test_unperturbed_simulation_reproduces_the_trajectory(cycle):
    m, t, X, V, Ee, Ef = cycle
    sim = simulate(m, t, Ee, Ef, (X[0], V[0]), duration=t[-1] + (t[1] - t[0]), samples=200)
    X_true = 0.76 - 0.09 * np.cos(2 * np.pi * 1.5 * sim.t)
    # deviations come from the spline of the sampled activations (400 per cycle): 0.5 um
    assert np.abs(sim.X - X_true).max() < 5e-6


def test_monodromy_equals_finite_differences_of_end_states(cycle):
    """d x(T)/d x0 from CVODES sensitivities equals central differences of simulated end
    states. The step h = 3e-5 balances the differences' truncation error (~h^2: about 1e-3
    at h = 1e-4) against the end states' integration noise (~1e-8 / h)."""
    m, t, X, V, Ee, Ef = cycle
    T = t[-1] + (t[1] - t[0])
    flo = cycle_floquet(m, t, Ee, Ef, (X[0], V[0]), orbit=False)
    h, cols = 3e-5, []
    for dx in (np.array([h, 0.0]), np.array([0.0, h])):
        up = simulate(m, t, Ee, Ef, np.array([X[0], V[0]]) + dx, T, samples=1)
        dn = simulate(m, t, Ee, Ef, np.array([X[0], V[0]]) - dx, T, samples=1)
        cols.append((np.r_[up.X[-1], up.V[-1]] - np.r_[dn.X[-1], dn.V[-1]]) / (2 * h))
    fd = np.array(cols).T
    assert np.abs(flo.monodromy - fd).max() < 1e-3 * np.abs(fd).max()
    assert flo.multipliers.size == 2
    assert np.abs(flo.closure).max() < 1e-4  # the simulated cycle closes


def test_cycle_floquet_can_disagree_with_the_frozen_time_verdict(cycle):
    """MCR-bi with a constant co-activation Ef = 0.05: unstable by the frozen-time criterion
    for most of the cycle, yet both Floquet multipliers lie inside the unit circle."""
    m, t, X, V, Ee, Ef = cycle
    res = m.evaluate(X, V, np.zeros_like(X), Ee=Ee, Ef=Ef)  # FG is not used when prescribed
    assert res.stable.mean() < 0.5
    flo = cycle_floquet(m, t, Ee, Ef, (X[0], V[0]))
    assert flo.stable and flo.spectral_radius < 0.5


@pytest.mark.parametrize("change,match", [
    ({"Ee": -0.1}, r"Ee\[0\] = -0.1 is outside \[0, 1\]"),
    ({"Ef": 1.5}, r"Ef\[0\] = 1.5 is outside \[0, 1\]"),
    ({"x0": (0.7,)}, "x0 must be two finite numbers"),
    ({"duration": 0.0}, "duration must be finite and > 0"),
])
def test_bad_input(cycle, change, match):
    m, t, X, V, Ee, Ef = cycle
    args = {"Ee": Ee.copy(), "Ef": Ef.copy(), "x0": (X[0], V[0]), "duration": 0.1}
    for k, v in change.items():
        if k in ("Ee", "Ef"):
            args[k][0] = v
        else:
            args[k] = v
    with pytest.raises(InputError, match=match):
        simulate(m, t, args["Ee"], args["Ef"], args["x0"], args["duration"])


def test_non_periodic_activations_cover_the_simulated_time(cycle):
    m, t, X, V, Ee, Ef = cycle
    sim = simulate(m, t, Ee, Ef, (X[0], V[0]), duration=0.3, periodic=False, samples=10)
    assert sim.t[-1] == pytest.approx(0.3)
    with pytest.raises(InputError, match="would run from 0 to 1"):
        simulate(m, t, Ee, Ef, (X[0], V[0]), duration=1.0, periodic=False)


def test_non_periodic_activations_are_refused_where_a_period_is_needed(cycle):
    m, t, X, V, Ee, Ef = cycle
    ramp = np.linspace(0.05, 0.3, Ef.size)
    with pytest.raises(InputError, match="Ef is not periodic"):
        cycle_floquet(m, t, Ee, ramp, (X[0], V[0]))


def test_symbolic_activation_values_give_the_same_spline_and_true_derivatives(cycle):
    """Activations.at with CasADi symbols for the sample values: the same values as the
    numeric spline, and derivatives with respect to the samples equal to differences."""
    import casadi as ca

    from kneestab.dynamics import Activations
    m, t, X, V, Ee, Ef = cycle
    act = Activations(t[::8], Ee[::8], Ef[::8])
    w = ca.MX.sym("w", act.t.size)
    tau = ca.MX.sym("tau")
    sym = ca.Function("f", [tau, w], [act.at(tau, Ef=w)[1]])
    num = ca.Function("g", [tau], [act.at(tau)[1]])
    grad = ca.Function("h", [tau, w], [ca.gradient(act.at(tau, Ef=w)[1], w)])
    for time in (0.013, 0.31, 0.6):
        assert float(sym(time, act.Ef)) == pytest.approx(float(num(time)), abs=1e-12)
        g = grad(time, act.Ef).full().ravel()
        k = int(np.argmax(np.abs(g)))
        e = np.zeros(act.t.size)
        e[k] = 1e-6
        fd = (float(sym(time, act.Ef + e)) - float(sym(time, act.Ef - e))) / 2e-6
        assert g[k] == pytest.approx(fd, rel=1e-6) and abs(g[k]) > 0.1
