"""Property-based fuzzing of every public entry point (issue 6 §1).

The invariant: a call either returns a result whose every number is finite and passes the
model's own identities (Eq. 1 reproduced, Eq. 14, eigenvalues with sum a1 and product -a2),
or raises one of kneestab's own errors naming the input - never a silent NaN, a crash, a hang
or an exception from deep inside NumPy, CasADi or ezc3d. Hypothesis runs derandomised (the
same cases on every run); the outcome of each case is counted per entry point and the last
test prints the table and checks that at least 10^4 cases ran.
"""
from __future__ import annotations

import collections
import fractions
import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import kneestab
from kneestab import cli
from kneestab.data import (
    KneeBendTrial,
    LegPressTrial,
    emg,
    paramfile,
    processing,
    read_trial,
    write_csv,
    write_knee_bend_c3d,
    write_leg_press_c3d,
)
from kneestab.errors import IntegrationError, KneestabError

#: an overflow or invalid operation on the way to a result is a bug even when it is caught
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

#: entry point -> outcome ("result" or the error class) -> cases
OUTCOMES: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
MIN_CASES = 10_000
#: KNEESTAB_FUZZ_SCALE=0.1 runs a tenth of the examples (quick local runs; CI uses 1)
SCALE = float(os.environ.get("KNEESTAB_FUZZ_SCALE", "1"))


def fuzz(n: int):
    """Hypothesis settings of one fuzz test: ``n`` derandomised examples, no deadline."""
    return settings(max_examples=max(1, int(n * SCALE)), derandomize=True, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck))


def run(entry: str, fn, *, allowed=(ValueError,)):
    """Call ``fn``; count its outcome under ``entry``. A kneestab error that is one of
    ``allowed`` is an outcome (and must name something: a non-empty message); anything else
    propagates and fails the test."""
    try:
        out = fn()
    except KneestabError as exc:
        if not isinstance(exc, allowed):
            raise
        assert str(exc).strip(), f"{type(exc).__name__} without a message"
        assert "\n" not in str(exc).strip() or entry.startswith("cli"), str(exc)
        OUTCOMES[entry][type(exc).__name__] += 1
        return None
    OUTCOMES[entry]["result"] += 1
    return out


# --- strategies -------------------------------------------------------------------------------
WILD_FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, 1e300,
                     -1e300, 1.7976931348623157e308, math.nan, math.inf, -math.inf]))


def as_container(values: list, how: str):
    """``values`` as one of the array-like forms callers pass."""
    a = np.asarray(values, dtype=np.float64)
    if how == "list":
        return list(values)
    if how == "float32":
        with np.errstate(over="ignore"):
            return a.astype(np.float32)
    if how == "int":
        with np.errstate(invalid="ignore"):
            return np.where(np.isfinite(a), np.clip(a, -1e15, 1e15), 0).astype(np.int64)
    if how == "object":
        return np.array(list(values), dtype=object)
    if how == "strided":
        b = np.empty(2 * a.size)
        b[::2] = a
        return b[::2]
    if how == "2d":
        return a[None, :]
    if how == "tuple":
        return tuple(values)
    return a


CONTAINERS = st.sampled_from(["array"] * 6 + ["list", "float32", "int", "object", "strided",
                                              "tuple", "2d"])


@st.composite
def signal(draw, good, n, wild=0.15):
    """An array-like of length ``n`` drawn mostly from ``good``, sometimes wild values."""
    values = [draw(WILD_FLOATS) if draw(st.floats(0, 1)) < wild else draw(good)
              for _ in range(n)]
    return as_container(values, draw(CONTAINERS))


ODD_VALUES = st.sampled_from([None, "0.8", "abc", [], [[1.0, 2.0]], {"a": 1}, 1 + 2j,
                              np.array([1 + 1j]), np.float32(0.8), True, b"\x00"])

#: numbers float64 cannot hold (issue 12 §4): integers and Fractions beyond 1.8e308 (2**1034
#: over at most 1000 is still beyond it)
HUGE_INTS = st.integers(2 ** 1034, 10 ** 400).flatmap(lambda n: st.sampled_from([n, -n]))
BEYOND_FLOAT = st.one_of(HUGE_INTS, st.builds(fractions.Fraction, HUGE_INTS, st.integers(1, 1000)))
#: items that make a list ragged or nested
RAGGED = st.sampled_from([[0.7], [[0.7]], (0.7, 0.7), np.array([0.7]), []])


def huge_floats(least: float):
    """Floats of magnitude ``least`` up to the largest float, either sign."""
    return st.floats(least, 1.7976931348623157e308).flatmap(lambda x: st.sampled_from([x, -x]))


# --- models -----------------------------------------------------------------------------------
VARIANTS = [("hinge", "mono"), ("hinge", "bi"), ("mcr", "mono"), ("mcr", "bi_geometric")]
MODELS = {v: kneestab.Model(*v) for v in VARIANTS}


