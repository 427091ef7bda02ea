"""SymPy (mpmath, 30 digits), CasADi's interpreter and the compiled kernel agree."""
from __future__ import annotations

import mpmath
import numpy as np
import pytest

import kneestab
from derivations.evaluate import program_function
from kneestab import kernels as ks_backend
from tests.conftest import random_states

VARIANTS = [(k, f) for k in kneestab.KNEES for f in kneestab.FLEXORS]


def _sample_matrix(X, V, FG, Ee=None, Ef=None):
    n = len(X)
    z = np.zeros(n)
    pres = np.zeros(n) if Ee is None else np.ones(n)
    return np.vstack([X, V, FG, z if Ee is None else Ee, z if Ef is None else Ef, pres])


def _run(backend, model, sample):
    meta = model.metadata["sample"]
    return backend.run(meta["function"], list(sample), sample.shape[1],
                       [model.parameter_vector, model.derived_values], meta["n_out"], 1)[0]


def _mp_reference(model, sample):
    """The same program in mpmath at 30 digits, then rounded to double."""
    mpmath.mp.dps = 30
    key = (model.knee, model.flexor)
    prep = program_function(key, "prepare")
    samp = program_function(key, "sample")
    p = [mpmath.mpf(v) for v in model.parameter_vector]
    d = prep(params=p)[:len(model.metadata["prepare"]["derived"])]
    cols = []
    for col in sample.T:
        out = samp(sample=[mpmath.mpf(float(x)) for x in col], params=p, derived=d)
        cols.append([float(x) for x in out])
    return np.array(cols).T


def _states(model, rng, n):
    """Random states plus the branch switches: v = 0 exactly and each force-length corner."""
    if model.knee == "hinge":
        X, V, FG = random_states(model, rng, n)
    else:
        lo, hi = model.valid_range
        X, V, FG = rng.uniform(lo, hi - 0.002, n), rng.uniform(-1, 1, n), rng.uniform(100, 1500, n)
    V[:4] = 0.0                                   # Hill branch switch at v = 0 ...
    V[4:8] = np.array([1e-9, -1e-9, 1e-6, -1e-6])  # ... and just either side
    return X, V, FG


def _near_corner_states(model, variant):
    """X placed just below and above each force-length corner of the extensor and flexor."""
    X = np.linspace(0.6, model.valid_range[1] - 0.01, 4001)
    res = model.evaluate(X, np.zeros_like(X), np.full_like(X, 800.0))
    picks = []
    for s, lengths in (("e", res.lme), ("f", res.lmf)):
        p = model.params
        corners = [p[f"lmin_{s}"], p[f"lopt_{s}"] - p[f"dlopt_{s}"] / 2,
                   p[f"lopt_{s}"] + p[f"dlopt_{s}"] / 2, p[f"lmax_{s}"]]
        for c in corners:
            crossing = np.flatnonzero(np.diff(np.sign(lengths - c)))
            for i in crossing[:1]:
                picks += [X[i], X[i + 1]]          # one sample either side of the corner
    return np.array(picks)


#: outputs computed from the minimal activations (Eq. 15-16), which solve Eq. 1 with Eq. 14
_FROM_ACTIVATIONS = {"Ee", "Ef", "a1", "a2", "eig1_re", "eig1_im", "eig2_re", "eig2_im",
                     "FG_model"}


def _activation_condition(names, ref):
    """Condition number of the minimal activations per sample: they divide by
    c = gf S / ge - B (the Eq. 1 / Eq. 14 elimination), so rounding in S and B is amplified
    by (|gf S / ge| + |B|) / |c|."""
    get = dict(zip(names, ref)).__getitem__
    ge, gf = get("Ge") * get("fme"), get("Gf") * get("fmf")
    lead = gf * get("S") / ge
    return 1 + (np.abs(lead) + np.abs(get("B"))) / np.abs(lead - get("B"))


def _assert_agree(compiled, interpreted, ref, names, prescribed):
    """Compiled = interpreter to 1e-13; both = the 30-digit reference to 1e-12, times the
    activations' condition number for what follows from the minimal activations."""
    cond = np.ones(ref.shape[1]) if prescribed else _activation_condition(names, ref)
    for k, name in enumerate(names):
        scale = max(1.0, np.nanmax(np.abs(ref[k])))
        np.testing.assert_allclose(compiled[k], interpreted[k], rtol=1e-13, atol=1e-13 * scale,
                                   err_msg=name)
        factor = cond if name in _FROM_ACTIVATIONS else 1.0
        err = np.abs(compiled[k] - ref[k])
        bound = 1e-12 * factor * (np.abs(ref[k]) + scale)
        both_nan = np.isnan(compiled[k]) & np.isnan(ref[k])
        bad = ~(both_nan | (err <= bound))
        assert not bad.any(), (f"{name}: sample {int(np.argmax(bad))} differs by "
                               f"{err[bad].max():.3g} from the 30-digit reference")


@pytest.mark.parametrize("variant", VARIANTS, ids=["_".join(v) for v in VARIANTS])
@pytest.mark.parametrize("prescribed", [False, True])
def test_three_backends_agree(variant, interpreter, rng, prescribed):
    model = kneestab.Model(*variant)
    compiled = ks_backend.backend_for(model.variant)
    assert compiled.name == "compiled"
    X, V, FG = _states(model, rng, 40 if variant[0] == "hinge" else 12)
    Ee = rng.uniform(0, 1, X.size) if prescribed else None
    Ef = rng.uniform(0, 1, X.size) if prescribed else None
    sample = _sample_matrix(X, V, FG, Ee, Ef)
    c = _run(compiled, model, sample)
    i = _run(interpreter, model, sample)
    ref = _mp_reference(model, sample)
    _assert_agree(c, i, ref, model.metadata["sample"]["outputs"], prescribed)


