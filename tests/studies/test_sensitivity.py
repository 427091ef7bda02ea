"""Parameter sensitivities of max Re lambda and of the Floquet spectral radius: CasADi's AD
against central differences of the model's own evaluate / cycle_floquet (issue 4)."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab import InputError, ParameterError
from kneestab.dynamics import cycle_floquet
from kneestab.studies.sensitivity import (
    central_difference,
    floquet_sensitivities,
    spectral_radius_derivative,
    stability_sensitivities,
)

#: a geometric length, knee-internal geometry, extensor and flexor muscle properties, the
#: mass and the margin of the minimal activations
PARAMETERS = {
    "hinge": ["lo", "r", "kuf", "fiso_e", "vmax_e", "lopt_e", "fiso_f", "m",
              "stiffness_margin"],
    "mcr": ["lo", "acl_femur_x", "patellar_tendon_length", "fiso_e", "vmax_e", "lopt_e",
            "fiso_f", "m", "stiffness_margin"],
}
VARIANTS = [(k, f) for k in kneestab.KNEES for f in kneestab.FLEXORS]


@pytest.fixture(scope="module")
def bend():
    return kneestab.knee_bend(400)


def coactivation(model, X, V, FG, Ef_level=0.05):
    """Ee from Eq. 1 for a constant flexor activation: activations that reproduce FG."""
    res = model.evaluate(X, V, FG)
    Ef = np.full_like(X, Ef_level)
    return (FG + res.Gf * res.fmf * Ef) / (res.Ge * res.fme), Ef


def max_real_eig(model, X, V, FG, Ee=None, Ef=None):
    re = model.evaluate(X, V, FG, Ee=Ee, Ef=Ef).max_real_eig
    return float(np.nanmax(re)), int(np.nanargmax(re))


def check_against_central_differences(model, sens, X, V, FG, Ee=None, Ef=None):
    """Relative step 1e-6: the truncation error (~h^2, 1e-12 relative) is negligible, the
    kernel's rounding (~1e-14 of the value, amplified by the Newton inversion) gives
    ~1e-14/1e-6 = 1e-8 in the elasticity p/|f| df/dp; observed differences are ~1e-10, the
    tolerance 1e-6 keeps a wide margin. The argmax must stay the same sample at p +- h, or
    the difference quotient would mix two samples."""
    for name in sens.gradient:
        p = model.params[name]
        h = 1e-6 * abs(p)
        up, i_up = max_real_eig(model.with_params(**{name: p + h}), X, V, FG, Ee, Ef)
        down, i_down = max_real_eig(model.with_params(**{name: p - h}), X, V, FG, Ee, Ef)
        assert i_up == i_down == sens.argmax, f"the argmax moves with {name}"
        fd = (up - down) / (2 * h)
        ad = sens.gradient[name]
        assert abs(p * (ad - fd)) <= 1e-6 * abs(sens.value) + 1e-6 * abs(p * fd), \
            f"{name}: AD {ad:.10g}, central difference {fd:.10g}"


@pytest.mark.parametrize("knee,flexor", VARIANTS)
def test_max_real_eigenvalue_gradient_minimal_activations(knee, flexor, bend):
    """The minimal activations depend on the parameters and are differentiated with them."""
    t, X, V, FG = bend
    model = kneestab.Model(knee, flexor)
    sens = stability_sensitivities(model, X, V, FG, t=t, parameters=PARAMETERS[knee])
    assert sens.differentiable and not sens.prescribed
    assert sens.value == max_real_eig(model, X, V, FG)[0]
    check_against_central_differences(model, sens, X, V, FG)


@pytest.mark.parametrize("knee,flexor", [("hinge", "mono"), ("mcr", "bi"),
                                         ("mcr", "bi_geometric")])
def test_max_real_eigenvalue_gradient_prescribed_activations(knee, flexor, bend):
    """Prescribed Ee, Ef are held fixed: stiffness_margin then has no influence at all."""
    t, X, V, FG = bend
    model = kneestab.Model(knee, flexor)
    Ee, Ef = coactivation(model, X, V, FG)
    sens = stability_sensitivities(model, X, V, FG, Ee=Ee, Ef=Ef,
                                   parameters=PARAMETERS[knee])
    assert sens.prescribed and sens.differentiable
    assert sens.value == max_real_eig(model, X, V, FG, Ee, Ef)[0]
    assert sens.gradient["stiffness_margin"] == 0.0
    check_against_central_differences(model, sens, X, V, FG, Ee, Ef)


def test_stiffness_margin_matters_where_the_maximum_coactivates():
    """On the default bend the maximum sits where no co-activation stabilises (Ef = 0), so
    d/d stiffness_margin is 0 there. On a smaller, slower bend of MCR-bi every sample
    co-activates (a2 = -margin/m), and the margin's derivative is checked for real."""
    t, X, V, FG = kneestab.knee_bend(400, mean=0.82, amplitude=0.03, frequency=1.0)
    model = kneestab.Model("mcr", "bi")
    res = model.evaluate(X, V, FG)
    assert res.feasible.all() and (res.Ef > 0).all()
    sens = stability_sensitivities(model, X, V, FG, t=t,
                                   parameters=["stiffness_margin", "m", "lopt_e", "lo"])
    i = sens.argmax
    assert res.a2[i] == pytest.approx(-model.params["stiffness_margin"] / model.params["m"])
    assert sens.value < 0 and sens.gradient["stiffness_margin"] < 0  # more margin, more stable
    check_against_central_differences(model, sens, X, V, FG)