def x_values(model):
    """X in the valid range, at its ends and beyond."""
    lo, hi = model.valid_range
    inside = st.floats(lo + 1e-9 * hi, hi - 1e-9 * hi)
    edges = st.sampled_from([lo, hi, np.nextafter(lo, hi), np.nextafter(hi, lo), lo - 1e-3,
                             hi + 1e-3, 0.0, -0.8, 5.0, (lo + hi) / 2])
    return st.one_of(inside, inside, inside, edges)


V_VALUES = st.one_of(st.floats(-3, 3), st.floats(-1e6, 1e6), st.sampled_from([0.0, -0.0]))
FG_VALUES = st.one_of(st.floats(0, 3000), st.floats(-1e7, 1e7), st.sampled_from([0.0]))
ACT_VALUES = st.one_of(st.floats(0, 1), st.floats(-2, 3), st.sampled_from([0.0, 1.0]))


def close(a, b, scale, rtol=1e-7):
    return np.abs(a - b) <= rtol * scale + 1e-9


def check_result(model, res, X, V, FG, Ee=None, Ef=None):
    """The documented identities of a Result."""
    n = len(res)
    assert n == np.asarray(X).size
    solvable = res.solvable
    always = ["knee_angle", "flexion", "Ge", "Gf", "dGe_dX", "dGf_dX", "lme", "lmf", "vme",
              "vmf", "fle", "flf", "fHe", "fHf", "fme", "fmf", "S", "B", "case"]
    for name in res.names:
        values = np.asarray(getattr(res, name), dtype=float)
        assert values.shape == (n,), name
        bad = ~np.isfinite(values) & (solvable | (name in always))
        assert not bad.any(), f"{name} not finite at sample {int(np.argmax(bad))}"
    eig = res.eig
    assert np.isfinite(eig[solvable]).all()
    ok = solvable
    ge, gf = res.Ge * res.fme, res.Gf * res.fmf
    Ee_used, Ef_used = res.Ee[ok], res.Ef[ok]
    eq1 = ge[ok] * Ee_used - gf[ok] * Ef_used
    scale = np.abs(ge[ok] * Ee_used) + np.abs(gf[ok] * Ef_used) + np.abs(res.FG[ok])
    assert close(res.FG_model[ok], eq1, scale).all(), "FG_model is not Eq. 1"
    if Ee is None:
        assert close(res.FG_model[ok], res.FG[ok], scale).all(), "Eq. 1 does not reproduce FG"
    else:
        assert np.array_equal(res.Ee, np.asarray(Ee, dtype=float).ravel())
        assert np.array_equal(res.Ef, np.asarray(Ef, dtype=float).ravel())
    m = model.params["m"]
    sb = np.abs(Ee_used * res.S[ok]) + np.abs(Ef_used * res.B[ok])
    assert close(m * res.a2[ok], Ee_used * res.S[ok] - Ef_used * res.B[ok], sb).all(), "Eq. 14"
    a1, a2 = res.a1[ok], res.a2[ok]
    e = eig[ok]
    # [[0, 1], [a2, a1]]: trace a1, determinant -a2
    big = np.abs(e[:, 0]) + np.abs(e[:, 1])
    assert close((e[:, 0] + e[:, 1]).real, a1, big).all(), "eigenvalue sum != a1"
    assert close((e[:, 0] * e[:, 1]).real, -a2, big ** 2 + np.abs(a2)).all(), \
        "eigenvalue product != -a2"
    assert np.all(e[:, 0].real >= e[:, 1].real)
    assert np.array_equal(res.stable, (res.a1 < 0) & (res.a2 < 0))
    assert set(np.unique(res.case)) <= {1, 2, 3, 4}


# --- Model(...) and with_params ---------------------------------------------------------------
NAMES = sorted(MODELS[("mcr", "bi_geometric")].params) + sorted(MODELS[("hinge", "mono")].params)


@st.composite
def param_changes(draw):
    model = MODELS[draw(st.sampled_from(VARIANTS))]
    names = draw(st.lists(st.sampled_from(sorted(model.params) + ["bogus", "FISO_E"]),
                          min_size=0, max_size=4, unique=True))
    changes = {}
    for name in names:
        default = model.params.get(name, 1.0)
        kind = draw(st.integers(0, 9))
        if kind <= 4:
            value = default * draw(st.sampled_from([0.5, 0.9, 1.01, 1.1, 2.0]))
        elif kind == 5:
            value = default * draw(st.floats(-10, 10))
        elif kind == 6:
            value = draw(WILD_FLOATS)
        elif kind == 7:
            value = draw(ODD_VALUES)
        else:
            value = draw(st.sampled_from([0, -1, 1e-12, 1e12, 0.0]))
        changes[name] = value
    return model, changes


@fuzz(2000)
@given(param_changes(), st.data())
@example((MODELS[("hinge", "mono")], {"fiso_e": math.nan}), None)
def test_with_params(case, data):
    model, changes = case
    new = run("with_params", lambda: model.with_params(**changes))
    if new is None:
        return
    for name, value in new.params.items():
        assert math.isfinite(value), name
    lo, hi = new.valid_range
    assert math.isfinite(lo) and math.isfinite(hi) and lo < hi
    # the new model must evaluate inside its range or refuse with a kneestab error
    X = np.linspace(lo, hi, 9)[1:-1]
    V = np.linspace(-1, 1, 7)
    FG = np.full(7, 800.0)
    res = run("with_params+evaluate", lambda: new.evaluate(X, V, FG))
    if res is not None:
        check_result(new, res, X, V, FG)


