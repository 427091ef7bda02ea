"""The compiled kernels against an independent hand-written NumPy version (bench/).

``tests/reference/handwritten_numpy.py`` writes the hinge / monoarticular pipeline out by hand from
the README (Eq. 3-4 with hand-derived X-derivatives, Hill constants via kappa, trapezoid,
S, B, a1, a2, minimal activations, eigenvalues). Here it is first checked on its own (facts
of the README, finite differences, eigenvalue identities), then compared field by field with
``Model.evaluate`` at the default knee bend, at seeded random states and for non-default
parameters, and with the plain C loop of ``bench/plain_c.c``.

Samples within a small margin of a switch (force-length corners, S = 0, B = 0, the
co-activation condition, activation bounds, a2 = 0, disc = 0) are left out of the fields
that switch there rather than loosening the tolerances; each test asserts that the masks
keep most samples.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import kneestab
from tests.reference import handwritten_numpy as hn

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
import plain_c  # noqa: E402  (the benchmark's plain C loop, checked against the reference)

RTOL = 1e-9
ATOL_REL = 1e-12   # atol = ATOL_REL * magnitude of the field over the samples
NEWTON_ATOL = 1e-14  # |X(beta) - X| (m) both implementations must reach
CORNER_MARGIN = 1e-6  # m, distance of muscle lengths from force-length corners
SWITCH_MARGIN = 1e-7  # relative distance from S = 0, B = 0, Ee*S + k = 0, ...

GEOMETRY_FIELDS = ["knee_coordinate", "knee_angle", "flexion", "Ge", "Gf", "dGe_dX", "dGf_dX",
                   "lme", "lmf", "vme", "vmf"]
MUSCLE_FIELDS = ["fle", "flf", "fHe", "fHf", "fme", "fmf", "S", "B"]
ACTIVATION_FIELDS = ["Ee", "Ef", "a1", "a2", "FG_model"]
EIGEN_FIELDS = ["eig1_re", "eig1_im", "eig2_re", "eig2_im"]
FLAG_FIELDS = ["case", "solvable", "feasible"]

PARAMETER_SETS = {
    "paper_k0": {"stiffness_margin": 0.0},
    "geometry": {"lo": 0.45, "lu": 0.41, "ko": 0.45, "ku": 0.06, "r": 0.05, "kof": 0.40,
                 "kuf": 0.05},
    "muscles": {"fiso_e": 22000.0, "vmax_e": 1.1, "pmax_e": 3500.0, "fecc_e": 1.8,
                "lopt_e": 0.10, "dlopt_e": 0.02, "lmin_e": 0.05, "lmax_e": 0.16,
                "flexion_opt_e": 0.9, "fiso_f": 4000.0, "vmax_f": 0.7, "pmax_f": 400.0,
                "fecc_f": 1.3, "lopt_f": 0.09, "dlopt_f": 0.006, "lmin_f": 0.05,
                "lmax_f": 0.12, "flexion_opt_f": 1.0},
    "body": {"m": 60.0, "g": 9.0, "stiffness_margin": 800.0},
}


@pytest.fixture(scope="module")
def default_model():
    return kneestab.Model(knee="hinge", flexor="mono")


def random_states(model, seed, n=3000):
    """Seeded random X over the valid range, V in (-1, 1) m/s, FG in (100, 1500) N."""
    rng = np.random.default_rng(seed)
    lo, hi = model.valid_range
    X = rng.uniform(lo + 0.01 * (hi - lo), hi - 0.002 * (hi - lo), n)
    return X, rng.uniform(-1.0, 1.0, n), rng.uniform(100.0, 1500.0, n)


def kernel_fields(model, X, V, FG) -> dict:
    res = model.evaluate(X, V, FG)
    assert model.backend == "compiled"
    assert not res.prescribed
    out = {name: np.asarray(getattr(res, name), dtype=float) for name in res.names}
    out.update(eig1_re=res.eig[:, 0].real, eig1_im=res.eig[:, 0].imag,
               eig2_re=res.eig[:, 1].real, eig2_im=res.eig[:, 1].imag)
    return out


# --- masks away from switches ---------------------------------------------------------------

def _away(value, scale, margin=SWITCH_MARGIN):
    """True where |value| > margin*scale (NaN counts as away: both sides give NaN)."""
    with np.errstate(invalid="ignore"):
        return ~(np.abs(value) <= margin * scale)


def _away_or_zero(value):
    """Exactly 0, or clear of 0 relative to the field's magnitude."""
    return (value == 0) | _away(value, np.nanmax(np.abs(value)))