def test_result_reports_the_maximising_sample(bend):
    t, X, V, FG = bend
    model = kneestab.Model("hinge", "mono")
    sens = stability_sensitivities(model, X, V, FG, t=t, cyclic=True)
    re = model.evaluate(X, V, FG).max_real_eig
    order = np.argsort(-re)
    assert sens.argmax == order[0] and sens.runner_up == order[1]
    assert sens.time == t[order[0]] and sens.X == X[order[0]]
    assert sens.gap == pytest.approx(re[order[0]] - re[order[1]]) and sens.gap > 0
    assert sens.eigenvalue.real == sens.value
    # the competitor is another peak, not a neighbour on the maximum's own hill
    c = sens.competitor
    assert c is not None and re[c] >= re[(c - 1) % 400] and re[c] >= re[(c + 1) % 400]
    assert min(abs(c - sens.argmax), 400 - abs(c - sens.argmax)) > 1
    assert sens.competitor_gap == pytest.approx(sens.value - re[c]) and sens.competitor_gap > 0
    assert set(sens.gradient) == set(model.params)               # parameters=None: all
    for name, elasticity in sens.relative.items():
        assert elasticity == pytest.approx(sens.parameters[name] * sens.gradient[name]
                                           / abs(sens.value))
    ranked = [abs(e) for _, e in sens.ranked()]
    assert ranked == sorted(ranked, reverse=True)
    assert sens.ranked(1)[0][0] in sens.table(3)


def test_a_tie_for_the_maximum_has_no_derivative(bend):
    t, X, V, FG = bend
    model = kneestab.Model("hinge", "mono")
    i = stability_sensitivities(model, X, V, FG, parameters="m").argmax
    twice = [np.r_[a, a[i]] for a in (X, V, FG)]
    sens = stability_sensitivities(model, *twice, parameters="m")
    assert sens.gap == 0 and not sens.differentiable and "tie" in sens.note


def test_central_difference_helper(bend):
    t, X, V, FG = bend
    model = kneestab.Model("mcr", "bi")
    sens = stability_sensitivities(model, X, V, FG, parameters=["vmax_e"])
    fd = central_difference(lambda m: max_real_eig(m, X, V, FG)[0], model, "vmax_e")
    assert fd == pytest.approx(sens.gradient["vmax_e"], rel=1e-6)