@pytest.mark.parametrize("knee, changes, named", [
    ("mcr", {"lo": 1e12}, "lo <= 1e6*lu"), ("hinge", {"lu": 1e7}, "lu <= 1e6*lo"),
    ("mcr", {"lo": 1e12, "lu": 1e12}, "shorter cruciate ligament")])
def test_absurd_geometry_refused(knee, changes, named):
    """Found by fuzzing: a 1e12 m thigh passed the checks, then the in-kernel Newton could not
    converge (X(q) rounds to ~eps*lo). Such lengths are now impossible parameters."""
    with pytest.raises(kneestab.ParameterError, match=re.escape(named)):
        MODELS[(knee, "mono")].with_params(**changes)


@fuzz(600)
@given(st.sampled_from(VARIANTS), st.data())
@example(("hinge", "mono"), {"lo": 10 ** 400})                           # was OverflowError
@example(("hinge", "mono"), {"lo": fractions.Fraction(10 ** 400, 3)})    # was OverflowError
@example(("mcr", "bi_geometric"), {"fiso_e": 1e300})   # was KernelError (NaN in S) at evaluate
@example(("hinge", "mono"), {"pmax_e": 1e-200})        # the Hill constant b underflowed: NaN
@example(("mcr", "bi"), {"flexor_insertion_x": 1e200})       # its square overflowed: NaN
@example(("hinge", "mono"), {"stiffness_margin": 1e306})     # NaN in a2
@example(("hinge", "mono"), {"kuf": 4e-298})                 # NaN in Gf (with a tiny kof)
def test_with_params_beyond_any_leg(variant, data):
    """A number float64 cannot hold, a parameter more than PARAMETER_FACTOR times its unit's
    largest default or a positive one with a unit that much smaller: a ParameterError
    naming it."""
    from kneestab.core.model import _SCALES, PARAMETER_FACTOR
    model = MODELS.get(variant) or kneestab.Model(*variant)
    if isinstance(data, dict):
        (name, value), = data.items()
    else:
        name = data.draw(st.sampled_from(sorted(model.params)))
        info = model.parameter_info[name]
        scale = _SCALES[model.variant][info.unit]
        small = st.floats(0, scale / PARAMETER_FACTOR, exclude_max=True)
        tiny = info.domain == "positive" and info.unit != "1"
        value = data.draw(st.one_of(BEYOND_FLOAT, huge_floats(PARAMETER_FACTOR * scale * 1.001),
                                    *([small] if tiny else [])))
    with pytest.raises(kneestab.ParameterError, match=re.escape(name)) as info:
        model.with_params(**{name: value})
    assert "\n" not in str(info.value)
    OUTCOMES["with_params (beyond any leg)"][type(info.value).__name__] += 1


@fuzz(300)
@given(st.sampled_from(["hinge", "mcr", "HINGE", "", "knee", None, 3]),
       st.sampled_from(["mono", "bi", "bi_geometric", "Bi", "", None]),
       st.dictionaries(st.sampled_from(["m", "lo", "fiso_e", "flexion_max", "nope"]),
                       st.one_of(WILD_FLOATS, ODD_VALUES), max_size=2))
def test_model_constructor(knee, flexor, params):
    out = run("Model(...)", lambda: kneestab.Model(knee, flexor, **params))
    if out is not None:
        assert all(math.isfinite(v) for v in out.params.values())


# --- evaluate ---------------------------------------------------------------------------------
@st.composite
def trajectories(draw, prescribed: bool):
    model = MODELS[draw(st.sampled_from(VARIANTS))]
    n = draw(st.sampled_from([0, 1, 1, 2, 3, 5, 17]))
    lengths = [n, n, n, n, n]
    if draw(st.floats(0, 1)) < 0.05:  # mismatched shapes
        lengths[draw(st.integers(0, 4))] = draw(st.integers(0, 6))
    X = draw(signal(x_values(model), lengths[0], wild=0.05))
    V = draw(signal(V_VALUES, lengths[1], wild=0.05))
    FG = draw(signal(FG_VALUES, lengths[2], wild=0.05))
    Ee = Ef = None
    if prescribed:
        Ee = draw(signal(ACT_VALUES, lengths[3], wild=0.05))
        Ef = draw(signal(ACT_VALUES, lengths[4], wild=0.05))
        if draw(st.floats(0, 1)) < 0.03:
            Ef = None
    return model, X, V, FG, Ee, Ef


@fuzz(2500)
@given(trajectories(prescribed=False), st.booleans())
@example((MODELS[("hinge", "mono")], np.array([0.5, 0.5, 8.6e-10]), np.zeros(3), np.zeros(3),
          None, None), False)   # NaN geometry at the folded knee passed as "unsolvable"
@example((MODELS[("hinge", "mono")], np.array([0.5]), np.zeros(1), np.array([7.2e158]),
          None, None), False)   # an eigenvalue overflowed to -inf silently
