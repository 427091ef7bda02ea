"""``make bench``: speed and memory of kneestab's compiled kernels against the alternatives.

Contenders, all on the default knee bend (hinge knee, monoarticular flexor, minimal
activations), N = 10³, 10⁵, 10⁶ samples:

  (a) ``Model.evaluate``, compiled backend, default threads (both cores from 2x20000 samples)
  (a') the same for the moving-centre knee (knee="mcr") with flexor="mono" and "bi"
  (b) the same with ``KNEESTAB_THREADS=1``
  (c) ``Model.evaluate`` with CasADi's interpreter (a worker process, KNEESTAB_BACKEND=interpreter)
  (d) ``sympy.lambdify`` of the very same SymPy programs (NumPy, cse=True, same Newton)
  (e) the hand-written NumPy version (tests/reference/handwritten_numpy.py)
  (f) the hand-written plain scalar C loop (bench/plain_c.c, one core)
  (g) the same hand-written kernel in numba (bench/numba_kernel.py, one core), the contender
      an expert would write instead (skipped, with a note, if numba is not installed)

plus diagnostics: the kernel call alone, and the scalar CasADi kernel (the batch loop over the
per-sample function that the vector kernels replaced). The targets at 10⁶ are issue 15's.
A parameter sweep (``kneestab.studies.sweeps.force_length_sweep``, a 100 x 100 grid of the limb
widths of both muscles = 10⁴ parameter sets x 200 samples) is timed for hinge-mono and
mcr-bi, with ``Model.evaluate_many`` on the same table beside it, and the old route (one
``with_params`` + one ``evaluate`` per set) for comparison. Then the full ``kneestab compare``
and ``kneestab demo``, each once, in a subprocess.

Each time is the best of several repeats; contenders are interleaved (order rotated every
repeat) so that noise from other work on the machine hits all of them alike. Then: peak
memory of ``Model.evaluate`` at 10⁶ samples, the time of ``make derive``, of a cold compile,
of ``kneestab build`` on an empty cache, of a warm ``import kneestab`` + first ``evaluate``,
of one simulated cycle and its Floquet multipliers (compiled vs interpreted dynamics) and of
reading a trial (CSV, C3D). Prints Markdown and writes it atomically to bench/RESULTS.md.
"""
from __future__ import annotations

import datetime
import gc
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
REPO = BENCH.parent
sys.path.insert(0, str(BENCH))
sys.path.insert(1, str(REPO))  # derivations/ (the lambdify contender)

import explore_bench  # noqa: E402
import plain_c  # noqa: E402

import kneestab  # noqa: E402
from kneestab import kernels as ks_backend  # noqa: E402
from kneestab._files import atomic_write_text  # noqa: E402
from tests.reference import handwritten_numpy as hn  # noqa: E402

SIZES = [10**3, 10**5, 10**6]
REPEATS = {10**3: 5, 10**5: 5, 10**6: 5}
MIN_SECONDS = 0.05  # each timing repeats the call until it takes at least this long
PY = sys.executable

TARGETS = {  # issue targets at 10⁶ samples; "sweep": seconds for 10⁴ sets x 200 samples
    "lambdify": 4.0, "numpy": 4.0, "plain_c": 0.5, "plain_c_moonshot": 0.3, "numba": 1.0,
    "memory": 3.0, "warm": 0.5, "mcr": 2.0, "sweep": 0.5, "compare": 90.0, "demo": 120.0}
#: the MCR variants timed beside the hinge (contender name -> (knee, flexor))
MCR_VARIANTS = {"mcr_mono": ("mcr", "mono"), "mcr_bi": ("mcr", "bi")}
SWEEP_GRID = 100          # 100 x 100 force-length grid = 10⁴ parameter sets
SWEEP_SAMPLES = 200
SWEEP_VARIANTS = (("hinge", "mono"), ("mcr", "bi"))
SWEEP_REPEATS = 2
OLD_ROUTE_SETS = 1000


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def child_env(**changes) -> dict:
    """The environment for a subprocess: kneestab's variables cleared, then ``changes``."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("KNEESTAB_THREADS", "KNEESTAB_BACKEND")}
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.update(changes)
    return env


# --- contenders ------------------------------------------------------------------------------

class Threads:
    """Set KNEESTAB_THREADS for one call (``threads_for`` reads it on every call)."""

    def __init__(self, value):
        self.value = value

    def __enter__(self):
        self.old = os.environ.pop("KNEESTAB_THREADS", None)
        if self.value is not None:
            os.environ["KNEESTAB_THREADS"] = str(self.value)

    def __exit__(self, *exc):
        os.environ.pop("KNEESTAB_THREADS", None)
        if self.old is not None:
            os.environ["KNEESTAB_THREADS"] = self.old


INTERPRETER_WORKER = r"""
import gc, json, sys, time
import kneestab
model = kneestab.Model()
print(json.dumps({"backend": model.backend}), flush=True)
cache = {}
for line in sys.stdin:
    n, inner = map(int, line.split())
    if n not in cache:
        cache[n] = kneestab.knee_bend(samples=n)[1:]
    X, V, FG = cache[n]
    gc.collect()
    t0 = time.perf_counter()
    for _ in range(inner):
        model.evaluate(X, V, FG)
    print(json.dumps({"seconds": (time.perf_counter() - t0) / inner}), flush=True)
