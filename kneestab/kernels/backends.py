"""Running the generated kernels: compiled C (default) or CasADi's interpreter (fallback).

``Kernels.for_variant`` compiles a variant on its first use (``kneestab.kernels.cache``) and
drives it through ctypes: the sample and kinematics kernels in their vector form (``ks_blocks``,
each instruction on a vector of samples), prepare by the scalar batch loop (``ks_batch``); if no compiler is found or compiling fails, the
``.casadi`` files are run by CasADi's interpreter, with one warning.
``KNEESTAB_BACKEND=compiled|interpreter`` forces one (``kneestab.config``).
"""
from __future__ import annotations

import ctypes
import functools
import os
import threading
import warnings
from pathlib import Path

import numpy as np

from kneestab import config
from kneestab._progress import logger
from kneestab.errors import BackendWarning, KernelError
from kneestab.kernels.artefacts import Artefacts, artefacts
from kneestab.kernels.cache import build_library

#: below this many samples per thread, extra threads cost more than they save
SAMPLES_PER_THREAD = 20_000


def _pointers(arrays: list[np.ndarray], ctype=ctypes.c_void_p):
    return (ctype * max(len(arrays), 1))(*[a.ctypes.data for a in arrays])


def _longs(values) -> ctypes.Array:
    values = list(values)
    return (ctypes.c_longlong * max(len(values), 1))(*values)


def _per_set(run, function, fields, per_set, n_sets, fixed, n_out, threads):
    """``run_sets`` by one ``run`` per set (the interpreter; a kernel without vector form)."""
    result, bad = np.empty((n_out, per_set * n_sets)), 0
    for s in range(n_sets):
        part = slice(s * per_set, (s + 1) * per_set)
        own = [x if np.size(x) in (1, per_set) else np.ravel(x)[part] for x in fields]
        constants = [x[s] if np.ndim(x) == 2 else x for x in fixed]
        result[:, part], count = run(function, own, per_set, constants, n_out, threads)
        bad += count
    return result, bad