def test_evaluate_minimal(case, with_t):
    model, X, V, FG, _, _ = case
    n = np.asarray(X, dtype=object).size
    t = np.arange(n) * 0.01 if with_t else None
    res = run("evaluate", lambda: model.evaluate(X, V, FG, t=t))
    if res is not None:
        check_result(model, res, X, V, FG)
        res.summary(), res.as_dict()


@fuzz(2500)
@given(trajectories(prescribed=True))
def test_evaluate_prescribed(case):
    model, X, V, FG, Ee, Ef = case
    res = run("evaluate(Ee, Ef)", lambda: model.evaluate(X, V, FG, Ee=Ee, Ef=Ef))
    if res is not None:
        check_result(model, res, X, V, FG, Ee, Ef)
        region = kneestab.activation_region(res)
        for a in (region.Ef_low, region.Ef_high, region.Ee_low, region.Ee_high):
            assert np.isfinite(a[region.exists]).all()
        OUTCOMES["activation_region"]["result"] += 1


EVALUATE_ARGS = ["X", "V", "FG", "Ee", "Ef", "t"]


@fuzz(800)
@given(st.sampled_from(VARIANTS), st.sampled_from(EVALUATE_ARGS), st.integers(0, 2),
       st.one_of(BEYOND_FLOAT, RAGGED, huge_floats(1.000001e12)), st.sampled_from(["list", "object"]))
@example(("hinge", "mono"), "X", 0, 10 ** 400, "list")                 # was OverflowError
@example(("hinge", "mono"), "FG", 1, fractions.Fraction(10 ** 400, 3), "list")  # OverflowError
@example(("hinge", "mono"), "X", 1, [0.7], "list")               # was NumPy's ValueError
@example(("hinge", "mono"), "FG", 0, 1e308, "list")   # X = 0.4: KernelError; X = 0.7: InputError
@example(("hinge", "mono"), "t", 0, -1e308, "list")   # t[1] - t[0] overflowed
def test_evaluate_beyond_float(variant, name, i, value, how):
    """A number float64 cannot hold, a ragged item or a huge float in any argument of evaluate:
    an InputError naming the argument and the sample; a huge t (carried only) may pass."""
    model = MODELS[variant]
    lo, hi = model.valid_range
    args = {"X": list(lo + (hi - lo) * np.array([0.47, 0.5, 0.8])), "V": [-6.7, 0.0, 1.0],
            "FG": [1e308 if value == 1e308 else 700.0, 700.0, 800.0], "Ee": [0.5, 0.3, 0.2],
            "Ef": [0.1, 0.0, 0.2], "t": [0.0, 0.01, 0.02]}
    args[name][i] = value
    if how == "object":
        args[name] = np.array(args[name] + [None], dtype=object)[:-1]  # keeps a list item whole
    prescribed = {"Ee": args["Ee"], "Ef": args["Ef"]} if name in ("Ee", "Ef") else {}
    try:
        res = model.evaluate(args["X"], args["V"], args["FG"], t=args["t"], **prescribed)
    except kneestab.InputError as exc:
        assert f"{name}[{i}]" in str(exc), str(exc)
        OUTCOMES["evaluate (beyond float)"][type(exc).__name__] += 1
        return
    assert name == "t" and isinstance(value, float), f"{name}[{i}] = {value!r} gave a result"
    check_result(model, res, args["X"], args["V"], args["FG"], *prescribed.values())
    OUTCOMES["evaluate (beyond float)"]["result"] += 1


@fuzz(1000)
@given(st.data())
@example(None)
def test_kinematics(data):
    if data is None:  # regression: KernelError (not RangeError) at the folded hinge knee
        model = MODELS[("hinge", "mono")]
        with pytest.raises(kneestab.RangeError, match="too close to the end"):
            model.kinematics([8.6e-10])
        return
    model = MODELS[data.draw(st.sampled_from(VARIANTS))]
    n = data.draw(st.sampled_from([0, 1, 2, 7]))
    X = data.draw(signal(x_values(model), n, wild=0.05))
    out = run("kinematics", lambda: model.kinematics(X))
    if out is not None:
        for name, values in out.items():
            assert np.isfinite(values).all(), name


# --- simulation, Floquet, perturbations -------------------------------------------------------
def _cycle(n=40):
    model = MODELS[("hinge", "mono")]
    t, X, V, FG = kneestab.knee_bend(n)
    res = model.evaluate(X, V, FG, t=t)
    from kneestab.studies.cycle import reproducing_course
    course = reproducing_course(res)
    return model, t, X, V, course.Ee, course.Ef


CYCLE = _cycle()