# --- spectral radius of the monodromy matrix --------------------------------------------------
FLOQUET_PARAMETERS = ["m", "lo", "acl_femur_x", "patellar_tendon_length", "fiso_e", "vmax_e",
                      "lopt_e", "dlopt_e", "fiso_f", "stiffness_margin"]


@pytest.fixture(scope="module")
def cycle(bend):
    """As tests/test_simulate.py: MCR-bi, the default bend, Ef = 0.05, Ee from Eq. 1."""
    t, X, V, FG = bend
    model = kneestab.Model("mcr", "bi")
    Ee, Ef = coactivation(model, X, V, FG)
    x0 = (X[0], V[0])
    return model, t, Ee, Ef, x0, floquet_sensitivities(model, t, Ee, Ef, x0,
                                                       parameters=FLOQUET_PARAMETERS)


def test_monodromy_gradient_equals_central_differences(cycle):
    """dPhi/dp against differences of cycle_floquet's monodromy at a relative step of 1e-4:
    Phi is smooth on that scale (steps 1e-4 and 1e-5 agree to ~1e-4) and CVODES' noise in
    Phi (~1e-9) is ~1e-9/h, far below. Observed differences <= 2e-4 of max|dPhi/dp|,
    tolerance 2e-3. Without the force-length corner terms the AD part alone is off by
    0.5-10 %, so this also checks those."""
    model, t, Ee, Ef, x0, sens = cycle
    # the extensor leaves its plateau at both ends of the bend, going down and coming up
    plus, minus = "l_me = lopt_e + dlopt_e/2", "l_me = lopt_e - dlopt_e/2"
    assert [c for _, c in sens.crossings] == [plus, minus, minus, plus]
    for name in FLOQUET_PARAMETERS:
        p = model.params[name]
        h = 1e-4 * abs(p)
        up = cycle_floquet(model.with_params(**{name: p + h}), t, Ee, Ef, x0,
                           orbit=False).monodromy
        down = cycle_floquet(model.with_params(**{name: p - h}), t, Ee, Ef, x0,
                             orbit=False).monodromy
        fd = (up - down) / (2 * h)
        ad = sens.monodromy_gradient[name]
        if name == "stiffness_margin":   # only the minimal activations use it
            assert np.all(ad == 0) and np.all(fd == 0)
            continue
        assert np.abs(ad - fd).max() <= 2e-3 * np.abs(fd).max(), name


def test_spectral_radius_gradient_equals_central_differences(cycle):
    """d rho/dp against differences of cycle_floquet's spectral radius.

    rho is far more curved than Phi here: the multipliers -0.32 and -0.13 merge into a
    complex pair after a relative change of the mass of only +5e-5 (rho moving ~30 %), so
    relative steps of 1e-4..1e-3 give errors of 30-100 %. The step is therefore chosen to
    move rho by 1 % (h = 0.01 rho / |d rho/dp|, relative steps 5e-7..7e-5): truncation
    ~(0.01/0.3)^2/6 = 2e-4; CVODES' noise in rho (~1e-6 rho: Phi's ~1e-8 times the
    multipliers' condition number ~1e2) adds ~1e-6/0.02 = 5e-5. Observed <= 7e-4, tolerance
    3e-3."""
    model, t, Ee, Ef, x0, sens = cycle
    flo = cycle_floquet(model, t, Ee, Ef, x0, orbit=False)
    assert sens.value == flo.spectral_radius and sens.differentiable
    np.testing.assert_array_equal(sens.multipliers, flo.multipliers)
    for name in FLOQUET_PARAMETERS:
        ad = sens.gradient[name]
        if name == "stiffness_margin":
            assert ad == 0.0
            continue
        p = model.params[name]
        h = 0.01 * sens.value / abs(ad)
        up = cycle_floquet(model.with_params(**{name: p + h}), t, Ee, Ef, x0, orbit=False)
        down = cycle_floquet(model.with_params(**{name: p - h}), t, Ee, Ef, x0, orbit=False)
        fd = (up.spectral_radius - down.spectral_radius) / (2 * h)
        assert abs(ad - fd) <= 3e-3 * abs(ad), f"{name}: AD {ad:.8g}, central diff. {fd:.8g}"
        # rho = |mu_1| with mu_1 real and negative here: d rho = -d mu_1
        assert sens.multiplier_gradient[name] == pytest.approx(-ad, rel=1e-12)


