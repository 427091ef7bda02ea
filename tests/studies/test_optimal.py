"""Optimal coactivation: least-effort activations under frozen-time and Floquet stability
(issue 4)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import kneestab
from kneestab import InputError, KneestabError
from kneestab.core import activation_region
from kneestab.dynamics import Activations, cycle_floquet
from kneestab.errors import InfeasibleError, OptimisationError
from kneestab.studies import optimal
from kneestab.studies.optimal import (
    effort,
    effort_comparison,
    floquet_optimum,
    frozen_time_closed_form,
    frozen_time_optimum,
    knot_matrix,
)

SAMPLES = 120


@pytest.fixture(scope="module")
def model():
    return kneestab.Model("mcr", "bi")


@pytest.fixture(scope="module")
def small_bend(model):
    """A small knee bend near extension (0.79-0.85 m, 1.5 Hz): MCR-bi has a nonempty
    frozen-time region at every sample here (checked, not assumed)."""
    t, X, V, FG = kneestab.knee_bend(SAMPLES, mean=0.82, amplitude=0.03)
    res = model.evaluate(X, V, FG, t=t)
    assert activation_region(res).exists.all()
    return t, X, V, FG


@pytest.fixture(scope="module")
def default_bend(model):
    """The default knee bend: the frozen-time region of MCR-bi is empty at part of it."""
    t, X, V, FG = kneestab.knee_bend(SAMPLES)
    res = model.evaluate(X, V, FG, t=t)
    assert not activation_region(res).exists.all()
    return t, X, V, FG


@pytest.fixture(scope="module")
def small_comparison(model, small_bend):
    return effort_comparison(model, *small_bend)


@pytest.fixture(scope="module")
def default_comparison(model, default_bend):
    return effort_comparison(model, *default_bend)


def eq1_parts(model, t, X, V, FG):
    res = model.evaluate(X, V, FG, t=t)
    ge, gf = res.Ge * res.fme, res.Gf * res.fmf
    return res, FG / ge, gf / ge


# --- helpers -------------------------------------------------------------------------------
def test_knot_matrix_is_periodic_linear_interpolation():
    P = knot_matrix(12, 4)
    np.testing.assert_allclose(P.sum(axis=1), 1.0)
    w = np.array([0.0, 1.0, 3.0, 2.0])
    # samples at knots take the knot value; between knots the mean; wrap 2 -> 0 at the end
    np.testing.assert_allclose(P @ w, [0, 1 / 3, 2 / 3, 1, 5 / 3, 7 / 3, 3, 8 / 3, 7 / 3, 2,
                                       4 / 3, 2 / 3])
    # periodic: the last sample lies between the last knot and knot 0, not on a line
    ramp = knot_matrix(12, 6) @ np.arange(6.0)
    np.testing.assert_allclose(ramp[:11], np.arange(11) / 2)
    assert ramp[11] == pytest.approx(2.5)


def test_effort_is_the_periodic_trapezoid_rule():
    t = np.arange(50) * 0.02
    Ee, Ef = 0.5 + 0.3 * np.sin(2 * np.pi * t), 0.1 + 0.05 * np.cos(4 * np.pi * t)
    closed = np.r_[t, 1.0]
    y = np.r_[Ee**2 + Ef**2, Ee[0]**2 + Ef[0]**2]
    assert effort(t, Ee, Ef) == pytest.approx(np.trapezoid(y, closed), rel=1e-12)
    # and the exact integral of this trigonometric polynomial
    assert effort(t, Ee, Ef) == pytest.approx(0.25 + 0.09 / 2 + 0.01 + 0.0025 / 2, rel=1e-12)


# --- frozen time ---------------------------------------------------------------------------
def test_closed_form_minimises_each_instant_over_the_region(model, small_bend):
    """Brute force: on a fine grid of each instant's interval [Ef_low, Ef_high], no point
    has a smaller Ee(Ef)^2 + Ef^2 than the closed form (Eq. 1 for Ee)."""
    sol = frozen_time_closed_form(model, *small_bend, verify=False)
    res, p, q = eq1_parts(model, *small_bend)
    reg = activation_region(res)
    assert np.all(sol.Ef >= reg.Ef_low - 1e-12) and np.all(sol.Ef <= reg.Ef_high + 1e-12)
    u = np.linspace(0, 1, 401)
    grid = reg.Ef_low[:, None] + u[None, :] * reg.width[:, None]
    cost = (p[:, None] + q[:, None] * grid) ** 2 + grid**2
    best = (p + q * sol.Ef) ** 2 + sol.Ef**2
    assert np.all(best <= cost.min(axis=1) + 1e-12)
    np.testing.assert_allclose(sol.Ee, p + q * sol.Ef, atol=1e-12)  # Eq. 1
    # the vertex is never inside the region, so the optimum is the region's lower end,
    # which is the paper's minimal solution (Eq. 15-16 with the margin)
    np.testing.assert_allclose(sol.Ef, reg.Ef_low, atol=1e-12)
    np.testing.assert_allclose(sol.Ef, res.Ef, atol=1e-9)
    np.testing.assert_allclose(sol.Ee, res.Ee, atol=1e-9)


@pytest.mark.parametrize("start", [None, 0.5])
def test_ipopt_frozen_time_agrees_with_the_closed_form(model, small_bend, start):
    exact = frozen_time_closed_form(model, *small_bend, verify=False)
    sol = frozen_time_optimum(model, *small_bend, start=start, verify=False)
    assert sol.converged and sol.status == "Solve_Succeeded"
    np.testing.assert_allclose(sol.Ef, exact.Ef, atol=1e-6)
    np.testing.assert_allclose(sol.Ee, exact.Ee, atol=1e-6)
    assert sol.effort == pytest.approx(exact.effort, rel=1e-6)
    # strict frozen-time stability, evaluated with the activations prescribed
    assert sol.frozen.stable.all() and sol.a1_negative and (sol.frozen.a1 < 0).all()
    assert sol.margin_met_fraction == 1.0
    np.testing.assert_allclose(sol.frozen.FG_model, small_bend[3], rtol=1e-6)  # Eq. 1
    assert "Eq. 14 with the margin and a1 < 0 hold at every sample" in sol.verdict


def test_frozen_time_infeasibility_is_an_error_naming_the_instants(model, default_bend):
    res = model.evaluate(*default_bend[1:], t=default_bend[0])
    empty = int((~activation_region(res).exists).sum())
    for solve in (frozen_time_optimum, frozen_time_closed_form):
        with pytest.raises(InfeasibleError, match=rf"infeasible.* at {empty} of {SAMPLES} "
                                                  r"samples \(\d+\.\d% of the cycle; t = "):
            solve(model, *default_bend)
    assert issubclass(InfeasibleError, ValueError) and issubclass(InfeasibleError,
                                                                  KneestabError)


def test_non_convergence_is_reported_not_presented(model, small_bend):
    sol = frozen_time_optimum(model, *small_bend, start=0.5, options={"max_iter": 1})
    assert not sol.converged and sol.status == "Maximum_Iterations_Exceeded"
    assert math.isnan(sol.effort) and math.isfinite(sol.objective)
    assert sol.verdict.startswith("NOT CONVERGED") and sol.floquet is None
    s = sol.summary()
    assert s["effort"] is None and s["converged"] is False and "NOT CONVERGED" in s["verdict"]
    with pytest.raises(OptimisationError, match="Maximum_Iterations_Exceeded"):
        sol.require_converged()
    assert issubclass(OptimisationError, RuntimeError)
    ok = frozen_time_optimum(model, *small_bend, verify=False)
    assert ok.require_converged() is ok


def test_progress_callback(model, small_bend, capsys):
    calls = []
    sol = frozen_time_optimum(model, *small_bend, start=0.5, verify=False,
                              progress=lambda d, t, m: calls.append((d, t, m)))
    assert [c[0] for c in calls] == list(range(sol.iterations + 1))
    assert all(t == 3000 and m.startswith(f"IPOPT iteration {d}: J = ") for d, t, m in calls)
    assert [h[0] for h in sol.history] == [c[0] for c in calls]
    assert all(math.isfinite(f) and v >= 0 for _, f, v in sol.history)
    assert sol.history[-1][1] == pytest.approx(sol.effort, rel=1e-8)
    assert sol.history[-1][2] < 1e-6
    frozen_time_optimum(model, *small_bend, verify=False, progress=True)
    err = capsys.readouterr().err
    assert "IPOPT iteration 0: J = " in err and err.endswith("\n")

    def broken(d, t, m):
        raise ZeroDivisionError("progress bug")
    with pytest.raises(ZeroDivisionError, match="progress bug"):
        frozen_time_optimum(model, *small_bend, verify=False, progress=broken)


# --- Floquet -------------------------------------------------------------------------------
def test_knot_activations_are_the_simulation_splines(model, default_bend, rng):
    """The knot parametrisation evaluates exactly the B-splines of Activations (what
    simulate and cycle_floquet use), and its derivatives in the knot values are right."""
    import casadi as ca
    t, X, V, FG = default_bend
    _, p, q = eq1_parts(model, *default_bend)
    K = 7
    P = knot_matrix(t.size, K)
    w = ca.MX.sym("w", K)
    act = optimal.floquet.KnotActivations(t, p, q, P, w)
    time_ = ca.MX.sym("t")
    F = ca.Function("F", [time_, w], act.at(time_))
    wv = rng.uniform(0.0, 0.09, K)
    ref = Activations(t, p + q * (P @ wv), P @ wv)
    G = ca.Function("G", [time_], ref.at(time_))
    T = t[-1] + t[1] - t[0]
    for tau in rng.uniform(-T, 2 * T, 25):
        np.testing.assert_allclose(np.array([float(v) for v in F(tau, wv)]),
                                   np.array([float(v) for v in G(tau)]), atol=1e-12)
    J = ca.Function("J", [time_, w], [ca.jacobian(ca.vertcat(*act.at(time_)), w)])
    tau, h, k = 0.3 * T, 1e-6, 3
    e = np.zeros(K)
    e[k] = h
    fd = (np.array([float(v) for v in F(tau, wv + e)]) -
          np.array([float(v) for v in F(tau, wv - e)])) / (2 * h)
    np.testing.assert_allclose(np.asarray(J(tau, wv))[:, k], fd, rtol=1e-6, atol=1e-9)
    assert np.abs(fd).max() > 1e-3  # the knot does move the activations


def test_start_monodromy_matches_cycle_floquet(model, default_bend, rng):
    """The CVODES monodromy that ranks the start's candidates is cycle_floquet's."""
    t, X, V, FG = default_bend
    cyc = optimal.problem.cycle_problem(model, t, X, V, FG)
    K = 6
    P = knot_matrix(t.size, K)
    Fphi = optimal.floquet.monodromy_function(cyc, P, optimal.ODE_TOLERANCE)
    wv = 0.05 + rng.uniform(-0.01, 0.01, K)
    phi = np.asarray(Fphi(wv), dtype=float).reshape(2, 2, order="F")
    Ef = P @ wv
    ref = cycle_floquet(model, t, cyc.p + cyc.q * Ef, Ef, (X[0], V[0]), orbit=False).monodromy
    assert np.abs(phi - ref).max() < 1e-3 * np.abs(ref).max()


def test_floquet_optimum_on_the_default_bend(model, default_bend, default_comparison):
    """Frozen-time stability is impossible on part of the default cycle, yet a Floquet-stable
    cycle exists: a short flexor burst, needing barely more effort than no coactivation."""
    t, X, V, FG = default_bend
    sol = default_comparison.solutions["floquet"]
    sol.require_converged()
    assert sol.converged and sol.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    bound = optimal.DEFAULT_BOUND
    # the independent check: cycle_floquet on the solution, and the NLP's own Phi (its mesh
    # cut at the orbit's switches; measured 2.2e-4 apart at these 120 samples, 3e-5 at 600)
    assert sol.spectral_radius <= bound * (1 + optimal.VERIFY_TOLERANCE)
    np.testing.assert_allclose(np.abs(sol.floquet.multipliers), np.abs(sol.nlp_multipliers),
                               rtol=5e-4, atol=1e-5)
    # the activations' periodic orbit reproduces the trajectory (it may start within
    # ORBIT_OFFSET = 1 % of the excursion of the trajectory's start; measured: 0.3 mm)
    assert sol.max_deviation < 1e-3
    assert 0 <= sol.Ee.min() and sol.Ee.max() <= 1 and 0 <= sol.Ef.min() and sol.Ef.max() <= 1
    np.testing.assert_allclose(sol.frozen.FG_model, FG, rtol=1e-6)  # Eq. 1
    assert sol.frozen_stable_fraction < 0.5  # frozen-time unstable for most of the cycle
    # effort: below the known Floquet-stable constant Ef = 0.05 (tests/test_simulate.py) and
    # above the unconstrained minimum Ef = 0, which is Floquet-unstable
    res, p, q = eq1_parts(model, *default_bend)
    const = np.full_like(X, 0.05)
    assert cycle_floquet(model, t, p + q * const, const, (X[0], V[0])).spectral_radius < bound
    assert sol.effort < effort(t, p + q * const, const)
    zero = np.zeros_like(X)
    assert cycle_floquet(model, t, p, zero, (X[0], V[0])).spectral_radius > 1
    assert sol.effort > effort(t, p, zero)
    assert sol.spectral_radius == pytest.approx(bound, rel=1e-2)  # the bound is active
    rows = default_comparison.rows
    assert not rows["paper_minimum"]["valid"] and rows["paper_minimum"]["effort"] is None
    assert "not a valid time course" in rows["paper_minimum"]["reason"]
    assert not rows["frozen_time"]["valid"] and rows["frozen_time"]["effort"] is None
    assert "infeasible" in rows["frozen_time"]["reason"]
    assert rows["floquet"]["valid"] and rows["floquet"]["effort"] == pytest.approx(sol.effort)


def test_floquet_needs_less_effort_than_frozen_time_where_both_exist(model, small_bend,
                                                                     small_comparison):
    rows, sols = small_comparison.rows, small_comparison.solutions
    assert all(rows[name]["valid"] for name in ("paper_minimum", "frozen_time", "floquet"))
    # (a) = (b): minimal activation is minimal effort under frozen-time stability
    assert rows["paper_minimum"]["effort"] == pytest.approx(rows["frozen_time"]["effort"],
                                                            rel=1e-6)
    assert rows["frozen_time"]["frozen_stable_fraction"] == 1.0
    assert rows["floquet"]["frozen_stable_fraction"] < 1.0
    assert rows["floquet"]["effort"] < rows["frozen_time"]["effort"]
    flo = sols["floquet"]
    assert flo.spectral_radius <= optimal.DEFAULT_BOUND * (1 + optimal.VERIFY_TOLERANCE)
    table = small_comparison.to_markdown()
    assert table.count("\n") == 4 and "(c) Floquet optimum" in table
    assert set(small_comparison.to_dict()) == {"paper_minimum", "frozen_time", "floquet"}
    # another start (a constant) reaches the same optimum
    again = floquet_optimum(model, *small_bend, start=0.1, verify=False).require_converged()
    assert again.effort == pytest.approx(flo.effort, rel=1e-4)


def test_floquet_restart_after_local_infeasibility(model, small_bend, monkeypatch):
    """A solve that IPOPT ends as locally infeasible is restarted from its last iterate;
    the restart converges and the independent check agrees."""
    real = optimal.floquet.solve
    calls = []   # (start, solution) of every solve

    def first_infeasible(nlp, x0, *args, **kwargs):
        x, f, stats, took, steps, lam = real(nlp, x0, *args, **kwargs)
        calls.append((np.array(x0), x))
        if len(calls) == 1:
            stats = {**stats, "success": False, "return_status": "Infeasible_Problem_Detected"}
        return x, f, stats, took, steps, lam

    monkeypatch.setattr(optimal.floquet, "solve", first_infeasible)
    sol = floquet_optimum(model, *small_bend)
    assert len(calls) >= 2 and sol.restarts == 1 and sol.summary()["restarts"] == 1
    (_, first), (restart, _) = calls[:2]
    assert restart.shape == first.shape and np.abs(restart - first).max() < 1e-8  # from there
    sol.require_converged()
    assert sol.spectral_radius <= optimal.DEFAULT_BOUND * (1 + optimal.VERIFY_TOLERANCE)


def test_floquet_keeps_the_last_mesh_when_a_remesh_fails(model, default_bend, monkeypatch):
    """A re-meshed solve that does not converge leaves the previous mesh's converged solution,
    which the independent check then examines."""
    real = optimal.floquet.solve
    calls = []

    def second_fails(*args, **kwargs):
        x, f, stats, took, steps, lam = real(*args, **kwargs)
        calls.append(f)
        if len(calls) == 2:
            stats = {**stats, "success": False, "return_status": "Maximum_Iterations_Exceeded"}
            x = x + 1e-3   # not the solution
        return x, f, stats, took, steps, lam

    monkeypatch.setattr(optimal.floquet, "solve", second_fails)
    sol = floquet_optimum(model, *default_bend)   # its orbit's switches are not the bend's
    assert len(calls) == 2 and sol.converged and sol.status == "Solve_Succeeded"
    assert sol.effort == pytest.approx(calls[0], rel=1e-9)
    # the check ran on it (here the first mesh's orbit, cut where the bend switches, is
    # too coarse for cycle_floquet's closure: it says so)
    assert sol.verification_error != "solver did not converge"
    assert sol.floquet is not None or "periodic orbit" in sol.verification_error


def test_floquet_non_convergence(model, small_bend):
    sol = floquet_optimum(model, *small_bend, knots=6, start=0.05, options={"max_iter": 1})
    assert not sol.converged and sol.status == "Maximum_Iterations_Exceeded"
    assert sol.floquet is None and math.isnan(sol.effort)
    assert "NOT CONVERGED" in sol.verdict
    with pytest.raises(OptimisationError):
        sol.require_converged()


# --- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("change,match", [
    ({"X": "nan"}, r"X\[3\] = nan is not finite"),
    ({"V": "short"}, "V has length"),
    ({"t": None}, "t is required"),
    ({"t": "uneven"}, "equally spaced"),
])
def test_bad_trajectories(model, small_bend, change, match):
    t, X, V, FG = (a.copy() for a in small_bend)
    arrays = {"t": t, "X": X, "V": V, "FG": FG}
    for name, how in change.items():
        if how == "nan":
            arrays[name][3] = np.nan
        elif how == "short":
            arrays[name] = arrays[name][:-1]
        elif how == "uneven":
            arrays[name] = t * (1 + 0.1 * t)
        else:
            arrays[name] = how
    for solve in (frozen_time_optimum, floquet_optimum, effort_comparison):
        with pytest.raises(InputError, match=match):
            solve(model, arrays["t"], arrays["X"], arrays["V"], arrays["FG"])


def test_non_periodic_data(model):
    t, X, V, FG = kneestab.knee_bend(SAMPLES, cycles=0.7, mean=0.82, amplitude=0.03)
    for solve in (frozen_time_closed_form, floquet_optimum):
        with pytest.raises(InputError, match="is not periodic"):
            solve(model, t, X, V, FG)


@pytest.mark.parametrize("kwargs,match", [
    ({"bound": 0.0}, "bound must be finite and > 0"),
    ({"bound": -0.5}, "bound must be finite and > 0"),
    ({"bound": float("nan")}, "bound must be finite and > 0"),
    ({"bound": "x"}, "bound must be a number"),
    ({"knots": 2}, r"knots must be an integer in \[3, 120\]"),
    ({"knots": 121}, "knots must be an integer"),
    ({"knots": 4.5}, "knots must be an integer"),
    ({"knots": True}, "knots must be an integer"),
    ({"start": np.zeros(3)}, "start must be a finite number or 20 finite numbers"),
    ({"start": 1.5}, r"start must lie in \[0, 1\]"),
    ({"options": [("max_iter", 1)]}, "options must be a mapping"),
    ({"progress": "yes"}, "progress must be None, True or callable"),
    ({"tolerance": 0.0}, "tolerance must be finite and > 0"),
    ({"restarts": -1}, "restarts must be a non-negative integer"),
    ({"restarts": 1.5}, "restarts must be a non-negative integer"),
    ({"restarts": True}, "restarts must be a non-negative integer"),
])
def test_bad_floquet_arguments(model, small_bend, kwargs, match):
    with pytest.raises(InputError, match=match):
        floquet_optimum(model, *small_bend, **kwargs)


def test_bad_frozen_time_arguments(model, small_bend):
    with pytest.raises(InputError, match=r"start must be a finite number or 120"):
        frozen_time_optimum(model, *small_bend, start=[0.1, 0.2])
    with pytest.raises(InputError, match="progress must be"):
        frozen_time_optimum(model, *small_bend, progress=3)


def test_floquet_infeasible_when_eq1_needs_more_than_full_activation(model):
    """A fast deep bend whose ground reaction force needs Ee > 1 at some instants whatever
    Ef is: an InfeasibleError before any solve, never a number."""
    t, X, V, FG = kneestab.knee_bend(SAMPLES, frequency=2.5)
    res, p, q = eq1_parts(model, t, X, V, FG)
    assert p.max() > 1  # Ee = FG/(Ge fme) > 1 even with Ef = 0
    with pytest.raises(InfeasibleError, match=r"Eq. 1 needs Ee > 1"):
        floquet_optimum(model, t, X, V, FG)
