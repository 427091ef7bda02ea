"""Perturbations of the cycle and recovery metrics (issue 4, §1), and the per-variant cycle
study behind the compare report's dynamic section."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab import InputError
from kneestab.dynamics import Perturbation, Response, cycle_floquet, perturbation_response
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


def test_small_step_decays_at_the_rate_of_the_floquet_multipliers(mcr_bi):
    """Linear regime: the per-cycle factor of the deviation's peaks approaches the spectral
    radius of the monodromy matrix (0.32 here), and the motion returns."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    rho = cycle_floquet(m, t, Ee, Ef, (X[0], V[0])).spectral_radius
    r = perturbation_response(m, t, Ee, Ef, (X[0], V[0]), Perturbation("X", 1e-5, 0.25),
                              cycles=6)
    assert r.failure is None and r.returned
    assert abs(r.factor_per_cycle - rho) < 0.25 * rho
    assert r.decay_rate > 0
    assert r.deviation[0] == pytest.approx(1e-5)          # the step itself
    assert r.deviation[-1] < r.tolerance                  # inside the tolerance at the end
    assert r.t[-1] == pytest.approx(6 * (t[1] - t[0]) * t.size)


def test_larger_step_leaves_the_basin_and_says_so(mcr_bi):
    """A few millimetres already leave the basin of the (Floquet-stable) cycle: the response
    ends where X leaves the knee's range, and it did not return."""
    m, t, X, V, FG, Ee, Ef = mcr_bi
    r = perturbation_response(m, t, Ee, Ef, (X[0], V[0]), Perturbation("X", 0.003, 0.25))
    assert r.failure is not None and not r.returned and r.time_to_return is None
    assert np.isnan(r.factor_per_cycle) or r.factor_per_cycle > 1


def test_unstable_cycle_amplifies_a_small_step():
    m, t, X, V, FG, Ee, Ef = _coactivated("hinge", "mono")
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
