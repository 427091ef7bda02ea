"""The generated kernels at run time: the only reader of ``generated/``.

``artefacts`` (manifest check, metadata, the cached ``.casadi`` loader), ``cache`` (compile
once per machine: key, lock, digest) and ``backends`` (the compiled batch loop through ctypes,
CasADi's interpreter as the fallback)."""
from kneestab.kernels.artefacts import Artefacts, artefacts, generated_dir, load_function
from kneestab.kernels.backends import (
    SAMPLES_PER_THREAD,
    CompiledBackend,
    InterpreterBackend,
    Kernels,
    backend_for,
    dynamics_for,
    kernels,
    threads_for,
    variational_for,
)
from kneestab.kernels.cache import CFLAGS, build_library, cache_dir

__all__ = ["Artefacts", "artefacts", "generated_dir", "load_function", "SAMPLES_PER_THREAD",
           "CompiledBackend", "InterpreterBackend", "Kernels", "backend_for", "dynamics_for",
           "kernels", "threads_for", "variational_for", "CFLAGS", "build_library", "cache_dir"]
