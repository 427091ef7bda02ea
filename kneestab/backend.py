"""Loading the generated kernels: compiled C (default) or CasADi's interpreter (fallback).

Each variant's C (``generated/<variant>.c``) and the batch driver ``csrc/batch.c`` are
compiled with the system C compiler on first use of the variant, once, into a per-user cache
(``KNEESTAB_CACHE``, default ``$XDG_CACHE_HOME/kneestab``). The cache key covers the sources, the compiler and its version,
the flags, CasADi's version and the platform. The library is written under a temporary name
and moved into place atomically, so concurrent first imports are safe. If no compiler is found
or compiling fails, the ``.casadi`` files are run by CasADi's interpreter, with one warning.
``KNEESTAB_BACKEND=compiled|interpreter`` forces one.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import ArtefactError, BackendWarning, KernelError

#: -fno-semantic-interposition lets gcc inline CasADi's exported helpers (casadi_sq, ...)
CFLAGS = ["-O2", "-fPIC", "-shared", "-pthread", "-fno-semantic-interposition"]
#: below this many samples per thread, extra threads cost more than they save
SAMPLES_PER_THREAD = 20_000


def generated_dir() -> Path:
    return Path(str(resources.files("kneestab._generated")))


def _csrc() -> Path:
    return Path(str(resources.files("kneestab").joinpath("csrc", "batch.c")))


def cache_dir() -> Path:
    """KNEESTAB_CACHE, else $XDG_CACHE_HOME/kneestab, else ~/.cache/kneestab; without a
    home directory, a per-user folder in the system's temporary directory."""
    env = os.environ.get("KNEESTAB_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        home = os.path.expanduser("~")
        if not os.path.isabs(home):  # no HOME and no passwd entry
            return _temporary_cache()
        base = os.path.join(home, ".cache")
    return Path(base) / "kneestab"


def _temporary_cache() -> Path:
    uid = os.getuid() if hasattr(os, "getuid") else os.getlogin()
    return Path(tempfile.gettempdir()) / f"kneestab-cache-{uid}"


def _writable_cache() -> Path:
    """The cache folder, created if needed; a temporary one (with a warning) if it cannot
    be written, e.g. a read-only home."""
    cache = cache_dir()
    try:
        cache.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=cache, prefix=".probe-")
        probe.close()
        return cache
    except OSError as exc:
        fallback = _temporary_cache()
        if fallback == cache:
            raise KernelError(f"no writable cache folder for compiled kernels ({cache}: "
                              f"{exc.strerror or exc})") from exc
        warnings.warn(f"kneestab: cache folder {cache} is not writable ({exc.strerror or exc});"
                      f" compiled kernels go to {fallback} (set KNEESTAB_CACHE to choose)",
                      BackendWarning, stacklevel=4)
        fallback.mkdir(parents=True, exist_ok=True, mode=0o700)
        return fallback


class _FileLock:
    """An exclusive lock on a file (fcntl where available): one builder per library."""

    def __init__(self, path: Path):
        self.path, self.fh = path, None

    def __enter__(self):
        self.fh = open(self.path, "a+b")
        try:
            import fcntl
            fcntl.flock(self.fh, fcntl.LOCK_EX)
        except ImportError:  # no fcntl (Windows): the atomic rename still keeps files whole
            pass
        return self

    def __exit__(self, *exc):
        self.fh.close()  # releases the lock


def _digest_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _intact(target: Path) -> bool:
    """A cached library is used only if it matches the SHA-256 recorded when it was built:
    a truncated or overwritten file is never loaded."""
    sidecar = target.with_name(target.name + ".sha256")
    try:
        return target.exists() and sidecar.read_text().strip() == _digest_file(target)
    except OSError:
        return False


