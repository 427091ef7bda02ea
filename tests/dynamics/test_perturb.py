"""Perturbations of the cycle and recovery metrics (issue 4, §1; their accuracy, issue 15
§4), and the per-variant cycle study behind the compare report's dynamic section."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab import InputError
from kneestab.dynamics import Perturbation, Response, cvodes, cycle_floquet, perturbation_response
from kneestab.errors import NoCycleError
from kneestab.studies.cycle import reproducing_course, study


def _coactivated(knee, flexor, Ef_level=0.05, samples=400):
    """A variant on the default knee bend with constant Ef and Ee from Eq. 1."""
    m = kneestab.Model(knee, flexor)
    t, X, V, FG = kneestab.knee_bend(samples)
    res = m.evaluate(X, V, FG, t=t)
    Ef = np.full_like(X, Ef_level)
    Ee = (FG + res.Gf * res.fmf * Ef) / (res.Ge * res.fme)
    return m, t, X, V, FG, Ee, Ef


@pytest.fixture(scope="module")
def mcr_bi():
    return _coactivated("mcr", "bi")


@pytest.fixture(scope="module")
def mcr_bi_floquet(mcr_bi):
    m, t, X, V, FG, Ee, Ef = mcr_bi
    return cycle_floquet(m, t, Ee, Ef, (X[0], V[0]))


@pytest.fixture(scope="module")
def hinge_mono():
    return _coactivated("hinge", "mono")


@pytest.mark.parametrize("kind,size,phase", [("X", 1e-6, 0.25), ("V", 1e-5, 0.5)])
def test_small_step_decays_at_the_spectral_radius(mcr_bi, mcr_bi_floquet, kind, size, phase):
    """Issue 15 §4: a micrometre step (1e-5 m/s is 1.1 um in the distance d) on the
    Floquet-stable MCR-bi cycle decays at the spectral radius of its monodromy matrix
    (0.33) over 10 cycles, its peaks down to ~1e-9 m. The two motions integrated apart gave
    0.45 (X) and 0.40 (V): their peaks stopped decaying near 2e-8 m."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    rho = mcr_bi_floquet.spectral_radius
    r = perturbation_response(m, t, Ee, Ef, mcr_bi_floquet.start,
                              Perturbation(kind, size, phase), cycles=10)
    assert r.failure is None and r.returned
    assert r.factor_per_cycle == pytest.approx(rho, rel=0.02)
    assert r.decay_rate > 0
    peaks = r.cycle_peaks()
    assert peaks.size == 10
    assert np.all(np.diff(peaks[1:]) < 0)          # decays in every cycle, down to ~1e-9 m
    # from the fifth cycle on each peak is rho times the one before: by then the transient
    # of the second multiplier (-0.126, 0.38 of rho per cycle) is below 2 %
    np.testing.assert_allclose(peaks[5:] / peaks[4:-1], rho, rtol=0.02)
    w = 2 * np.pi / r.period
    assert r.deviation[0] == pytest.approx(size if kind == "X" else size / w)  # the step
    assert r.deviation[-1] < r.tolerance
    assert r.t[-1] == pytest.approx(10 * r.period)


@pytest.mark.parametrize("size", [1e-6, 1e-7, -1e-7])
def test_small_step_deviation_is_the_monodromy_matrix_times_the_step(mcr_bi, mcr_bi_floquet,
                                                                     size):
    """Linear in the step: after k whole cycles, a step e0 at the orbit's start has become
    Phi^k e0, Phi the monodromy matrix of ``cycle_floquet`` (forward sensitivities, a
    separate computation), within 1 % for k = 1..10, down to ~1e-12 m. The motions
    integrated apart missed by more than 1 % within two cycles, by 1000 times after ten.
    (1 and 10 um steps differ per unit step by up to 20 %: the model's own second-order
    part, here up to 0.6 % at 1 um and a tenth of that at 0.1 um.)"""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    phi = mcr_bi_floquet.monodromy
    r = perturbation_response(m, t, Ee, Ef, mcr_bi_floquet.start, Perturbation("X", size),
                              cycles=10)
    assert r.failure is None
    w = 2 * np.pi / r.period
    e0 = np.array([size, 0.0])
    for k in range(1, 11):
        i = int(np.argmin(np.abs(r.t - k * r.period)))
        assert r.t[i] == pytest.approx(k * r.period)
        got = np.array([r.X[i] - r.X_ref[i], (r.V[i] - r.V_ref[i]) / w])
        want = np.linalg.matrix_power(phi, k) @ e0 / [1.0, w]
        assert np.linalg.norm(got - want) < 0.01 * np.linalg.norm(want), k


