"""The vector form of the kernels (derivations/simd_c.py, run by ks_blocks) against the scalar
CasADi-generated kernel it replaces.

The bound: for every output y, |y_vector - y_scalar| <= 1e-12 kappa (|y| + s), with
s = max(1, max |y| over the samples) and kappa the condition number of the minimal activations
(1 for what does not follow from them; see test_backends_agree). That is the bound the scalar
kernel itself is held to against the 30-digit reference. Its source is libmvec's error (at most
4 ulp per call of sin, cos, asin, acos, atan2, pow), carried through the formulas: measured on
the default bend it reaches ~3000 eps only in the eigenvalues' imaginary parts near a double
root; half of all values are bit-identical, and 99.9 % (tested: 99 %) within 64 eps (|y| + s). Without
libmvec the vector form equals the scalar kernel bit for bit.
"""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

import kneestab
from kneestab import config
from kneestab import kernels as ks
from kneestab.kernels import cache
from tests.physics.test_backends_agree import (
    _FROM_ACTIVATIONS,
    _activation_condition,
    _mp_reference,
    _near_corner_states,
    _sample_matrix,
)

VARIANTS = [(k, f) for k in kneestab.KNEES for f in kneestab.FLEXORS]
EPS = np.finfo(float).eps


def _backend(model):
    backend = ks.backend_for(model.variant)
    assert backend.name == "compiled" and backend.vector_width >= 2, \
        "this machine's compiler should build the vector kernels"
    return backend


def _both(backend, model, sample, threads=1):
    meta = model.metadata["sample"]
    fixed = [model.parameter_vector, model.derived_values]
    args = (meta["function"], list(sample), sample.shape[1], fixed, meta["n_out"], threads)
    return backend.run(*args, vector=False), backend.run(*args)


def _assert_within_bound(scalar, vector, names, prescribed):
    with np.errstate(invalid="ignore", divide="ignore"):  # 0/0 where the outputs are NaN
        cond = np.ones(scalar.shape[1]) if prescribed else _activation_condition(names, scalar)
    cond = np.where(np.isnan(cond), np.inf, cond)
    close = []
    for k, name in enumerate(names):
        if name == "newton_residual":  # rounding noise itself; checked against its tolerance
            continue
        scale = max(1.0, np.nanmax(np.abs(scalar[k])))
        both_nan = np.isnan(scalar[k]) & np.isnan(vector[k])
        assert np.array_equal(np.isnan(scalar[k]), np.isnan(vector[k])), name
        err = np.where(both_nan, 0.0, np.abs(vector[k] - scalar[k]))
        factor = cond if name in _FROM_ACTIVATIONS else 1.0
        bad = ~(err <= 1e-12 * factor * (np.abs(scalar[k]) + scale))
        assert not bad.any(), (f"{name}: sample {int(np.argmax(bad))} differs by "
                               f"{err[bad].max():.3g} from the scalar kernel")
        close.append(err <= 64 * EPS * (np.abs(scalar[k]) + scale))
    return np.mean(close)


@pytest.mark.parametrize("variant", VARIANTS, ids=["_".join(v) for v in VARIANTS])
@pytest.mark.parametrize("prescribed", [False, True], ids=["minimal", "prescribed"])
def test_vector_equals_scalar_over_the_default_bend(variant, prescribed):
    model = kneestab.Model(*variant)
    _, X, V, FG = kneestab.knee_bend(samples=20_003)   # not a multiple of the vector width
    rng = np.random.default_rng(7)
    acts = (rng.uniform(0, 1, X.size), rng.uniform(0, 1, X.size)) if prescribed else ()
    sample = _sample_matrix(X, V, FG, *acts)
    (scalar, bad_s), (vector, bad_v) = _both(_backend(model), model, sample)
    names = model.metadata["sample"]["outputs"]
    for flag in ("case", "solvable", "feasible", "stable"):
        if flag in names:
            np.testing.assert_array_equal(vector[names.index(flag)], scalar[names.index(flag)])
    assert bad_v == bad_s
    assert _assert_within_bound(scalar, vector, names, prescribed) >= 0.99


