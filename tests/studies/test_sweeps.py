"""Parameter sweeps (kneestab.studies.sweeps): grids, agreement with single evaluations, impossible
sets recorded, stable ranges, force-length and plateau sets, figures."""
from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

import kneestab
from kneestab._progress import print_progress
from kneestab.report import save_figure, sweep_map_figure
from kneestab.studies import sweeps


@pytest.fixture(scope="module")
def bend():
    t, X, V, FG = kneestab.knee_bend(120)
    return X, V, FG


@pytest.fixture(scope="module")
def hinge():
    return kneestab.Model(knee="hinge", flexor="mono")


def test_grid_shape_values_and_order(hinge, bend):
    kuf = [0.03, 0.04, 0.05]
    kof = [0.40, 0.46]
    res = sweeps.sweep(hinge, {"kuf": kuf, "kof": kof}, *bend)
    assert res.is_grid and res.shape == (3, 2) and res.names == ("kuf", "kof")
    np.testing.assert_array_equal(res.axes[0], kuf)
    np.testing.assert_array_equal(res.axes[1], kof)
    for name in sweeps.METRICS:
        assert getattr(res, name).shape == (3, 2)
    assert res.whole_cycle_stable_and_feasible.dtype == bool
    for i in range(3):
        for j in range(2):
            assert res.values["kuf"][i, j] == kuf[i] and res.values["kof"][i, j] == kof[j]
            assert res.params[i * 2 + j] == {"kuf": kuf[i], "kof": kof[j]}   # C order
            single = hinge.with_params(kuf=kuf[i], kof=kof[j]).evaluate(*bend).summary()
            assert res.fraction_stable_and_feasible[i, j] == pytest.approx(
                single["fraction_stable_and_feasible"], abs=0)
    assert res.units == {"kuf": "m", "kof": "m"}
    assert res.samples == bend[0].size and res.size == 6


@pytest.mark.parametrize("knee, flexor, name, values", [
    ("hinge", "mono", "flexion_opt_e", np.radians([45.0, 60.0, 75.0])),
    ("mcr", "bi", "flexor_insertion_x", [-0.045, -0.035, -0.025]),
])
def test_one_parameter_sweep_equals_separate_evaluations(knee, flexor, name, values, bend):
    model = kneestab.Model(knee=knee, flexor=flexor)
    res = sweeps.sweep(model, {name: values}, *bend)
    assert res.shape == (3,)
    for i, v in enumerate(values):
        r = model.with_params(**{name: v}).evaluate(*bend)
        s = r.summary()
        for key in ("fraction_stable", "fraction_feasible", "fraction_stable_and_feasible"):
            assert getattr(res, key)[i] == s[key]
        assert res.max_real_eigenvalue[i] == s["max_real_eigenvalue"]
        assert res.whole_cycle_stable_and_feasible[i] == bool(np.all(r.stable & r.feasible))
        assert res.error[i] is None
    # the sweep is not trivially constant: the parameter matters
    assert np.ptp(res.fraction_stable_and_feasible) > 0