@fuzz(120)
@given(st.data())
def test_simulate(data):
    from kneestab.dynamics import simulate
    model, t, X, V, Ee, Ef = CYCLE
    kind = data.draw(st.integers(0, 4))
    if kind == 0:
        Ee = data.draw(signal(ACT_VALUES, Ee.size, wild=0.2))
    elif kind == 1:
        t = data.draw(signal(st.floats(0, 1), data.draw(st.sampled_from([0, 1, 3, 40]))))
    x0 = data.draw(st.one_of(st.just((X[0], V[0])),
                             st.tuples(x_values(model), V_VALUES),
                             st.lists(WILD_FLOATS, max_size=3), ODD_VALUES))
    duration = data.draw(st.one_of(st.floats(0.01, 1.0), WILD_FLOATS, ODD_VALUES))
    samples = data.draw(st.sampled_from([1, 10, 0, -3]))
    periodic = data.draw(st.booleans())
    out = run("simulate", lambda: simulate(model, t, Ee, Ef, x0, duration, samples=samples,
                                           periodic=periodic),
              allowed=(ValueError, IntegrationError))
    if out is not None:
        assert np.isfinite(out.t).all() and np.isfinite(out.X).all() and np.isfinite(out.V).all()
        lo, hi = model.valid_range
        assert ((out.X >= lo) & (out.X <= hi)).all()


@fuzz(40)
@given(st.data())
def test_cycle_floquet(data):
    model, t, X, V, Ee, Ef = CYCLE
    x0 = data.draw(st.one_of(st.just((X[0], V[0])), st.tuples(x_values(model), V_VALUES),
                             ODD_VALUES))
    if data.draw(st.booleans()):
        Ef = data.draw(signal(ACT_VALUES, Ef.size, wild=0.1))
    orbit = data.draw(st.booleans())
    out = run("cycle_floquet", lambda: kneestab.cycle_floquet(model, t, Ee, Ef, x0, orbit=orbit),
              allowed=(ValueError, IntegrationError))
    if out is not None:
        assert np.isfinite(out.multipliers).all() and np.isfinite(out.monodromy).all()
        assert math.isclose(np.prod(out.multipliers).real, np.linalg.det(out.monodromy),
                            rel_tol=1e-6, abs_tol=1e-9)


@fuzz(80)
@given(st.sampled_from(["X", "V", "impulse", "x", ""]),
       st.one_of(st.floats(-0.002, 0.002), WILD_FLOATS, ODD_VALUES),
       st.one_of(st.floats(0, 1), WILD_FLOATS),
       st.one_of(st.just(0.01), st.floats(-0.1, 0.1), WILD_FLOATS))
def test_perturbation(kind, size, phase, width):
    model, t, X, V, Ee, Ef = CYCLE
    p = run("Perturbation", lambda: kneestab.Perturbation(kind, size, phase, width))
    if p is None:
        return
    out = run("perturbation_response",
              lambda: kneestab.perturbation_response(model, t, Ee, Ef, (X[0], V[0]), p,
                                                     cycles=1, samples_per_cycle=16),
              allowed=(ValueError, IntegrationError))
    if out is not None:
        assert np.isfinite(out.X).all() and np.isfinite(out.V).all()
        assert np.isfinite(out.deviation).all()


@fuzz(300)
@given(st.data())
def test_floquet_multipliers(data):
    """(Regressions: a stiff A ran for minutes; A(t) or period of the wrong type raised
    TypeError/ValueError from NumPy.)"""
    kind = data.draw(st.integers(0, 3))
    size = data.draw(st.sampled_from([0, 1, 2, 3]))
    entries = data.draw(st.lists(st.one_of(st.floats(-5, 5), WILD_FLOATS), min_size=size * size,
                                 max_size=size * size))
    M = np.asarray(entries, dtype=float).reshape(size, size)
    if kind == 0:
        A = lambda t: M  # noqa: E731
    elif kind == 1:
        A = lambda t: M * np.cos(t)  # noqa: E731
    elif kind == 2:
        A = lambda t: M.ravel()  # noqa: E731
    else:
        A = lambda t: [[data.draw(ODD_VALUES)]]  # noqa: E731 - odd values
    period = data.draw(st.one_of(st.floats(0.01, 3), WILD_FLOATS, ODD_VALUES))
    out = run("floquet_multipliers", lambda: kneestab.floquet_multipliers(A, period),
              allowed=(ValueError, IntegrationError))
    if out is not None:
        assert np.isfinite(out.multipliers).all() and np.isfinite(out.monodromy).all()


# --- processing -------------------------------------------------------------------------------
class Drawn:
    """Stands for ``st.data()`` in an ``@example``: hands out recorded draws in order (a case
    hypothesis found, replayed through the same test body)."""

    def __init__(self, *values):
        self.values = list(values)

    def draw(self, strategy):
        return self.values.pop(0)


T40 = np.arange(40) / 100.0
#: samples near the largest float (found with more examples than CI runs: issue 12)
HUGE_X = np.r_[np.zeros(37), 1e300, 1.7976931348623157e308, 0.0]


@fuzz(1500)
@given(st.data())
@example(None)
# draws: n, t, x, rate, cutoff, order, the function, its extra draws
@example(Drawn(40, T40, HUGE_X, 100.0, 6.0, 4, "resample", "cubic"))  # overflow in the spline
@example(Drawn(40, T40, HUGE_X, 100.0, 6.0, 4, "lowpass"))        # overflow in multiply
@example(Drawn(40, T40, HUGE_X, 100.0, 6.0, 4, "emg_envelope"))   # overflow in the mean
@example(Drawn(40, T40, HUGE_X, 9038.66, 6.0, 1, "mvc_amplitude", 0.1))     # the same
@example(Drawn(2, np.array([0.0, 5e-324]), np.zeros(2), 100.0, 6.0, 4, "sampling_rate"))  # 1/step
@example(Drawn(2, np.array([-1.7976931348623157e308, 0.0]), np.array([0.5, 0.6]), 100.0, 6.0,
               4, "resample", "linear"))                          # t[-1] - t[0] overflowed
