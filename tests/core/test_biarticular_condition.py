"""The biarticular flexor's co-activation condition (issue 14): its LaTeX exists for the
``bi`` variants only, and ``kneestab.core.biarticular_condition`` evaluates it,
d ln(Ge fme)/dX < d ln Gf/dX, i.e. S/(Ge fme) < (dGf/dX)/Gf, from a Result: it is the sign
of Eq. 15's case-1 denominator, independent of the flexor's strength, and where it fails
(FG > 0, S > 0) nothing stabilises."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab.core import activation_region, biarticular_condition
from kneestab.errors import InputError

BI = ["hinge", "mcr"]
NAME = "bi_condition"


def random_model(knee: str, rng) -> kneestab.Model:
    """The bi variant with its muscles, body and margin scaled at random (and, for the
    hinge, its moment arms): inside the constraints for every draw."""
    base = kneestab.Model(knee, "bi")
    p = base.params

    def scaled(name, spread=0.15):
        return p[name] * rng.uniform(1 - spread, 1 + spread)

    changes = {n: scaled(n) for n in ("m", "fiso_e", "vmax_e", "pmax_e", "fiso_f", "vmax_f",
                                      "pmax_f", "flexion_opt_e", "flexion_opt_f")}
    changes["fecc_e"] = 1 + (p["fecc_e"] - 1) * rng.uniform(0.5, 1.5)
    length = rng.uniform(0.85, 1.15)             # the extensor's force-length curve
    changes.update({n: p[n] * length for n in ("lopt_e", "dlopt_e", "lmin_e", "lmax_e")})
    changes["stiffness_margin"] = rng.uniform(0.0, 1500.0)
    if knee == "hinge":
        changes.update({n: scaled(n, 0.1) for n in ("r", "ku", "kuf")})
    return base.with_params(**changes)


def random_states(model, rng, n=4000):
    lo, hi = model.valid_range
    X = rng.uniform(max(lo, 0.55) + 0.005, hi - 0.012, n)
    return X, rng.uniform(-1.0, 1.0, n), rng.uniform(100.0, 1500.0, n)


# --- the LaTeX name ------------------------------------------------------------------------

@pytest.mark.parametrize("knee", kneestab.KNEES)
def test_the_condition_is_named_for_the_bi_variants_only(knee):
    for flexor in kneestab.FLEXORS:
        assert (NAME in kneestab.latex_names(knee, flexor)) == (flexor == "bi"), flexor
    tex = kneestab.latex(NAME, knee=knee, flexor="bi")
    assert r"\frac{\partial \ln (G_e f_{me})}{\partial X} < \frac{\mathrm{d} \ln G_f}" in tex
    assert r"\frac{S}{G_{e} f_{me}} < \frac{G_f'}{G_{f}}" in tex and "f_{mf}" not in tex
    assert r"\Leftrightarrow" in kneestab.latex(NAME, knee, "bi", mathtext=True)
    assert kneestab.latex(NAME, knee, "bi", display=True).startswith(r"\begin{multline*}")


@pytest.mark.parametrize("knee", kneestab.KNEES)
@pytest.mark.parametrize("flexor", ["mono", "bi_geometric"])
def test_other_flexors_say_why_they_have_no_condition(knee, flexor):
    for call in (lambda: kneestab.latex(NAME, knee, flexor),
                 lambda: kneestab.latex(NAME, knee, flexor, mathtext=True),
                 lambda: biarticular_condition(kneestab.Model(knee, flexor).evaluate(
                     *kneestab.knee_bend(5)[1:]))):
        with pytest.raises(InputError) as info:
            call()
        message = str(info.value)
        assert f"knee={knee!r}, flexor={flexor!r}" in message
        assert "varies with X and V" in message and "strength does not cancel" in message
        assert message.endswith("(did you mean flexor='bi'?)")
    # a misspelt name offers the condition (whose error then says why it is absent here)
    with pytest.raises(InputError, match="did you mean 'bi_condition'"):
        kneestab.latex("bi_conditon", knee, flexor)


# --- the runtime evaluation ----------------------------------------------------------------

@pytest.mark.parametrize("knee", BI)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_condition_is_the_sign_of_the_case1_denominator(knee, seed):
    """At random parameters and states: S/(Ge fme) < dGf_dX/Gf exactly where Eq. 15's
    case-1 denominator Ge fme - Gf fmf S/B is positive (B > 0, where dGf/dX > 0)."""
    rng = np.random.default_rng(seed)
    model = random_model(knee, rng)
    res = model.evaluate(*random_states(model, rng))
    holds = biarticular_condition(res)
    assert holds.dtype == bool and holds.shape == res.X.shape
    ge = res.Ge * res.fme
    denominator = ge - res.Gf * res.fmf * res.S / res.B
    clear = (res.B > 0) & (np.abs(denominator) > 1e-12 * ge)   # off the boundary
    assert clear.mean() > 0.95
    np.testing.assert_array_equal(holds[clear], denominator[clear] > 0)
    assert 0.05 < holds[clear].mean() < 0.95      # both sides are sampled
    # where S <= 0 (and dGf/dX > 0) it holds trivially
    assert holds[(res.S <= 0) & clear].all()


@pytest.mark.parametrize("knee", BI)
def test_condition_does_not_depend_on_the_flexors_strength(knee, rng):
    """fiso_f changes Ef (Ef fiso_f stays: B = fiso_f dGf/dX) and the feasible samples, not
    the condition; pmax_f and vmax_f change neither (fmf = fH(0) = fiso_f for this flexor)."""
    model = random_model(knee, rng)
    states = random_states(model, rng)
    base = model.evaluate(*states)
    holds = biarticular_condition(base)
    coactive = base.case == 1
    assert coactive.sum() > 100
    weak = {"fiso_f": 0.3 * model.params["fiso_f"], "pmax_f": 0.3 * model.params["pmax_f"]}
    for changes in (weak,             # pmax_f with it: its Hill curve must exist
                    {"fiso_f": 3.0 * model.params["fiso_f"]},
                    {"pmax_f": 0.5 * model.params["pmax_f"], "vmax_f": 1.7}):
        other = model.with_params(**changes).evaluate(*states)
        np.testing.assert_array_equal(biarticular_condition(other), holds)
        if "fiso_f" in changes:
            ratio = changes["fiso_f"] / model.params["fiso_f"]
            assert not np.allclose(other.Ef[coactive], base.Ef[coactive])
            np.testing.assert_allclose(other.Ef * ratio, base.Ef, rtol=1e-9, atol=1e-15)
            assert (other.feasible != base.feasible).any()    # the strength decides
        else:
            np.testing.assert_allclose(other.Ef, base.Ef, rtol=1e-12)
            np.testing.assert_allclose(other.Ee, base.Ee, rtol=1e-12)


@pytest.mark.parametrize("knee", BI)
@pytest.mark.parametrize("seed", [4, 5])
def test_no_stabilising_activation_where_the_condition_fails(knee, seed):
    """With FG > 0 and S > 0 and the condition failing: no minimal solution is feasible, the
    activation region is empty, and no Ef in [0, 50] (far beyond a flexor's maximum) gives
    Eq. 14 with Ee from Eq. 1 - also for a flexor 30 times as strong."""
    rng = np.random.default_rng(seed)
    model = random_model(knee, rng)
    states = random_states(model, rng)
    for m in (model, model.with_params(fiso_f=30 * model.params["fiso_f"])):
        res = m.evaluate(*states)
        fails = ~biarticular_condition(res) & (res.FG > 0) & (res.S > 0) & res.solvable
        assert fails.sum() > 200
        assert not res.feasible[fails].any()
        assert not activation_region(res).exists[fails].any()
        k = m.params["stiffness_margin"]
        Ef = np.linspace(0.0, 50.0, 501)[:, None]
        Ee = (res.FG + res.Gf * res.fmf * Ef) / (res.Ge * res.fme)        # Eq. 1
        stable = Ee * res.S - Ef * res.B <= -k                            # Eq. 14
        assert not stable[:, fails].any()
        assert stable[:, ~fails & res.feasible].any(axis=0).all()        # the check can pass


def test_default_knee_bend_hinge_bi_is_feasible_only_where_the_condition_holds():
    """The paper's HJ-bi finding: with the default parameters its feasible samples are the
    ones where the condition holds (the flexor's strength is never the limit there)."""
    t, X, V, FG = kneestab.knee_bend(400)
    res = kneestab.Model("hinge", "bi").evaluate(X, V, FG, t=t)
    holds = biarticular_condition(res)
    assert 0.05 < holds.mean() < 0.95
    np.testing.assert_array_equal(res.feasible, holds)