"""


class InterpreterWorker:
    """A process with KNEESTAB_BACKEND=interpreter that times ``evaluate`` on request."""

    def __init__(self):
        self.proc = subprocess.Popen([PY, "-c", INTERPRETER_WORKER], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True,
                                     env=child_env(KNEESTAB_BACKEND="interpreter"))
        hello = json.loads(self.proc.stdout.readline())
        if hello["backend"] != "interpreter":
            raise RuntimeError(f"worker runs the {hello['backend']} backend")

    def seconds(self, n: int, inner: int) -> float:
        self.proc.stdin.write(f"{n} {inner}\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())["seconds"]

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def numba_contender():
    """The numba kernel (compiled on construction), or None with a note if numba is absent."""
    try:
        import numba_kernel
        return numba_kernel.NumbaKernel()
    except ImportError as exc:
        log(f"numba contender skipped: {exc} (make bench installs the [bench] extra)")
        return None


def make_contenders(model, worker, pc, nb=None):
    """name -> (label, timer); timer(n, inner) returns seconds per call."""
    params = dict(model.params)
    prep = hn.prepare(params)
    from derivations.evaluate import lambdified
    from derivations.variant import Variant
    lam_prepare = lambdified(("hinge", "mono"), "prepare")
    lam_sample = lambdified(("hinge", "mono"), "sample")
    n_derived = len(Variant("hinge", "mono").derived_names)
    p_vec = [params[prm.name] for prm in Variant("hinge", "mono").parameters]
    derived = lam_prepare(params=p_vec)[:n_derived]
    data = {}

    def inputs(n):
        if n not in data:
            _, X, V, FG = kneestab.knee_bend(samples=n)
            data[n] = (X, V, FG, np.zeros(n))
        return data[n]

    def timed(call):
        def timer(n, inner):
            args = inputs(n)
            gc.collect()
            t0 = time.perf_counter()
            for _ in range(inner):
                call(*args)
            return (time.perf_counter() - t0) / inner
        return timer

    def evaluate(threads, m=model):
        def call(X, V, FG, _):
            with Threads(threads):
                return m.evaluate(X, V, FG)
        return call

    def lam(X, V, FG, zeros):
        return lam_sample(sample=[X, V, FG, zeros, zeros, zeros], params=p_vec, derived=derived)

    contenders = {
        "compiled": ("(a) Model.evaluate, compiled, default threads", timed(evaluate(None))),
        **{name: (f"(a') Model.evaluate, compiled, default threads, knee={knee}, "
                  f"flexor={flexor}", timed(evaluate(None, kneestab.Model(knee=knee,
                                                                           flexor=flexor))))
           for name, (knee, flexor) in MCR_VARIANTS.items()},
        "compiled1": ("(b) Model.evaluate, compiled, KNEESTAB_THREADS=1", timed(evaluate(1))),
        "interpreter": ("(c) Model.evaluate, CasADi interpreter", worker.seconds),
        "lambdify": ("(d) sympy lambdify (NumPy, cse=True)", timed(lam)),
        "numpy": ("(e) hand-written NumPy", timed(lambda X, V, FG, _: hn.evaluate(
            X, V, FG, prepared=prep))),
        "plain_c": ("(f) plain C loop, one core", timed(lambda X, V, FG, _: pc.evaluate(
            X, V, FG, prepared=prep))),
    }
    if nb is not None:
        contenders["numba"] = ("(g) numba, the same hand-written kernel, one core",
                               timed(lambda X, V, FG, _: nb.evaluate(X, V, FG, prepared=prep)))
    for name, threads, vector, label in (
            ("kernel", None, True, "compiled vector kernel alone, default threads"),
            ("kernel1", 1, True, "compiled vector kernel alone, 1 thread"),
            ("scalar1", 1, False, "scalar CasADi kernel in the C batch loop (what the vector "
             "kernel replaced), 1 thread")):
        kernel = kernel_only(model, threads, vector)
        if kernel is not None:
            contenders[name] = (f"(diag.) {label} (no API checks, no Result)", timed(kernel))
    # every contender computes the same numbers (the tests check this in detail)
    X, V, FG, zeros = inputs(1000)
    ref = model.evaluate(X, V, FG)
    outs = {"lambdify": dict(zip(lam_sample.program.output_names, lam(X, V, FG, zeros))),
            "numpy": hn.evaluate(X, V, FG, prepared=prep),
            "plain_c": pc.evaluate(X, V, FG, prepared=prep)}
    if nb is not None:
        outs["numba"] = nb.evaluate(X, V, FG, prepared=prep)
    for who, out in outs.items():
        for field in ("Ge", "S", "B", "Ee", "Ef", "a2"):
            if not np.allclose(out[field], getattr(ref, field), rtol=1e-8, atol=1e-6,
                               equal_nan=True):
                raise RuntimeError(f"{who} disagrees with Model.evaluate in {field}")
    return contenders


def kernel_only(model, threads, vector=True):
    """The backend call of ``Model.evaluate`` without its input/output checks and Result
    (diagnostic; skipped if the backend's interface changes). ``threads`` None: as
    ``Model.evaluate`` chooses; ``vector`` False: the scalar per-sample kernel."""
    try:
        meta = model.metadata["sample"]
        fixed = [model.parameter_vector, model.derived_values]
        run = ks_backend.backend_for(model.variant).run

        def call(X, V, FG, zeros):
            zero = np.zeros(1)
            with Threads(threads):
                n_threads = ks_backend.threads_for(X.size)
            return run(meta["function"], [X, V, FG, zero, zero, zero], X.size, fixed,
                       meta["n_out"], n_threads, vector=vector)
        call(*[np.full(3, 0.7), np.zeros(3), np.full(3, 700.0), np.zeros(3)])
        return call
    except Exception as exc:  # noqa: BLE001 - a diagnostic only
        log(f"kernel-only diagnostic skipped: {exc}")
        return None


def run_speed(contenders) -> dict:
    """best seconds per call: {name: {n: seconds}}, interleaved and rotated per repeat."""
    best = {name: {} for name in contenders}
    names = list(contenders)
    for n in SIZES:
        inner = {}
        for name in names:  # warm up, then choose the inner repeat count
            timer = contenders[name][1]
            timer(n, 1)
            once = timer(n, 1)
            inner[name] = max(1, math.ceil(MIN_SECONDS / max(once, 1e-9)))
            best[name][n] = once
        for rep in range(REPEATS[n]):
            order = names[rep % len(names):] + names[:rep % len(names)]
            for name in order:
                best[name][n] = min(best[name][n], contenders[name][1](n, inner[name]))
        log(f"N={n:>7}: " + ", ".join(f"{k} {best[k][n] / n * 1e9:.0f}" for k in names)
            + " ns/sample")
    return best


# --- parameter sweeps ------------------------------------------------------------------------

def run_sweeps() -> dict:
    """10⁴ parameter sets x 200 samples per variant: a SWEEP_GRID x SWEEP_GRID grid of the
    ascending/descending limb widths of both muscles (factors 0.5..1.8, every set possible).
    Best of SWEEP_REPEATS of: the sweep, ``Model.evaluate_many`` on its table with every
    output and with the three the sweep keeps; and the old route, one ``with_params`` + one
    ``evaluate`` per set, on the first OLD_ROUTE_SETS sets (scaled to all)."""
    from kneestab.studies import sweeps
    _, X, V, FG = kneestab.knee_bend(samples=SWEEP_SAMPLES)
    factors = np.linspace(0.5, 1.8, SWEEP_GRID)
    out = {}
    for knee, flexor in SWEEP_VARIANTS:
        model = kneestab.Model(knee=knee, flexor=flexor)
        sweeps.force_length_sweep(model, X, V, FG, factors[:10], muscle="both")  # warm-up
        res = sweeps.force_length_sweep(model, X, V, FG, factors, muscle="both")
        names = list(res.params[0])
        table = {n: np.array([s[n] for s in res.params]) for n in names}
        calls = {   # default arguments bind this variant's model and table
            "sweep": lambda m=model: sweeps.force_length_sweep(m, X, V, FG, factors,
                                                               muscle="both"),
            "many_all": lambda m=model, t=table: m.evaluate_many(t, X, V, FG),
            "many_sweep": lambda m=model, t=table: m.evaluate_many(t, X, V, FG,
                                                                     outputs=sweeps.OUTPUTS),
        }
        best = dict.fromkeys(calls, math.inf)
        for _ in range(SWEEP_REPEATS):
            for name, call in calls.items():
                gc.collect()
                t0 = time.perf_counter()
                call()
                best[name] = min(best[name], time.perf_counter() - t0)
        gc.collect()
        t0 = time.perf_counter()
        for changes in res.params[:OLD_ROUTE_SETS]:
            model.with_params(**changes).evaluate(X, V, FG)
        old = (time.perf_counter() - t0) / OLD_ROUTE_SETS * res.size
        frac = res.fraction_stable_and_feasible
        out[f"{knee}_{flexor}"] = {
            "knee": knee, "flexor": flexor, "sets": res.size, "samples": res.samples,
            **best, "old_route": old,
            "impossible": int((~res.ok).sum()),
            "whole_cycle": int(res.whole_cycle_stable_and_feasible.sum()),
            "fraction_range": (float(np.nanmin(frac)), float(np.nanmax(frac)))}
        log(f"sweep {knee}-{flexor}: {res.size} sets x {res.samples} samples: sweep "
            f"{best['sweep']:.2f} s, evaluate_many {best['many_all']:.2f} s (all outputs), "
            f"{best['many_sweep']:.2f} s (3); old route {old:.2f} s")
    return out


# --- compare and demo ------------------------------------------------------------------------

def run_compare_and_demo() -> dict:
    """Wall time of the full ``kneestab compare`` and of ``kneestab demo`` (each once, in a
    subprocess, into a temporary folder)."""
    out = {}
    for name, args in (("compare", ["compare"]), ("demo", ["demo"])):
        with tempfile.TemporaryDirectory(prefix=f"kneestab-{name}-") as tmp:
            t0 = time.perf_counter()
            done = subprocess.run([PY, "-m", "kneestab", *args, "--out", str(Path(tmp, name))],
                                  capture_output=True, text=True, env=child_env(), timeout=3600)
            out[name] = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"kneestab {name} failed:\n" + done.stderr[-3000:])
        log(f"kneestab {name}: {out[name]:.0f} s")
    return out


# --- memory ---------------------------------------------------------------------------------

MEMORY_SCRIPT = r"""
import gc, json, sys, tracemalloc
import kneestab
sys.path.insert(0, sys.argv[2])
from tests.reference import handwritten_numpy as hn

def status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key):
                return int(line.split()[1]) * 1024