@example(Drawn(40, T40, np.sin(np.arange(40.0)), 100.0, 1e-300, 4, "lowpass"))  # LinAlgError
@example(Drawn(40, T40, np.sin(np.arange(40.0)), 1e308, 1.0, 4, "lowpass"))     # int(inf)
@example(Drawn(40, T40, np.sin(np.arange(40.0)), 100.0, 6.0, 4, "mvc_amplitude",
               np.array([1 + 1j])))                               # NumPy's ComplexWarning
def test_processing(data):
    if data is None:  # regression: a denormal MVC amplitude gave inf %MVC silently
        with pytest.raises(kneestab.InputError, match="mvc_amplitude"):
            emg.normalise_emg([1.0], 5e-324)
        with pytest.raises(kneestab.InputError, match="cutoff"):  # was SciPy's ValueError
            processing.lowpass(np.zeros(50), 100.0, 5e-324)
        with pytest.raises(kneestab.InputError, match="duration"):  # was int(inf)
            emg.best_interval(np.ones(10), 1e300, 1e10)
        with pytest.raises(kneestab.InputError, match="mass"):      # overflow in multiply
            processing.force_consistency(T40, np.ones(40), np.ones(40), 1e300)
        return
    n = data.draw(st.sampled_from([0, 1, 2, 3, 5, 40, 200]))
    t = data.draw(st.one_of(st.just(np.arange(n) / 100.0), signal(st.floats(0, 10), n)))
    x = data.draw(signal(st.floats(-1, 1), n, wild=0.05))
    rate = data.draw(st.one_of(st.just(100.0), st.floats(0.1, 1e4), WILD_FLOATS, ODD_VALUES))
    cutoff = data.draw(st.one_of(st.just(6.0), st.floats(0.01, 100), WILD_FLOATS))
    order = data.draw(st.sampled_from([4, 1, 12, 0, 13, 2.0, True, "4"]))
    which = data.draw(st.sampled_from(["lowpass", "derivatives", "sampling_rate", "resample",
                                       "detect_cycles", "emg_envelope", "mvc_amplitude",
                                       "normalise_emg", "mean_sd"]))
    fns = {
        "lowpass": lambda: processing.lowpass(x, rate, cutoff, order),
        "derivatives": lambda: processing.derivatives(t, x),
        "sampling_rate": lambda: processing.sampling_rate(t),
        "resample": lambda: processing.resample(t, x, np.linspace(0, 0.3, 5),
                                                method=data.draw(st.sampled_from(
                                                    ["linear", "cubic", "spline"]))),
        "detect_cycles": lambda: processing.detect_cycles(t, x),
        "emg_envelope": lambda: emg.emg_envelope(x, rate, cutoff, order=order),
        "mvc_amplitude": lambda: emg.mvc_amplitude(
            x, rate, data.draw(st.one_of(st.floats(-1, 2), st.tuples(st.floats(-1, 2),
                                                                       st.floats(-1, 2)),
                                         ODD_VALUES))),
        "normalise_emg": lambda: emg.normalise_emg(x, data.draw(st.one_of(
            st.floats(-1, 1), WILD_FLOATS))),
        "mean_sd": lambda: processing.mean_sd({"d": x}, skip_nan=data.draw(st.booleans())),
    }
    out = run(f"processing.{which}", fns[which])
    if out is None:
        return
    for a in (out if isinstance(out, tuple) else [out]):
        if isinstance(a, np.ndarray):
            assert np.isfinite(a).all(), which
        elif isinstance(a, float):
            assert math.isfinite(a), which


# --- parameter files --------------------------------------------------------------------------
PARAM_TEXT = st.one_of(
    st.text(max_size=200),
    st.builds(lambda k, v: f"{k} = {v}\n", st.sampled_from(["fiso_e", "lo", "nope", "[model]",
                                                           "m", "activation_rate"]),
              st.sampled_from(["1.0", "-3", "nan", "inf", "'x'", "true", "[1, 2]", "{a = 1}",
                               "", "1e999"])),
    st.builds(lambda body: "[parameters]\n" + body, st.text(max_size=80)),
    st.sampled_from(['{"fiso_e": 1e400}', '{"fiso_e": NaN}', '[1, 2]', '"x"', '{"model": 3}',
                     '{"parameters": {"lo": 0.4}, "legpress": []}',
                     '{"parameters": {"lo": 0.4}, "extra": {}}', "\xff\xfe", "{}",
                     '{"model": {"knee": "mcr", "colour": 1}}']))


@fuzz(1500)
@given(PARAM_TEXT, st.sampled_from([".toml", ".json", ".TOML", ".txt", ""]),
       st.booleans())
