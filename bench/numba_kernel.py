"""A numba version of the hand-written hinge-knee / monoarticular-flexor kernel.

The contender an expert would write instead of generating code: ``plain_c.c``'s per-sample
scalar loop (the same Newton inversion of the patella angle, the same branches, the same
33 outputs field-major in the order of ``handwritten_numpy.OUTPUTS``) transcribed line by
line into a ``numba.njit`` function. One core (no ``parallel=True``), no temporaries, the
``math`` module's functions, ``fastmath=False`` so that NaN and infinity behave as in C.

``error_model="numpy"``: with numba's default ("python") a float division by zero raises
``ZeroDivisionError`` (and costs a check per division); C and NumPy give inf/NaN instead.
``math.acos``/``asin``/``sqrt`` of an argument out of range give NaN in nopython mode (no
``ValueError``), as C's do.

``NumbaKernel().evaluate(X, V, FG, prepared=prep)`` returns the same dict of arrays as
``PlainC().evaluate`` and ``handwritten_numpy.evaluate``; the constructor compiles
(``warm``), so a timed call does not include the JIT. The parameter-only constants come
from ``plain_c.constants`` (same vector, same layout ``plain_c.CONSTANTS``).
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numba
import numpy as np

_BENCH = Path(__file__).resolve().parent
for _p in (str(_BENCH), str(_BENCH.parent)):  # plain_c and tests.reference, as in bench.py
    if _p not in sys.path:
        sys.path.append(_p)

from plain_c import CONSTANTS, constants  # noqa: E402

from tests.reference import handwritten_numpy as hn  # noqa: E402

__all__ = ["NumbaKernel", "ks_numba", "constants", "CONSTANTS"]

N_OUT = len(hn.OUTPUTS)
# positions in the constant vector (plain_c.c's enum); module globals are compile-time
# constants to numba
(LO, LU, KO, KU, R, KOF, KUF, MASS, MARGIN,
 LMIN_E, LOPT_E, DLOPT_E, LMAX_E, LMIN_F, LOPT_F, DLOPT_F, LMAX_F,
 A_E, B_E, C_E, AECC_E, BECC_E, CECC_E, A_F, B_F, C_F, AECC_F, BECC_F, CECC_F,
 BETA_STRAIGHT, LPATH_OPT_E, LPATH_OPT_F) = (CONSTANTS.index(name) for name in (
    "lo", "lu", "ko", "ku", "r", "kof", "kuf", "m", "stiffness_margin",
    "lmin_e", "lopt_e", "dlopt_e", "lmax_e", "lmin_f", "lopt_f", "dlopt_f", "lmax_f",
    "a_e", "b_e", "c_e", "A_e", "B_e", "C_e", "a_f", "b_f", "c_f", "A_f", "B_f", "C_f",
    "beta_straight", "lpath_opt_e", "lpath_opt_f"))
NAN = math.nan
PI = math.pi

JIT = {"nogil": True, "cache": False, "fastmath": False, "error_model": "numpy"}


@numba.njit(inline="always", **JIT)
def _fmax(a, b):
    """C's fmax: a NaN argument gives the other one."""
    return a if (a > b or b != b) else b


@numba.njit(inline="always", **JIT)
def _fmin(a, b):
    """C's fmin: a NaN argument gives the other one."""
    return a if (a < b or b != b) else b


@numba.njit(inline="always", **JIT)
def _force_length(l, lmin, lopt, dlopt, lmax):
    """Trapezoid (Eq. 8) and its slope, plain_c.c's branches (value, slope)."""
    lminus = lopt - 0.5 * dlopt
    lplus = lopt + 0.5 * dlopt
    if l < lmin or l >= lmax:
        return 0.0, 0.0
    if l < lminus:
        slope = 1.0 / (lminus - lmin)
        return (l - lmin) * slope, slope
    if l <= lplus:
        return 1.0, 0.0
    slope = -1.0 / (lmax - lplus)
    return (l - lmax) * slope, slope


@numba.njit(inline="always", **JIT)
def _force_velocity(v, a, b, c, A, B, C):
    """Hill curve (Eq. 6 for v >= 0, Eq. 7 for v < 0) and its slope (value, slope)."""
    if v >= 0:
        q = c / (v + b)
        return q - a, -q / (v + b)
    q = C / (B - v)
    return A - q, -q / (B - v)