def test_backends_agree_either_side_of_force_length_corners(model, variant, compiled, interpreter):
    X = _near_corner_states(model, variant)
    assert X.size >= 4, "the default knee bend should cross some force-length corners"
    sample = _sample_matrix(X, np.zeros_like(X), np.full_like(X, 800.0))
    c, i, ref = _run(compiled, model, sample), _run(interpreter, model, sample), _mp_reference(model, sample)
    _assert_agree(c, i, ref, model.metadata["sample"]["outputs"], prescribed=False)


@pytest.mark.parametrize("knee", kneestab.KNEES)
@pytest.mark.parametrize("changes", [{"lo": 1e4}, {"lo": 1e4, "lu": 1e4}, {"lu": 2e4}],
                         ids=["long_thigh", "long_leg", "long_shank"])
def test_long_segments_agree_with_sympy(knee, changes):
    """Legs far from human size (up to the 1e6 length ratios the constraints allow) still
    evaluate, and to ~1e-9 of the 30-digit reference: the Newton check scales with the leg."""
    model = kneestab.Model(knee, "mono").with_params(**changes)
    lo, hi = model.valid_range
    X = lo + (hi - lo) * np.linspace(0.7, 0.98, 7)
    V, FG = np.full(7, 0.137), np.full(7, 800.0)
    res = model.evaluate(X, V, FG)                   # before the fix: KernelError (Newton)
    assert np.all(np.abs(res.newton_residual) <= 1e-12 * hi)
    sample = _sample_matrix(X, V, FG)
    c, ref = _run(ks_backend.backend_for(model.variant), model, sample), _mp_reference(model, sample)
    for k, name in enumerate(model.metadata["sample"]["outputs"]):
        if name != "newton_residual":
            scale = np.nanmax(np.abs(ref[k]))
            np.testing.assert_allclose(c[k], ref[k], rtol=1e-8, atol=1e-9 * scale, err_msg=name)


@pytest.mark.parametrize("variant", VARIANTS, ids=["_".join(v) for v in VARIANTS])
def test_prepare_agrees_with_sympy(variant, interpreter):
    model = kneestab.Model(*variant)
    compiled = ks_backend.backend_for(model.variant)
    meta = model.metadata["prepare"]
    col = list(model.parameter_vector[:, None])
    c = compiled.run(meta["function"], col, 1, [], meta["n_out"], 1)[0][:, 0]
    i = interpreter.run(meta["function"], col, 1, [], meta["n_out"], 1)[0][:, 0]
    mpmath.mp.dps = 30
    ref = np.array([float(x) for x in program_function(variant, "prepare")(
        params=[mpmath.mpf(v) for v in model.parameter_vector])])
    np.testing.assert_allclose(c, i, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(c, ref, rtol=1e-11, atol=1e-13)


def test_threads_give_identical_results(model, compiled, rng):
    X, V, FG = random_states(model, rng, 50_001)
    sample = _sample_matrix(X, V, FG)
    meta = model.metadata["sample"]
    one = compiled.run(meta["function"], list(sample), X.size, [model.parameter_vector, model.derived_values],
                       meta["n_out"], 1)
    two = compiled.run(meta["function"], list(sample), X.size, [model.parameter_vector, model.derived_values],
                       meta["n_out"], 2)
    np.testing.assert_array_equal(one[0], two[0])
    assert one[1] == two[1] == 0


def test_broadcast_inputs_equal_full_arrays(model, compiled, rng):
    """A length-1 field (stride 0) is the same as an array of that value."""
    X, V, FG = random_states(model, rng, 1000)
    meta = model.metadata["sample"]
    fixed = [model.parameter_vector, model.derived_values]
    full = [X, V, FG, np.full(1000, 0.3), np.full(1000, 0.1), np.ones(1000)]
    brd = [X, V, FG, np.array([0.3]), np.array([0.1]), np.array([1.0])]
    a = compiled.run(meta["function"], full, 1000, fixed, meta["n_out"], 1)[0]
    b = compiled.run(meta["function"], brd, 1000, fixed, meta["n_out"], 2)[0]
    np.testing.assert_array_equal(a, b)


def test_nan_outputs_are_counted(model, compiled):
    """The batch loop counts non-finite outputs (unsolvable samples: no extensor force)."""
    meta = model.metadata["sample"]
    lo, hi = model.valid_range
    X = np.array([0.7, 0.8])
    # beyond the extensor's vmax the Hill force is negative: no activation reproduces FG
    fields = [X, np.array([20.0, 0.1]), np.array([700.0]), np.zeros(1), np.zeros(1), np.zeros(1)]
    out, nans = compiled.run(meta["function"], fields, 2, [model.parameter_vector, model.derived_values],
                             meta["n_out"], 1)
    solvable = out[meta["outputs"].index("solvable")]
    assert solvable.tolist() == [0.0, 1.0]
    assert nans == int(np.isnan(out).sum()) > 0
    assert not np.isnan(out[:, 1]).any()


def test_results_do_not_depend_on_how_the_samples_are_split(model, rng):
    """The same samples evaluated at once (two threads) and in uneven pieces (one thread
    each): bit-identical results."""
    X, V, FG = random_states(model, rng, 50_001)
    whole = model.evaluate(X, V, FG)
    cuts = [0, 1, 17, 4096, 30_000, X.size]
    pieces = [model.evaluate(X[a:b], V[a:b], FG[a:b]) for a, b in zip(cuts, cuts[1:])]
    for name in ("Ee", "Ef", "a1", "a2", "eig", "FG_model"):
        joined = np.concatenate([getattr(p, name) for p in pieces])
        np.testing.assert_array_equal(getattr(whole, name), joined)
