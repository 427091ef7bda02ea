"""Eq. 10 as a compiled ODE (generated/<variant>_dynamics.c): the same numbers as the sample
kernel and the .casadi form, derivatives that match differences (issue 4, §1)."""
from __future__ import annotations

import os
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import kneestab
from kneestab import kernels as backend

VARIANTS = [(k, f) for k in kneestab.KNEES for f in kneestab.FLEXORS]


def _points(model, n=25, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = model.valid_range
    X = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.05 * (hi - lo), n)
    V = rng.uniform(-0.8, 0.8, n)
    Ee, Ef, F = rng.uniform(0, 1, n), rng.uniform(0, 1, n), rng.uniform(-50, 50, n)
    return X, V, Ee, Ef, F


@pytest.mark.parametrize("knee,flexor", VARIANTS)
def test_compiled_dynamics_equal_the_sample_kernel_and_the_casadi_form(knee, flexor):
    m = kneestab.Model(knee, flexor)
    compiled = backend.dynamics_for(m.variant)
    name = m.metadata["dynamics"]["function"]
    interpreted = ca.Function.deserialize(backend.artefacts().bytes(f"{name}.casadi").decode())
    X, V, Ee, Ef, F = _points(m)
    res = m.evaluate(X, V, np.zeros_like(X), Ee=Ee, Ef=Ef)
    expected = (res.FG_model + F) / m.params["m"] - m.params["g"]          # Eq. 10
    for f in (compiled, interpreted):
        out = np.array([f(np.r_[x, v], np.r_[a, b, c], m.parameter_vector, m.derived_values).full().ravel()
                        for x, v, a, b, c in zip(X, V, Ee, Ef, F)])
        np.testing.assert_array_equal(out[:, 0], V)
        np.testing.assert_allclose(out[:, 1], expected, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("knee,flexor", [("hinge", "mono"), ("mcr", "bi")])
def test_compiled_jacobian_matches_central_differences(knee, flexor):
    """The generated Jacobian (what CVODES uses) against differences of the compiled ODE,
    and against the interpreted form's own automatic differentiation."""
    m = kneestab.Model(knee, flexor)
    f = backend.dynamics_for(m.variant)
    name = m.metadata["dynamics"]["function"]
    g = ca.Function.deserialize(backend.artefacts().bytes(f"{name}.casadi").decode())
    x = ca.MX.sym("x", 2)
    jac_c = ca.Function("jc", [x], [ca.jacobian(f(x, [0.4, 0.1, 0.0], m.parameter_vector, m.derived_values), x)])
    jac_i = ca.Function("ji", [x], [ca.jacobian(g(x, [0.4, 0.1, 0.0], m.parameter_vector, m.derived_values), x)])
    for X, V in zip(*_points(m, 5, seed=1)[:2]):
        J = jac_c([X, V]).full()
        np.testing.assert_allclose(J, jac_i([X, V]).full(), rtol=1e-10, atol=1e-8)
        h = 1e-6
        fd = np.array([(f(np.r_[X, V] + d, [0.4, 0.1, 0.0], m.parameter_vector, m.derived_values)
                        - f(np.r_[X, V] - d, [0.4, 0.1, 0.0], m.parameter_vector, m.derived_values)).full()
                       .ravel() / (2 * h) for d in (np.r_[h, 0], np.r_[0, h])]).T
        np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-5 * np.abs(J).max())


PROBE = """
import numpy as np, kneestab
from kneestab.dynamics.simulate import simulate
m = kneestab.Model("mcr", "bi")
t, X, V, FG = kneestab.knee_bend(200)
res = m.evaluate(X, V, FG, t=t)
Ef = np.full_like(X, 0.05)
Ee = (FG + res.Gf * res.fmf * Ef) / (res.Ge * res.fme)
s = simulate(m, t, Ee, Ef, (X[0], V[0]), 0.5, samples=5)
ulp = simulate(m, t, np.nextafter(Ee, np.inf), Ef, (X[0], V[0]), 0.5, samples=5)
print(m.backend, repr([list(s.X), list(ulp.X)]))
"""


@pytest.mark.slow
def test_interpreter_simulates_the_same_motion(tmp_path):
    """With the interpreter forced, the simulation runs on the .casadi form: the same states
    within the integration's own noise floor, measured as what moving every activation by one
    ulp changes (~2e-9 m at CVODES's 1e-10 tolerances: the step sizes follow the last bits)."""
    runs = {}
    for choice in ("compiled", "interpreter"):
        env = {**os.environ, "KNEESTAB_BACKEND": choice}
        out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                             text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        name, values = out.stdout.strip().split(" ", 1)
        runs[name] = np.array(eval(values))
    compiled, ulp = runs["compiled"]
    interpreted, _ = runs["interpreter"]
    floor = max(np.abs(np.subtract(compiled, ulp)).max(), 1e-10)
    np.testing.assert_allclose(compiled, interpreted, rtol=0, atol=4 * floor)
