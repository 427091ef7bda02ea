"""Leg-press identification (issue 5 §1): the derived model, its simulator and the fit."""
from __future__ import annotations

import dataclasses
import itertools
import json
import math
import warnings

import numpy as np
import pytest

import kneestab
import kneestab._files
import kneestab.report
from kneestab import InputError, ParameterError, RangeError, legpress
from kneestab.data import LegPressTrial
from kneestab.errors import LegPressFitWarning
from kneestab.legpress import fit_legpress, simulate_legpress

TRUTH = {"fiso_e": 18000.0, "vmax_e": 0.8, "pmax_e": 1825.0, "activation_rate": 7.0}
INCLINATION = math.pi / 4
NOISE = (5.0, 2e-4)         # N, m: small, as from a force plate and a position encoder
RATE = 1000.0
KNEEEXT_GEOMETRY = {"lo": 0.52, "lu": 0.45, "ko": 0.52, "ku": 0.06, "r": 0.06}
#: the same extensor for the knee-bend model (which has no activation rate)
TRUTH_FOR_MODEL = {n: TRUTH[n] for n in ("fiso_e", "vmax_e", "pmax_e")}


def _off(factors):
    return {n: TRUTH[n] * f for n, f in zip(TRUTH, factors)}


@pytest.fixture(scope="module")
def trials():
    """Synthetic 25 kg and 85 kg pushes from X0 = 0.6 m and an isometric trial at 0.65 m."""
    return {
        "25": simulate_legpress(TRUTH, 25.0, INCLINATION, 0.60, 2.0, RATE, noise=NOISE, seed=1),
        "85": simulate_legpress(TRUTH, 85.0, INCLINATION, 0.60, 2.0, RATE, noise=NOISE, seed=2),
        "iso": simulate_legpress(TRUTH, 85.0, INCLINATION, 0.65, 1.0, RATE, kind="isometric",
                                 noise=(NOISE[0], 0.0), seed=3),
    }


# --- the derived model ------------------------------------------------------------------------

@pytest.mark.parametrize("geometry", [{}, KNEEEXT_GEOMETRY], ids=["defaults", "kneeext"])
def test_G_is_the_knee_bend_models_Ge(geometry, rng):
    """G(X) of the leg-press kernel is the hinge model's Ge (Eq. 3) at random X."""
    model = kneestab.Model("hinge", "mono", **geometry)
    lo, hi = model.valid_range
    assert legpress.valid_range(geometry) == pytest.approx((lo, hi), rel=1e-15)
    X = rng.uniform(lo + 0.5 * (hi - lo), hi - 0.005, 200)
    Ge = model.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0)).Ge
    np.testing.assert_allclose(legpress.geometric_function(X, geometry), Ge, rtol=1e-12)


def test_metadata_is_a_kernel_not_a_variant():
    """generated/legpress.json (byte-checked against a fresh derivation by test_generated)
    is loaded as a kernel, beside the model variants."""
    art = kneestab.kernels.backends.artefacts()
    assert "legpress" in art.kernels and "legpress" not in art.variants
    assert legpress.fitted_names() == ["fiso_e", "vmax_e", "pmax_e", "activation_rate"]


def test_activation_course_is_derived_from_the_onset():
    from derivations import legpress as derived
    (t, S, A0), closed, tau = derived.activation_course()
    import sympy as sp
    values = {t: 0.3, S: 7.0, A0: 0.4}
    assert float((1 - sp.exp(-S * (t - tau))).subs(values)) == pytest.approx(
        float(closed.subs(values)), rel=1e-14)
    assert float(closed.subs({t: 0, S: 7.0, A0: 0.4})) == pytest.approx(0.4, rel=1e-15)


# --- simulator --------------------------------------------------------------------------------

def test_isometric_simulation_is_the_analytic_solution():
    """F(t) = G(X) fiso (1 - exp(-S_act t)) from rest, G from the knee-bend model."""
    tr = simulate_legpress(TRUTH, 85.0, INCLINATION, 0.65, 1.0, 500.0, kind="isometric")
    Ge = kneestab.Model("hinge", "mono").evaluate([0.65], [0.0], [700.0]).Ge[0]
    expected = Ge * TRUTH["fiso_e"] * (1 - np.exp(-TRUTH["activation_rate"] * tr.t))
    np.testing.assert_allclose(tr.F, expected, rtol=1e-12, atol=1e-9)
    assert np.all(tr.X == 0.65) and tr.kind == "isometric" and tr.t.size == 501


