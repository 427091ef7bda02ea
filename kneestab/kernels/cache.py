"""The compile cache: each variant's generated C built once per machine into a per-user folder.

Each variant's C (``generated/<variant>.c``, its vector form ``<variant>_vector.c``) and the
batch driver ``csrc/batch.c`` are compiled with the system C compiler on first use of the variant, once, into a per-user cache
(``KNEESTAB_CACHE``, default ``$XDG_CACHE_HOME/kneestab``). The cache key covers the sources,
the compiler and its version, the flags, the instruction set the compiler targets (the
library is built for the machine the cache lives on), CasADi's version and the platform. A file lock lets
one process compile while concurrent first users wait; the library is written under a
temporary name and moved into place atomically, its SHA-256 written last, and a library whose
digest does not match is rebuilt rather than loaded.
"""
from __future__ import annotations

import functools
import hashlib
import os
import platform
import subprocess
import sys
import tempfile
import warnings
from importlib import resources
from pathlib import Path

from kneestab import config
from kneestab._progress import logger
from kneestab.errors import BackendWarning, KernelError
from kneestab.kernels.artefacts import Artefacts

#: -fno-semantic-interposition lets gcc inline CasADi's exported helpers (casadi_sq, ...);
#: -ffp-contract=off: no fused multiply-add, so the vector and the scalar kernels round alike;
#: -fno-math-errno: sqrt is one (vector) instruction (errno is never read; NaN stays NaN)
CFLAGS = ["-fPIC", "-shared", "-pthread", "-fno-semantic-interposition",
          "-ffp-contract=off", "-fno-math-errno"]
#: per library part: -O3 makes the vector kernels ~15 % faster for ~1 s more compiling; the
#: dynamics (Eq. 10 with its derivatives, 14 s at -O2 for the four-bar) stay at -O2
OPTIMISE = {"kernels": "-O3", "dynamics": "-O2"}
#: the machine's own instruction set (AVX2: 4 samples per vector), where the compiler has it
NATIVE = ["-march=native"]


def _csrc() -> Path:
    return Path(str(resources.files("kneestab.kernels").joinpath("csrc", "batch.c")))


def cache_dir() -> Path:
    """KNEESTAB_CACHE, else $XDG_CACHE_HOME/kneestab, else ~/.cache/kneestab; without a
    home directory, a per-user folder in the system's temporary directory."""
    setting = config.cache_setting()
    if setting is not None:
        return setting
    base = config.xdg_cache_home()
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


def _compiler_identity(cc: list[str]) -> str:
    try:
        out = subprocess.run(cc + ["--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError) as exc:
        raise KernelError(f"C compiler {' '.join(cc)} does not run: {exc}") from exc
    if out.returncode != 0:
        raise KernelError(f"C compiler {' '.join(cc)} --version failed: {out.stderr.strip()}")
    return " ".join(cc) + "\n" + out.stdout.splitlines()[0] if out.stdout else " ".join(cc)


@functools.cache
def target_flags(cc: tuple[str, ...]) -> tuple[tuple[str, ...], str]:
    """``NATIVE`` if the compiler accepts it (else nothing) and the macros it then predefines,
    which name the instruction set (``__AVX2__``, ...): part of the cache key, so a cache
    shared by machines with other processors never hands one a library it cannot run."""
    for extra in (NATIVE, []):
        try:
            out = subprocess.run([*cc, *extra, "-dM", "-E", "-x", "c", os.devnull],
                                 capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError):
            break
        if out.returncode == 0:
            return tuple(extra), "".join(sorted(out.stdout.splitlines(keepends=True)))
    return (), ""


def _casadi_version() -> str:
    """CasADi's version without importing it (an import costs ~0.1 s)."""
    from importlib import metadata
    try:
        return metadata.version("casadi")
    except metadata.PackageNotFoundError:
        return "unknown"


def build_library(artefacts: Artefacts, variant: str,
                  part: str = "kernels") -> Path:
    """Compile (or find in the cache) one variant's shared library; returns its path.

    ``part``: "kernels" (prepare, sample, kinematics and the batch loop) or "dynamics" (Eq. 10
    and its derivatives, loaded by CasADi's ``external`` for simulation).
    """
    cc = config.compiler()
    if cc is None:
        raise KernelError("no C compiler found (set CC, or install gcc/cc)")
    meta = artefacts.variants[variant]
    if part == "kernels":
        c_names, extra = [meta["c_source"], meta["vector_source"]], [_csrc()]
    elif part == "dynamics":
        c_names, extra = [meta["dynamics"]["c_source"]], []
    else:
        raise KernelError(f"unknown library part {part!r}: 'kernels' or 'dynamics'")
    sources = [artefacts.bytes(c_name) for c_name in c_names] + [p.read_bytes() for p in extra]
    native, target = target_flags(tuple(cc))
    flags = [OPTIMISE[part], *CFLAGS, *native]
    key = hashlib.sha256()
    for piece in sources + [_compiler_identity(cc).encode(), " ".join(flags).encode(),
                            target.encode(),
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
            c_files = [Path(tmp, c_name) for c_name in c_names]
            for c_file, source in zip(c_files, sources):
                c_file.write_bytes(source)
            lib_tmp = Path(tmp, "kneestab.so")
            cmd = cc + flags + [*map(str, c_files + extra), "-o", str(lib_tmp), "-lm"]
            logger.info("compiling %s: %s", name, " ".join(cmd))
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