def test_tiny_step_grows_at_the_spectral_radius_of_an_unstable_cycle(hinge_mono):
    """The same on a Floquet-unstable cycle (HJ-mono, multiplier 10.4): a 1 nm step grows by
    the spectral radius in every cycle, the first included, within 1 %. Integrated apart,
    the motions' noise (~1e-8 m) made the first cycle's peak 3 times too large."""
    m, t, X, V, FG, Ee, Ef = hinge_mono
    flo = cycle_floquet(m, t, Ee, Ef, (X[0], V[0]))
    r = perturbation_response(m, t, Ee, Ef, flo.start, Perturbation("X", 1e-9, 0.25), cycles=4)
    assert r.failure is None
    peaks = r.cycle_peaks()
    np.testing.assert_allclose(peaks[1:] / peaks[:-1], flo.spectral_radius, rtol=0.01)
    assert r.factor_per_cycle == pytest.approx(flo.spectral_radius, rel=0.02)


def test_cvodes_failing_on_the_pair_is_the_perturbed_motions_failure(mcr_bi, monkeypatch):
    """If CVODES fails on the reference-and-deviation system while the reference alone can be
    followed, the perturbed motion could not be: the response ends with the sentence the
    separate runs gave (the knee-bend cases take seconds to reach CV_TOO_MUCH_WORK)."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    real = cvodes.integrator

    def integrator(name, *args, **kwargs):
        if name != "kneestab_deviation":
            return real(name, *args, **kwargs)

        def fail(**_):
            raise RuntimeError('Error in Function::call for "F": .../cvodes_interface.cpp: '
                               'CVode returned "CV_TOO_MUCH_WORK". Consult CVODES documentation.')
        return fail

    monkeypatch.setattr(cvodes, "integrator", integrator)
    r = perturbation_response(m, t, Ee, Ef, (X[0], V[0]), Perturbation("X", 1e-6, 0.25))
    start = t[0] + 0.25 * r.period
    assert r.failure == (f"the perturbed motion could not be followed: CVODES failed after "
                         f"t = {start:.4g} s (CV_TOO_MUCH_WORK; did X leave the knee's range?)")
    assert not r.returned and r.t.size == 1


def test_larger_step_leaves_the_basin_and_says_so(mcr_bi):
    """A few millimetres already leave the basin of the (Floquet-stable) cycle: the response
    ends where X leaves the knee's range, and it did not return."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    r = perturbation_response(m, t, Ee, Ef, (X[0], V[0]), Perturbation("X", 0.003, 0.25))
    assert r.failure is not None and not r.returned and r.time_to_return is None
    assert np.isnan(r.factor_per_cycle) or r.factor_per_cycle > 1


def test_unstable_cycle_amplifies_a_small_step(hinge_mono):
    m, t, X, V, FG, Ee, Ef = hinge_mono
    rho = cycle_floquet(m, t, Ee, Ef, (X[0], V[0])).spectral_radius
    assert rho > 1
    r = perturbation_response(m, t, Ee, Ef, (X[0], V[0]), Perturbation("V", 1e-6, 0.5),
                              cycles=3)
    assert not r.returned
    peaks = r.cycle_peaks()
    assert peaks[-1] > 10 * peaks[0]


