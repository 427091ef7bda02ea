"""Check ``numba_kernel.NumbaKernel`` against ``plain_c.PlainC`` and the hand-written NumPy
version, and time all three.

Agreement on ``kneestab.knee_bend(samples=10_000)`` for every output: ``assert_allclose``
with rtol=1e-10, atol=1e-9 x the output's scale (its largest finite magnitude in the NumPy
reference, 1 if that is 0), NaN where the reference has NaN. Prints the largest deviation
of each contender relative to that scale, then ns/sample of each on 10^6 samples (best of
3, one core). Also out of the domain (random X in [-0.1, 1] m beyond the reachable range, V,
FG of either sign, NaN/inf inputs): numba vs plain C to the same tolerance, and the NaN pattern
against the NumPy version. Run: ``.venv/bin/python bench/check_numba.py``.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
sys.path.insert(1, str(BENCH.parent))

import numba  # noqa: E402
import plain_c  # noqa: E402
from numba_kernel import NumbaKernel  # noqa: E402

import kneestab  # noqa: E402
from tests.reference import handwritten_numpy as hn  # noqa: E402

RTOL, ATOL = 1e-10, 1e-9
N_CHECK, N_TIME, REPEATS = 10_000, 10**6, 3


def scale_of(a: np.ndarray) -> float:
    finite = np.abs(a[np.isfinite(a)])
    s = float(finite.max()) if finite.size else 0.0
    return s if s > 0 else 1.0


def deviation(got: np.ndarray, ref: np.ndarray, scale: float) -> float:
    """max |got - ref| / (scale + |ref|) over the samples where both are finite."""
    both = np.isfinite(got) & np.isfinite(ref)
    if not both.any():
        return 0.0
    return float(np.max(np.abs(got[both] - ref[both]) / (scale + np.abs(ref[both]))))


def check(contenders: dict, params: dict) -> None:
    prep = hn.prepare(params)
    _, X, V, FG = kneestab.knee_bend(samples=N_CHECK)
    ref = hn.evaluate(X, V, FG, prepared=prep)
    outs = {name: c.evaluate(X, V, FG, prepared=prep) for name, c in contenders.items()}
    pairs = [(f"{name} vs numpy", out, ref) for name, out in outs.items()]
    pairs.append(("numba vs plain C", outs["numba"], outs["plain C"]))
    print(f"agreement on knee_bend(samples={N_CHECK}), {len(hn.OUTPUTS)} outputs "
          f"(rtol={RTOL:g}, atol={ATOL:g} x scale, equal_nan):")
    for label, got, want in pairs:
        worst, worst_field, identical, nans = 0.0, "-", 0, 0
        for field in hn.OUTPUTS:
            g, w = np.asarray(got[field]), np.asarray(want[field])
            scale = scale_of(np.asarray(ref[field]))
            np.testing.assert_allclose(g, w, rtol=RTOL, atol=ATOL * scale, equal_nan=True,
                                       err_msg=f"{label}: {field}")
            d = deviation(g, w, scale)
            if d > worst:
                worst, worst_field = d, field
            identical += bool(np.array_equal(g, w, equal_nan=True))
            nans += int(np.isnan(w).sum())
        print(f"  {label:18s} ok; max |diff|/(scale + |ref|) = {worst:.2e} ({worst_field}); "
              f"{identical}/{len(hn.OUTPUTS)} outputs bit-identical; {nans} NaN entries")


def check_edges(contenders: dict, params: dict, n: int = 100_000) -> None:
    prep = hn.prepare(params)
    rng = np.random.default_rng(0)
    X = np.concatenate([rng.uniform(-0.1, 1.0, n), [0.0, np.nan, np.inf, 0.86, 1e-4, 0.7]])
    V = np.concatenate([rng.uniform(-20, 20, n), [0.0, 0.0, 0.0, 0.0, np.nan, 0.1]])
    FG = np.concatenate([rng.uniform(-3000, 3000, n), [1.0, 1.0, 1.0, 1.0, 1.0, np.nan]])
    ref = hn.evaluate(X, V, FG, prepared=prep)
    nb, pc = (contenders[k].evaluate(X, V, FG, prepared=prep) for k in ("numba", "plain C"))
    print(f"out of the domain ({X.size} samples, {int(np.isnan(ref['Ee']).sum())} with Ee NaN):")
    identical, differ = 0, []
    for field in hn.OUTPUTS:
        scale = scale_of(np.asarray(ref[field]))
        np.testing.assert_allclose(nb[field], pc[field], rtol=RTOL, atol=ATOL * scale,
                                   equal_nan=True, err_msg=f"numba vs plain C: {field}")
        identical += bool(np.array_equal(nb[field], pc[field], equal_nan=True))
        mismatch = int((np.isnan(nb[field]) != np.isnan(ref[field])).sum())
        if mismatch:
            differ.append(f"{field} ({mismatch})")
    print(f"  numba vs plain C   ok; {identical}/{len(hn.OUTPUTS)} outputs bit-identical")
    # plain_c.c's force_length lets a NaN length fall through to the descending limb (NaN);
    # handwritten_numpy's np.where chain gives 0 there. numba mirrors plain_c.c.
    allowed = {"fle", "flf"}
    bad = [d for d in differ if d.split()[0] not in allowed]
    assert not bad, f"NaN pattern differs from the NumPy version in {bad}"
    print("  NaN pattern = NumPy version's in every output"
          + (f" except {', '.join(differ)}: NaN length -> NaN (plain_c.c), 0 (NumPy)"
             if differ else ""))


def best_seconds(call, repeats: int = REPEATS) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    return best


def timing(contenders: dict, params: dict) -> None:
    prep = hn.prepare(params)
    _, X, V, FG = kneestab.knee_bend(samples=N_TIME)
    calls = {name: (lambda c=c: c.evaluate(X, V, FG, prepared=prep))
             for name, c in contenders.items()}
    calls["numpy"] = lambda: hn.evaluate(X, V, FG, prepared=prep)
    for call in calls.values():  # one untimed call each (page faults, caches)
        call()
    print(f"\nns/sample on {N_TIME:.0e} samples, best of {REPEATS}, one core:")
    times = {name: best_seconds(call) / N_TIME * 1e9 for name, call in calls.items()}
    for name, ns in times.items():
        print(f"  {name:8s} {ns:8.1f} ns/sample  ({ns / times['plain C']:.2f}x plain C)")


def main() -> None:
    t0 = time.perf_counter()
    nk = NumbaKernel()
    print(f"numba {numba.__version__} (NumPy {np.__version__}): compiled in "
          f"{time.perf_counter() - t0:.2f} s")
    contenders = {"numba": nk, "plain C": plain_c.PlainC()}
    params = dict(kneestab.Model().params)
    check(contenders, params)
    check_edges(contenders, params)
    timing(contenders, params)


if __name__ == "__main__":
    main()