def test_impossible_sets_are_recorded_not_raised(hinge, bend):
    # what the model itself raises for these sets
    with pytest.raises(kneestab.ParameterError, match="ascending limb"):
        hinge.with_params(lmin_e=0.085)          # corner crosses the plateau
    with pytest.raises(kneestab.ParameterError, match="> 0"):
        hinge.with_params(lmin_e=-0.005)
    with pytest.raises(kneestab.RangeError):
        hinge.with_params(lo=0.3).evaluate(*bend)   # lo + lu = 0.73 m < max X
    sets = [{"lmin_e": 0.03}, {"lmin_e": 0.085}, {"lmin_e": -0.005}, {"lo": 0.3}, {}]
    res = sweeps.sweep(hinge, sets, *bend)
    assert res.shape == (5,) and not res.is_grid and res.names == ("lmin_e", "lo")
    assert res.error[0] is None and res.error[4] is None
    assert res.error[1].startswith("ParameterError") and "ascending limb" in res.error[1]
    assert res.error[2].startswith("ParameterError")
    assert res.error[3].startswith("RangeError")
    assert list(res.ok) == [True, False, False, False, True]
    for i in (1, 2, 3):
        assert math.isnan(res.fraction_stable[i]) and math.isnan(res.max_real_eigenvalue[i])
        assert not res.whole_cycle_stable_and_feasible[i]
    # unspecified names keep the model's values
    assert res.values["lo"][0] == hinge.params["lo"] and res.values["lmin_e"][3] == hinge.params[
        "lmin_e"]
    base = hinge.evaluate(*bend).summary()
    assert res.fraction_stable_and_feasible[4] == base["fraction_stable_and_feasible"]
    # JSON-able records, NaN -> None
    records = res.as_records()
    text = json.dumps(records, allow_nan=False)
    assert json.loads(text)[1]["fraction_stable"] is None
    assert records[1]["error"] == res.error[1] and records[0]["lmin_e"] == 0.03
    assert isinstance(records[0]["whole_cycle_stable_and_feasible"], bool)


def test_unknown_name_raises_before_evaluating(hinge, bend):
    with pytest.raises(kneestab.ParameterError, match="kuff"):
        sweeps.sweep(hinge, {"kuff": [0.04]}, *bend)
    with pytest.raises(kneestab.ParameterError, match="hip_knee_ratio"):
        sweeps.sweep(hinge, [{"hip_knee_ratio": 2.0}], *bend)   # only bi_geometric has it
    with pytest.raises(ValueError):
        sweeps.sweep(hinge, {"kuf": [[0.03, 0.04]]}, *bend)      # not 1-D


def _constructed(x, whole, errors=None):
    """A 1-D SweepResult with a prescribed whole-cycle pattern."""
    x = np.asarray(x, dtype=float)
    whole = np.asarray(whole, dtype=bool)
    n = x.size
    errors = errors or [None] * n
    frac = np.where(whole, 1.0, 0.5)
    metrics = {"fraction_stable": frac, "fraction_feasible": frac,
               "fraction_stable_and_feasible": frac, "whole_cycle_stable_and_feasible": whole,
               "max_real_eigenvalue": np.where(whole, -1.0, 1.0)}
    return sweeps.SweepResult(("p",), (x,), (n,), {"p": x}, [{"p": v} for v in x],
                              {"p": "m"}, {}, metrics, errors, None, 10, 0.0)


def test_stable_ranges_constructed():
    res = _constructed([0, 1, 2, 3, 4, 5, 6, 7], [1, 1, 0, 1, 0, 0, 1, 1])
    assert res.stable_ranges("p") == [(0.0, 1.0), (3.0, 3.0), (6.0, 7.0)]
    assert res.stable_ranges() == res.stable_ranges("p")
    # unsorted values: ranges follow the value, not the order of the sets
    res = _constructed([3, 0, 2, 1, 4], [1, 0, 1, 0, 0])
    assert res.stable_ranges() == [(2.0, 3.0)]
    assert _constructed([1, 2, 3], [0, 0, 0]).stable_ranges() == []
    assert _constructed([1, 2, 3], [1, 1, 1]).stable_ranges() == [(1.0, 3.0)]
    with pytest.raises(ValueError):
        res.stable_ranges("q")


def test_stable_ranges_of_a_real_sweep(hinge):
    """One instant of the extending phase near the top (case 2, stable with the extensor
    alone): the extensor's optimum angle decides whether it stays so."""
    t, X, V, FG = kneestab.knee_bend(400)
    r = hinge.evaluate(X, V, FG)
    i = int(np.flatnonzero(r.stable & r.feasible)[0])
    values = np.radians(np.linspace(20.0, 100.0, 17))
    res = sweeps.sweep(hinge, {"flexion_opt_e": values}, X[i:i + 1], V[i:i + 1], FG[i:i + 1])
    whole = res.whole_cycle_stable_and_feasible
    assert whole.any() and not whole.all()
    expected, start = [], None
    for k, w in enumerate(list(whole) + [False]):
        if w and start is None:
            start = k
        elif not w and start is not None:
            expected.append((float(values[start]), float(values[k - 1])))
            start = None
    assert res.stable_ranges() == expected
    with pytest.raises(ValueError, match="1-D"):
        sweeps.sweep(hinge, {"kuf": [0.03, 0.04], "kof": [0.4, 0.5]}, X[:3], V[:3],
                     FG[:3]).stable_ranges("kuf")