def test_impulse_changes_the_momentum_by_its_size(mcr_bi):
    """During a short impulse J the velocity deviation grows to J/m (the muscles' own
    response within 2 ms is small)."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    J, width = 0.3, 0.002
    r = perturbation_response(m, t, Ee, Ef, (X[0], V[0]),
                              Perturbation("impulse", J, 0.1, width), cycles=1)
    end = np.argmin(np.abs(r.t - width))
    assert (r.V - r.V_ref)[end] == pytest.approx(J / m.params["m"], rel=0.05)
    assert r.deviation[0] == 0.0


def test_time_to_return_on_a_known_decay():
    """An exponentially decaying deviation crosses 5 % of its peak at ln(20)/rate."""
    t = np.linspace(0, 3, 3001)
    rate = 2.0
    d = 0.01 * np.exp(-rate * t)
    r = Response(Perturbation("X", 0.01), t, 0.5 + d, np.zeros_like(t), 0.5 + 0 * t,
                 np.zeros_like(t), period=0.5, tolerance=0.05 * 0.01, failure=None)
    assert r.time_to_return == pytest.approx(np.log(20) / rate, abs=2e-3)
    assert r.factor_per_cycle == pytest.approx(np.exp(-rate * 0.5), rel=1e-2)
    assert r.decay_rate == pytest.approx(rate, rel=1e-2)
    failed = Response(**{**r.__dict__, "failure": "left the range"})
    assert failed.time_to_return is None and not failed.returned


@pytest.mark.parametrize("kwargs,match", [
    ({"kind": "Y", "size": 1.0}, "perturbation kind 'Y'"),
    ({"kind": "X", "size": float("nan")}, "size must be a finite number"),
    ({"kind": "X", "size": 0.01, "phase": 1.0}, r"phase must be in \[0, 1\)"),
    ({"kind": "impulse", "size": 1.0, "width": 0.0}, "width must be > 0"),
])
def test_bad_perturbations(kwargs, match):
    with pytest.raises(InputError, match=match):
        Perturbation(**kwargs)


def test_bad_response_arguments(mcr_bi):
    m, t, X, V, FG, Ee, Ef = mcr_bi
    p = Perturbation("X", 1e-4)
    with pytest.raises(InputError, match="tolerance must be finite and > 0"):
        perturbation_response(m, t, Ee, Ef, (X[0], V[0]), p, tolerance=-1.0)
    with pytest.raises(InputError, match="Perturbation"):
        perturbation_response(m, t, Ee, Ef, (X[0], V[0]), "X")
    Ee_bad = Ee.copy()
    Ee_bad[:200] = 0.2
    with pytest.raises(InputError, match="Ee is not periodic"):
        perturbation_response(m, t, Ee_bad, Ef, (X[0], V[0]), p)


def test_cycle_floquet_refuses_a_motion_that_is_not_a_cycle(mcr_bi):
    """With 3 % less extensor activation than Eq. 1 asks for, the motion from the trajectory's
    start does not close and no periodic orbit is near it: there is no verdict. Asked for the
    monodromy of that motion as it is (orbit=False), the same refusal."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    with pytest.raises(NoCycleError, match="no periodic orbit near x0"):
        cycle_floquet(m, t, 0.97 * Ee, Ef, (X[0], V[0]))
    with pytest.raises(InputError, match="does not return after one period"):
        cycle_floquet(m, t, 0.97 * Ee, Ef, (X[0], V[0]), orbit=False)


def test_cycle_floquet_finds_the_periodic_orbit(mcr_bi):
    """Newton on x(T) = x(0): the orbit closes to the tolerance, starts a hair off the
    trajectory's first state, and its multipliers equal those of the motion from there."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    flo = cycle_floquet(m, t, Ee, Ef, (X[0], V[0]))
    excursion = np.array([np.ptp(X), np.ptp(V)])
    assert np.all(np.abs(flo.closure) <= 1e-6 * excursion)
    assert 0 < np.abs(flo.offset / excursion).max() < 0.01 and flo.newton_steps >= 1
    again = cycle_floquet(m, t, Ee, Ef, flo.start, orbit=False)
    np.testing.assert_allclose(again.multipliers, flo.multipliers, rtol=1e-6)


def test_reproducing_course_is_the_minimal_solution_where_that_is_valid():
    m = kneestab.Model("mcr", "bi")
    t, X, V, FG = kneestab.knee_bend(200)
    res = m.evaluate(X, V, FG, t=t)
    c = reproducing_course(res)
    assert (0 <= c.Ee).all() and (c.Ee <= 1).all() and (0 <= c.Ef).all() and (c.Ef <= 1).all()
    again = m.evaluate(X, V, FG, Ee=c.Ee, Ef=c.Ef)
    np.testing.assert_allclose(again.FG_model, FG, rtol=1e-9)       # Eq. 1 reproduced
    assert np.array_equal(c.minimal, res.feasible)
    np.testing.assert_array_equal(c.Ef[res.feasible], res.Ef[res.feasible])


def test_study_puts_the_floquet_verdict_beside_the_frozen_one():
    m = kneestab.Model("hinge", "mono")
    t, X, V, FG = kneestab.knee_bend(200)
    s = study(m, m.evaluate(X, V, FG, t=t), perturbations=[Perturbation("X", 1e-4, 0.25)],
              cycles=2)
    d = s.summary()
    assert not s.errors
    assert d["frozen_time_stable_fraction"] < 1 and d["floquet"]["spectral_radius"] > 1
    assert d["verdicts_disagree"] is False
    assert len(d["perturbations"]) == 1 and d["perturbations"][0]["returned"] is False