def test_spectral_radius_derivative_of_matrices():
    """The eigenvalue-perturbation formula on matrices whose spectral radius is known."""
    rng = np.random.default_rng(7)
    for n, complex_pair in ((2, False), (3, False), (2, True)):
        a = rng.normal(size=(n, n))
        if complex_pair:
            a = np.array([[0.3, -0.8], [0.5, 0.1]])
        d = rng.normal(size=(n, n))
        rho, drho, dmu, ok, _ = spectral_radius_derivative(a, {"p": d})
        h = 1e-6

        def radius(x):
            return np.abs(np.linalg.eigvals(x)).max()

        fd = (radius(a + h * d) - radius(a - h * d)) / (2 * h)
        assert ok and rho == pytest.approx(radius(a), rel=1e-14)
        assert drho["p"] == pytest.approx(fd, rel=1e-6, abs=1e-9)
        if complex_pair:   # rho^2 = det for a complex pair of a real 2x2 matrix
            ddet = np.linalg.det(a) * np.trace(np.linalg.solve(a, d))
            assert drho["p"] == pytest.approx(ddet / (2 * rho), rel=1e-10)
    for a, what in ((np.array([[0.5, 1.0], [0.0, 0.5]]), "repeated"),
                    (np.diag([0.5, -0.5]), "kink")):
        rho, drho, _, ok, note = spectral_radius_derivative(a, {"p": np.eye(2)})
        assert rho == pytest.approx(0.5) and not ok and what in note
        assert np.isnan(drho["p"])


# --- bad input ----------------------------------------------------------------------------------
def test_unknown_parameter_names(bend, cycle):
    t, X, V, FG = bend
    model, t, Ee, Ef, x0, _ = cycle
    with pytest.raises(ParameterError, match=r"unknown parameter 'nope'"):
        stability_sensitivities(model, X, V, FG, parameters=["m", "nope"])
    with pytest.raises(ParameterError, match=r"'LO'.*did you mean 'lo'"):
        floquet_sensitivities(model, t, Ee, Ef, x0, parameters=["LO"])
    with pytest.raises(ParameterError, match="no parameters"):
        stability_sensitivities(model, X, V, FG, parameters=[])
    with pytest.raises(ParameterError, match="must be strings"):
        stability_sensitivities(model, X, V, FG, parameters=[3])
    with pytest.raises(ParameterError, match="name or an iterable"):
        stability_sensitivities(model, X, V, FG, parameters=3)
    sens = stability_sensitivities(model, X, V, FG, parameters=("m", "m", "lo"))
    assert list(sens.gradient) == ["m", "lo"]


def test_bad_trajectories(bend, cycle):
    t, X, V, FG = bend
    model, t, Ee, Ef, x0, _ = cycle
    with pytest.raises(InputError, match="give both Ee and Ef"):
        stability_sensitivities(model, X, V, FG, Ee=Ee)
    with pytest.raises(InputError, match="has length 399"):
        stability_sensitivities(model, X, V[1:], FG)
    with pytest.raises(InputError, match="x0 must be two finite numbers"):
        floquet_sensitivities(model, t, Ee, Ef, (0.7,), parameters="m")
    bad = Ee.copy()
    bad[3] = 1.2
    with pytest.raises(InputError, match=r"Ee\[3\] = 1.2 is outside \[0, 1\]"):
        floquet_sensitivities(model, t, bad, Ef, x0, parameters="m")
    with pytest.raises(InputError, match="does not return after one period"):
        floquet_sensitivities(model, t, Ee, Ef, (x0[0], 0.05), parameters="m")