@pytest.mark.parametrize("muscle", ["e", "f", "both"])
def test_force_length_sweep_sets(hinge, bend, muscle):
    factors = [0.5, 1.0, 2.5]
    res = sweeps.force_length_sweep(hinge, *bend, factors=factors, muscle=muscle)
    assert res.shape == (3, 3) and res.names == ("ascending_factor", "descending_factor")
    p = hinge.params
    muscles = ("e", "f") if muscle == "both" else (muscle,)
    for k, (fa, fd) in enumerate([(a, d) for a in factors for d in factors]):
        s = res.params[k]
        assert set(s) == {f"{w}_{m}" for m in muscles for w in ("lmin", "lmax")}
        for m in muscles:
            w = sweeps.limb_widths(hinge, m)
            asc = p[f"lopt_{m}"] - p[f"dlopt_{m}"] / 2 - s[f"lmin_{m}"]
            desc = s[f"lmax_{m}"] - p[f"lopt_{m}"] - p[f"dlopt_{m}"] / 2
            assert asc == pytest.approx(fa * w["ascending"], rel=1e-12)
            assert desc == pytest.approx(fd * w["descending"], rel=1e-12)
            assert res.info[f"ascending_slope_{m}"] == pytest.approx(1 / w["ascending"])
    # factor 1, 1 is the model itself
    base = hinge.evaluate(*bend).summary()
    assert res.fraction_stable_and_feasible[1, 1] == pytest.approx(
        base["fraction_stable_and_feasible"], abs=1e-15)
    # factor 2.5 of the ascending width puts lmin below 0: impossible, recorded
    assert all(e.startswith("ParameterError") for e in res.error[2])
    assert all(e is None for e in res.error[:2].ravel())


def test_force_length_slopes_matter(hinge, bend):
    """A steeper ascending limb of the extensor changes its S (force-length term) and so
    the stability; the two axes can have different factors."""
    res = sweeps.force_length_sweep(hinge, *bend, factors=[0.5, 1.0, 1.5],
                                    descending_factors=[1.0, 2.0])
    assert res.shape == (3, 2)
    assert np.ptp(res.fraction_stable_and_feasible[:, 0]) > 0.05
    with pytest.raises(ValueError):
        sweeps.force_length_sweep(hinge, *bend, muscle="x")


@pytest.mark.parametrize("keep", ["slopes", "corners"])
def test_plateau_sweep(hinge, bend, keep):
    res = sweeps.plateau_sweep(hinge, *bend, factors=[0.5, 1.0, 2.0], muscle="e", keep=keep)
    assert res.shape == (3,) and res.names == ("plateau_factor",)
    base_w = sweeps.limb_widths(hinge, "e")
    for f, s in zip([0.5, 1.0, 2.0], res.params):
        assert s["dlopt_e"] == pytest.approx(f * hinge.params["dlopt_e"])
        w = sweeps.limb_widths(hinge.with_params(**s), "e")
        if keep == "slopes":
            assert w["ascending"] == pytest.approx(base_w["ascending"], rel=1e-12)
            assert w["descending"] == pytest.approx(base_w["descending"], rel=1e-12)
        else:
            assert set(s) == {"dlopt_e"}
    base = hinge.evaluate(*bend).summary()
    assert res.fraction_stable_and_feasible[1] == pytest.approx(
        base["fraction_stable_and_feasible"], abs=1e-15)