def reset_peak():
    with open("/proc/self/clear_refs", "w") as fh:  # resets VmHWM to the current RSS
        fh.write("5")

n = int(sys.argv[1])
model = kneestab.Model()
_, X, V, FG = kneestab.knee_bend(samples=n)
model.evaluate(X[:1000], V[:1000], FG[:1000])  # load the library, warm up
out = {"threads": kneestab.kernels.threads_for(n), "n_out": model.metadata["sample"]["n_out"]}
gc.collect()
rss0 = status("VmRSS:")
reset_peak()
res = model.evaluate(X, V, FG)
out["rss_peak"] = status("VmHWM:") - rss0
out["rss_retained"] = status("VmRSS:") - rss0
out["n_fields"] = len(res.names)
del res
gc.collect()
tracemalloc.start()
res = model.evaluate(X, V, FG)
out["traced_retained"], out["traced_peak"] = tracemalloc.get_traced_memory()
tracemalloc.stop()
del res
gc.collect()
prep = hn.prepare(dict(model.params))
tracemalloc.start()
ref = hn.evaluate(X, V, FG, prepared=prep)
out["numpy_traced_peak"] = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
print(json.dumps(out))
"""


def run_memory(n=10**6) -> dict:
    done = subprocess.run([PY, "-c", MEMORY_SCRIPT, str(n), str(REPO)], capture_output=True,
                          text=True, env=child_env(), timeout=600)
    if done.returncode != 0:
        raise RuntimeError("memory measurement failed:\n" + done.stderr[-3000:])
    out = json.loads(done.stdout)
    out["output_bytes"] = out["n_out"] * 8 * n  # float64 kernel outputs of length N
    return out


# --- derive, compile, start-up ----------------------------------------------------------------

def run_derive() -> float:
    with tempfile.TemporaryDirectory(prefix="kneestab-derive-") as tmp:
        t0 = time.perf_counter()
        done = subprocess.run([PY, "-m", "derivations", tmp], cwd=REPO, capture_output=True,
                              text=True, env=child_env(PYTHONHASHSEED="0"), timeout=1200)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError("python -m derivations failed:\n" + done.stderr[-3000:])
        # one C file per variant (hinge_mono.c, mcr_bi.c, ...) and the manifest
        if not (Path(tmp, "manifest.json").exists() and list(Path(tmp).glob("*.c"))):
            raise RuntimeError("python -m derivations wrote no manifest.json and C kernels")
    return wall


COLD_SCRIPT = r"""
import json, time
t0 = time.perf_counter()
import kneestab
t1 = time.perf_counter()
model = kneestab.Model()
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "model": t2 - t1, "backend": model.backend}))
"""

WARM_SCRIPT = r"""
import json, time
t0 = time.perf_counter()
import kneestab
t1 = time.perf_counter()
_, X, V, FG = kneestab.knee_bend(samples=400)
res = kneestab.Model().evaluate(X, V, FG)
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "total": t2 - t0, "backend": kneestab.Model().backend}))
"""


def _timed_script(script: str, env: dict) -> tuple[float, dict]:
    t0 = time.perf_counter()
    done = subprocess.run([PY, "-c", script], capture_output=True, text=True, env=env,
                          timeout=900)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError("subprocess failed:\n" + done.stderr[-3000:])
    return wall, json.loads(done.stdout.strip().splitlines()[-1])


def run_cold_compile() -> dict:
    with tempfile.TemporaryDirectory(prefix="kneestab-cache-") as cache:
        wall, inner = _timed_script(COLD_SCRIPT, child_env(KNEESTAB_CACHE=cache))
        libs = list(Path(cache).glob("kneestab-*"))
    if inner["backend"] != "compiled" or not libs:
        raise RuntimeError(f"cold compile did not build a library ({inner})")
    return {"wall": wall, **inner}


def run_warm_start(repeats=5) -> dict:
    best = None
    for _ in range(repeats):
        wall, inner = _timed_script(WARM_SCRIPT, child_env())
        if inner["backend"] != "compiled":
            raise RuntimeError(f"warm start ran the {inner['backend']} backend")
        best = {"wall": wall, **inner} if best is None else {
            "wall": min(best["wall"], wall), "import": min(best["import"], inner["import"]),
            "total": min(best["total"], inner["total"])}
    return best


def run_full_build() -> dict:
    """``python -m kneestab build`` on an empty cache: every variant's kernels and dynamics."""
    with tempfile.TemporaryDirectory(prefix="kneestab-cache-") as cache:
        t0 = time.perf_counter()
        done = subprocess.run([PY, "-m", "kneestab", "build"], capture_output=True, text=True,
                              env=child_env(KNEESTAB_CACHE=cache), timeout=1800)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError("kneestab build failed:\n" + done.stderr[-3000:])
        libs = len(list(Path(cache).glob("kneestab-*.so")))
    return {"wall": wall, "libraries": libs}


