"""Moving-centre knee: four-bar kinematics, force balance at the patella, published bands."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import kneestab
from derivations.geometry import mcr
from kneestab import ParameterError, RangeError


@pytest.fixture(scope="module")
def knee():
    return kneestab.Model("mcr", "mono")


def X_at_flexion(model, degrees):
    """Leg extension at given flexion angles, from the SymPy four-bar (independent of Newton)."""
    theta = sp.Symbol("theta", real=True)
    values = {p.symbol: model.params[p.name] for p in mcr.PARAMETERS}
    branch = float(mcr.branch_sign().subs(values))
    X2 = sp.lambdify(theta, mcr.build(theta, branch)["X2"].subs(values), "numpy")
    return np.sqrt(X2(np.radians(np.asarray(degrees, dtype=float))))


def test_newton_recovers_the_flexion_angle(knee):
    deg = np.linspace(1.0, 100.0, 397)
    kin = knee.kinematics(X_at_flexion(knee, deg))
    np.testing.assert_allclose(np.degrees(kin["flexion"]), deg, atol=1e-9)


def test_newton_residual_at_machine_precision_over_the_range(knee):
    lo, hi = knee.valid_range
    X = np.linspace(lo, hi, 100001)
    res = knee.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))
    assert np.abs(res.newton_residual).max() < 8 * np.finfo(float).eps


def test_kinematics_and_evaluate_refuse_an_unconverged_inversion(knee, monkeypatch):
    """Both entry points check the residual of X(q) (here with a zero tolerance, which the
    ulp-sized residuals of some samples exceed)."""
    lo, hi = knee.valid_range
    X = np.linspace(lo, hi, 1001)
    assert np.abs(knee.kinematics(X)["newton_residual"]).max() > 0
    monkeypatch.setattr(kneestab.core.model, "NEWTON_TOLERANCE", 0.0)
    with pytest.raises(kneestab.KernelError, match=r"X\(q\) inversion did not converge at X\["):
        knee.kinematics(X)
    with pytest.raises(kneestab.KernelError, match="did not converge"):
        knee.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))


def test_patella_force_ratio_matches_cadaver_bands(knee):
    """Fpt/Fq: 1.12 at 10 deg flexion, 0.6-0.7 at 70-75 deg (cadaver data 1.16 and 0.65)."""
    kin = knee.kinematics(X_at_flexion(knee, [10.0, 70.0, 75.0]))
    ratio = kin["patella_force_ratio"]
    assert ratio[0] == pytest.approx(1.12, abs=0.02)
    assert 0.6 <= ratio[1] <= 0.7 and 0.6 <= ratio[2] <= 0.7


def test_icr_moves_posteriorly_on_the_tibia(knee):
    kin = knee.kinematics(X_at_flexion(knee, np.linspace(1, 100, 100)))
    assert np.all(np.diff(kin["icr_tibia_x"]) < 0)
    assert kin["icr_tibia_x"][-1] - kin["icr_tibia_x"][0] < -0.01   # more than 1 cm
    assert np.all(np.diff(kin["icr_y"]) > 0)   # and rises on the femur


def test_effective_extensor_moment_arm_band(knee):
    """3.5-5.5 cm between extension and 45 deg of flexion."""
    kin = knee.kinematics(X_at_flexion(knee, np.linspace(1, 45, 45)))
    arm = kin["effective_extensor_moment_arm"]
    assert np.all((arm >= 0.035) & (arm <= 0.055))


def test_virtual_work_equals_force_balance_and_moment_arms(knee, rng):
    """Ge = (Fpt/Fq) h_PT / h_F and Gf = h_flexor / h_F about the ICR, at random angles."""
    X = X_at_flexion(knee, rng.uniform(1.0, 100.0, 300))
    kin = knee.kinematics(X)
    res = knee.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))
    np.testing.assert_allclose(res.Ge, kin["effective_extensor_moment_arm"] / kin["grf_moment_arm"],
                               rtol=1e-9)
    np.testing.assert_allclose(res.Gf, kin["flexor_moment_arm"] / kin["grf_moment_arm"], rtol=1e-9)


def test_geometric_functions_increase_with_X(knee):
    lo, hi = knee.valid_range
    X = np.linspace(lo, hi, 4001)
    res = knee.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))
    assert np.all(np.diff(res.Ge) > 0) and np.all(np.diff(res.Gf) > 0)
    assert np.all(res.dGe_dX > 0) and np.all(res.dGf_dX > 0)


def test_hinge_kinematics_are_the_hinge(model):
    X = np.linspace(0.6, 0.85, 50)
    kin = model.kinematics(X)
    res = model.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))
    assert np.all(kin["patella_force_ratio"] == 1) and np.all(kin["icr_x"] == 0)
    np.testing.assert_allclose(res.Ge, kin["effective_extensor_moment_arm"] / kin["grf_moment_arm"],
                               rtol=1e-12)
    np.testing.assert_allclose(kin["flexion"], res.flexion, rtol=1e-14)


def test_outside_the_reachable_range(knee):
    lo, hi = knee.valid_range
    with pytest.raises(RangeError, match=r"X\[1\] .* outside the mcr knee's range \[0.5698"):
        knee.evaluate([0.7, lo - 1e-6], [0.0, 0.0], [700.0, 700.0])
    with pytest.raises(RangeError, match="flexion between flexion_min and flexion_max"):
        knee.kinematics([hi + 1e-6])


@pytest.mark.parametrize("changes,match", [
    ({"acl_tibia_x": -0.030}, "cruciate ligaments stay crossed"),
    ({"pcl_femur_x": 0.060, "pcl_tibia_x": -0.060}, "four-bar closes|ligaments stay crossed"),
    ({"patellar_tendon_length": 0.2}, "patella circle and the patellar tendon meet"),
    ({"flexion_max": math.radians(170)}, "crossed|X decreases monotonically|patella|four-bar"),
    ({"flexion_min": math.radians(60), "flexion_max": math.radians(50)}, "flexion_min < flexion_max"),
])
def test_impossible_geometry(knee, changes, match):
    with pytest.raises(ParameterError, match=match):
        knee.with_params(**changes)


def test_scaling_to_knee_depth(knee):
    ref = knee.reference_knee_depth
    same = knee.scaled_to_knee_depth(ref)
    assert dict(same.params) == dict(knee.params)
    big = knee.scaled_to_knee_depth(1.2 * ref)
    for name, info in knee.parameter_info.items():
        want = knee.params[name] * (1.2 if info.knee_internal else 1.0)
        assert big.params[name] == pytest.approx(want, rel=1e-15), name
    assert big.params["lo"] == knee.params["lo"]
    assert big.params["quadriceps_origin_y"] == knee.params["quadriceps_origin_y"]
    # a deeper knee: longer moment arms, larger Ge at the same X
    X = np.array([0.75, 0.8])
    assert np.all(big.evaluate(X, 0 * X, 0 * X + 700).Ge > knee.evaluate(X, 0 * X, 0 * X + 700).Ge)
    for bad in (0.0, -0.1, float("nan"), "deep"):
        with pytest.raises(ParameterError, match="knee depth"):
            knee.scaled_to_knee_depth(bad)