def test_uncertain_parameter_sweeps(bend):
    X, V, FG = (a[::6] for a in bend)
    hinge = kneestab.Model(knee="hinge", flexor="mono")
    out = sweeps.uncertain_parameter_sweeps(hinge, X, V, FG, n=3)
    assert list(out) == ["kuf", "kof", "flexion_opt_e", "flexion_opt_f"]
    np.testing.assert_allclose(out["kuf"].axes[0], 0.04 * np.array([0.7, 1.0, 1.3]))
    np.testing.assert_allclose(out["flexion_opt_e"].axes[0], np.radians([45.0, 60.0, 75.0]))
    mcr = kneestab.Model(knee="mcr", flexor="bi_geometric")
    out = sweeps.uncertain_parameter_sweeps(mcr, X, V, FG, n=3)
    assert list(out) == ["flexor_insertion_x", "flexor_insertion_y", "flexor_origin_x",
                         "flexion_opt_e", "flexion_opt_f", "hip_knee_ratio"]
    x0 = mcr.params["flexor_insertion_x"]   # negative: the span is +-30 % of |value|
    np.testing.assert_allclose(out["flexor_insertion_x"].axes[0],
                               [x0 - 0.3 * abs(x0), x0, x0 + 0.3 * abs(x0)])
    np.testing.assert_allclose(out["hip_knee_ratio"].axes[0], [1.4, 2.0, 2.6])
    for r in out.values():
        assert r.shape == (3,)
        r.stable_ranges()   # 1-D: works


def test_progress_calls(hinge, bend):
    calls = []
    X, V, FG = (a[:10] for a in bend)
    sweeps.sweep(hinge, {"kuf": np.linspace(0.03, 0.05, 25), "kof": [0.4, 0.43, 0.46, 0.5,
                                                                      0.55, 0.6, 0.65, 0.7, 0.75,
                                                                      0.8, 0.85]},
                 X, V, FG, progress=lambda d, t, m: calls.append((d, t, m)))
    total = 25 * 11
    assert 1 <= len(calls) <= 101 and calls[-1][:2] == (total, total)
    assert all(t == total and m == "parameter sets evaluated" for _, t, m in calls)
    assert [d for d, _, _ in calls] == sorted({d for d, _, _ in calls})
    buf = io.StringIO()
    print_progress(50, 200, "sweep", file=buf)
    print_progress(200, 200, "sweep", file=buf)
    assert "sweep 50/200 (25%)" in buf.getvalue()
    assert buf.getvalue().endswith("sweep 200/200 (100%)\n")


def test_figures_write_png(hinge, bend, tmp_path):
    X, V, FG = (a[::4] for a in bend)
    grid = sweeps.sweep(hinge, {"kuf": [0.03, 0.04, 0.05, 0.06], "flexion_opt_e": [0.8, 1.0,
                                                                                  1.2]},
                        X, V, FG)
    fig = sweep_map_figure(grid, "kuf x flexion_opt_e")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "kuf (m)" and ax.get_ylabel() == "flexion_opt_e (rad)"
    assert "stable and feasible" in fig.axes[1].get_ylabel()          # the colour bar
    np.testing.assert_allclose(ax.get_xlim(), [0.025, 0.065])         # cell edges
    paths = [save_figure(fig, tmp_path / "grid.png")]
    fl = sweeps.force_length_sweep(hinge, X, V, FG, factors=[0.5, 1.0, 2.5])  # an error row
    fig = sweep_map_figure(fl)
    assert "ascending" in fig.axes[0].get_xlabel()
    paths.append(save_figure(fig, tmp_path / "fl.png"))
    line = sweeps.sweep(hinge, {"kuf": [0.03, 0.04, 0.05]}, X, V, FG)
    fig = sweep_map_figure(line)
    assert fig.axes[0].get_xlabel() == "kuf (m)"
    paths.append(save_figure(fig, tmp_path / "line.png"))
    for path in paths:
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
