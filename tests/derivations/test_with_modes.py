"""derivations.dynamics.with_modes: the dynamics with the branches of its piecewise laws held
from outside (the collocation form of the Floquet optimum, issue 15)."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from derivations.dynamics import with_modes
from kneestab.kernels import artefacts


@pytest.fixture(scope="module", params=["hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi"])
def variant(request):
    knee, flexor = request.param.split("_")
    model = kneestab.Model(knee, flexor)
    f = artefacts().function(f"{request.param}_dynamics")
    return model, f, *with_modes(f)


def test_held_at_its_own_modes_is_the_dynamics(variant, rng):
    model, f, held, modes = variant
    lo, hi = model.valid_range
    p, d = model.parameter_vector, model.derived_values
    n = 500
    x = np.vstack([rng.uniform(lo, hi, n), rng.normal(0, 0.5, n)])
    u = np.vstack([rng.uniform(0, 1, n), rng.uniform(0, 1, n), np.zeros(n)])
    m = np.asarray(modes.map(n)(x, u, p, d))
    assert modes.size1_out(0) >= 4 and set(np.unique(m)) == {0.0, 1.0}   # both branches met
    np.testing.assert_array_equal(np.asarray(held.map(n)(x, u, p, d, m)),
                                  np.asarray(f.map(n)(x, u, p, d)))


def test_held_modes_continue_a_branch_across_its_corner(variant):
    """Across a corner of the extensor's force-length trapezoid the dynamics' slope in X
    jumps; with the modes held from one side, it does not (the branch's formula goes on)."""
    model, f, held, modes = variant
    p, d = model.parameter_vector, model.derived_values
    par = model.params
    corner = par["lopt_e"] - par["dlopt_e"] / 2
    X = np.linspace(*model.valid_range, 2003)[1:-1]   # the range is open
    res = model.evaluate(X, np.zeros_like(X), np.zeros_like(X))
    i = int(np.nonzero(np.diff(np.sign(res.lme - corner)))[0][0])
    Xc = X[i] + (X[i + 1] - X[i]) * (corner - res.lme[i]) / (res.lme[i + 1] - res.lme[i])
    u = [0.5, 0.1, 0.0]
    h = 1e-7

    def slope(fn, at, *extra):
        up = np.asarray(fn([at + h, 0.1], u, p, d, *extra))[1, 0]
        down = np.asarray(fn([at - h, 0.1], u, p, d, *extra))[1, 0]
        return (up - down) / (2 * h)

    left, right = Xc - 1e-5, Xc + 1e-5
    jump = abs(slope(f, right) - slope(f, left))
    assert jump > 1.0   # N/(kg m): the trapezoid's corner in dV/dt
    m = modes([left, 0.1], u, p, d)
    assert np.any(np.asarray(m) != np.asarray(modes([right, 0.1], u, p, d)))
    assert abs(slope(held, right, m) - slope(held, left, m)) < 1e-2 * jump   # curvature only
