"""The compile cache: each variant's generated C built once per machine into a per-user folder.

Each variant's C (``generated/<variant>.c``, its vector form ``<variant>_vector.c``) and the
batch driver ``csrc/batch.c`` are compiled with the system C compiler on first use of the
variant, once, into a per-user cache (``KNEESTAB_CACHE``, default
``$XDG_CACHE_HOME/kneestab``). The cache key covers the sources, the compiler and its
version, the flags, the instruction set the compiler targets (the library is built for the
machine the cache lives on), CasADi's version and the platform. A file lock lets one process
compile while concurrent first users wait; the library is written under a temporary name and
moved into place atomically, its SHA-256 written last, and a library whose digest does not
match is rebuilt rather than loaded.

A loaded library runs inside the process, so the folder, the library and its digest must
belong to this user (or root) and be writable by nobody else (``untrusted``): a cache folder
that fails is refused with a KernelError saying how to fix it, and the predictable temporary
fallback ``<tmp>/kneestab-cache-<uid>`` is replaced by a fresh private folder.
"""
from __future__ import annotations

import functools
import hashlib
import os
import platform
import stat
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
#: dynamics (Eq. 10 with its derivatives, 14 s at -O2 for the four-bar) stay at -O2; the
#: variational functions (the collocation Floquet problem's, a Hessian of ~34,000 operations
#: for the four-bar) at -O1, which compiles them in ~20 s where -O2 needs ~35 s
OPTIMISE = {"kernels": "-O3", "dynamics": "-O2", "variational": "-O1"}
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


def untrusted(path: Path) -> str | None:
    """Why ``path`` (a cache folder, a library or its digest) must not be trusted, or None:
    it must belong to this user (or root) and be writable by nobody else, the rule ssh and
    pip apply, since whoever can write there can plant a library that kneestab would load
    and run. A symbolic link is judged by what it points to. Always None where there are no
    user ids (Windows)."""
    if not hasattr(os, "getuid"):
        return None
    try:
        st = os.stat(path)
    except OSError as exc:
        return f"{path} cannot be examined ({exc.strerror or exc})"
    uid = os.getuid()
    if st.st_uid not in (uid, 0):
        return f"{path} belongs to another user (uid {st.st_uid}; you are uid {uid})"
    writable = [who for who, bit in (("its group", stat.S_IWGRP), ("everyone", stat.S_IWOTH))
                if st.st_mode & bit]
    if writable:
        return f"{path} is writable by {' and '.join(writable)} (mode {st.st_mode & 0o777:o})"
    return None


def _refused(cache: Path, why: str) -> KernelError:
    mine = hasattr(os, "getuid") and cache.stat().st_uid == os.getuid()
    fix = (f"remove it (rm -r {cache}; kneestab rebuilds it) or, if you trust what is in it, "
           f"make it private (chmod go-w {cache})" if mine else
           "set KNEESTAB_CACHE to a folder of your own")
    return KernelError(f"kneestab will not use the cache folder {cache}: {why}, so another "
                       f"user could plant a library there that kneestab would load; {fix}")


_private: list[Path] = []   # this process's fresh private fallback folder, once made


def _temporary_cache() -> Path:
    """``<tmp>/kneestab-cache-<uid>``, made private (0700) if it does not exist. That name is
    predictable in a world-writable folder: if it exists and is not this user's private
    folder, a fresh private one (``mkdtemp``) instead, with one warning, never the planted one.
    """
    uid = os.getuid() if hasattr(os, "getuid") else os.getlogin()
    path = Path(tempfile.gettempdir()) / f"kneestab-cache-{uid}"
    try:
        path.mkdir(mode=0o700)
    except OSError:   # it exists (or cannot be made): judged below
        pass
    why = untrusted(path) if path.is_dir() else f"{path} cannot be made"
    if why is None:
        return path
    if not _private:
        _private.append(Path(tempfile.mkdtemp(prefix="kneestab-cache-")))
        warnings.warn(f"kneestab: not using {path} ({why}); compiled kernels go to the new "
                      f"private folder {_private[0]} (set KNEESTAB_CACHE to keep them)",
                      BackendWarning, stacklevel=5)
    return _private[0]


def _writable_cache() -> Path:
    """The cache folder, created private if needed, refused (KernelError) if someone else
    could write to it; a temporary one (with a warning) if it cannot be written, e.g. a
    read-only home."""
    cache = cache_dir()
    try:
        cache.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError as exc:
        return _fallback(cache, exc)
    why = untrusted(cache)
    if why is not None:
        raise _refused(cache, why)
    try:
        probe = tempfile.NamedTemporaryFile(dir=cache, prefix=".probe-")
        probe.close()
        return cache
    except OSError as exc:
        return _fallback(cache, exc)


def _fallback(cache: Path, exc: OSError) -> Path:
    fallback = _temporary_cache()
    if fallback == cache:
        raise KernelError(f"no writable cache folder for compiled kernels ({cache}: "
                          f"{exc.strerror or exc})") from exc
    warnings.warn(f"kneestab: cache folder {cache} is not writable ({exc.strerror or exc});"
                  f" compiled kernels go to {fallback} (set KNEESTAB_CACHE to choose)",
                  BackendWarning, stacklevel=5)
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
    """A cached library is used only if it and its digest are trusted (``untrusted``) and it
    matches the SHA-256 recorded when it was built: a truncated or overwritten file is never
    loaded, nor one another user could have written."""
    sidecar = target.with_name(target.name + ".sha256")
    try:
        return (target.exists() and untrusted(target) is None and untrusted(sidecar) is None
                and sidecar.read_text().strip() == _digest_file(target))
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

    ``part``: "kernels" (prepare, sample, kinematics and the batch loop), "dynamics" (Eq. 10
    and its derivatives, loaded by CasADi's ``external`` for simulation) or "variational"
    (Eq. 10 with its variational equation and their derivatives, for the Floquet optimum).
    """
    cc = config.compiler()
    if cc is None:
        raise KernelError("no C compiler found (set CC, or install gcc/cc)")
    meta = artefacts.variants[variant]
    if part == "kernels":
        c_names, extra = [meta["c_source"], meta["vector_source"]], [_csrc()]
    elif part in ("dynamics", "variational"):
        c_names, extra = [meta[part]["c_source"]], []
    else:
        raise KernelError(f"unknown library part {part!r}: 'kernels', 'dynamics' or "
                          "'variational'")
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
    if untrusted(cache) is None and _intact(cache / name):  # the common case: no lock, no writing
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
            os.chmod(lib_tmp, 0o755)   # writable by this user alone, whatever the umask
            os.chmod(sidecar_tmp, 0o644)
            # atomic: nobody sees half a file; the digest last, so a library without its
            # digest (a crash in between) is rebuilt rather than trusted
            os.replace(lib_tmp, target)
            os.replace(sidecar_tmp, target.with_name(name + ".sha256"))
        with open(cache / "build.log", "a") as log:  # one line per compile, for diagnosis
            log.write(f"{name} pid={os.getpid()}{' (replaced a corrupt file)' if stale else ''}\n")
    return target