@numba.njit(**JIT)
def ks_numba(X_in, V_in, FG_in, c, out):
    """plain_c.c's ``ks_plain``: ``out[j, i]`` = output j of sample i (out is (33, n))."""
    n = X_in.shape[0]
    lo, lu, ko, ku, r = c[LO], c[LU], c[KO], c[KU], c[R]
    lolu = lo * lu
    lsq = lo * lo + lu * lu
    ko2 = ko * ko
    ku2 = ku * ku
    gf0 = c[KOF] * c[KUF] / lolu
    f2 = c[KOF] * c[KOF] + c[KUF] * c[KUF]
    f2kk = 2 * c[KOF] * c[KUF]
    m = c[MASS]
    k = c[MARGIN]
    chord = c[BETA_STRAIGHT] / PI
    lmin_e, lopt_e, dlopt_e, lmax_e = c[LMIN_E], c[LOPT_E], c[DLOPT_E], c[LMAX_E]
    lmin_f, lopt_f, dlopt_f, lmax_f = c[LMIN_F], c[LOPT_F], c[DLOPT_F], c[LMAX_F]
    a_e, b_e, c_e, A_e, B_e, C_e = c[A_E], c[B_E], c[C_E], c[AECC_E], c[BECC_E], c[CECC_E]
    a_f, b_f, c_f, A_f, B_f, C_f = c[A_F], c[B_F], c[C_F], c[AECC_F], c[BECC_F], c[CECC_F]
    lpath_opt_e, lpath_opt_f = c[LPATH_OPT_E], c[LPATH_OPT_F]
    for i in range(n):
        X = X_in[i]
        V = V_in[i]
        FG = FG_in[i]
        # knee angle from X; patella angle by 3 Newton steps from the chord guess
        alpha = math.acos((lsq - X * X) / (2 * lolu))
        beta = chord * alpha
        for _ in range(3):
            rs = r * math.sin(beta)
            rc = r * math.cos(beta)
            wo = math.sqrt(ko2 - rs * rs)
            wu = math.sqrt(ku2 - rs * rs)
            res = 2 * beta + math.asin(rs / ko) + math.asin(rs / ku) - alpha
            beta -= res / (2 + rc / wo + rc / wu)
        sb = math.sin(beta)
        cb = math.cos(beta)
        rs = r * sb
        rc = r * cb
        wo = math.sqrt(ko2 - rs * rs)
        wu = math.sqrt(ku2 - rs * rs)
        alpha_b = 2 * beta + math.asin(rs / ko) + math.asin(rs / ku)
        dalpha = 2 + rc / wo + rc / wu
        X_b = math.sqrt(lsq - 2 * lolu * math.cos(alpha_b))
        sa = math.sin(alpha)
        ca = math.cos(alpha)

        # geometric functions (Eq. 3-4) and their X-derivatives
        Xa = lolu * sa / X
        Xaa = (lolu * ca - Xa * Xa) / X
        Ge = rs / Xa
        dGe = (rc / dalpha * Xa - rs * Xaa) / (Xa * Xa * Xa)
        lf = math.sqrt(f2 - f2kk * ca)
        Gf = gf0 * X / lf
        dGf = gf0 / lf * (1 - X * Gf / lf)

        # muscles
        lme = lopt_e + 2 * rc + wo + wu - lpath_opt_e
        lmf = lopt_f + lf - lpath_opt_f
        vme = Ge * V
        vmf = -Gf * V
        fle, dfle = _force_length(lme, lmin_e, lopt_e, dlopt_e, lmax_e)
        flf, dflf = _force_length(lmf, lmin_f, lopt_f, dlopt_f, lmax_f)
        fHe, dfHe = _force_velocity(vme, a_e, b_e, c_e, A_e, B_e, C_e)
        fHf, dfHf = _force_velocity(vmf, a_f, b_f, c_f, A_f, B_f, C_f)
        fme = fle * fHe
        fmf = flf * fHf
        S = dGe * fme + Ge * (-dfle * Ge * fHe + fle * dfHe * dGe * V)
        B = dGf * fmf + Gf * (dflf * Gf * fHf - flf * dfHf * dGf * V)
        if S > 0:
            case = 1.0 if B > 0 else 3.0
        else:
            case = 2.0 if B > 0 else 4.0

        # minimal activations (Eq. 15-16 with the stiffness margin k)
        ext_gain = Ge * fme
        flex_gain = Gf * fmf
        has_extensor = ext_gain > 0
        Ee_alone = FG / ext_gain if has_extensor else NAN
        B_safe = B if B > 0 else 1.0
        den = ext_gain - flex_gain * S / B_safe
        coactivate = B > 0 and Ee_alone * S + k > 0 and den > 0
        Ee = Ee_alone
        Ef = 0.0
        if coactivate:
            Ee = (FG + flex_gain * k / B_safe) / den
            Ef = (Ee * S + k) / B_safe
        admissible = coactivate or Ee_alone * S + k <= 0

        # linearised dynamics and eigenvalues (cancellation-free)
        a1 = (Ee * Ge * Ge * fle * dfHe + Ef * Gf * Gf * flf * dfHf) / m
        a2 = (Ee * S - Ef * B) / m
        disc = 0.25 * a1 * a1 + a2
        root = math.sqrt(_fmax(disc, 0.0))
        far = 0.5 * a1 + root if a1 > 0 else 0.5 * a1 - root
        e1i = 0.0
        if disc >= 0:
            near = -a2 / far if far != 0 else 0.0
            e1r = _fmax(far, near)
            e2r = _fmin(far, near)
        else:
            e1r = 0.5 * a1
            e2r = e1r
            e1i = math.sqrt(_fmax(-disc, 0.0))
        in_unit = Ee >= 0 and Ee <= 1 and Ef >= 0 and Ef <= 1

        out[0, i] = beta
        out[1, i] = alpha_b
        out[2, i] = PI - alpha_b
        out[3, i] = X_b - X
        out[4, i] = Ge
        out[5, i] = Gf
        out[6, i] = dGe
        out[7, i] = dGf
        out[8, i] = lme
        out[9, i] = lmf
        out[10, i] = vme
        out[11, i] = vmf
        out[12, i] = fle
        out[13, i] = flf
        out[14, i] = fHe
        out[15, i] = fHf
        out[16, i] = fme
        out[17, i] = fmf
        out[18, i] = S
        out[19, i] = B
        out[20, i] = case
        out[21, i] = Ee
        out[22, i] = Ef
        out[23, i] = a1
        out[24, i] = a2
        out[25, i] = 1.0 if has_extensor else 0.0
        out[26, i] = e1r
        out[27, i] = e1i
        out[28, i] = e2r
        out[29, i] = -e1i
        out[30, i] = 1.0 if (has_extensor and in_unit and admissible) else 0.0
        out[31, i] = 1.0 if (a1 < 0 and a2 < 0) else 0.0
        out[32, i] = Ge * Ee * fme - Gf * Ef * fmf


class NumbaKernel:
    """``ks_numba`` behind ``PlainC``'s interface; compiled (``warm``) on construction."""

    n_out = N_OUT

    def __init__(self):
        self.warm()

    @staticmethod
    def warm() -> float:
        """Compile ``ks_numba`` for float64 arrays (once per process); returns the seconds."""
        t0 = time.perf_counter()
        x = np.full(2, 0.75)  # the values do not matter, only the types
        ks_numba(x, x, x, np.ones(len(CONSTANTS)), np.empty((N_OUT, 2)))
        return time.perf_counter() - t0

    def evaluate(self, X, V, FG, params=None, prepared=None) -> dict:
        """All outputs (``handwritten_numpy.OUTPUTS``) for arrays X, V, FG (one core)."""
        prep = prepared if prepared is not None else hn.prepare(params)
        const = constants(prep)
        X, V, FG = (np.ascontiguousarray(a, dtype=np.float64).ravel() for a in (X, V, FG))
        n = X.size
        if V.size != n or FG.size != n:
            raise ValueError("X, V, FG must have one length")
        out = np.empty((N_OUT, n))
        ks_numba(X, V, FG, const, out)
        return dict(zip(hn.OUTPUTS, out))