TRIALS_SCRIPT = r"""
import json, time
from pathlib import Path
from kneestab import demo
from kneestab.data import read_trial
from kneestab.data.c3d_file import _probe_c3d
data = Path(demo.data_dir())
out = {}
for name, call in (("csv", lambda: read_trial(data / "bends.csv")),
                   ("c3d", lambda: read_trial(data / "bends.c3d")),
                   ("probe", lambda: _probe_c3d(data / "bends.c3d"))):
    call()
    best = 1e9
    for _ in range(5):
        t0 = time.perf_counter(); call(); best = min(best, time.perf_counter() - t0)
    out[name] = best
print(json.dumps(out))
"""


def run_trials() -> dict:
    """Reading the demo knee-bend trial: CSV, C3D (which first parses the file in a child
    process, so that a corrupt file cannot crash the caller), and that child alone."""
    _, inner = _timed_script(TRIALS_SCRIPT, child_env())
    return inner


# --- simulation ----------------------------------------------------------------------------

SIMULATION_SCRIPT = r"""
import json, time
import numpy as np
import kneestab
from kneestab.core import extensor_for_flexor
from kneestab.dynamics import cycle_floquet, simulate
out = {}
for knee, flexor in (("hinge", "mono"), ("mcr", "bi")):
    m = kneestab.Model(knee, flexor)
    t, X, V, FG = kneestab.knee_bend(400)
    res = m.evaluate(X, V, FG, t=t)
    Ef = np.full_like(X, 0.05)
    Ee = extensor_for_flexor(res).extensor(Ef)               # Eq. 1 reproduces FG
    T = t[-1] + t[1]
    simulate(m, t, Ee, Ef, (X[0], V[0]), T)                   # warm-up (loads the library)
    best = {"simulate": 1e9, "floquet": 1e9}
    for _ in range(5):
        t0 = time.perf_counter(); simulate(m, t, Ee, Ef, (X[0], V[0]), T)
        t1 = time.perf_counter(); cycle_floquet(m, t, Ee, Ef, (X[0], V[0]))
        t2 = time.perf_counter()
        best = {"simulate": min(best["simulate"], t1 - t0),
                "floquet": min(best["floquet"], t2 - t1)}
    out[f"{knee}_{flexor}"] = {**best, "backend": m.backend}
print(json.dumps(out))
"""