def masks(ref: dict, params: dict) -> dict[str, np.ndarray]:
    """Samples to compare, per group of fields, judged on the reference values
    (``ref["_FG"]`` holds the input FG)."""
    p = params
    geometry = np.ones(ref["Ge"].shape, dtype=bool)
    muscle = geometry.copy()
    for s, l in (("e", ref["lme"]), ("f", ref["lmf"])):
        lopt, half = p[f"lopt_{s}"], p[f"dlopt_{s}"] / 2
        for corner in (p[f"lmin_{s}"], lopt - half, lopt + half, p[f"lmax_{s}"]):
            muscle &= np.abs(l - corner) > CORNER_MARGIN
    S, B, Ge, Gf = ref["S"], ref["B"], ref["Ge"], ref["Gf"]
    ext_gain, flex_gain = Ge * ref["fme"], Gf * ref["fmf"]
    k = p["stiffness_margin"]
    with np.errstate(all="ignore"):
        Ee_alone = np.where(ext_gain > 0, ref["_FG"] / ext_gain, np.nan)  # extensor alone
        den = ext_gain - flex_gain * S / np.where(B > 0, B, 1.0)
    # S, B and the extensor gain are exactly 0 where a muscle is off its force-length range
    # (fl = 0, slope 0): no switch is in doubt there.
    act = (muscle & _away_or_zero(S) & _away_or_zero(B) & _away_or_zero(ext_gain)
           & _away(Ee_alone * S + k, np.abs(Ee_alone * S) + k) & _away(den, np.abs(ext_gain)))
    for name in ("Ee", "Ef"):
        value = ref[name]
        act &= (value == 0) | (_away(value, 1.0) & _away(value - 1, 1.0))
    a1, a2 = ref["a1"], ref["a2"]
    terms = (np.abs(ref["Ee"] * S) + np.abs(ref["Ef"] * B)) / p["m"]
    eig = act & _away(a1 * a1 / 4 + a2, 1e3 * (a1 * a1 / 4 + np.abs(a2)))
    stable = act & _away(a2, terms)
    return {"geometry": geometry, "muscle": muscle, "activation": act, "eigen": eig,
            "stable": stable}


def scales(ref: dict, params: dict) -> dict[str, float]:
    """Magnitude of each field over the samples (the atol unit)."""
    out = {name: float(np.nanmax(np.abs(v))) if np.isfinite(v).any() else 1.0
           for name, v in ref.items() if not name.startswith("_")}
    with np.errstate(invalid="ignore"):
        out["a2"] = float(np.nanmax((np.abs(ref["Ee"] * ref["S"]) + np.abs(ref["Ef"] * ref["B"]))
                                    / params["m"]))
        eig = max(out[n] for n in EIGEN_FIELDS)
        out.update({n: eig for n in EIGEN_FIELDS})
        out["FG_model"] = float(np.nanmax(np.abs(ref["Ge"] * ref["Ee"] * ref["fme"])
                                          + np.abs(ref["Gf"] * ref["Ef"] * ref["fmf"])))
    return out


def mismatches(got: dict, ref: dict, params: dict, min_kept=0.95) -> list[str]:
    """Fields of ``got`` that differ from ``ref`` beyond the tolerances (on the masks)."""
    mask = masks(ref, params)
    n = ref["Ge"].size
    for group, keep in (("geometry", 1.0), ("muscle", min_kept), ("activation", min_kept),
                        ("eigen", min_kept), ("stable", min_kept / 2)):
        assert mask[group].sum() >= keep * n - 1, f"mask {group} keeps only {mask[group].sum()}/{n}"
    scale = scales(ref, params)
    groups = ([(f, "geometry") for f in GEOMETRY_FIELDS] + [(f, "muscle") for f in MUSCLE_FIELDS]
              + [(f, "activation") for f in ACTIVATION_FIELDS + FLAG_FIELDS]
              + [(f, "eigen") for f in EIGEN_FIELDS])
    bad = []
    for field, group in groups:
        m = mask[group]
        a, b = got[field][m], ref[field][m]
        if not np.array_equal(np.isnan(a), np.isnan(b)):
            bad.append(f"{field}: NaN at different samples")
            continue
        ok = np.isnan(b) | (np.abs(a - b) <= RTOL * np.abs(b) + ATOL_REL * scale[field])
        if not ok.all():
            i = int(np.argmax(~ok))
            bad.append(f"{field}: {int((~ok).sum())} samples differ, e.g. {a[i]!r} vs {b[i]!r}")
    m = mask["stable"]  # a2 = 0 exactly for co-activation at stiffness_margin = 0
    if not np.array_equal(got["stable"][m], ref["stable"][m]):
        bad.append("stable: flags differ")
    for name, values in (("kernel", got), ("reference", ref)):
        resid = np.abs(values["newton_residual"])
        if not (resid <= NEWTON_ATOL).all():
            bad.append(f"newton_residual of the {name}: {resid.max():.3g} m")
    return bad


