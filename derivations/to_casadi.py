"""SymPy -> CasADi SX.

A direct tree walk rather than ``lambdify(modules=casadi)`` with a printer: it maps
``Piecewise``/``Select`` to ``if_else``, ``Max``/``Min`` to ``fmax``/``fmin``, logic to
``logic_and``/..., and it memoises sub-trees so a sub-expression used twice becomes one SX
node (a string-printed lambda would rebuild it). ``DiracDelta``/``Heaviside`` are refused:
branches must be ``Piecewise``.
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from .muscle import CURVES
from .program import UNDEFINED, Assign, Newton, Program, Select

_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.asin: ca.asin, sp.acos: ca.acos,
    sp.atan: ca.atan, sp.exp: ca.exp, sp.log: ca.log, sp.Abs: ca.fabs, sp.sign: ca.sign,
    sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh,
}
_RELATIONAL = {
    sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
    sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b,
    sp.Equality: lambda a, b: a == b, sp.Unequality: lambda a, b: a != b,
}


class UnsupportedExpression(TypeError):
    pass


def _fold(op, items):
    out = items[0]
    for item in items[1:]:
        out = op(out, item)
    return out


def _integer_power(base, n: int):
    """base**n by repeated squaring: CasADi would print ``pow``, a slow libm call."""
    if n < 0:
        return 1 / _integer_power(base, -n)
    result, square = None, base
    while n:
        if n & 1:
            result = square if result is None else result * square
        n >>= 1
        if n:
            square = square * square
    return ca.SX(1) if result is None else result


def _power(base, exponent: sp.Expr):
    if exponent.is_Integer:
        return _integer_power(base, int(exponent))
    if exponent.is_Rational and exponent.q == 2:  # x**(k/2) = sqrt(x)**k
        return _integer_power(ca.sqrt(base), int(exponent.p))
    return base ** float(exponent)


def to_casadi(expr: sp.Expr, env: dict, memo: dict | None = None):
    """Convert ``expr`` (a scalar, boolean or matrix); ``env`` maps SymPy symbols to SX."""
    memo = {} if memo is None else memo

    def walk(e):
        if isinstance(e, sp.MatrixBase):  # mutable matrices are unhashable: no memo
            return ca.blockcat([[walk(x) for x in e.row(i)] for i in range(e.rows)])
        if e in env:
            return env[e]
        if e in memo:
            return memo[e]
        out = convert(e)
        memo[e] = out
        return out

    def convert(e):
        if isinstance(e, sp.Symbol):
            raise UnsupportedExpression(f"free symbol {e} has no value")
        if e is sp.true:
            return ca.SX(1)
        if e is sp.false:
            return ca.SX(0)
        if e in (sp.oo, -sp.oo, sp.zoo, sp.nan):
            raise UnsupportedExpression(f"non-finite constant {e} (use UNDEFINED on purpose)")
        if e.is_Number or isinstance(e, sp.NumberSymbol):
            return ca.SX(float(e))
        if isinstance(e, (sp.DiracDelta, sp.Heaviside)):
            raise UnsupportedExpression(f"{e.func.__name__} is forbidden: use Piecewise")
        if isinstance(e, sp.Add):
            return _fold(lambda x, y: x + y, [walk(a) for a in e.args])
        if isinstance(e, sp.Mul):
            return _fold(lambda x, y: x * y, [walk(a) for a in e.args])
        if isinstance(e, sp.Pow):
            return _power(walk(e.base), e.exp)
        if e.func in _UNARY:
            return _UNARY[e.func](walk(e.args[0]))
        if isinstance(e, sp.atan2):
            return ca.atan2(walk(e.args[0]), walk(e.args[1]))
        if isinstance(e, sp.Max):
            return _fold(ca.fmax, [walk(a) for a in e.args])
        if isinstance(e, sp.Min):
            return _fold(ca.fmin, [walk(a) for a in e.args])
        if type(e) in _RELATIONAL:
            return _RELATIONAL[type(e)](walk(e.lhs), walk(e.rhs))
        if isinstance(e, sp.And):
            return _fold(ca.logic_and, [walk(a) for a in e.args])
        if isinstance(e, sp.Or):
            return _fold(ca.logic_or, [walk(a) for a in e.args])
        if isinstance(e, sp.Not):
            return ca.logic_not(walk(e.args[0]))
        if isinstance(e, Select):
            return ca.if_else(walk(e.args[0]), walk(e.args[1]), walk(e.args[2]))
        if isinstance(e, sp.Piecewise):
            out = None
            for value, cond in reversed(e.args):
                if out is None:
                    if cond is not sp.true:
                        raise UnsupportedExpression("Piecewise without an otherwise branch")
                    out = walk(value)
                else:
                    out = ca.if_else(walk(cond), walk(value), out)
            return out
        if isinstance(e, CURVES):
            return walk(e.doit(deep=False))
        raise UnsupportedExpression(f"no CasADi translation for {e.func.__name__}: {e}")

    return walk(expr if isinstance(expr, sp.MatrixBase) else sp.sympify(expr))


def run_program(program: Program, inputs: dict[str, ca.SX]) -> dict[sp.Symbol, ca.SX]:
    """Execute a program on SX input vectors; returns the value of every symbol."""
    env: dict = {UNDEFINED: ca.SX(float("nan"))}
    for group, symbols in program.inputs:
        vec = inputs[group]
        for i, sym in enumerate(symbols):
            env[sym] = vec[i]
    memo: dict = {}
    for step in program.steps:
        if isinstance(step, Assign):
            env[step.symbol] = to_casadi(step.expr, env, memo)
        elif isinstance(step, Newton):
            q = to_casadi(step.guess, env, memo)
            for _ in range(step.steps):
                local = dict(env)
                local[step.symbol] = q
                q = q - to_casadi(step.residual, local) / to_casadi(step.slope, local)
            env[step.symbol] = q
    return env


def casadi_function(program: Program) -> ca.Function:
    """The program as a CasADi Function: one dense input vector per group, one output."""
    inputs = {name: ca.SX.sym(name, len(symbols)) for name, symbols in program.inputs}
    env = run_program(program, inputs)
    out = ca.vertcat(*[env[s] for s in program.outputs])
    return ca.Function(program.name, [inputs[name] for name, _ in program.inputs], [out],
                       [name for name, _ in program.inputs], ["out"], {"cse": True})