def run_simulation(rounds: int = 2) -> dict:
    """One cycle of the default knee bend: ``simulate`` and ``cycle_floquet`` with the
    compiled dynamics and with the interpreter (.casadi form), in subprocesses, interleaved;
    best over the rounds of each script's best of 5."""
    best: dict = {}
    for _ in range(rounds):
        for choice in ("compiled", "interpreter"):
            _, inner = _timed_script(SIMULATION_SCRIPT, child_env(KNEESTAB_BACKEND=choice))
            for variant, times in inner.items():
                if times["backend"] != choice:
                    raise RuntimeError(f"{variant} ran {times['backend']}, not {choice}")
                mine = best.setdefault((variant, choice), times)
                for key in ("simulate", "floquet"):
                    mine[key] = min(mine[key], times[key])
    for (variant, choice), times in sorted(best.items()):
        log(f"simulation {variant} {choice}: simulate {times['simulate'] * 1e3:.1f} ms, "
            f"cycle_floquet {times['floquet'] * 1e3:.1f} ms")
    return best


# --- report --------------------------------------------------------------------------------

def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def tool_versions() -> str:
    import casadi
    cc = plain_c.compiler()
    try:
        gcc = subprocess.run(cc + ["--version"], capture_output=True, text=True).stdout.split(
            "\n")[0] if cc else "none"
    except OSError:
        gcc = "unknown"
    return (f"Python {platform.python_version()}, NumPy {np.__version__}, CasADi "
            f"{casadi.__version__}, {gcc}")