def test_isometric_with_force_length_uses_the_models_fl():
    fl = dict(force_length=1.0)
    tr = simulate_legpress({**TRUTH, **fl}, 85.0, INCLINATION, 0.62, 0.5, 200.0,
                           kind="isometric")
    res = kneestab.Model("hinge", "mono").evaluate([0.62], [0.0], [700.0])
    expected = res.Ge[0] * res.fle[0] * TRUTH["fiso_e"] * (1 - np.exp(-7.0 * tr.t))
    assert res.fle[0] < 0.99  # the factor matters here
    np.testing.assert_allclose(tr.F, expected, rtol=1e-12, atol=1e-9)


def test_concentric_simulation_matches_an_independent_integration():
    """The CVODES simulation against SciPy's DOP853 on G and fH from the knee-bend kernels:
    m dV/dt = G A fH(G V) - m g sin(incl), A = 1 - (1 - A0) exp(-S t), A0 from F(0) = m g sin."""
    from scipy.integrate import solve_ivp
    m, incl, X0 = 85.0, INCLINATION, 0.60
    tr = simulate_legpress(TRUTH, m, incl, X0, 1.0, 500.0)
    model = kneestab.Model("hinge", "mono", **TRUTH_FOR_MODEL)
    weight = m * 9.81 * math.sin(incl)
    assert tr.F[0] == pytest.approx(weight, rel=1e-12)   # held at rest: F(0) = m g sin(incl)
    res0 = model.evaluate([X0], [0.0], [weight])
    A0 = weight / (res0.Ge[0] * res0.fHe[0])
    assert tr.metadata["initial_activation"] == pytest.approx(A0, rel=1e-12)

    def muscle(X, V):
        r = model.evaluate([X], [V], [weight])
        return r.Ge[0], r.fHe[0]

    def rhs(t, y):
        G, fH = muscle(*y)
        A = 1 - (1 - A0) * math.exp(-TRUTH["activation_rate"] * t)
        return [y[1], G * A * fH / m - 9.81 * math.sin(incl)]

    sol = solve_ivp(rhs, (0, tr.t[-1]), [X0, 0.0], t_eval=tr.t, method="DOP853",
                    rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(tr.X, sol.y[0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(tr.metadata["V_exact"], sol.y[1], rtol=0, atol=1e-7)
    G, fH = np.array([muscle(x, v) for x, v in zip(sol.y[0], sol.y[1])]).T
    A = 1 - (1 - A0) * np.exp(-TRUTH["activation_rate"] * tr.t)
    np.testing.assert_allclose(tr.F, G * A * fH, rtol=2e-6)


def test_concentric_push_ends_at_the_stop_or_when_the_force_vanishes(trials):
    for tr in (trials["25"], trials["85"]):
        meta = tr.metadata
        assert meta["reached_end"] and meta["ended_by"] in ("X_end", "force zero")
        assert np.all(meta["X_exact"] < meta["X_end"]) and np.all(meta["F_exact"] > 0)
        assert np.all(np.diff(meta["X_exact"]) > 0)
    short = simulate_legpress(TRUTH, 85.0, INCLINATION, 0.60, 2.0, RATE, X_end=0.70)
    assert short.metadata["ended_by"] == "X_end" and short.X.max() < 0.70
    # noise: seeded, the exact courses kept
    again = simulate_legpress(TRUTH, 25.0, INCLINATION, 0.60, 2.0, RATE, noise=NOISE, seed=1)
    np.testing.assert_array_equal(again.F, trials["25"].F)
    resid = trials["25"].F - trials["25"].metadata["F_exact"]
    assert 3.0 < resid.std() < 7.0



def test_the_push_ends_at_the_stop_for_a_fast_subject():
    """Issue 12: fiso_e 14 kN, vmax_e 1 m/s, pmax_e 2 kW, 10/s failed inside CVODES (it
    stepped past the end stop towards the straight leg within a chunk)."""
    tr = simulate_legpress({"fiso_e": 14000.0, "vmax_e": 1.0, "pmax_e": 2000.0,
                            "activation_rate": 10.0}, 85.0, math.pi / 2, 0.6, 1.5, 500.0)
    meta = tr.metadata
    assert meta["ended_by"] == "X_end" and meta["reached_end"]
    assert tr.X.max() < meta["X_end"] and tr.X.max() > meta["X_end"] - 0.02
    assert np.all(np.diff(tr.X) > 0) and np.all(tr.F > 0)


@pytest.mark.parametrize("fiso", [1000.0, 5000.0, 15000.0])
def test_plausible_subjects_never_fail_inside_cvodes(fiso):
    """vmax_e 0.5-3 m/s, pmax_e 10-24 % of fiso vmax, 10-40/s, a load held at half the
    maximal activation from a bent and a straighter knee: every push ends at the stop or where
    the force vanishes."""
    for vmax, share, rate, X0 in itertools.product([0.5, 1.5, 3.0], [0.1, 0.24], [10.0, 40.0],
                                                   [0.45, 0.7]):
        params = {"fiso_e": fiso, "vmax_e": vmax, "pmax_e": share * fiso * vmax,
                  "activation_rate": rate}
        load = 0.5 * legpress.geometric_function([X0])[0] * fiso / 9.81
        tr = simulate_legpress(params, load, math.pi / 2, X0, 1.5, 500.0)
        assert tr.metadata["ended_by"] in ("X_end", "force zero"), params
        assert tr.X.max() < tr.metadata["X_end"] and np.all(tr.F > 0)

# --- fitting ----------------------------------------------------------------------------------

def _check_recovered(fit):
    assert fit.converged, fit.table()
    for n, v in TRUTH.items():
        assert fit.params[n] == pytest.approx(v, rel=0.01), (n, fit.table())
        lo, hi = fit.ci[n]
        assert lo < v < hi, (n, fit.ci[n])
    assert fit.identifiable == {n: True for n in TRUTH}, fit.notes
    assert max(fit.variance_inflation.values()) < 30
    assert 0.8 < fit.residual_sd < 1.25     # weights = noise level: weighted sd about 1


def test_recovers_known_parameters_from_25_and_85_kg_started_50_percent_off(trials):
    with warnings.catch_warnings():
        warnings.simplefilter("error", LegPressFitWarning)
        fit = fit_legpress([trials["25"], trials["85"]], start=_off([1.5, 1.5, 1.5, 1.5]))
    _check_recovered(fit)
    assert fit.noise_estimated
    assert fit.noise[0] == pytest.approx(NOISE[0], rel=0.2)
    assert fit.noise[1] == pytest.approx(NOISE[1], rel=0.2)
    for tr in fit.trials:
        assert tr.kind == "concentric" and tr.r2_F > 0.99 and tr.r2_X > 0.999
        assert tr.rms_F == pytest.approx(NOISE[0], rel=0.25)
        assert tr.rms_X == pytest.approx(NOISE[1], rel=0.25)
        assert tr.X0 == pytest.approx(0.60, abs=3 * NOISE[1])   # start estimated along
        assert tr.F_residual.shape == tr.t.shape


def test_recovers_with_an_isometric_trial_from_all_low_start(trials, tmp_path):
    """All four 50 % low: that start has no Hill curve (pmax >= fiso vmax / 4); it is moved
    into the domain, said so, and the fit still converges."""
    fit = fit_legpress([trials["25"], trials["85"], trials["iso"]],
                       start=_off([0.5, 0.5, 0.5, 0.5]), noise=NOISE)
    _check_recovered(fit)
    assert not fit.noise_estimated and fit.noise == NOISE
    assert any("start pmax_e" in n for n in fit.notes)
    iso = fit.trials[2]
    assert iso.kind == "isometric" and np.isnan(iso.r2_X) and iso.rms_X == 0.0
    assert np.all(iso.X_residual == 0)
    assert fit.condition_number < 20
    assert abs(fit.correlation[0, 1]) < 0.99 and np.allclose(fit.correlation,
                                                             fit.correlation.T)
    text = fit.table()
    assert "converged" in text and "fiso_e" in text and "NOT" not in text
    json.dumps(kneestab._files.jsonable(fit.to_dict()), allow_nan=False)
    from kneestab.report import legpress_figure
    fig = legpress_figure(fit)
    assert len(fig.axes) == 6
    kneestab.report.save_figure(fig, tmp_path / "legpress.png")
    assert (tmp_path / "legpress.png").stat().st_size > 10_000


def test_one_load_does_not_separate_vmax_and_pmax():
    """One short push against one load: the sensitivities of vmax_e and pmax_e (and of
    fiso_e and activation_rate) are nearly collinear; flagged with a warning, not hidden.
    Adding a second load and an isometric trial separates them (the recovery tests)."""
    tr = simulate_legpress(TRUTH, 85.0, INCLINATION, 0.60, 2.0, RATE, X_end=0.70,
                           noise=NOISE, seed=4)
    with pytest.warns(LegPressFitWarning, match="not identifiable"):
        fit = fit_legpress([tr], start=TRUTH)
    assert fit.converged
    assert set(fit.not_identifiable) == set(TRUTH)
    assert all(v > 10 * legpress.COLLINEAR_VIF for v in fit.variance_inflation.values())
    names = list(TRUTH)
    assert fit.correlation[names.index("vmax_e"), names.index("pmax_e")] > 0.95
    assert abs(fit.correlation[names.index("fiso_e"), names.index("activation_rate")]) > 0.99
    assert fit.condition_number > 100
    assert any(n.startswith("vmax_e: its sensitivity") and "pmax_e" in n for n in fit.notes)
    assert "NOT IDENTIFIABLE" in fit.table()
    # a longer push at the same load reaches the muscle's vmax: vmax_e is determined,
    # fiso_e and activation_rate still are not
    long = simulate_legpress(TRUTH, 85.0, INCLINATION, 0.60, 2.0, RATE, noise=NOISE, seed=4)
    with pytest.warns(LegPressFitWarning):
        fit = fit_legpress([long], start=TRUTH)
    assert fit.identifiable["vmax_e"] and not fit.identifiable["fiso_e"]
    assert not fit.identifiable["activation_rate"]


def test_isometric_trials_alone_say_nothing_about_vmax_and_pmax(trials):
    with pytest.warns(LegPressFitWarning, match="vmax_e, pmax_e"):
        fit = fit_legpress([trials["iso"]], start=_off([1.2, 1.2, 1.2, 1.2]))
    assert fit.params["fiso_e"] == pytest.approx(TRUTH["fiso_e"], rel=0.01)
    assert fit.params["activation_rate"] == pytest.approx(TRUTH["activation_rate"], rel=0.01)
    assert fit.params["vmax_e"] == pytest.approx(1.2 * TRUTH["vmax_e"])   # held at the start
    assert math.isnan(fit.stderr["vmax_e"]) and math.isnan(fit.ci["pmax_e"][0])
    assert fit.not_identifiable == ["vmax_e", "pmax_e"]
    assert fit.held == ("vmax_e", "pmax_e") and fit.to_dict()["held"] == ["vmax_e", "pmax_e"]
    assert fit.table().count("HELD at its start value") == 2


def test_the_report_of_isometric_trials_flags_the_held_parameters(trials, tmp_path):
    """Issue 12: the TOML writer failed on the NaN intervals of the held parameters."""
    import tomllib

    from kneestab.report import write_fit_report
    with pytest.warns(LegPressFitWarning, match="vmax_e, pmax_e"):
        fit = fit_legpress([trials["iso"]])
    paths = write_fit_report(fit, tmp_path)
    text = paths["parameters"].read_text()
    assert "# vmax_e, pmax_e: not estimated" in text
    data = tomllib.loads(text)
    assert data["provenance"]["held"] == ["vmax_e", "pmax_e"]
    assert data["provenance"]["converged"] is True
    assert "ci_vmax_e" not in data["provenance"] and "ci_fiso_e" in data["provenance"]
    assert data["parameters"]["vmax_e"] == 0.8          # the start value
    assert "HELD" in paths["markdown"].read_text()
    assert json.loads(paths["json"].read_text())["held"] == ["vmax_e", "pmax_e"]
    # a failed fit (no finite estimates) writes its report but no parameter file
    failed = dataclasses.replace(fit, params={n: math.nan for n in fit.params},
                                 converged=False)
    paths = write_fit_report(failed, tmp_path / "failed")
    assert "parameters" not in paths and not (tmp_path / "failed" / "parameters.toml").exists()
    assert "no parameters.toml" in paths["markdown"].read_text()


def test_non_convergence_is_reported(trials):
    with pytest.warns(LegPressFitWarning, match="did not converge"):
        fit = fit_legpress([trials["25"], trials["85"]], start=_off([1.5, 1.5, 1.5, 1.5]),
                           max_iterations=1)
    assert not fit.converged and fit.status == 0 and fit.evaluations == 1
    assert "not a solution" in fit.notes[0] and "NOT CONVERGED" in fit.table()


# --- bad input --------------------------------------------------------------------------------

def _trial(**changes):
    t = np.linspace(0, 0.2, 50)
    base = dict(name="x", t=t, X=0.6 + t, F=np.full(50, 500.0), load_mass=25.0,
                inclination=INCLINATION, kind="concentric")
    return LegPressTrial(**{**base, **changes})


@pytest.mark.parametrize("trials_, error, match", [
    ([], InputError, "no trials"),
    ([_trial()] * 9, InputError, "at most 8"),
    ([_trial(F=np.r_[np.full(49, 500.0), np.nan])], InputError, r"F\[49\] = nan"),
    ([_trial(kind="eccentric")], InputError, "kind must be one of"),
    ([_trial(X=np.linspace(0.6, 0.9, 50))], RangeError, "outside the hinge knee's range"),
    ([_trial(X=np.full(50, 0.3) - np.linspace(0, 0.4, 50))], RangeError, "outside"),
    ([_trial(kind="isometric", X=np.linspace(0.6, 0.7, 50))], InputError, "varies by"),
    ([_trial(t=np.zeros(50))], InputError, "increase strictly"),
    ([_trial(X=np.ones(3))], InputError, "one length"),
    ([_trial(inclination=45.0)], InputError, "radians"),
    ([_trial(load_mass=-1.0)], InputError, "load_mass"),
    (["a trial"], InputError, "not a LegPressTrial"),
])
def test_bad_trials_are_refused(trials_, error, match):
    with pytest.raises(error, match=match):
        fit_legpress(trials_)



def test_the_load_is_checked_against_force_and_leg_extension(trials):
    """Issue 12: a load in N given as kg (9.81 times too large) is refused with the hint."""
    for key, load in (("25", 25.0), ("85", 85.0)):
        assert legpress.implied_load(trials[key], 9.81) == pytest.approx(load, rel=0.01)
    newton = dataclasses.replace(trials["85"], load_mass=85.0 * 9.81)
    with pytest.raises(InputError, match=r"trial 0 .*load_mass = 833.85 kg .* imply 84.9 kg.*"
                                         r"is load_mass in N\? give kg \(833.85 N = 85 kg\)"):
        fit_legpress([newton])
    with pytest.raises(InputError, match="check load_mass"):
        fit_legpress([dataclasses.replace(trials["25"], load_mass=25.0 / 20)])


def test_the_simulator_hints_at_a_load_in_newton():
    with pytest.raises(ParameterError, match=r"too heavy.*834 N = 85 kg"):
        simulate_legpress(TRUTH, 834.0, math.pi / 2, 0.6, 1.0, 100.0)

def test_bad_arguments_are_refused(trials):
    good = [trials["85"]]
    with pytest.raises(ParameterError, match="is fitted"):
        fit_legpress(good, fixed={"fiso_e": 1.0})
    with pytest.raises(ParameterError, match="unknown leg-press parameter 'LO'.*'lo'"):
        fit_legpress(good, fixed={"LO": 0.4})
    with pytest.raises(ParameterError, match="not a fitted parameter"):
        fit_legpress(good, start={"lo": 0.4})
    with pytest.raises(ParameterError, match="must be finite"):
        fit_legpress(good, start={"vmax_e": math.nan})
    with pytest.raises(InputError, match="max_iterations"):
        fit_legpress(good, max_iterations=0)
    with pytest.raises(InputError, match="noise"):
        fit_legpress(good, noise=(1.0, -1.0))
    with pytest.raises(ParameterError, match="r <= ku"):
        fit_legpress(good, fixed={"r": 0.2})
    with pytest.raises(ParameterError, match="property of the trial"):
        simulate_legpress({"load_mass": 10.0}, 25.0, INCLINATION, 0.6, 1.0, 100.0)


def test_simulator_refuses_impossible_trials():
    with pytest.raises(ParameterError, match="too heavy to lift"):
        simulate_legpress(TRUTH, 400.0, math.pi / 2, 0.55, 1.0, 100.0)
    with pytest.raises(RangeError, match="X0"):
        simulate_legpress(TRUTH, 25.0, INCLINATION, 0.87, 1.0, 100.0)
    with pytest.raises(RangeError, match="X_end"):
        simulate_legpress(TRUTH, 25.0, INCLINATION, 0.6, 1.0, 100.0, X_end=0.9)
    with pytest.raises(InputError, match="must exceed X0"):
        simulate_legpress(TRUTH, 25.0, INCLINATION, 0.6, 1.0, 100.0, X_end=0.55)
    with pytest.raises(InputError, match="kind"):
        simulate_legpress(TRUTH, 25.0, INCLINATION, 0.6, 1.0, 100.0, kind="eccentric")
    with pytest.raises(ParameterError, match="Hill curve"):
        simulate_legpress({**TRUTH, "pmax_e": 4000.0}, 25.0, INCLINATION, 0.6, 1.0, 100.0)
    with pytest.raises(InputError, match="noise"):
        simulate_legpress(TRUTH, 25.0, INCLINATION, 0.6, 1.0, 100.0, noise=5.0)
    with pytest.raises(InputError, match="samples"):
        simulate_legpress(TRUTH, 25.0, INCLINATION, 0.6, 0.01, 100.0)