class CompiledBackend:
    """One variant's kernels driven by the C batch loops on NumPy buffers (ctypes)."""
    name = "compiled"

    def __init__(self, library: Path, load_as: str | None = None):
        self.library = library
        self._lib = ctypes.CDLL(load_as or str(library.resolve()))
        if self._lib.ks_abi_version() != 3:
            raise KernelError(f"{library} has an unexpected ABI version")
        self._batch = self._lib.ks_batch
        self._batch.restype = ctypes.c_int
        self._batch.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                                ctypes.c_int, ctypes.c_longlong, ctypes.c_int,
                                ctypes.POINTER(ctypes.c_longlong)]
        self._blocks = self._lib.ks_blocks
        self._blocks.restype = ctypes.c_int
        self._blocks.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int,
                                 ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                                 ctypes.c_longlong, ctypes.c_longlong, ctypes.c_int,
                                 ctypes.POINTER(ctypes.c_longlong)]
        #: samples per vector instruction (4 with AVX2), 0 if the compiler had no vector types
        self.vector_width = int(self._lib.ks_blocks_available())
        self._fns: dict[str, tuple[int, int, int | None]] = {}

    def _function(self, name: str) -> tuple[int, int, int | None]:
        """The scalar function, its work-size query and its vector form (None: none)."""
        if name not in self._fns:
            f = ctypes.cast(getattr(self._lib, name), ctypes.c_void_p).value
            w = ctypes.cast(getattr(self._lib, name + "_work"), ctypes.c_void_p).value
            block = None
            if self.vector_width and hasattr(self._lib, name + "_block"):
                block = ctypes.cast(getattr(self._lib, name + "_block"), ctypes.c_void_p).value
            self._fns[name] = (f, w, block)
        return self._fns[name]

    def has_vector_form(self, function: str) -> bool:
        return self._function(function)[2] is not None

    def run(self, function: str, fields: list[np.ndarray], n: int, fixed: list[np.ndarray],
            n_out: int, threads: int, vector: bool = True) -> tuple[np.ndarray, int]:
        """Evaluate ``function`` on n samples.

        ``fields``: one float64 array per sample input, of length n or 1 (broadcast), or one
        C-contiguous float64 array (inputs, n) whose rows are the inputs (the parameter vector
        of ``prepare`` as (k, 1): its row pointers are arithmetic, where a list of k arrays
        costs ~3 us per input in ctypes, 70 % of a prepare call).
        ``vector``: the vector form where the kernel has one (False: the scalar loop, which
        the tests compare it with).
        Returns the outputs (n_out, n) and the number of non-finite (NaN or inf) outputs.
        """
        if vector and not isinstance(fields, np.ndarray) and self.has_vector_form(function):
            return self.run_sets(function, fields, n, 1, fixed, n_out, threads)
        if isinstance(fields, np.ndarray):
            rows = np.ascontiguousarray(fields, dtype=np.float64)
            base, step, count = rows.ctypes.data, rows.strides[0], rows.shape[0]
            strides = _longs([0 if rows.shape[1] == 1 else 1] * count)
            field_ptrs = (ctypes.c_void_p * count)(*range(base, base + step * count, step))
            fields = rows   # kept alive through the call
        else:
            fields = [np.ascontiguousarray(x, dtype=np.float64) for x in fields]
            strides = _longs(0 if x.size == 1 else 1 for x in fields)
            field_ptrs = _pointers(fields)
        fixed = [np.ascontiguousarray(x, dtype=np.float64) for x in fixed]
        out = np.empty((n_out, n), dtype=np.float64)
        nan_count = ctypes.c_longlong(0)
        f, w, _ = self._function(function)
        status = self._batch(f, w, field_ptrs, strides, len(fields), _pointers(fixed),
                             len(fixed), out.ctypes.data, n_out, n, threads,
                             ctypes.byref(nan_count))
        if status != 0:
            raise KernelError(f"kernel {function} failed with status {status}")
        return out, nan_count.value

    def run_sets(self, function: str, fields: list[np.ndarray], per_set: int, n_sets: int,
                 fixed: list[np.ndarray], n_out: int, threads: int,
                 out: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Evaluate ``function`` on ``n_sets`` sets of ``per_set`` samples, set s with its own
        constant inputs (in one vector call; set by set where there is no vector form).

        ``fields``: per sample input one float64 array of length 1 (the same value for all),
        ``per_set`` (one trajectory for every set) or ``n_sets * per_set``. ``fixed``: per
        constant input a 1-D array (the same for every set) or a C-contiguous (n_sets, k)
        array whose row s is set s's. Returns the outputs (n_out, n_sets * per_set), set s in
        columns [s * per_set, (s + 1) * per_set), and the number of non-finite outputs.
        ``out``: a C-contiguous float64 buffer of at least that size to write into (a new
        array's pages cost ~0.1 ms per MB to fault in).
        """
        if not self.has_vector_form(function):   # a compiler without vector types
            return _per_set(functools.partial(self.run, vector=False), function, fields,
                            per_set, n_sets, fixed, n_out, threads)
        n = per_set * n_sets
        fields = [np.ascontiguousarray(x, dtype=np.float64).ravel() for x in fields]
        for x in fields:
            if x.size not in (1, per_set, n):
                raise KernelError(f"a field of {x.size} values for {n_sets} sets of {per_set}")
        periods = _longs(x.size for x in fields)
        fixed = [np.ascontiguousarray(x, dtype=np.float64) for x in fixed]
        steps = _longs(x.shape[1] if x.ndim == 2 else 0 for x in fixed)
        if out is None:
            out = np.empty((n_out, n), dtype=np.float64)
        else:
            if out.dtype != np.float64 or not out.flags.c_contiguous or out.size < n_out * n:
                raise KernelError("run_sets: out must be a C-contiguous float64 buffer of "
                                  f"at least {n_out * n} values")
            out = out.ravel()[:n_out * n].reshape(n_out, n)
        nan_count = ctypes.c_longlong(0)
        block = self._function(function)[2]
        status = self._blocks(block, _pointers(fields), periods, len(fields), _pointers(fixed),
                              steps, len(fixed), out.ctypes.data, n, max(per_set, 1), threads,
                              ctypes.byref(nan_count))
        if status != 0:
            raise KernelError(f"kernel {function} failed with status {status}")
        return out, nan_count.value


class InterpreterBackend:
    """The same kernels from the ``.casadi`` files, run by CasADi's virtual machine."""
    name = "interpreter"
    CHUNK = 4096

    def __init__(self, artefacts: Artefacts):
        self._artefacts = artefacts
        self._mapped: dict = {}
        self._lock = threading.Lock()

    def _function(self, name: str, n: int):
        fn = self._artefacts.function(name)
        with self._lock:
            if (name, n) not in self._mapped:
                self._mapped[name, n] = fn.map(n, "thread", config.CORES)
            return self._mapped[name, n]

    def run(self, function: str, fields: list[np.ndarray], n: int, fixed: list[np.ndarray],
            n_out: int, threads: int, vector: bool = True) -> tuple[np.ndarray, int]:
        """Same contract as ``CompiledBackend.run``."""
        sample = np.vstack([np.broadcast_to(np.asarray(x, dtype=np.float64), (n,)) for x in fields])
        out = np.empty((n_out, n))
        chunk = min(n, self.CHUNK) or 1
        mapped = self._function(function, chunk)
        for start in range(0, n, chunk):
            block = sample[:, start:start + chunk]
            width = block.shape[1]
            if width < chunk:  # pad the last block to the mapped width
                block = np.hstack([block, np.repeat(block[:, -1:], chunk - width, axis=1)])
            out[:, start:start + width] = mapped(block, *fixed).full()[:, :width]
        return out, int((~np.isfinite(out)).sum())

    def run_sets(self, function: str, fields: list[np.ndarray], per_set: int, n_sets: int,
                 fixed: list[np.ndarray], n_out: int, threads: int,
                 out: np.ndarray | None = None) -> tuple[np.ndarray, int]:
        """Same contract as ``CompiledBackend.run_sets``: one ``run`` per set."""
        return _per_set(self.run, function, fields, per_set, n_sets, fixed, n_out, threads)


class Kernels:
    """Runs a variant's kernels: compiled on first use of the variant (cached on disk), or by
    CasADi's interpreter if that is forced or compiling is impossible (one warning)."""

    def __init__(self, art: Artefacts, choice: str):
        self.artefacts, self.choice = art, choice
        self._compiled: dict[str, CompiledBackend] = {}
        self._externals: dict = {}
        self._interpreter = InterpreterBackend(art)
        self._warned = False
        self._lock = threading.Lock()

    def for_variant(self, variant: str):
        if self.choice == "interpreter":
            return self._interpreter
        with self._lock:
            if variant in self._compiled:
                return self._compiled[variant]
            try:
                backend = self._load(variant)
            except (KernelError, OSError) as exc:
                if self.choice == "compiled":
                    raise
                logger.info("compiled kernels of %s unavailable: %s", variant, exc)
                if not self._warned:
                    warnings.warn(f"kneestab: compiled kernels unavailable ({exc}); using "
                                  "CasADi's interpreter, about 10x slower", BackendWarning,
                                  stacklevel=4)
                    self._warned = True
                return self._interpreter
            self._compiled[variant] = backend
            return backend

    def _load(self, variant: str) -> CompiledBackend:
        """The compiled library; one that loads but is not what this kneestab expects (an
        unknown ABI, missing symbols) is discarded and rebuilt once."""
        path = build_library(self.artefacts, variant)
        try:
            return CompiledBackend(path)
        except (KernelError, OSError, AttributeError):
            for stale in (path, path.with_name(path.name + ".sha256")):
                stale.unlink(missing_ok=True)
            path = build_library(self.artefacts, variant)
            # another spelling of the path: the dynamic loader would return the discarded
            # library, still loaded under the old one
            return CompiledBackend(path, load_as=os.path.join(str(path.resolve().parent), ".",
                                                              path.name))

    def dynamics(self, variant: str):
        """Eq. 10 of ``variant`` as a CasADi Function with derivatives: the compiled library
        through ``casadi.external``, or the ``.casadi`` form when the kernels are interpreted."""
        name = self.artefacts.variants[variant]["dynamics"]["function"]
        return self._external(variant, "dynamics", [name], "simulating")[0]

    def variational(self, variant: str) -> tuple:
        """Eq. 10 with its variational equation at one instant, its Jacobian and Hessian,
        with the piecewise laws' branches held at given modes, and the modes of a point
        (``<variant>_variational``, ``_jacobian``, ``_hessian``, ``_modes``) as CasADi
        Functions, compiled or interpreted like :meth:`dynamics`."""
        names = self.artefacts.variants[variant]["variational"]["functions"]
        return self._external(variant, "variational", names, "optimising")

    def _external(self, variant: str, part: str, names: list, doing: str) -> tuple:
        import casadi

        with self._lock:
            if all(n in self._externals for n in names):
                return tuple(self._externals[n] for n in names)
        fns = None
        if isinstance(self.for_variant(variant), CompiledBackend):
            try:
                with self._lock:
                    library = str(build_library(self.artefacts, variant, part=part))
                    fns = [casadi.external(n, library) for n in names]
            except (KernelError, OSError, RuntimeError) as exc:
                if self.choice == "compiled":
                    raise KernelError(f"cannot load the compiled {part} of {variant}: "
                                      f"{exc}") from exc
                warnings.warn(f"kneestab: compiled {part} unavailable ({exc}); {doing} "
                              "with CasADi's interpreter", BackendWarning, stacklevel=4)
        if fns is None:
            fns = [self.artefacts.function(n) for n in names]
        with self._lock:
            return tuple(self._externals.setdefault(n, f) for n, f in zip(names, fns))


_lock = threading.Lock()
_state: dict = {}


def kernels() -> Kernels:
    """The process-wide kernel runner; KNEESTAB_BACKEND=compiled|interpreter forces one."""
    with _lock:
        if "kernels" not in _state:
            _state["kernels"] = Kernels(artefacts(), config.backend_choice())
        return _state["kernels"]


def backend_for(variant: str):
    """The backend (compiled or interpreter) that runs ``variant``'s kernels."""
    return kernels().for_variant(variant)


def dynamics_for(variant: str):
    """Eq. 10 of ``variant`` with its derivatives, as a CasADi Function (see Kernels.dynamics)."""
    return kernels().dynamics(variant)


def variational_for(variant: str) -> tuple:
    """Eq. 10 with its variational equation, its Jacobian, Hessian and modes at one instant,
    as CasADi Functions (see Kernels.variational)."""
    return kernels().variational(variant)


def threads_for(n: int) -> int:
    """Threads for n samples: KNEESTAB_THREADS caps it (default: all cores)."""
    return max(1, min(config.thread_limit(), n // SAMPLES_PER_THREAD))