class Artefacts:
    """The generated files, verified against ``manifest.json``."""

    def __init__(self, root: Path | None = None):
        self.root = root or generated_dir()
        try:
            self.manifest = json.loads((self.root / "manifest.json").read_text())
            expected = self.manifest["artefacts"]
        except (OSError, ValueError, KeyError) as exc:
            raise ArtefactError(f"cannot read {self.root / 'manifest.json'}: {exc}; "
                                "reinstall kneestab or run `make derive`") from exc
        self._bytes: dict[str, bytes] = {}
        for name, digest in expected.items():
            try:
                data = (self.root / name).read_bytes()
            except OSError as exc:
                raise ArtefactError(f"generated file {name} is missing: {exc}") from exc
            if hashlib.sha256(data).hexdigest() != digest:
                raise ArtefactError(f"generated file {self.root / name} does not match its "
                                    "manifest hash (corrupt or edited); run `make derive`")
            self._bytes[name] = data
        self.variants, self.kernels = {}, {}   # model variants; other kernels (leg press)
        for name in expected:
            if name.endswith(".json"):
                meta = json.loads(self._bytes[name])
                if "variant" in meta:
                    self.variants[meta["variant"]] = meta
                else:
                    self.kernels[meta["kernel"]] = meta

    def bytes(self, name: str) -> bytes:
        return self._bytes[name]


def _compiler() -> list[str] | None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    return cc.split() if cc else None


