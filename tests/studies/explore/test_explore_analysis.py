"""``analyse`` of stores made by hand: the Sobol indices of the Ishigami function and the
Morris ranking of a linear one through the analysis' own SALib calls, and the headline counts
of known whole-cycle verdicts (issue 14, §5)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from kneestab.studies.explore.analysis import analyse
from kneestab.studies.explore.sampling import unit_points
from kneestab.studies.explore.screen import columns
from kneestab.studies.explore.store import open_store
from kneestab.studies.explore.study import Range, Study

PAPER = ("hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi")


def _study(method, sets, ranges, variants=("hinge_mono",), **kw) -> Study:
    return Study(name=f"hand-made {method}", variants=tuple(variants), method=method,
                 sets=sets, seed=kw.pop("seed", 5), samples=16, chunk=kw.pop("chunk", 4096),
                 tier=kw.pop("tier", "A"), ranges=tuple(ranges), **kw)


def _store(out, study, per_set: dict) -> None:
    """Write rows (one per set and variant, sets in order) into a store at ``out``: the
    ``per_set`` columns, given per row; every other metric NaN, status ok, tier A."""
    n = len(unit_points(study))
    points = study.points(unit_points(study))
    cols = columns(study, [])
    rows = {name: np.full(n * len(study.variants), math.nan) for name in cols}
    rows["set"] = np.repeat(np.arange(n, dtype=np.int64), len(study.variants))
    rows["variant"] = np.array(list(study.variants) * n, dtype=object)
    rows["status"] = np.full(rows["set"].size, "ok", dtype=object)
    rows["tier"] = np.ones(rows["set"].size, dtype=np.int8)
    for r in study.ranges:
        rows[r.name] = np.repeat([p[r.name] for p in points], len(study.variants))
    for name, values in per_set.items():
        rows[name] = np.asarray(values, dtype=rows[name].dtype)
    store = open_store(out, study, cols, n)
    for index in reversed(range(store.chunks)):       # any order: the store sorts
        mine = np.isin(rows["set"], list(store.chunk_sets(index)))
        store.write(index, {name: v[mine] for name, v in rows.items()})


def ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


#: the Ishigami function's analytic indices (a = 7, b = 0.1, uniform on [-pi, pi]^3)
ISHIGAMI_S1 = (0.3139, 0.4424, 0.0)
ISHIGAMI_ST = (0.5576, 0.4424, 0.2437)


def test_sobol_indices_of_the_ishigami_function(tmp_path):
    """N = 2^12 base sets (20480 points): SALib's 95 % bootstrap intervals are 0.01-0.05
    wide there, narrower than the gaps between the indices, and hold the analytic values."""
    ranges = [Range(f"x{i}", -math.pi, math.pi, "box") for i in (1, 2, 3)]
    study = _study("sobol_indices", 2 ** 12, ranges)
    x = np.array([[p[r.name] for r in ranges] for p in study.points(unit_points(study))])
    assert x.shape == (2 ** 12 * 5, 3)                 # Saltelli: N (D + 2)
    assert x.min() >= -math.pi and x.max() <= math.pi
    y = ishigami(x)
    _store(tmp_path, study, {"fraction_stable_and_feasible": y,
                             "fraction_stable": -y})
    result = analyse(tmp_path)
    assert result.complete
    per = result.sensitivity["hinge_mono"]
    assert per["unscreened_share"] == 0.0
    for metric in ("fraction_stable_and_feasible", "fraction_stable"):  # indices of -y = y's
        got = per[metric]
        for i, name in enumerate(("x1", "x2", "x3")):
            for key, truth in (("S1", ISHIGAMI_S1[i]), ("ST", ISHIGAMI_ST[i])):
                estimate, conf = got[name][key], got[name][f"{key}_conf"]
                assert conf < 0.05, (name, key, conf)
                assert abs(estimate - truth) <= conf, (metric, name, key, estimate, conf)


def test_morris_ranks_the_coefficients_of_a_linear_function(tmp_path):
    """y = 3 x1 - 5 x2 + 2 x3 + 0.1 x4 on ranges of widths 2, 2, 1, 5: elementary effects
    in the unit cube are c_i w_i = 6, -10, 2, 0.5 at every step, so mu* = |c_i w_i| and
    sigma = 0 exactly; mu* ranks x2, x1, x3, x4 (mu would not: x2's is negative)."""
    ranges = [Range("x1", 0.0, 2.0, "box"), Range("x2", -1.0, 1.0, "box"),
              Range("x3", 10.0, 11.0, "box"), Range("x4", 0.0, 5.0, "box")]
    coefficients = np.array([3.0, -5.0, 2.0, 0.1])
    study = _study("morris", 20, ranges, morris_levels=4)
    x = np.array([[p[r.name] for r in ranges] for p in study.points(unit_points(study))])
    assert x.shape == (20 * 5, 4)                      # trajectories of D + 1 points
    _store(tmp_path, study, {"fraction_stable_and_feasible": x @ coefficients,
                             "fraction_stable": x @ coefficients})
    got = analyse(tmp_path).sensitivity["hinge_mono"]["fraction_stable_and_feasible"]
    widths = np.array([r.high - r.low for r in ranges])
    assert [got[f"x{i}"]["mu_star"] for i in (1, 2, 3, 4)] == \
        pytest.approx(np.abs(coefficients * widths), rel=1e-9)
    assert [got[f"x{i}"]["sigma"] for i in (1, 2, 3, 4)] == pytest.approx([0] * 4, abs=1e-9)
    assert sorted(got, key=lambda n: -got[n]["mu_star"]) == ["x2", "x1", "x3", "x4"]


#: per set: the four variants' (whole cycle, fraction stable and feasible), in PAPER order;
#: None where that variant's row is not usable for the headline (status, tier)
TABLE = [
    # hinge_mono   hinge_bi     mcr_mono     mcr_bi
    ((0, .50), (0, .60), (0, .70), (1, 1.0)),   # 0 exact, ordering
    ((0, .50), (0, .60), (1, 1.0), (1, 1.0)),   # 1 MCR mono too: neither; any whole
    ((0, .20), (0, .30), (0, .40), (0, .90)),   # 2 ordering only
    ((0, .95), (0, .30), (0, .40), (0, .90)),   # 3 nothing
    (None, (0, .10), (0, .10), (1, 1.0)),       # 4 HJ mono impossible: not counted
    ((0, .10), "tier", (0, .10), (1, 1.0)),     # 5 HJ bi outside tier A: not counted
    ((0, .10), (0, .20), (0, .30), (1, 1.0)),   # 6 exact, ordering
    ((1, 1.0), (0, .20), (0, .30), (0, .40)),   # 7 HJ mono only: any whole
    (None, None, None, None),                   # 8 feet leave the ground: not counted
    ((0, .10), (0, .99), (0, .30), (1, 1.0)),   # 9 exact, ordering
]


def test_headline_counts_equal_hand_counts(tmp_path):
    ranges = [Range("lo", 0.38, 0.50, "box"), Range("m", 55.0, 95.0, "box")]
    study = _study("sobol", len(TABLE), ranges, variants=PAPER, chunk=4)
    whole, fraction, status, tier = [], [], [], []
    for s, entries in enumerate(TABLE):
        for entry in entries:
            if entry is None:
                whole.append(math.nan)
                fraction.append(math.nan)
                status.append("feet_leave_ground" if s == 8 else "impossible_geometry")
                tier.append(0)
            elif entry == "tier":
                whole.append(1.0)               # a success outside the tier: not counted
                fraction.append(1.0)
                status.append("ok")
                tier.append(0)
            else:
                whole.append(float(entry[0]))
                fraction.append(entry[1])
                status.append("ok")
                tier.append(1 + s % 3)          # tiers A, B, C all meet tier A
    _store(tmp_path, study, {"whole_cycle": whole, "fraction_stable_and_feasible": fraction,
                             "status": np.array(status, dtype=object), "tier": tier})
    result = analyse(tmp_path)
    h = result.headline
    # by hand, from the table's comments
    assert h["sets"] == 7                                    # 0, 1, 2, 3, 6, 7, 9
    assert (h["exact"], h["exact_sets"]) == (3, [0, 6, 9])
    assert h["ordering"] == 4                                # 0, 2, 6, 9
    assert h["any_whole_cycle"] == 5                         # 0, 1, 6, 7, 9
    assert h["exact_share"] == 3 / 7 and h["ordering_share"] == 4 / 7
    assert h["exact_of_any_whole_cycle"] == 3 / 5
    # per variant, over its own usable rows
    counts = {v: s["whole_cycle_sets"] for v, s in result.variants.items()}
    assert counts == {"hinge_mono": 1, "hinge_bi": 0, "mcr_mono": 1, "mcr_bi": 6}
    screened = {v: s["screened"] for v, s in result.variants.items()}
    assert screened == {"hinge_mono": 8, "hinge_bi": 8, "mcr_mono": 9, "mcr_bi": 9}
    assert result.statuses == {"ok": 35, "impossible_geometry": 1, "feet_leave_ground": 4}
    assert "holds in 3 of 7 sets (42.9%)" in result.statement()
