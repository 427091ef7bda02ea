"""Model.evaluate_many: a table of parameter sets in one call equals one with_params and one
evaluate per set, and reports the sets those refuse with their own messages."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab.errors import InputError, ParameterError


def _table(model, rng, n):
    """n sets around the defaults, then sets each check refuses."""
    p = model.params
    table = {"fiso_e": p["fiso_e"] * rng.uniform(0.7, 1.3, n),
             "lopt_f": p["lopt_f"] * rng.uniform(0.9, 1.1, n),
             "stiffness_margin": rng.uniform(0, 200, n)}
    bad = [("fiso_e", -1.0),                  # outside its domain
           ("fiso_e", np.nan),                # not finite
           ("lopt_f", 1e9),                   # beyond PARAMETER_FACTOR
           ("fiso_e", 1e5),                   # the Hill curve cannot exist (a constraint)
           ("lo", 0.2)]                       # a short thigh: the bend leaves its range
    for k, (name, value) in enumerate(bad):
        if name not in table:
            table[name] = np.full(n, p[name])
        table[name][k] = value
    return table


@pytest.mark.parametrize("variant", [("hinge", "mono"), ("mcr", "bi")])
def test_each_set_equals_its_own_model(variant, rng):
    model = kneestab.Model(*variant)
    _, X, V, FG = kneestab.knee_bend(samples=203)
    table = _table(model, rng, 24)
    many = model.evaluate_many(table, X, V, FG)
    assert many.verdict_code.shape == many.Ee.shape == (24, 203)
    names = model.metadata["sample"]["outputs"]
    for s in range(24):
        changes = {n: float(v[s]) for n, v in table.items()}
        try:
            one = model.with_params(**changes).evaluate(X, V, FG)
        except (ParameterError, kneestab.errors.RangeError) as exc:
            assert not many.valid[s]
            assert many.errors[s] == f"{type(exc).__name__}: {exc}"
            assert np.isnan(many.Ee[s]).all()
            continue
        assert many.valid[s] and many.errors[s] is None
        columns = one.as_dict()
        for name in names:
            np.testing.assert_array_equal(getattr(many, name)[s], columns[name], err_msg=name)
        np.testing.assert_array_equal(many.verdict_code[s], one.verdict_code)
    assert 0 < many.valid.sum() < 24


def test_one_trajectory_per_set_and_outputs(rng):
    model = kneestab.Model("mcr", "mono")
    sets = 5
    bends = [kneestab.knee_bend(samples=101, amplitude=a) for a in np.linspace(0.06, 0.09, sets)]
    X, V, FG = (np.vstack([b[k] for b in bends]) for k in (1, 2, 3))
    table = {"fiso_f": model.params["fiso_f"] * rng.uniform(0.8, 1.2, sets)}
    many = model.evaluate_many(table, X, V, FG, outputs=["Ee", "stable"])
    assert many.names == ["Ee", "stable"] and many.stable.dtype == bool
    for s in range(sets):
        one = model.with_params(fiso_f=float(table["fiso_f"][s])).evaluate(X[s], V[s], FG[s])
        np.testing.assert_array_equal(many.Ee[s], one.Ee)
        np.testing.assert_array_equal(many.result(s).stable, one.stable)
    with pytest.raises(AttributeError, match="outputs= chooses"):
        _ = many.a2


def test_tables_of_any_kind_agree(model):
    pd = pytest.importorskip("pandas")
    _, X, V, FG = kneestab.knee_bend(samples=50)
    values = np.array([15000.0, 20000.0, 25000.0])
    plain = model.evaluate_many({"fiso_e": values}, X, V, FG)
    frame = model.evaluate_many(pd.DataFrame({"fiso_e": values}), X, V, FG)
    struct = np.zeros(3, dtype=[("fiso_e", float)])
    struct["fiso_e"] = values
    record = model.evaluate_many(struct, X, V, FG)
    listed = model.evaluate_many([{"fiso_e": v} for v in values], X, V, FG)
    for other in (frame, record, listed):
        np.testing.assert_array_equal(other.Ee, plain.Ee)
    unchanged = model.evaluate_many([{}, {}], X, V, FG)   # sets that keep every value
    np.testing.assert_array_equal(unchanged.Ee[1], model.evaluate(X, V, FG).Ee)


def test_interpreter_gives_the_same_sets(monkeypatch):
    from kneestab import kernels as ks
    model = kneestab.Model("hinge", "bi")
    _, X, V, FG = kneestab.knee_bend(samples=60)
    table = {"fiso_e": np.array([16000.0, -3.0, 24000.0])}
    compiled = model.evaluate_many(table, X, V, FG)
    monkeypatch.setattr(type(model), "_kernels",
                        property(lambda self: ks.InterpreterBackend(ks.artefacts())))
    interpreted = model.evaluate_many(table, X, V, FG)
    assert interpreted.valid.tolist() == compiled.valid.tolist() == [True, False, True]
    assert interpreted.errors == compiled.errors
    np.testing.assert_allclose(interpreted.Ee, compiled.Ee, rtol=1e-12)


@pytest.mark.parametrize("params, match", [
    ([1.0, 2.0], "must be a table"),
    ([], "empty list"),
    ({}, "no columns"),
    ({"fiso_e": [1.0, 2.0], "lopt_e": [0.1]}, "differ in length"),
    ({"fiso_e": [[1.0, 2.0]]}, "1-D column"),
    ({"fiso_e": ["a", "b"]}, "must be real numbers"),
    ({"fiso_e": ["1.5", "2"]}, "must be real numbers"),
])
def test_bad_tables(model, params, match):
    _, X, V, FG = kneestab.knee_bend(samples=20)
    with pytest.raises(InputError, match=match):
        model.evaluate_many(params, X, V, FG)


def test_unknown_names_and_bad_trajectories(model):
    _, X, V, FG = kneestab.knee_bend(samples=20)
    with pytest.raises(ParameterError, match="unknown parameter 'fiso'"):
        model.evaluate_many({"fiso": [1.0]}, X, V, FG)
    with pytest.raises(ParameterError, match="unknown output 'Eee'"):
        model.evaluate_many({"fiso_e": [15000.0]}, X, V, FG, outputs=["Eee"])
    with pytest.raises(InputError, match="2 trajectories"):
        model.evaluate_many({"fiso_e": [15000.0]}, *(np.vstack([a, a]) for a in (X, V, FG)))
    with pytest.raises(InputError, match="all be 1-D"):
        model.evaluate_many({"fiso_e": [15000.0]}, X[None, :], V, FG)
    with pytest.raises(InputError, match="FG"):
        model.evaluate_many({"fiso_e": [15000.0]}, X, V, FG * 1e12)