def _compiler_identity(cc: list[str]) -> str:
    try:
        out = subprocess.run(cc + ["--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError) as exc:
        raise KernelError(f"C compiler {' '.join(cc)} does not run: {exc}") from exc
    if out.returncode != 0:
        raise KernelError(f"C compiler {' '.join(cc)} --version failed: {out.stderr.strip()}")
    return " ".join(cc) + "\n" + out.stdout.splitlines()[0] if out.stdout else " ".join(cc)


def _casadi_version() -> str:
    """CasADi's version without importing it (an import costs ~0.1 s)."""
    from importlib import metadata
    try:
        return metadata.version("casadi")
    except metadata.PackageNotFoundError:
        return "unknown"


def build_library(artefacts: Artefacts, variant: str, verbose: bool = False,
                  part: str = "kernels") -> Path:
    """Compile (or find in the cache) one variant's shared library; returns its path.

    ``part``: "kernels" (prepare, sample, kinematics and the batch loop) or "dynamics" (Eq. 10
    and its derivatives, loaded by CasADi's ``external`` for simulation).
    """
    cc = _compiler()
    if cc is None:
        raise KernelError("no C compiler found (set CC, or install gcc/cc)")
    meta = artefacts.variants[variant]
    if part == "kernels":
        c_name, extra = meta["c_source"], [_csrc()]
    elif part == "dynamics":
        c_name, extra = meta["dynamics"]["c_source"], []
    else:
        raise ValueError(f"unknown library part {part!r}")
    sources = [artefacts.bytes(c_name)] + [p.read_bytes() for p in extra]
    key = hashlib.sha256()
    for piece in sources + [_compiler_identity(cc).encode(), " ".join(CFLAGS).encode(),
                            _casadi_version().encode(), platform.platform().encode(),
                            platform.machine().encode()]:
        key.update(hashlib.sha256(piece).digest())
    digest = key.hexdigest()[:20]
    stem = variant if part == "kernels" else f"{variant}-{part}"
    name = f"kneestab-{stem}-{digest}{'.dll' if sys.platform == 'win32' else '.so'}"
    cache = cache_dir()
    if _intact(cache / name):  # the common case: no lock, no writing
        return cache / name
    cache = _writable_cache()
    target = cache / name
    with _FileLock(cache / f".{name}.lock"):  # concurrent first uses: one compiles
        if _intact(target):
            return target
        stale = target.exists()
        with tempfile.TemporaryDirectory(dir=cache, prefix=".build-") as tmp:
            c_file = Path(tmp, c_name)
            c_file.write_bytes(sources[0])
            lib_tmp = Path(tmp, "kneestab.so")
            cmd = cc + CFLAGS + [str(c_file), *map(str, extra), "-o", str(lib_tmp), "-lm"]
            if verbose:
                print("compiling:", " ".join(cmd), file=sys.stderr)
            try:
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            except (OSError, subprocess.SubprocessError) as exc:
                raise KernelError(f"compiling the kernels failed: {exc}") from exc
            if out.returncode != 0:
                raise KernelError("compiling the kernels failed:\n" + out.stderr[-4000:])
            sidecar_tmp = Path(tmp, "digest")
            sidecar_tmp.write_text(_digest_file(lib_tmp) + "\n")
            # atomic: nobody sees half a file; the digest last, so a library without its
            # digest (a crash in between) is rebuilt rather than trusted
            os.replace(lib_tmp, target)
            os.replace(sidecar_tmp, target.with_name(name + ".sha256"))
        with open(cache / "build.log", "a") as log:  # one line per compile, for diagnosis
            log.write(f"{name} pid={os.getpid()}{' (replaced a corrupt file)' if stale else ''}\n")
    return target


class CompiledBackend:
    """One variant's kernels driven by the C batch loop on NumPy buffers (ctypes)."""
    name = "compiled"

    def __init__(self, library: Path, load_as: str | None = None):
        self.library = library
        self._lib = ctypes.CDLL(load_as or str(library.resolve()))
        if self._lib.ks_abi_version() != 2:
            raise KernelError(f"{library} has an unexpected ABI version")
        self._batch = self._lib.ks_batch
        self._batch.restype = ctypes.c_int
        self._batch.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                                ctypes.c_int, ctypes.c_longlong, ctypes.c_int,
                                ctypes.POINTER(ctypes.c_longlong)]
        self._fns: dict[str, tuple[int, int]] = {}

    def _function(self, name: str) -> tuple[int, int]:
        if name not in self._fns:
            f = ctypes.cast(getattr(self._lib, name), ctypes.c_void_p).value
            w = ctypes.cast(getattr(self._lib, name + "_work"), ctypes.c_void_p).value
            self._fns[name] = (f, w)
        return self._fns[name]

    def run(self, function: str, fields: list[np.ndarray], n: int, fixed: list[np.ndarray],
            n_out: int, threads: int) -> tuple[np.ndarray, int]:
        """Evaluate ``function`` on n samples.

        ``fields``: one float64 array per sample input, of length n or 1 (broadcast).
        Returns the outputs (n_out, n) and the number of non-finite (NaN or inf) outputs.
        """
        fields = [np.ascontiguousarray(x, dtype=np.float64) for x in fields]
        fixed = [np.ascontiguousarray(x, dtype=np.float64) for x in fixed]
        strides = (ctypes.c_longlong * len(fields))(*[0 if x.size == 1 else 1 for x in fields])
        field_ptrs = (ctypes.c_void_p * len(fields))(*[x.ctypes.data for x in fields])
        fixed_ptrs = (ctypes.c_void_p * max(len(fixed), 1))(*[x.ctypes.data for x in fixed])
        out = np.empty((n_out, n), dtype=np.float64)
        nan_count = ctypes.c_longlong(0)
        f, w = self._function(function)
        status = self._batch(f, w, field_ptrs, strides, len(fields), fixed_ptrs, len(fixed),
                             out.ctypes.data, n_out, n, threads, ctypes.byref(nan_count))
        if status != 0:
            raise KernelError(f"kernel {function} failed with status {status}")
        return out, nan_count.value


class InterpreterBackend:
    """The same kernels from the ``.casadi`` files, run by CasADi's virtual machine."""
    name = "interpreter"
    CHUNK = 4096

    def __init__(self, artefacts: Artefacts):
        self._artefacts = artefacts
        self._fns: dict = {}
        self._lock = threading.Lock()

    def _function(self, name: str, n: int):
        import casadi

        with self._lock:
            if name not in self._fns:
                text = self._artefacts.bytes(f"{name}.casadi").decode()
                self._fns[name] = casadi.Function.deserialize(text)
            key = (name, n)
            if key not in self._fns:
                self._fns[key] = self._fns[name].map(n, "thread", max(1, os.cpu_count() or 1))
            return self._fns[key]

    def run(self, function: str, fields: list[np.ndarray], n: int, fixed: list[np.ndarray],
            n_out: int, threads: int) -> tuple[np.ndarray, int]:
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


_lock = threading.Lock()
_state: dict = {}


def _artefacts_locked() -> Artefacts:
    if "artefacts" not in _state:
        _state["artefacts"] = Artefacts()
    return _state["artefacts"]


def artefacts() -> Artefacts:
    with _lock:
        return _artefacts_locked()


class Kernels:
    """Runs a variant's kernels: compiled on first use of the variant (cached on disk), or by
    CasADi's interpreter if that is forced or compiling is impossible (one warning)."""

    def __init__(self, art: Artefacts, choice: str):
        self.artefacts, self.choice = art, choice
        self._compiled: dict[str, CompiledBackend] = {}
        self._dynamics: dict = {}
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
                if not self._warned:
                    warnings.warn(f"kneestab: compiled kernels unavailable ({exc}); using "
                                  "CasADi's interpreter, about 10x slower", BackendWarning,
                                  stacklevel=4)
                    self._warned = True
                return self._interpreter
            self._compiled[variant] = backend
            return backend

    def _load(self, variant: str) -> "CompiledBackend":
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
        import casadi

        name = self.artefacts.variants[variant]["dynamics"]["function"]
        with self._lock:
            if name in self._dynamics:
                return self._dynamics[name]
        fn = None
        if isinstance(self.for_variant(variant), CompiledBackend):
            try:
                with self._lock:
                    fn = casadi.external(name, str(build_library(self.artefacts, variant,
                                                                 part="dynamics")))
            except (KernelError, OSError, RuntimeError) as exc:
                if self.choice == "compiled":
                    raise KernelError(f"cannot load the compiled dynamics of {variant}: "
                                      f"{exc}") from exc
                warnings.warn(f"kneestab: compiled dynamics unavailable ({exc}); simulating "
                              "with CasADi's interpreter", BackendWarning, stacklevel=3)
        if fn is None:
            fn = casadi.Function.deserialize(self.artefacts.bytes(f"{name}.casadi").decode())
        with self._lock:
            return self._dynamics.setdefault(name, fn)


def kernels() -> Kernels:
    """The process-wide kernel runner; KNEESTAB_BACKEND=compiled|interpreter forces one."""
    with _lock:
        if "kernels" not in _state:
            choice = os.environ.get("KNEESTAB_BACKEND", "").strip().lower() or "auto"
            if choice not in ("auto", "compiled", "interpreter"):
                raise ValueError(f"KNEESTAB_BACKEND={choice!r}: use 'compiled' or 'interpreter'")
            _state["kernels"] = Kernels(_artefacts_locked(), choice)
        return _state["kernels"]


def backend_for(variant: str):
    """The backend (compiled or interpreter) that runs ``variant``'s kernels."""
    return kernels().for_variant(variant)


def dynamics_for(variant: str):
    """Eq. 10 of ``variant`` with its derivatives, as a CasADi Function (see Kernels.dynamics)."""
    return kernels().dynamics(variant)


def threads_for(n: int) -> int:
    """Threads for n samples: KNEESTAB_THREADS caps it (default: all cores)."""
    env = os.environ.get("KNEESTAB_THREADS", "").strip()
    try:
        limit = int(env) if env else (os.cpu_count() or 1)
    except ValueError:
        raise ValueError(f"KNEESTAB_THREADS={env!r} must be a positive integer") from None
    if limit < 1:
        raise ValueError(f"KNEESTAB_THREADS={env!r} must be a positive integer")
    return max(1, min(limit, n // SAMPLES_PER_THREAD))
