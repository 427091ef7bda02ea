"""The biarticular flexor's co-activation condition as ``make derive`` derives it
(``derivations.variant.biarticular_condition``): for a flexor of constant force the flexor's
strength cancels from Eq. 15's case-1 denominator, which divided by Ge fme is
1 - (Gf/(dGf/dX)) S/(Ge fme); for a flexor whose force varies it does not cancel."""
from __future__ import annotations

import dataclasses
import functools

import pytest
import sympy as sp

import derivations.variant as variant_module
from derivations import latex
from derivations.variant import Variant, X, biarticular_condition


@functools.cache
def variant(knee: str, flexor: str) -> Variant:
    return Variant(knee, flexor)


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
def test_flexor_strength_cancels_for_the_biarticular_flexor(knee):
    v = variant(knee, "bi")
    A, cond = v.abstract, v.bi_condition
    assert cond.exists and cond.flexor_symbols == []
    ge, dGf = A.Ge * A.fme, sp.Derivative(A.Gf, X)
    # re-derived here from Eq. 1 and 15 by hand, independently of minimal_activations
    by_hand = (ge - A.Gf * A.fmf * A.S / A.B) / ge
    assert sp.expand(by_hand - cond.ratio) == 0
    assert sp.expand(cond.ratio - (1 - A.Gf / dGf * A.S / ge)) == 0
    flexor = A.fmf.free_symbols - {X}
    assert {"a_f", "b_f", "c_f", "lopt_f"} <= {str(s) for s in flexor}
    assert not sp.expand(cond.ratio).free_symbols & flexor
    # the logarithmic form: d ln(Ge fme)/dX = S/(Ge fme), d ln Gf/dX = Gf'/Gf
    assert sp.expand(cond.log_extensor * ge - A.S) == 0
    assert sp.expand(cond.log_flexor * A.Gf - dGf) == 0


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
@pytest.mark.parametrize("flexor", ["mono", "bi_geometric"])
def test_flexor_strength_stays_in_for_a_varying_flexor(knee, flexor):
    v = variant(knee, flexor)
    cond = v.bi_condition
    assert not cond.exists
    assert {"a_f", "b_f", "c_f"} <= {str(s) for s in cond.flexor_symbols}
    assert "bi_condition" not in latex.specs(v)
    assert "varies with X and V" in latex.unavailable(v)["bi_condition"]


def test_the_derivations_checks_can_fail(monkeypatch):
    """A wrong B, or a denominator that is not Eq. 15's, stops ``make derive``."""
    v = variant("hinge", "bi")
    k = v.p["stiffness_margin"]
    wrong_B = dataclasses.replace(v.abstract, B=2 * v.abstract.B + v.abstract.fmf)
    with pytest.raises(AssertionError, match="B = fmf dGf/dX"):
        biarticular_condition(wrong_B, k)
    real = variant_module.minimal_activations

    def wrong_denominator(FG, ext_gain, flex_gain, S, B, k, guarded):
        out = real(FG, ext_gain, flex_gain, S, B, k, guarded)
        return {**out, "denominator": out["denominator"] - flex_gain * k / B}

    monkeypatch.setattr(variant_module, "minimal_activations", wrong_denominator)
    with pytest.raises(AssertionError, match="denominator"):
        biarticular_condition(v.abstract, k)


def test_latex_prints_the_condition_without_the_flexor_force():
    v = variant("hinge", "bi")
    one_line = latex.conditions(v)["latex"]["bi_condition"]
    assert one_line.startswith(r"\frac{\partial \ln (G_e f_{me})}{\partial X} < "
                               r"\frac{\mathrm{d} \ln G_f}{\mathrm{d} X} \iff")
    assert r"\frac{S}{G_{e} f_{me}} < \frac{G_f'}{G_{f}}" in one_line
    assert r"G_{e} f_{me} - \frac{G_{f} S}{G_f'} > 0" in one_line
    assert "f_{mf}" not in one_line and "B" not in one_line
    assert latex.unavailable(v) == {}
