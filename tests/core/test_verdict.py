"""The three-way verdict stable / marginal / unstable (Result.verdict, Eq. 13-14)."""
import numpy as np
import pytest

import kneestab
from kneestab.core.result import MARGINAL_TOLERANCE, VERDICTS

VARIANTS = [("hinge", "mono"), ("hinge", "bi"), ("mcr", "mono"), ("mcr", "bi")]


# hinge bi never co-activates on the default bend (case 1 with S > 0 does not occur there)
@pytest.mark.parametrize("knee,flexor", [v for v in VARIANTS if v != ("hinge", "bi")])
def test_case1_minimum_at_zero_margin_is_marginal(knee, flexor):
    """k = 0: the co-activating minimum has a2 = 0 (Eq. 15); the verdict calls it marginal
    wherever the strict test would flip by rounding; with k = 100 N/m the same samples are
    stable with a2 <= -k/m, far outside the tolerance."""
    t, X, V, FG = kneestab.knee_bend(400)
    model = kneestab.Model(knee=knee, flexor=flexor)
    r0 = model.with_params(stiffness_margin=0.0).evaluate(X, V, FG, t=t)
    coactive = (r0.case == 1) & r0.solvable & (r0.Ef > 0) & (r0.Ee * r0.S > 0)
    assert coactive.any()
    assert r0.marginal[coactive].all()
    assert (r0.verdict[coactive] == "marginal").all()
    r = model.evaluate(X, V, FG, t=t)
    k_over_m = model.params["stiffness_margin"] / model.params["m"]
    feasible = coactive & r.feasible
    assert feasible.any()
    assert (r.verdict[feasible] == "stable").all()
    assert (r.a2[feasible] <= -k_over_m * (1 - 1e-9)).all()


def test_prescribed_activations_on_both_sides_of_the_boundary():
    """Prescribed Ef = Ee S/B (1 + d): marginal for |d| inside the tolerance, stable for
    d > 0 and unstable for d < 0 beyond it."""
    model = kneestab.Model(knee="mcr", flexor="bi")
    t, X, V, FG = kneestab.knee_bend(200)
    probe = model.evaluate(X, V, FG)
    i = np.flatnonzero((probe.S > 0) & (probe.B > 0))
    assert i.size
    X, V, FG = X[i], V[i], FG[i]
    S, B = probe.S[i], probe.B[i]
    Ee = np.full(i.size, 0.3)
    for d, expected in [(0.0, "marginal"), (1e-12, "marginal"), (-1e-12, "marginal"),
                        (1e-6, "stable"), (-1e-6, "unstable")]:
        r = model.evaluate(X, V, FG, Ee=Ee, Ef=Ee * S / B * (1 + d))
        assert (r.verdict == expected).all(), (d, dict(zip(*np.unique(r.verdict,
                                                                        return_counts=True))))
        if d == 0.0:  # the strict kernel test is what rounding makes of it
            ratio = np.abs(r.a2) * model.params["m"] / (np.abs(Ee * S) + np.abs(r.Ef * B))
            assert ratio.max() < MARGINAL_TOLERANCE


def test_codes_summary_and_unsolvable():
    model = kneestab.Model()
    t, X, V, FG = kneestab.knee_bend(100)
    r = model.evaluate(X, V, FG)
    assert set(np.unique(r.verdict_code)) <= {0, 1, 2}
    assert np.array_equal(np.asarray(VERDICTS)[r.verdict_code], r.verdict)
    assert r.summary()["fraction_marginal"] == pytest.approx(r.marginal.mean())
    # zero activations: a1 = a2 = 0, on the boundary, not stable
    zero = np.zeros_like(X)
    rz = model.evaluate(X, V, FG, Ee=zero, Ef=zero)
    assert (rz.verdict == "marginal").all()
    assert not rz.stable.any()
