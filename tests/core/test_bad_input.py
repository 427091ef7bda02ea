"""Bad input raises kneestab's own ValueError subclasses naming the problem (issue §4)."""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

import kneestab
from kneestab import InputError, ParameterError, RangeError

t, X, V, FG = kneestab.knee_bend(50)


@pytest.mark.parametrize("bad,match", [
    (dict(X=X[:-1]), r"X has length 49|has length"),
    (dict(V=V[:-1]), r"V has length 49, but X has length 50"),
    (dict(FG=np.c_[FG, FG]), r"FG must be 1-D, got shape \(50, 2\)"),
    (dict(X=X.reshape(5, 10)), r"X must be 1-D"),
    (dict(X=np.array([])), r"X is empty"),
    (dict(X="abc"), r"X must be a 1-D array of numbers"),
    (dict(V=V + 1j), r"V must be real, got complex values"),
])
def test_shapes(model, bad, match):
    args = {**dict(X=X, V=V, FG=FG), **bad}
    with pytest.raises(InputError, match=match):
        model.evaluate(**args)


@pytest.mark.parametrize("name", ["X", "V", "FG"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_values_name_field_and_index(model, name, value):
    arrays = dict(X=X.copy(), V=V.copy(), FG=FG.copy())
    arrays[name][7] = value
    with pytest.raises(InputError, match=rf"{name}\[7\] = {value} is not finite"):
        model.evaluate(**arrays)


def test_non_finite_activation_and_time(model):
    Ee, Ef = np.full(50, 0.5), np.full(50, 0.1)
    Ef[3] = np.nan
    with pytest.raises(InputError, match=r"Ef\[3\]"):
        model.evaluate(X, V, FG, Ee=Ee, Ef=Ef)
    with pytest.raises(InputError, match="both Ee and Ef"):
        model.evaluate(X, V, FG, Ee=Ee)
    with pytest.raises(InputError, match=r"t must increase strictly; t\[9\]"):
        tt = t.copy()
        tt[10] = tt[9]
        model.evaluate(X, V, FG, t=tt)


@pytest.mark.parametrize("x", [0.86, 0.9, 1.5, 0.0, -0.1])
def test_X_outside_range(model, x):
    XX = X.copy()
    XX[12] = x
    with pytest.raises(RangeError, match=rf"X\[12\] = {x!r} m is outside the hinge knee's range "
                       r"\(0, 0.86\)"):
        model.evaluate(XX, V, FG)


def test_range_error_is_a_value_error(model):
    with pytest.raises(ValueError):
        model.evaluate([0.9], [0.0], [700.0])


def test_unknown_parameter(model):
    with pytest.raises(ParameterError, match=r"unknown parameter 'fiso' .*known: m, g, lo"):
        model.with_params(fiso=1.0)
    with pytest.raises(ParameterError, match=r"did you mean 'lo'"):
        kneestab.Model(LO=0.4)


@pytest.mark.parametrize("name,value,match", [
    ("lo", float("nan"), "must be finite"),
    ("m", float("inf"), "must be finite"),
    ("lo", -0.43, r"lo must be > 0 \(m\)"),
    ("fiso_e", 0.0, "fiso_e must be > 0"),
    ("stiffness_margin", -1.0, "stiffness_margin must be >= 0"),
    ("r", "wide", "must be a number"),
])
def test_non_finite_or_negative_parameters(model, name, value, match):
    with pytest.raises(ParameterError, match=match):
        model.with_params(**{name: value})


@pytest.mark.parametrize("changes,match", [
    ({"pmax_e": 18000 * 0.8 / 4}, r"pmax_e < fiso_e\*vmax_e/4 .* violated \(fiso_e=18000, vmax_e=0.8, pmax_e=3600\)"),
    ({"pmax_f": 2000.0}, r"pmax_f < fiso_f\*vmax_f/4"),
    ({"r": 0.09}, r"r <= ku .*\(ku=0.08, r=0.09\)"),
    ({"r": 0.5, "ku": 0.6}, r"r <= ko"),
    ({"fecc_e": 1.0}, r"fecc_e > 1"),
    ({"lmin_e": 0.09}, r"lmin_e < lopt_e - dlopt_e/2"),
    ({"lmax_f": 0.1}, r"lmax_f > lopt_f \+ dlopt_f/2"),
    ({"flexion_opt_e": 3.5}, r"flexion_opt_e < pi"),
])
def test_impossible_parameters(model, changes, match):
    with pytest.raises(ParameterError, match=match):
        model.with_params(**changes)


def test_unknown_variant():
    with pytest.raises(ParameterError, match="unknown knee 'ball'"):
        kneestab.Model(knee="ball")
    with pytest.raises(ParameterError, match="unknown flexor 'tri'"):
        kneestab.Model(flexor="tri")


def test_infeasible_instants_are_data_not_errors(model):
    """Very large FG needs Ee > 1: feasible is False, no exception."""
    res = model.evaluate(X, V, FG * 20)
    assert not res.feasible.all()
    assert np.isfinite(res.Ee).all()


@pytest.mark.parametrize("value", ["two", "0", "-3"])
def test_bad_thread_setting(model, monkeypatch, value):
    monkeypatch.setenv("KNEESTAB_THREADS", value)
    with pytest.raises(ValueError, match="KNEESTAB_THREADS"):
        model.evaluate(X, V, FG)


# --- found by fuzzing (issue 12 §4) ------------------------------------------------------------
@pytest.mark.parametrize("args, match", [
    (([10 ** 400], [0.0], [700.0]), r"X\[0\] = an integer of 401 digits is beyond the float range"),
    (([0.7], [0.0], [Fraction(10 ** 400, 3)]), r"FG\[0\] = Fraction\(.* is beyond the float range"),
    (([0.7, [0.7]], [0.0, 0.0], [700.0, 700.0]), r"X\[1\] = \[0.7\] is a sequence"),
    (([0.7, 0.7], [0.0, (1.0, 2.0)], [700.0, 700.0]), r"V\[1\] = \(1.0, 2.0\) is a sequence"),
])
def test_numbers_numpy_cannot_hold_are_named(model, args, match):
    """Were OverflowError (int too large to convert to float) and NumPy's ValueError
    (inhomogeneous shape)."""
    with pytest.raises(InputError, match=match):
        model.evaluate(*args)


@pytest.mark.parametrize("x", [0.4, 0.7, 0.05, 0.85])
@pytest.mark.parametrize("name, value, match", [
    ("FG", 1e308, r"FG\[0\] = 1e\+308 N is beyond \|FG\| <= 1e\+12 N: the weight of 100 "),
    ("V", -1e300, r"V\[0\] = -1e\+300 m/s is beyond \|V\| <= 1e\+06 m/s"),
])
def test_huge_force_or_velocity_is_one_error_for_every_X(model, x, name, value, match):
    """FG = 1e308 N gave KernelError "please report this" (NaN in a2) at X = 0.4 but an
    InputError at X = 0.7: the bound is now checked before the kernels run."""
    args = {"X": [x], "V": [-6.7], "FG": [700.0], name: [value]}
    with pytest.raises(InputError, match=match):
        model.evaluate(**args)


def test_huge_activations_and_time(model):
    with pytest.raises(InputError, match=r"Ef\[0\] = 1e\+300 is beyond \|Ef\| <= 1e\+06"):
        model.evaluate([0.7], [0.0], [700.0], Ee=[0.5], Ef=[1e300])
    with pytest.raises(InputError, match=r"t must increase strictly; t\[0\]=1\.79769e\+308"):
        model.evaluate([0.7, 0.7], [0.0, 0.0], [700.0, 700.0], t=[1.7976931348623157e308, 0.0])
    # within the bounds a huge t is only carried (its steps are not formed: t[1] - t[0] = inf)
    res = model.evaluate([0.7, 0.7], [0.0, 0.0], [700.0, 700.0], t=[-1e308, 1e308])
    assert np.isfinite(res.S).all()


@pytest.mark.parametrize("variant, changes, match", [
    (("hinge", "mono"), {"lo": 10 ** 400}, r"parameter lo = an integer of 401 digits is beyond "
                                           r"the float range"),
    (("hinge", "mono"), {"fiso_e": Fraction(10 ** 400, 7)}, r"parameter fiso_e = Fraction\("),
    (("mcr", "bi_geometric"), {"fiso_e": 1e300}, r"parameter fiso_e = 1e\+300 N fits no leg: "
                                                 r"\|fiso_e\| <= 1.8e\+10 N is accepted .* "
                                                 r"plausible for a human leg: 12000-30000 N"),
    (("hinge", "mono"), {"pmax_e": 1e-200}, r"pmax_e >= 0.001825 W is accepted \(10\^-6 times"),
    (("hinge", "mono"), {"stiffness_margin": 1e306}, r"\|stiffness_margin\| <= 1e\+08 N/m"),
    (("hinge", "mono"), {"kof": 4e-297}, r"kof >= 4.3e-07 m is accepted"),
])
def test_parameters_beyond_any_leg(variant, changes, match):
    """fiso_e = 1e300 passed with_params and evaluate raised KernelError (NaN in S); a huge
    int or Fraction raised OverflowError."""
    with pytest.raises(ParameterError, match=match):
        kneestab.Model(*variant).with_params(**changes)


@pytest.mark.parametrize("changes", [
    {"fiso_e": 1e9}, {"pmax_e": 1.0}, {"stiffness_margin": 1e5}, {"m": 1e4}, {"dlopt_e": 1e-6},
    {"fiso_e": Fraction(36000, 2)}, {"lo": 10 ** 0},
])
def test_implausible_but_representable_parameters_still_evaluate(changes):
    """Only what overflows is refused: a 1000 kN muscle or a 10 t body still gives a result."""
    m = kneestab.Model().with_params(**changes)
    lo, hi = m.valid_range
    res = m.evaluate(np.linspace(lo, hi, 9)[1:-1], np.zeros(7), np.full(7, 700.0))
    assert np.isfinite(res.S).all() and np.isfinite(res.Ge).all()