def reference(X, V, FG, params):
    ref = hn.evaluate(X, V, FG, params)
    ref["_FG"] = np.asarray(FG, dtype=float)
    return ref


# --- the hand-written reference on its own ------------------------------------------------------

def test_reference_facts_of_model_section_9():
    p = dict(kneestab.Model().params)
    prep = hn.prepare(p)
    alpha = math.pi - math.radians(60.0)
    beta = hn.patella_angle(alpha, p, prep["beta_straight"] * alpha / math.pi, 8)
    assert math.degrees(beta) == pytest.approx(42.45, abs=0.01)
    assert p["r"] * math.sin(beta) == pytest.approx(0.0397, abs=5e-5)
    X = math.sqrt(p["lo"] ** 2 + p["lu"] ** 2 - 2 * p["lo"] * p["lu"] * math.cos(alpha))
    ref = hn.evaluate(np.array([X]), np.zeros(1), np.array([700.0]), prepared=prep)
    assert ref["Ge"][0] == pytest.approx(0.185, abs=5e-4)
    assert hn.knee_angle(prep["beta_straight"], p)[0] == pytest.approx(math.pi, abs=1e-15)
    h = prep["hill_e"]
    # the KneeExt table prints them rounded to 4-5 digits (b = 0.3520)
    assert (h["a"], h["b"], h["c"]) == pytest.approx((7920.6, 0.3520, 9124.8), rel=2e-4)
    # KneeExt: a, b, c = 5000, 0.1, 4186 <-> fiso, vmax, pmax = 36860, 0.7372, 1792.6
    a, b, c = 5000.0, 0.1, 4186.0
    fiso, vmax, pmax = c / b - a, c / a - b, (math.sqrt(c) - math.sqrt(a * b)) ** 2
    assert (fiso, vmax, pmax) == pytest.approx((36860.0, 0.7372, 1792.6), abs=0.05)
    back = hn.hill_constants(fiso, vmax, pmax, 1.5)
    assert (back["a"], back["b"], back["c"]) == pytest.approx((a, b, c), rel=1e-12)
    kneeext = {"lo": 0.52, "lu": 0.45, "ko": 0.52, "ku": 0.06, "r": 0.06}
    alpha = math.radians(130.0)
    beta = hn.patella_angle(alpha, kneeext, alpha / 2.2, 30)
    X = math.sqrt(0.52**2 + 0.45**2 - 2 * 0.52 * 0.45 * math.cos(alpha))
    assert 0.06 * math.sin(beta) * X / (0.52 * 0.45 * math.sin(alpha)) == pytest.approx(
        0.1965, abs=5e-4)


def test_reference_hill_continuity_and_paths():
    h = hn.hill_constants(18000.0, 0.8, 1825.0, 1.5)
    f, df = hn.force_velocity(np.array([0.0, -1e-300]), h)
    assert f[0] == pytest.approx(18000.0, rel=1e-13) and f[1] == pytest.approx(f[0], rel=1e-13)
    assert df[1] == pytest.approx(df[0], rel=1e-12) and df[0] < 0
    assert hn.force_velocity(np.array([-1e3]), h)[0][0] < 1.5 * 18000.0
    p = dict(kneestab.Model().params)
    beta = np.linspace(0.05, 1.2, 50)
    np.testing.assert_allclose(hn.extensor_path(beta, p), hn.extensor_path_cosine_rule(beta, p),
                               rtol=1e-14)


