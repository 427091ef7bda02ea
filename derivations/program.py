"""Straight-line programs of SymPy assignments: the form in which every kernel is derived.

A kernel is a list of steps, each defining one symbol from inputs and earlier symbols.
Keeping intermediate quantities (G_e, f_me, S, ...) as symbols keeps each SymPy expression
small (SymPy slows down badly on large expressions) and lets the backends share them: CasADi's graph then does the
common-subexpression work. One program has three executors: CasADi SX (``to_casadi``),
NumPy and mpmath (``evaluate``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


class Select(sp.Function):
    """Inert ``if cond then a else b`` (printed as CasADi ``if_else`` / ``numpy.where``).

    Used instead of ``Piecewise`` for the case logic of Table 1: a ``Piecewise`` whose
    condition holds another ``Piecewise`` can make SymPy hang.
    """
    nargs = 3
    is_real = True  # only ever selects between real values

    @classmethod
    def eval(cls, cond, a, b):
        if cond is sp.true:
            return a
        if cond is sp.false:
            return b
        return None

    def doit(self, deep=True, **hints):
        cond, a, b = [x.doit(deep=deep, **hints) if deep else x for x in self.args]
        return sp.Piecewise((a, cond), (b, True))

    def _latex(self, printer, exp=None):
        tex = printer._print(self.doit(deep=False))
        return tex if exp is None else r"\left(" + tex + r"\right)^{" + exp + "}"


#: Marks a value that does not exist (e.g. no finite activation reproduces FG); NaN in kernels.
UNDEFINED = sp.Symbol("undefined", real=True)


def as_flag(cond):
    """A boolean condition as a 0/1 number (kernel outputs are all real)."""
    return Select(cond, sp.Integer(1), sp.Integer(0))


@dataclass(frozen=True)
class Assign:
    """``symbol := expr`` (expr in inputs and earlier symbols)."""
    symbol: sp.Symbol
    expr: sp.Expr


@dataclass(frozen=True)
class Newton:
    """``symbol := root of residual(symbol)`` by a fixed number of Newton steps from ``guess``.

    Unrolled in the kernel (an SX ``rootfinder`` cannot be code-generated);
    the step count is chosen so the residual reaches machine precision over the valid range,
    which the tests check.
    """
    symbol: sp.Symbol
    residual: sp.Expr
    guess: sp.Expr
    steps: int

    @property
    def slope(self) -> sp.Expr:
        return sp.diff(self.residual, self.symbol)


@dataclass
class Program:
    """A kernel: named input groups, ordered steps, named outputs (symbols)."""
    name: str
    inputs: list[tuple[str, list[sp.Symbol]]]
    steps: list[Assign | Newton] = field(default_factory=list)
    outputs: list[sp.Symbol] = field(default_factory=list)

    def assign(self, name: str, expr, **assumptions) -> sp.Symbol:
        sym = sp.Symbol(name, real=True, **assumptions)
        self.steps.append(Assign(sym, sp.sympify(expr)))
        return sym

    def newton(self, name: str, residual_of, guess, steps: int) -> sp.Symbol:
        """``residual_of(q)`` builds the residual in the unknown ``q``."""
        sym = sp.Symbol(name, real=True)
        self.steps.append(Newton(sym, sp.sympify(residual_of(sym)), sp.sympify(guess), steps))
        return sym

    def definitions(self) -> dict[sp.Symbol, sp.Expr]:
        return {s.symbol: s.expr for s in self.steps if isinstance(s, Assign)}

    @property
    def output_names(self) -> list[str]:
        return [str(s) for s in self.outputs]