def test_read_params(text, suffix, as_bytes):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"p{suffix}"
        if as_bytes:
            path.write_bytes(text.encode("utf-8", "surrogatepass")[::-1])
        else:
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
        out = run("read_params", lambda: paramfile.read_params(path))
    if out is not None:
        values, model = out
        assert all(isinstance(v, float) and math.isfinite(v) for v in values.values())
        assert isinstance(model, dict)


# --- trial files ------------------------------------------------------------------------------
def _knee_bend(n=60):
    t, X, V, FG = kneestab.knee_bend(n, cycles=2.0)
    t = np.round(t * 200) / 200  # whole frames at 200 Hz
    t = np.arange(n) / 200.0
    emg = {"vastus_lateralis": np.sin(np.arange(n)) * 1e-4}
    return KneeBendTrial("bend", t, X, FG, 75.0, emg, {"note": "fuzz"})


def _leg_press(n=40):
    t = np.arange(n) / 100.0
    X = 0.6 + 0.1 * t
    F = 1200 + 10 * np.sin(t)
    return LegPressTrial("press", t, X, F, 85.0, math.radians(45), "concentric", {})


SOURCES: dict[str, bytes] = {}


def _sources() -> dict[str, bytes]:
    if not SOURCES:
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            files = {"bend.csv": write_csv(_knee_bend(), tmp / "bend.csv"),
                     "press.csv": write_csv(_leg_press(), tmp / "press.csv"),
                     "bend.c3d": write_knee_bend_c3d(_knee_bend(), tmp / "bend.c3d"),
                     "press.c3d": write_leg_press_c3d(_leg_press(), tmp / "press.c3d")}
            SOURCES.update({k: Path(p).read_bytes() for k, p in files.items()})
    return SOURCES


@st.composite
def garbled(draw, name):
    """The bytes of a valid trial file, truncated, with bytes flipped or text spliced in."""
    raw = bytearray(_sources()[name])
    for _ in range(draw(st.integers(1, 3))):
        how = draw(st.sampled_from(["truncate", "flip", "flip", "splice", "line", "none"]))
        if how == "truncate" and raw:
            raw = raw[:draw(st.integers(0, len(raw) - 1))]
        elif how == "flip" and raw:
            # C3D: mostly the header and parameter section, where structure lives
            hi = min(len(raw), 2048) if name.endswith(".c3d") and draw(st.booleans()) \
                else len(raw)
            i = draw(st.integers(0, hi - 1))
            raw[i] = draw(st.integers(0, 255))
        elif how == "splice":
            i = draw(st.integers(0, len(raw)))
            raw[i:i] = draw(st.sampled_from([b",", b"\n", b"nan", b"inf", b"#", b"1e999",
                                             b"-", b"\x00", b"\xff", b"# mass: x\n", b" "]))
        elif how == "line" and name.endswith(".csv"):
            lines = bytes(raw).split(b"\n")
            i = draw(st.integers(0, len(lines) - 1))
            lines[i] = draw(st.text(max_size=30)).encode("utf-8", "surrogatepass")
            raw = bytearray(b"\n".join(lines))
    return bytes(raw)


def check_trial(trial):
    t = np.asarray(trial.t)
    assert t.size >= 2 and np.isfinite(t).all() and np.all(np.diff(t) > 0)
    assert np.isfinite(trial.X).all() and ((trial.X > 0) & (trial.X < 3)).all()
    force = trial.FG if isinstance(trial, KneeBendTrial) else trial.F
    assert np.isfinite(force).all() and force.shape == t.shape
    for v in getattr(trial, "emg", {}).values():
        assert np.isfinite(v).all()


def _read(name, data, suffix=None, **options):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / (f"trial{suffix}" if suffix else name)
        path.write_bytes(data)
        return run(f"read_trial {Path(name).suffix}", lambda: read_trial(path, **options))


@fuzz(1500)
@given(st.sampled_from(["bend.csv", "press.csv"]).flatmap(
    lambda name: st.tuples(st.just(name), garbled(name))))
def test_read_trial_csv(case):
    name, data = case
    out = _read(name, data)
    if out is not None:
        check_trial(out)


@fuzz(600)
@given(st.one_of(st.text(max_size=300), st.binary(max_size=300)),
       st.sampled_from([".csv", ".csv", ".c3d", ".txt"]))
def test_read_trial_random(content, suffix):
    data = content.encode("utf-8", "surrogatepass") if isinstance(content, str) else content
    out = _read(f"random{suffix}", data)
    if out is not None:
        check_trial(out)


@fuzz(100)
@given(st.sampled_from(["bend.c3d", "press.c3d"]).flatmap(
    lambda name: st.tuples(st.just(name), garbled(name))))
def test_read_trial_c3d(case):
    """(Regressions: ezc3d segfaulted on flipped parameter bytes; labels beyond the point
    data raised IndexError.)"""
    name, data = case
    out = _read(name, data)
    if out is not None:
        check_trial(out)


