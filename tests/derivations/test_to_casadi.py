"""The SymPy -> CasADi walker: every construct, hostile symbol names, refusals."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from derivations.program import Select
from derivations.to_casadi import UnsupportedExpression, to_casadi

# names that break naive printers: keywords, dunder, casadi names, unicode, spaces
NAMES = ["lambda", "__x", "if_else", "jac", "β", "x y", "sqrt", "1a"]


def _check(expr, symbols, points):
    sx = ca.SX.sym("v", len(symbols))
    env = {s: sx[i] for i, s in enumerate(symbols)}
    fn = ca.Function("f", [sx], [to_casadi(expr, env)])
    ref = sp.lambdify(symbols, expr, modules=[{"Select": lambda c, a, b: a if c else b}, "mpmath"],
                      dummify=True)
    for p in points:
        want = np.array(sp.Matrix(ref(*p)).evalf() if isinstance(expr, sp.MatrixBase)
                        else [[float(ref(*p))]], dtype=float)
        got = np.array(fn(p).full(), dtype=float)
        np.testing.assert_allclose(got.reshape(want.shape), want, rtol=1e-14, atol=1e-300)


def test_hostile_names_and_all_constructs():
    s = [sp.Symbol(n, real=True) for n in NAMES]
    a, b, c, d = s[:4]
    exprs = [
        a**2 + b**-1 + c**sp.Rational(1, 2) - sp.sqrt(d) ** 3 + a**2.5,
        sp.sin(a) * sp.cos(b) + sp.tan(c) + sp.asin(a / 4) + sp.acos(b / 4) + sp.atan(c)
        + sp.atan2(a, b) + sp.exp(-a) + sp.log(c) + sp.Abs(a - b) + sp.sign(a - b),
        sp.Max(a, b, c) - sp.Min(a, b, d) + sp.pi + sp.E,
        sp.Piecewise((a, a > b), (b * c, sp.And(c >= d, sp.Not(a > 3))), (0, True)),
        Select(sp.Or(a < b, sp.Eq(c, d)), a - b, a + b) + Select(sp.Ne(a, b), 1, 2),
        sp.Matrix([[a, b * c], [sp.sqrt(c), Select(a <= b, 1, 0)]]),
    ]
    points = [(1.5, 0.7, 2.0, 0.3, 0, 0, 0, 0), (0.2, 0.9, 0.5, 0.5, 0, 0, 0, 0),
              (3.5, 3.1, 1.0, 1.0, 0, 0, 0, 0)]
    for e in exprs:
        _check(e, list(s), points)


def test_shared_subexpressions_become_one_node():
    x = sp.Symbol("x", real=True)
    big = sp.sin(x) ** 2 + sp.cos(x) * sp.sin(x)
    sx = ca.SX.sym("x")
    f = ca.Function("f", [sx], [to_casadi(big * big + big, {x: sx})])
    assert f.n_instructions() < 12  # sin and cos computed once


@pytest.mark.parametrize("bad,match", [
    (sp.Heaviside(sp.Symbol("x", real=True)), "Heaviside is forbidden"),
    (sp.DiracDelta(sp.Symbol("x", real=True)), "DiracDelta is forbidden"),
    (sp.zoo * sp.Symbol("x", real=True), "non-finite constant"),
    (sp.Piecewise((1, sp.Symbol("x", real=True) > 0)), "without an otherwise branch"),
    (sp.Function("g")(sp.Symbol("x", real=True)), "no CasADi translation for g"),
    (sp.Symbol("y", real=True), "free symbol y"),
])
def test_refusals(bad, match):
    x = sp.Symbol("x", real=True)
    with pytest.raises(UnsupportedExpression, match=match):
        to_casadi(bad, {x: ca.SX.sym("x")})