@pytest.mark.parametrize("variant", VARIANTS, ids=["_".join(v) for v in VARIANTS])
def test_vector_at_the_range_ends_and_switches(variant):
    """Next to both ends of the valid range (where asin/acos and the inversion are
    ill-conditioned), at v = 0 and either side of it, either side of each force-length
    corner: within the bound, the same flags and the same NaNs. (test_backends_agree holds
    the vector form, which ``run`` uses, to the 30-digit reference at the switches.)"""
    model = kneestab.Model(*variant)
    lo, hi = model.valid_range
    # the hinge next to the straight knee: test_vector_next_to_the_straight_hinge_knee
    straight = hi - np.array([1e-4, 2e-3, 5e-3]) if model.knee == "mcr" else []
    X = np.concatenate([lo + (hi - lo) * np.array([1e-4, 1e-3, 1e-2]), straight,
                        _near_corner_states(model, None), np.full(6, 0.5 * (lo + hi))])
    V = np.zeros_like(X)
    V[-6:] = [0.0, 1e-9, -1e-9, 1e-6, -1e-6, 0.3]      # the Hill branch switch at v = 0
    sample = _sample_matrix(X, V, np.full_like(X, 800.0))
    backend = _backend(model)
    (scalar, bad_s), (vector, bad_v) = _both(backend, model, sample)
    names = model.metadata["sample"]["outputs"]
    for flag in ("case", "solvable", "feasible", "stable"):
        np.testing.assert_array_equal(vector[names.index(flag)], scalar[names.index(flag)])
    assert bad_v == bad_s
    _assert_within_bound(scalar, vector, names, prescribed=False)


@pytest.mark.parametrize("flexor", kneestab.FLEXORS)
def test_vector_next_to_the_straight_hinge_knee(flexor):
    """Within 1e-4 m of the straight hinge knee acos amplifies rounding by 1/sin(beta): the
    scalar kernel itself is only ~1e-11 from the 30-digit reference there. The vector form
    (libmvec's acos: 4 ulp, libm's: < 1) stays within 8 times the scalar kernel's error."""
    model = kneestab.Model("hinge", flexor)
    hi = model.valid_range[1]
    sample = _sample_matrix(hi - np.array([1e-5, 1e-4, 1e-3, 5e-3]), np.zeros(4),
                            np.full(4, 800.0))
    (scalar, _), (vector, _) = _both(_backend(model), model, sample)
    ref = _mp_reference(model, sample)
    for k, name in enumerate(model.metadata["sample"]["outputs"]):
        if name == "newton_residual":
            continue
        scale = max(1.0, np.nanmax(np.abs(ref[k])))
        bound = 8 * np.abs(scalar[k] - ref[k]) + 64 * EPS * (np.abs(ref[k]) + scale)
        assert np.all(np.abs(vector[k] - ref[k]) <= bound), name


def _library_without_libmvec(variant: str, folder) -> ks.CompiledBackend:
    """The kernels library built as the cache builds it, with KS_NO_LIBMVEC (libm per lane)."""
    art, cc = ks.artefacts(), config.compiler()
    meta = art.variants[variant]
    files = []
    for name in (meta["c_source"], meta["vector_source"]):
        files.append(folder / name)
        files[-1].write_bytes(art.bytes(name))
    lib = folder / "plain.so"
    native, _ = cache.target_flags(tuple(cc))
    flags = [cache.OPTIMISE["kernels"], *cache.CFLAGS, *native, "-DKS_NO_LIBMVEC"]
    subprocess.run(cc + flags + [*map(str, files), str(cache._csrc()), "-o", str(lib), "-lm"],
                   check=True, capture_output=True)
    return ks.CompiledBackend(lib)


@pytest.mark.parametrize("variant", ["hinge_mono", "mcr_bi"])
def test_without_libmvec_the_vector_form_is_bit_identical(variant, tmp_path):
    """Same operations in the same order: only libmvec makes the two differ."""
    backend = _library_without_libmvec(variant, tmp_path)
    model = kneestab.Model(*variant.split("_"))
    _, X, V, FG = kneestab.knee_bend(samples=4_001)
    (scalar, bad_s), (vector, bad_v) = _both(backend, model, _sample_matrix(X, V, FG))
    np.testing.assert_array_equal(vector, scalar)
    assert bad_v == bad_s
    kin = model.metadata["kinematics"]
    args = (kin["function"], [X], X.size, [model.parameter_vector, model.derived_values],
            kin["n_out"], 1)
    np.testing.assert_array_equal(backend.run(*args)[0], backend.run(*args, vector=False)[0])