# --- leg press --------------------------------------------------------------------------------
@fuzz(150)
@given(st.one_of(st.floats(1, 200), WILD_FLOATS, ODD_VALUES),
       st.one_of(st.floats(0, 1.6), WILD_FLOATS),
       st.one_of(st.floats(0.3, 0.9), WILD_FLOATS),
       st.one_of(st.floats(0.01, 0.2), WILD_FLOATS, ODD_VALUES),
       st.one_of(st.floats(10, 300), WILD_FLOATS),
       st.sampled_from(["concentric", "isometric", "eccentric"]),
       st.one_of(st.none(), st.tuples(st.floats(0, 5), st.floats(0, 1e-3)), st.just((-1, 0)),
                 ODD_VALUES),
       st.one_of(st.none(), st.dictionaries(st.sampled_from(["fiso_e", "vmax_e", "lo",
                                                              "activation_rate", "load_mass",
                                                              "bogus"]),
                                            st.one_of(st.floats(-1e4, 1e5), WILD_FLOATS),
                                            max_size=2)))
@example(85.0, 1.0, 0.6, 1.6e8, 10.0, "concentric", None, None)  # was a hang: 1.6e9 samples
@example(85.0, 1.0, 0.6, 1e300, 1e300, "concentric", None, None)  # was an OverflowError
@example(1.0, 0.0, 5e-324, 0.8, 10.0, "isometric", None, None)  # was a NaN force: a folded leg
def test_simulate_legpress(load, incl, X0, duration, rate, kind, noise, params):
    from kneestab import legpress
    out = run("simulate_legpress",
              lambda: legpress.simulate_legpress(params, load, incl, X0, duration, rate,
                                                 kind=kind, noise=noise, seed=1),
              allowed=(ValueError, IntegrationError))
    if out is not None:
        check_trial(out)


# --- the command line -------------------------------------------------------------------------
@st.composite
def argvs(draw, tmp):
    files = {name: tmp / name for name in ("bad.csv", "bad.c3d", "bad.toml", "bad.json",
                                           "missing.csv")}
    command = draw(st.sampled_from(["params", "analyze", "analyze", "fit", "simulate-legpress",
                                    "bogus", ""]))
    argv = [command] if command else []
    if command == "params":
        argv += draw(st.lists(st.sampled_from(["--knee", "--flexor", "mcr", "bi", "xx",
                                               "--debug-x"]), max_size=4))
    elif command in ("analyze", "fit"):
        argv.append(str(files[draw(st.sampled_from(sorted(files)))]))
        if draw(st.booleans()):
            argv += ["--params", str(files[draw(st.sampled_from(["bad.toml", "bad.json",
                                                                "missing.csv"]))])]
        argv += draw(st.lists(st.sampled_from(["--knee", "mcr", "--flexor", "bi",
                                               "--cutoff-markers", "-1", "nan", "1e999",
                                               "--mvc", "x=missing.csv", "--mvc-interval",
                                               "1,2,3", "--hip", "HIP"]), max_size=4))
        argv += ["--out", str(tmp / "out")]
    elif command == "simulate-legpress":
        argv += draw(st.lists(st.sampled_from(["--load", "--x0", "--duration", "--rate",
                                               "--inclination-deg", "-5", "0", "nan", "inf",
                                               "1e999", "0.6", "2", "--kind", "isometric",
                                               "--noise-force", "--seed"]), max_size=6))
        argv += ["--out", str(tmp / "sim.csv")]
    return argv


CLI_TMP = Path(tempfile.mkdtemp(prefix="kneestab-fuzz-cli-"))


def _cli_files():
    src = _sources()
    (CLI_TMP / "bad.csv").write_bytes(src["bend.csv"][:len(src["bend.csv"]) // 3] + b"x,\n")
    (CLI_TMP / "bad.c3d").write_bytes(src["bend.c3d"][:700])
    (CLI_TMP / "bad.toml").write_text("fiso_e = -1\n")
    (CLI_TMP / "bad.json").write_text('{"parameters": {"lo": "x"}}')


@fuzz(150)
@given(argvs(CLI_TMP))
def test_cli(argv):
    _cli_files()
    try:
        status = cli.main(argv)
    except SystemExit as exc:  # argparse: usage errors exit 2, --help 0
        assert exc.code in (0, 2), exc.code
        OUTCOMES["cli"][f"argparse exit {exc.code}"] += 1
        return
    assert status in (0, 2), (argv, status)
    OUTCOMES["cli"][f"exit {status}"] += 1


# --- the count --------------------------------------------------------------------------------
def test_zz_outcome_table(capsys):
    """Print the outcomes per entry point; at least 10^4 generated cases must have run."""
    if not OUTCOMES:
        pytest.skip("the fuzz tests did not run in this session")
    total = sum(sum(c.values()) for c in OUTCOMES.values())
    lines = [f"fuzz outcomes: {total} calls"]
    for entry in sorted(OUTCOMES):
        counts = OUTCOMES[entry]
        detail = ", ".join(f"{k} {v}" for k, v in counts.most_common())
        lines.append(f"  {entry:32s} {sum(counts.values()):6d}  ({detail})")
    with capsys.disabled():  # shown without -s
        print("\n" + "\n".join(lines), flush=True)
    ran_all = {"evaluate", "read_params", "read_trial .c3d", "simulate"} <= set(OUTCOMES)
    if ran_all and SCALE >= 1:
        assert total >= MIN_CASES, f"only {total} fuzz cases ran; the issue asks for 10^4"