def git_commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                             capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=REPO, capture_output=True,
                               text=True).stdout.strip()
        return rev + (" + uncommitted changes" if dirty else "") if rev else "unknown"
    except OSError:
        return "unknown"


def _sci(n: int) -> str:
    return f"10^{int(round(math.log10(n)))}"


def _met(value: float, target: float, below: bool = True) -> str:
    """"**met**" if value is below (or, ``below`` False, at least) the target, else how far
    it misses, as a factor of the target."""
    if value <= target if below else value >= target:
        return "**met**"
    return f"**not met**: {value / target if below else target / value:.2f}x off"


def report(contenders, best, memory, derive, cold, warm, sweep, simulation, build, trial_io,
           runs, elapsed) -> str:
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    threads = {n: ks_backend.threads_for(n) for n in SIZES}
    lines = [
        "# kneestab benchmark (`make bench`)", "",
        f"- Date: {now}; commit {git_commit()}",
        f"- Machine: {os.cpu_count()} cores, {cpu_model()}, {platform.platform()}",
        f"- Tools: {tool_versions()}",
        "- **Numbers are from one run on a shared, noisy machine**: each entry is the best of "
        + ", ".join(f"{REPEATS[n]} (N = {_sci(n)})" for n in SIZES) + " repeats after a "
        "warm-up call, contenders interleaved with the order rotated per repeat; small N repeat "
        "the call "
        f"until a timing lasts {MIN_SECONDS} s. Expect +-20 % between runs.",
        "- Workload: the default knee bend (`kneestab.knee_bend(samples=N)`), hinge knee, "
        f"monoarticular flexor, minimal activations, all {memory['n_out']} kernel outputs; "
        "rows (a') the same "
        "call for the moving-centre knee (`knee=\"mcr\"`). Parameter-only work "
        "(Model construction, `prepare`) is excluded for every contender. The compiled kernels "
        f"run in vectors of {ks_backend.backend_for('hinge_mono').vector_width} samples "
        "(generated/<variant>_vector.c, glibc's libmvec for the elementary functions).",
        "- Default threads used by (a): " + ", ".join(f"N = {_sci(n)}: {threads[n]}"
                                                      for n in SIZES)
        + f" (one thread per {ks_backend.SAMPLES_PER_THREAD} samples, at most the core count). "
        "The interpreter maps over all cores ('thread' map); (d)-(g) use one core.",
        "", "## Throughput", "",
        "| contender | " + " | ".join(f"N = {_sci(n)}: ns/sample | samples/s" for n in SIZES)
        + " |",
        "|---|" + "---:|---:|" * len(SIZES),
    ]
    for name, (label, _) in contenders.items():
        cells = []
        for n in SIZES:
            per = best[name][n] / n
            cells += [f"{per * 1e9:,.0f}", f"{1 / per:,.3g}"]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    def ratio(a, b, n):
        return best[a][n] / best[b][n]

    big = 10**6

    def row(a, b, text, target="", met=None, note=""):
        cells = " | ".join(f"{ratio(a, b, n):.2f}x" for n in SIZES)
        verdict = "" if met is None else _met(ratio(a, b, big), *met)
        return f"| {text} | {cells} | {target} | {verdict}{note} |"

    moonshot = ratio("compiled1", "plain_c", big) <= TARGETS["plain_c_moonshot"]
    lines += [
        "", "## Ratios (same run)", "",
        "| ratio | " + " | ".join(f"N = {_sci(n)}" for n in SIZES) + " | target at 10^6 | |",
        "|---|" + "---:|" * len(SIZES) + "---|---|",
        row("compiled1", "plain_c", "compiled 1 thread time / plain C loop time (per core)",
            f"<= {TARGETS['plain_c']:g}x (moonshot {TARGETS['plain_c_moonshot']:g}x)",
            (TARGETS["plain_c"],), " (the moonshot too)" if moonshot else ""),
        row("numpy", "compiled", "hand-written NumPy time / compiled (default threads) time",
            f">= {TARGETS['numpy']:g}x faster", (TARGETS["numpy"], False)),
        row("lambdify", "compiled", "lambdify time / compiled (default threads) time",
            f">= {TARGETS['lambdify']:g}x faster", (TARGETS["lambdify"], False)),
    ]
    if "numba" in best:
        lines.append(row("compiled1", "numba", "compiled 1 thread time / numba time (per core)",
                         f"< {TARGETS['numba']:g}x (beat numba)", (TARGETS["numba"],)))
    lines.append(row("compiled1", "compiled",
                     "compiled 1 thread time / compiled default threads time",
                     "(thread speed-up)"))
    for name, (knee, flexor) in MCR_VARIANTS.items():
        if name in best:
            lines.append(row(name, "compiled", f"knee={knee}, flexor={flexor} time / hinge-mono "
                             "time (both default threads)", f"<= {TARGETS['mcr']:g}x slower",
                             (TARGETS["mcr"],)))
    for a, b, text in (("scalar1", "kernel1", "scalar CasADi kernel / vector kernel (1 thread)"),
                       ("kernel1", "plain_c", "vector kernel alone 1 thread / plain C loop"),
                       ("numpy", "kernel", "hand-written NumPy / kernel alone (default threads)"),
                       ("scalar1", "plain_c", "scalar CasADi kernel 1 thread / plain C loop")):
        if a in best and b in best:
            lines.append(row(a, b, f"(diag.) {text}"))
    out_mb = memory["output_bytes"] / 1e6
    peak_ratio = memory["rss_peak"] / memory["output_bytes"]
    lines += [
        "", f"## Peak memory, `Model.evaluate` at N = 10^6 ({memory['threads']} threads)", "",
        f"Output arrays: {memory['n_out']} float64 kernel outputs x 10^6 = {out_mb:.0f} MB "
        f"(the Result keeps them as {memory['n_fields']} fields plus an (N, 2) complex "
        "eigenvalue array; case and the flags become int64/bool copies).", "",
        "| measure | MB | x output arrays | |", "|---|---:|---:|---|",
        f"| peak RSS increase during the call (VmHWM - VmRSS before) | "
        f"{memory['rss_peak'] / 1e6:.0f} | {peak_ratio:.2f} | target <= "
        f"{TARGETS['memory']:g}x: {_met(peak_ratio, TARGETS['memory'])} |",
        f"| RSS still held by the returned Result | {memory['rss_retained'] / 1e6:.0f} | "
        f"{memory['rss_retained'] / memory['output_bytes']:.2f} | |",
        f"| tracemalloc peak (NumPy buffers) | {memory['traced_peak'] / 1e6:.0f} | "
        f"{memory['traced_peak'] / memory['output_bytes']:.2f} | |",
        f"| for comparison: hand-written NumPy, tracemalloc peak | "
        f"{memory['numpy_traced_peak'] / 1e6:.0f} | "
        f"{memory['numpy_traced_peak'] / memory['output_bytes']:.2f} | |",
        "", f"## Parameter sweep: {SWEEP_GRID ** 2:,} parameter sets x {SWEEP_SAMPLES} "
        "samples", "",
        "`kneestab.studies.sweeps.force_length_sweep(model, X, V, FG, np.linspace(0.5, 1.8, "
        f"{SWEEP_GRID}), muscle=\"both\")`: a {SWEEP_GRID} x {SWEEP_GRID} grid of the ascending "
        "and descending limb widths of both muscles on the default knee bend, minimal "
        "activations, the per-set fractions. The sweep calls `Model.evaluate_many` once "
        "(prepare over all sets, the vector kernel over all sets and samples, both cores), "
        "keeping the 3 outputs it needs; `evaluate_many` on the same table with all 39 outputs "
        f"(624 MB) beside it. Best of {SWEEP_REPEATS}. The old route, one `with_params` + one "
        f"`evaluate` per set, timed on {OLD_ROUTE_SETS} sets and scaled.", "",
        "| variant | sets | sweep (s) | sets/s | `evaluate_many`, 3 outputs (s) | "
        "`evaluate_many`, all outputs (s) | old route (s) | speed-up | whole-cycle stable & "
        f"feasible sets | fraction stable & feasible (min..max) | target: < "
        f"{TARGETS['sweep']:g} s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for sw in sweep.values():
        lines.append(
            f"| knee={sw['knee']}, flexor={sw['flexor']} | {sw['sets']:,} | {sw['sweep']:.2f} | "
            f"{sw['sets'] / sw['sweep']:,.0f} | {sw['many_sweep']:.2f} | {sw['many_all']:.2f} | "
            f"{sw['old_route']:.2f} | {sw['old_route'] / sw['sweep']:.1f}x | "
            f"{sw['whole_cycle']} | "
            f"{sw['fraction_range'][0]:.2f}..{sw['fraction_range'][1]:.2f} | "
            f"{_met(sw['sweep'], TARGETS['sweep'])} |")
    lines += [
        "", "## Derivation, compilation, start-up", "",
        "| step | whole subprocess (s) | in-process (s) | |", "|---|---:|---:|---|",
        f"| `make derive` equivalent (`python -m derivations <tmp>`, PYTHONHASHSEED=0) | "
        f"{derive:.2f} | | |",
        f"| cold compile: fresh KNEESTAB_CACHE, `import kneestab; kneestab.Model()` | "
        f"{cold['wall']:.2f} | {cold['import'] + cold['model']:.2f} (import {cold['import']:.2f}, "
        f"Model() incl. compile {cold['model']:.2f}) | |",
        f"| `kneestab build` on an empty cache ({build['libraries']} libraries: the kernels "
        f"and the Eq. 10 dynamics of all six variants) | {build['wall']:.1f} | | |",
        f"| warm: `import kneestab` + first `evaluate` of 400 samples (best of 5) | "
        f"{warm['wall']:.3f} | {warm['total']:.3f} (import {warm['import']:.3f}) | target "
        f"< {TARGETS['warm']:g} s: {_met(warm['total'], TARGETS['warm'])} in-process, "
        f"{_met(warm['wall'], TARGETS['warm'])} incl. interpreter start-up |",
        "", "## Simulation of one cycle (400 activation samples, CVODES, tolerances 1e-10)", "",
        "`simulate` (400 output states) and `cycle_floquet` (with forward sensitivities) on the "
        "default knee bend with Ef = 0.05 and Ee from Eq. 1; the right-hand side is the compiled "
        "`<variant>_dynamics` library (`casadi.external`) or, with "
        "KNEESTAB_BACKEND=interpreter, its `.casadi` form. Best of 5 in each of 2 interleaved "
        "subprocess rounds.", "",
        "| variant | simulate, compiled (ms) | interpreter (ms) | ratio | cycle_floquet, "
        "compiled (ms) | interpreter (ms) | ratio |", "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for variant in sorted({v for v, _ in simulation}):
        c, i = simulation[(variant, "compiled")], simulation[(variant, "interpreter")]
        lines.append(f"| {variant} | {c['simulate'] * 1e3:.1f} | {i['simulate'] * 1e3:.1f} | "
                     f"{i['simulate'] / c['simulate']:.1f}x | {c['floquet'] * 1e3:.1f} | "
                     f"{i['floquet'] * 1e3:.1f} | {i['floquet'] / c['floquet']:.1f}x |")
    lines += [
        "", "## Reading a trial", "",
        "The demo subject's knee-bend trial (`kneestab/demo_data/bends.*`, "
        "`kneestab.data.read_trial`, best of 5). A C3D file is first parsed by ezc3d in a child "
        "process, so that a corrupt file that would crash ezc3d raises TrialError instead; "
        "the last row is that child alone.", "",
        "| read | ms |", "|---|---:|",
        f"| CSV | {trial_io['csv'] * 1e3:.1f} |",
        f"| C3D, including the child-process parse | {trial_io['c3d'] * 1e3:.1f} |",
        f"| of which the child-process parse | {trial_io['probe'] * 1e3:.1f} |",
        "", "## The comparison and the demo", "",
        "The full `kneestab compare` (all variants, Floquet multipliers, perturbations, the "
        "Floquet optima) and `make demo`'s `kneestab demo` (fit, analyze, compare on the "
        "synthetic subject), each once in a subprocess on this machine.", "",
        "| command | wall time (s) | target | |", "|---|---:|---|---|",
        f"| `kneestab compare --out <tmp>` | {runs['compare']:.0f} | < {TARGETS['compare']:g} s "
        f"| {_met(runs['compare'], TARGETS['compare'])} |",
        f"| `kneestab demo --out <tmp>` | {runs['demo']:.0f} | < {TARGETS['demo']:g} s | "
        f"{_met(runs['demo'], TARGETS['demo'])} |",
        "", f"Benchmark wall time: {elapsed:.0f} s.", "",
    ]
    return "\n".join(lines)


def main() -> int:
    t_start = time.perf_counter()
    model = kneestab.Model(knee="hinge", flexor="mono")
    if model.backend != "compiled":
        raise SystemExit(f"the compiled backend is not in use ({model.backend}); unset "
                         "KNEESTAB_BACKEND and make sure a C compiler is available")
    for knee, flexor in MCR_VARIANTS.values():
        backend = kneestab.Model(knee=knee, flexor=flexor).backend
        if backend != "compiled":
            raise SystemExit(f"knee={knee}, flexor={flexor} runs the {backend} backend")
    if plain_c.compiler() is None:
        raise SystemExit("no C compiler for the plain C contender")
    log("building contenders (lambdify of the SymPy programs takes a few seconds) ...")
    pc = plain_c.PlainC()
    nb = numba_contender()
    worker = InterpreterWorker()
    try:
        contenders = make_contenders(model, worker, pc, nb)
        log("timing ...")
        best = run_speed(contenders)
    finally:
        worker.close()
    log("parameter sweeps (10^4 sets x 200 samples) ...")
    sweep = run_sweeps()
    log("peak memory at 10^6 ...")
    memory = run_memory()
    log("make derive equivalent ...")
    derive = run_derive()
    log("cold compile ...")
    cold = run_cold_compile()
    log("warm import + first evaluate ...")
    warm = run_warm_start()
    log("simulation of one cycle, compiled vs interpreted dynamics ...")
    simulation = run_simulation()
    log("kneestab build on an empty cache ...")
    build = run_full_build()
    log("reading a trial (CSV, C3D) ...")
    trial_io = run_trials()
    log("parameter-space study on 1 and 2 Dask workers ...")
    study = explore_bench.run_explore()
    log("kneestab compare and kneestab demo ...")
    runs = run_compare_and_demo()
    text = report(contenders, best, memory, derive, cold, warm, sweep, simulation, build,
                  trial_io, runs, time.perf_counter() - t_start)
    text += "\n" + explore_bench.section(study)
    print(text)
    atomic_write_text(BENCH / "RESULTS.md", text)
    log(f"wrote {BENCH / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