@pytest.mark.parametrize("n", [0, 1, 2, 3, 5, 255, 256, 257, 1023])
def test_partial_vectors_and_blocks(model, n):
    """Every count of samples, around the vector width and the 256-sample block: the same
    values as the same samples inside a longer call."""
    backend = _backend(model)
    _, X, V, FG = kneestab.knee_bend(samples=2_000)
    full = _sample_matrix(X, V, FG)
    (_, _), (whole, _) = _both(backend, model, full)
    (scalar, _), (part, _) = _both(backend, model, full[:, :n])
    assert part.shape == (whole.shape[0], n)
    np.testing.assert_array_equal(part, whole[:, :n])
    _assert_within_bound(scalar, part, model.metadata["sample"]["outputs"], False) if n else None


def test_threads_and_broadcast_fields(model, rng):
    backend = _backend(model)
    from tests.conftest import random_states
    X, V, FG = random_states(model, rng, 50_001)
    meta = model.metadata["sample"]
    fixed = [model.parameter_vector, model.derived_values]
    full = [X, V, FG, np.full(X.size, 0.3), np.full(X.size, 0.1), np.ones(X.size)]
    brd = [X, V, FG, np.array([0.3]), np.array([0.1]), np.array([1.0])]
    one = backend.run(meta["function"], full, X.size, fixed, meta["n_out"], 1)
    two = backend.run(meta["function"], brd, X.size, fixed, meta["n_out"], 2)
    np.testing.assert_array_equal(one[0], two[0])
    assert one[1] == two[1]


def test_non_finite_outputs_are_counted_like_the_scalar_loop(model):
    backend = _backend(model)
    X = np.linspace(0.7, 0.8, 11)
    V = np.where(np.arange(11) % 3 == 0, 20.0, 0.1)   # beyond vmax: unsolvable, NaN outputs
    sample = _sample_matrix(X, V, np.full(11, 700.0))
    (scalar, bad_s), (vector, bad_v) = _both(backend, model, sample)
    assert bad_v == bad_s == int(np.isnan(vector).sum()) > 0


def test_sets_equal_one_call_per_set(rng):
    """run_sets: each set with its own parameter vector and derived values, one trajectory
    shared, equals a separate call per set."""
    base = kneestab.Model("mcr", "bi")
    models = [base.with_params(fiso_e=base.params["fiso_e"] * (1 + 0.1 * k), lopt_f=base.params["lopt_f"] * (1 + 0.02 * k)) for k in range(5)]
    backend = _backend(base)
    _, X, V, FG = kneestab.knee_bend(samples=203)
    meta = base.metadata["sample"]
    zero = np.zeros(1)
    fields = [X, V, FG, zero, zero, zero]
    params = np.vstack([m.parameter_vector for m in models])
    derived = np.vstack([m.derived_values for m in models])
    out, bad = backend.run_sets(meta["function"], fields, X.size, len(models), [params, derived],
                                meta["n_out"], 2)
    for s, m in enumerate(models):
        one, _ = backend.run(meta["function"], fields, X.size,
                             [m.parameter_vector, m.derived_values], meta["n_out"], 1)
        np.testing.assert_array_equal(out[:, s * X.size:(s + 1) * X.size], one)
    assert bad == int((~np.isfinite(out)).sum())


def test_sets_without_a_vector_form_run_set_by_set(monkeypatch):
    """A compiler without vector types (no <name>_block): run_sets falls back to the scalar
    loop per set, with the same values."""
    base = kneestab.Model("hinge", "mono")
    models = [base.with_params(fiso_e=base.params["fiso_e"] * (1 + 0.1 * k)) for k in range(3)]
    backend = _backend(base)
    _, X, V, FG = kneestab.knee_bend(samples=50)
    meta = base.metadata["sample"]
    zero = np.zeros(1)
    args = (meta["function"], [X, V, FG, zero, zero, zero], X.size, len(models),
            [np.vstack([m.parameter_vector for m in models]),
             np.vstack([m.derived_values for m in models])], meta["n_out"], 1)
    vector, _ = backend.run_sets(*args)
    monkeypatch.setattr(backend, "has_vector_form", lambda function: False)
    scalar, _ = backend.run_sets(*args)
    _assert_within_bound(scalar, vector, meta["outputs"], prescribed=False)
