"""Loader for ``plain_c.c``: compile it into a temporary directory and call it via ctypes.

``PlainC().evaluate(X, V, FG, params)`` returns the same dict of arrays as
``handwritten_numpy.evaluate`` (the parameter-only constants are prepared there).
"""
from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
import weakref
from pathlib import Path

import numpy as np

from tests.reference import handwritten_numpy as hn

SOURCE = Path(__file__).resolve().with_name("plain_c.c")
CFLAGS = ["-O2", "-fPIC", "-shared"]
#: layout of the constant vector (the enum in plain_c.c)
CONSTANTS = ["lo", "lu", "ko", "ku", "r", "kof", "kuf", "m", "stiffness_margin",
             "lmin_e", "lopt_e", "dlopt_e", "lmax_e", "lmin_f", "lopt_f", "dlopt_f", "lmax_f",
             "a_e", "b_e", "c_e", "A_e", "B_e", "C_e", "a_f", "b_f", "c_f", "A_f", "B_f", "C_f",
             "beta_straight", "lpath_opt_e", "lpath_opt_f"]


def compiler() -> list[str] | None:
    """The C compiler command (``$CC``, gcc or cc), or None."""
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    return cc.split() if cc else None


def constants(prepared: dict) -> np.ndarray:
    """The constant vector for ``ks_plain`` from a ``handwritten_numpy.prepare`` result."""
    values = dict(prepared["params"])
    for s in ("e", "f"):
        values.update({f"{k}_{s}": v for k, v in prepared[f"hill_{s}"].items()})
    values.update({k: prepared[k] for k in ("beta_straight", "lpath_opt_e", "lpath_opt_f")})
    return np.array([values[name] for name in CONSTANTS], dtype=np.float64)


class PlainC:
    """``plain_c.c`` compiled with ``gcc -O2 -fPIC -shared`` into a fresh temporary directory."""

    def __init__(self):
        cc = compiler()
        if cc is None:
            raise RuntimeError("no C compiler found (set CC or install gcc)")
        self._tmp = tempfile.TemporaryDirectory(prefix="kneestab-plain-c-")
        # removed with this object (explicitly: an implicit clean-up is a ResourceWarning)
        weakref.finalize(self, self._tmp.cleanup)
        lib = Path(self._tmp.name, "plain_c.so")
        cmd = cc + CFLAGS + [str(SOURCE), "-o", str(lib), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr}")
        self._lib = ctypes.CDLL(str(lib))
        if self._lib.ks_plain_n_constants() != len(CONSTANTS):
            raise RuntimeError("plain_c.c and plain_c.py disagree on the constants")
        self.n_out = self._lib.ks_plain_n_out()
        assert self.n_out == len(hn.OUTPUTS)
        self._fn = self._lib.ks_plain
        self._fn.restype = None
        self._fn.argtypes = [ctypes.c_void_p] * 5 + [ctypes.c_longlong]

    def evaluate(self, X, V, FG, params=None, prepared=None) -> dict:
        """All outputs (``handwritten_numpy.OUTPUTS``) for arrays X, V, FG (one core)."""
        prep = prepared if prepared is not None else hn.prepare(params)
        const = constants(prep)
        X, V, FG = (np.ascontiguousarray(a, dtype=np.float64) for a in (X, V, FG))
        n = X.size
        if V.size != n or FG.size != n:
            raise ValueError("X, V, FG must have one length")
        out = np.empty((self.n_out, n))
        self._fn(X.ctypes.data, V.ctypes.data, FG.ctypes.data, const.ctypes.data,
                 out.ctypes.data, n)
        return dict(zip(hn.OUTPUTS, out))
