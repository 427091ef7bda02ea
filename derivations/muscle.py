"""Hill-type muscle (Wagner & Blickhan 2003, Eq. 6-9).

The curves are SymPy ``Function`` classes, as in ``sympy.physics.biomechanics``:
they print as compact operators in LaTeX (``f_{H,e}(v_e)``), differentiate
analytically through ``fdiff`` and expand to their full ``Piecewise`` formula
with ``doit()``. Both take the muscle's *shortening* velocity (> 0 concentric).
"""
from __future__ import annotations

import sympy as sp

v, a, b, c = sp.symbols("v a b c", real=True)
fiso, vmax, pmax, fecc = sp.symbols("f_iso v_max p_max f_ecc", positive=True)


def _suffix(sym) -> str:
    """'e' or 'f' from a muscle parameter symbol such as ``a_e``."""
    return str(sym).rsplit("_", 1)[-1]


def _curve_latex(curve, letter: str, printer, exp, prime: str = "") -> str:
    """``f_{H,e}(v)``-style operator; ``(..)^{exp}`` when the printer passes an exponent."""
    tex = (rf"f_{{{letter},{_suffix(curve.args[1])}}}{prime}"
           rf"\left({printer._print(curve.args[0])}\right)")
    return tex if exp is None else rf"\left({tex}\right)^{{{exp}}}"


# --- force-velocity ------------------------------------------------------------------------

def concentric(v, a, b, c):
    """Eq. 6: fH = c/(v + b) - a for v >= 0."""
    return c / (v + b) - a


def eccentric(v, A, B, C):
    """Eq. 7 (Van Leeuwen 1992): fH = A - C/(B - v) for v < 0."""
    return A - C / (B - v)


def eccentric_constants():
    """Solve the eccentric constants (A, B, C) of Eq. 7 from symbolic continuity.

    A = fecc*fiso is the asymptote; B, C make value and slope continuous at v = 0.
    Returns expressions in (a, b, c, fecc), fiso eliminated by Eq. (fiso = c/b - a).
    """
    A, B, C = sp.symbols("A B C", positive=True)
    fiso_abc = concentric(0, a, b, c)
    eqs = [sp.Eq(eccentric(0, A, B, C), fiso_abc),
           sp.Eq(sp.diff(eccentric(v, A, B, C), v).subs(v, 0),
                 sp.diff(concentric(v, a, b, c), v).subs(v, 0))]
    (Bs, Cs), = sp.solve(eqs, [B, C], dict=False)
    A_expr = fecc * fiso_abc
    return A_expr, sp.factor(Bs.subs(A, A_expr)), sp.factor(Cs.subs(A, A_expr))


def physiological_from_abc():
    """(fiso, vmax, pmax) in terms of (a, b, c): isometric force, zero-force velocity and
    the maximum of v*fH(v) over the concentric branch."""
    f_iso = concentric(0, a, b, c)
    v_max = sp.solve(sp.Eq(concentric(v, a, b, c), 0), v)[0]
    power = v * concentric(v, a, b, c)
    v_opt = [s for s in sp.solve(sp.diff(power, v), v) if s.subs({a: 1, b: 1, c: 4}) > 0][0]
    p_max = sp.factor(sp.simplify(power.subs(v, v_opt)))
    return f_iso, v_max, p_max


def abc_from_physiological():
    """(a, b, c) from (fiso, vmax, pmax).

    With kappa = a/fiso: a = kappa*fiso, b = kappa*vmax, c = kappa*(1+kappa)*fiso*vmax,
    and pmax/(fiso*vmax) = kappa*(sqrt(1+kappa) - sqrt(kappa))**2.  Writing
    s = sqrt(kappa/(1+kappa)) turns that ratio into (s/(1+s))**2, hence the closed form
    kappa = s**2/(1-s**2), s = sqrt(rho)/(1-sqrt(rho)), rho = pmax/(fiso*vmax) < 1/4.
    """
    rho = pmax / (fiso * vmax)
    s = sp.sqrt(rho) / (1 - sp.sqrt(rho))
    kappa = s**2 / (1 - s**2)
    return kappa * fiso, kappa * vmax, kappa * (1 + kappa) * fiso * vmax


class HillForceVelocity(sp.Function):
    """Normalised-free Hill force-velocity relation fH(v) (Eq. 6-7), in newtons.

    Arguments ``(v, a, b, c, A, B, C)``: shortening velocity, Hill constants and the
    eccentric constants of Eq. 7.
    """
    nargs = 7

    def fdiff(self, argindex=1):
        if argindex == 1:
            return HillForceVelocitySlope(*self.args)
        return sp.diff(self.doit(deep=False), self.args[argindex - 1])

    def doit(self, deep=True, **hints):
        v, a, b, c, A, B, C = [x.doit(deep=deep, **hints) if deep else x for x in self.args]
        return sp.Piecewise((concentric(v, a, b, c), v >= 0), (eccentric(v, A, B, C), True))

    def _latex(self, printer, exp=None):
        return _curve_latex(self, "H", printer, exp)


class HillForceVelocitySlope(sp.Function):
    """d fH / d v of Eq. 6-7 (N s/m); negative on both branches."""
    nargs = 7

    def doit(self, deep=True, **hints):
        v = sp.Dummy("v", real=True)
        expr = HillForceVelocity(v, *self.args[1:]).doit(deep=deep, **hints)
        return sp.diff(expr, v).subs(v, self.args[0])

    def _latex(self, printer, exp=None):
        return _curve_latex(self, "H", printer, exp, prime="'")


# --- force-length --------------------------------------------------------------------------

class ForceLength(sp.Function):
    """Trapezoidal force-length relation fl(l) in [0, 1] (Eq. 8).

    Arguments ``(l, lmin, lopt, dlopt, lmax)``; plateau on [lopt - dlopt/2, lopt + dlopt/2],
    linear ascending limb from lmin and descending limb to lmax, zero outside.
    """
    nargs = 5

    def fdiff(self, argindex=1):
        if argindex == 1:
            return ForceLengthSlope(*self.args)
        return sp.diff(self.doit(deep=False), self.args[argindex - 1])

    def doit(self, deep=True, **hints):
        l, lmin, lopt, dlopt, lmax = [x.doit(deep=deep, **hints) if deep else x for x in self.args]
        lminus, lplus = lopt - dlopt / 2, lopt + dlopt / 2
        return sp.Piecewise((0, l < lmin), ((l - lmin) / (lminus - lmin), l < lminus),
                            (1, l <= lplus), ((lmax - l) / (lmax - lplus), l < lmax), (0, True))

    def _latex(self, printer, exp=None):
        return _curve_latex(self, "l", printer, exp)


class ForceLengthSlope(sp.Function):
    """d fl / d l of Eq. 8 (1/m): piecewise constant; at a corner the value of the limb
    that starts there."""
    nargs = 5

    def doit(self, deep=True, **hints):
        l = sp.Dummy("l", real=True)
        expr = ForceLength(l, *self.args[1:]).doit(deep=deep, **hints)
        return sp.piecewise_fold(sp.diff(expr, l)).subs(l, self.args[0])

    def _latex(self, printer, exp=None):
        return _curve_latex(self, "l", printer, exp, prime="'")


CURVES = (HillForceVelocity, HillForceVelocitySlope, ForceLength, ForceLengthSlope)