def _central(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


def test_reference_derivatives_by_finite_differences():
    """Ge = -dl_e/dX, Gf = dl_f/dX, dGe/dX, dGf/dX, S, B, a1, a2 against central differences."""
    p = dict(kneestab.Model().params)
    prep = hn.prepare(p)
    rng = np.random.default_rng(7)
    X = rng.uniform(0.3, 0.85, 400)
    V = rng.uniform(-1.0, 1.0, 400)
    FG = rng.uniform(100.0, 1500.0, 400)
    ref = hn.evaluate(X, V, FG, prepared=prep)
    mask = masks({**ref, "_FG": FG}, p)["muscle"]
    h = 1e-6

    def at(dx=0.0, dv=0.0):
        return hn.evaluate(X + dx, V + dv, FG, prepared=prep)

    plus, minus = at(h), at(-h)
    fd = {n: (plus[n] - minus[n]) / (2 * h) for n in ("lme", "lmf", "Ge", "Gf")}
    np.testing.assert_allclose(-fd["lme"], ref["Ge"], rtol=1e-7)
    np.testing.assert_allclose(fd["lmf"], ref["Gf"], rtol=1e-7)
    np.testing.assert_allclose(fd["Ge"], ref["dGe_dX"], rtol=1e-6)
    np.testing.assert_allclose(fd["Gf"], ref["dGf_dX"], rtol=1e-6)
    for field, fn in (("S", lambda r: r["Ge"] * r["fme"]), ("B", lambda r: r["Gf"] * r["fmf"])):
        fdx = (fn(plus) - fn(minus)) / (2 * h)
        scale = np.abs(ref[field]).max()
        np.testing.assert_allclose(fdx[mask], ref[field][mask], rtol=1e-5, atol=1e-7 * scale)
    # a1 = d rhs/dV, a2 = d rhs/dX with the activations held fixed (Eq. 11)
    Ee, Ef = ref["Ee"], ref["Ef"]

    def rhs(r):
        return (r["Ge"] * Ee * r["fme"] - r["Gf"] * Ef * r["fmf"]) / p["m"]

    a1 = (rhs(at(dv=h)) - rhs(at(dv=-h))) / (2 * h)
    a2 = (rhs(plus) - rhs(minus)) / (2 * h)
    ok = mask & np.isfinite(Ee)
    np.testing.assert_allclose(a1[ok], ref["a1"][ok], rtol=1e-6, atol=1e-8 * np.abs(ref["a1"][ok]).max())
    atol = 1e-6 * np.nanmax((np.abs(Ee * ref["S"]) + np.abs(Ef * ref["B"])) / p["m"])
    np.testing.assert_allclose(a2[ok], ref["a2"][ok], rtol=1e-5, atol=atol)


def test_reference_activations_and_eigenvalues():
    p = dict(kneestab.Model().params)
    for k in (0.0, 100.0):
        p["stiffness_margin"] = k
        _, X, V, FG = kneestab.knee_bend(samples=400)
        ref = hn.evaluate(X, V, FG, p)
        ok = ref["solvable"] == 1
        np.testing.assert_allclose(ref["FG_model"][ok], FG[ok], rtol=1e-12)
        co = (ref["Ef"] > 0) & ok
        assert co.sum() > 20
        terms = (np.abs(ref["Ee"] * ref["S"]) + np.abs(ref["Ef"] * ref["B"]))[co] / p["m"]
        np.testing.assert_allclose(ref["a2"][co], -k / p["m"], atol=1e-12 * terms.max())
        for i in np.flatnonzero(ok)[::7]:
            lam = np.linalg.eigvals([[0.0, 1.0], [ref["a2"][i], ref["a1"][i]]])
            mine = np.array([ref["eig1_re"][i] + 1j * ref["eig1_im"][i],
                             ref["eig2_re"][i] + 1j * ref["eig2_im"][i]])
            scale = np.abs(lam).max()
            assert np.sort_complex(mine) == pytest.approx(np.sort_complex(lam),
                                                          abs=1e-12 * scale)
            assert mine[0].real >= mine[1].real


def test_reference_eigenvalue_formula_for_both_signs_of_a1():
    rng = np.random.default_rng(17)
    a1 = rng.normal(0, 10, 500) * 10.0 ** rng.integers(-3, 3, 500)
    a2 = rng.normal(0, 100, 500) * 10.0 ** rng.integers(-6, 3, 500)
    eig = hn.eigenvalues(a1, a2)
    for i in range(a1.size):
        lam = np.linalg.eigvals([[0.0, 1.0], [a2[i], a1[i]]])
        lam = lam[np.argsort(-lam.real, kind="stable")]
        mine = np.array([eig["eig1_re"][i] + 1j * eig["eig1_im"][i],
                         eig["eig2_re"][i] + 1j * eig["eig2_im"][i]])
        assert mine[0].real >= mine[1].real
        assert np.sort_complex(mine) == pytest.approx(np.sort_complex(lam),
                                                      abs=1e-9 * np.abs(lam).max())
        # the root of smaller magnitude keeps full relative accuracy (product = -a2)
        if np.isreal(lam).all() and a2[i] != 0:
            assert mine.real.prod() == pytest.approx(-a2[i], rel=1e-13)


# --- kernel vs hand-written ------------------------------------------------------------------

def test_kernel_matches_reference_on_default_knee_bend(default_model):
    _, X, V, FG = kneestab.knee_bend(samples=400)
    params = dict(default_model.params)
    got, ref = kernel_fields(default_model, X, V, FG), reference(X, V, FG, params)
    assert mismatches(got, ref, params) == []
    assert set(np.unique(ref["case"])) == {1.0, 2.0, 3.0, 4.0}  # all of Table 1 is covered


@pytest.mark.parametrize("seed", [1, 2])
def test_kernel_matches_reference_at_random_states(default_model, seed):
    X, V, FG = random_states(default_model, seed)
    params = dict(default_model.params)
    got, ref = kernel_fields(default_model, X, V, FG), reference(X, V, FG, params)
    assert mismatches(got, ref, params) == []
    assert (ref["vme"] < 0).sum() > 500 and (ref["vme"] > 0).sum() > 500  # both Hill branches
    assert (ref["fle"] < 1).sum() > 100 and (ref["fle"] == 1).sum() > 100  # limb and plateau


@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_kernel_matches_reference_with_other_parameters(default_model, name):
    model = default_model.with_params(**PARAMETER_SETS[name])
    params = dict(model.params)
    assert all(params[k] == v for k, v in PARAMETER_SETS[name].items())
    X, V, FG = random_states(model, 11)
    got, ref = kernel_fields(model, X, V, FG), reference(X, V, FG, params)
    assert mismatches(got, ref, params) == []
    _, Xb, Vb, FGb = kneestab.knee_bend(samples=400, m=params["m"], g=params["g"])
    got, ref = kernel_fields(model, Xb, Vb, FGb), reference(Xb, Vb, FGb, params)
    assert mismatches(got, ref, params) == []


@pytest.mark.parametrize("change, field", [({"ku": 0.08 * (1 + 1e-7)}, "Ge"),
                                           ({"kuf": 0.04 * (1 + 1e-7)}, "Gf"),
                                           ({"fecc_e": 1.5 * (1 + 1e-7)}, "fHe"),
                                           ({"stiffness_margin": 100.001}, "Ef")])
def test_comparison_detects_small_parameter_changes(default_model, change, field):
    """The tolerances are tight enough to see a 1e-7 change in one parameter."""
    X, V, FG = random_states(default_model, 3, n=1000)
    params = dict(default_model.params)
    got = kernel_fields(default_model, X, V, FG)
    bad = mismatches(got, reference(X, V, FG, {**params, **change}), params)
    assert any(line.startswith(field + ":") for line in bad), bad


# --- plain C vs hand-written NumPy ----------------------------------------------------------

@pytest.mark.skipif(plain_c.compiler() is None, reason="no C compiler")
def test_plain_c_matches_numpy(default_model):
    lib = plain_c.PlainC()
    params = dict(default_model.with_params(**PARAMETER_SETS["geometry"]).params)
    for p in (dict(default_model.params), params):
        X, V, FG = random_states(kneestab.Model(**p), 5)
        _, Xb, Vb, FGb = kneestab.knee_bend(samples=400)
        X, V, FG = (np.concatenate(pair) for pair in ((X, Xb), (V, Vb), (FG, FGb)))
        ref = reference(X, V, FG, p)
        got = lib.evaluate(X, V, FG, p)
        assert set(got) == set(hn.OUTPUTS)
        assert mismatches(got, ref, p) == []
