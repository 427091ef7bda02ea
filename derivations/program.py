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
    slope: sp.Expr  # d residual / d symbol
    guess: sp.Expr
    steps: int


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

    def namer(self, prefix: str):
        """A ``let(name, expr)`` that assigns program symbols ``prefix_name``: geometry built
        through it stays a chain of small expressions."""
        return lambda name, expr: self.assign(f"{prefix}_{name}", expr)

    def newton(self, name: str, residual_of, guess, steps: int) -> sp.Symbol:
        """``residual_of(q)`` builds the residual in the unknown ``q``."""
        sym = sp.Symbol(name, real=True)
        residual = sp.sympify(residual_of(sym))
        self.steps.append(Newton(sym, residual, sp.diff(residual, sym), sp.sympify(guess), steps))
        return sym

    def inputs_of(self, expr) -> set[sp.Symbol]:
        """The input symbols ``expr`` depends on, through the program's definitions."""
        defs = {s.symbol: (s.expr if isinstance(s, Assign) else s.residual + s.guess)
                for s in self.steps}
        seen, todo, found = set(), list(sp.sympify(expr).free_symbols), set()
        while todo:
            sym = todo.pop()
            if sym in seen:
                continue
            seen.add(sym)
            if sym in defs:
                todo.extend(defs[sym].free_symbols)
            else:
                found.add(sym)
        return found

    def definitions(self) -> dict[sp.Symbol, sp.Expr]:
        return {s.symbol: s.expr for s in self.steps if isinstance(s, Assign)}

    @property
    def output_names(self) -> list[str]:
        return [str(s) for s in self.outputs]


class Jets:
    """Values with first and second derivatives along a program (forward chain rule).

    ``assign(name, expr)`` defines ``name`` and, from SymPy's partial derivatives of ``expr``
    with respect to the symbols it uses, ``name_d`` and ``name_dd`` (d/dq, d2/dq2). Each
    expression stays small however deep the geometry, where differentiating one explicit
    formula twice would blow up.
    """

    def __init__(self, prog: Program, q: sp.Symbol, prefix: str = ""):
        self.prog, self.q, self.prefix = prog, q, prefix
        self.first: dict = {q: sp.Integer(1)}
        self.second: dict = {q: sp.Integer(0)}

    def assign(self, name: str, expr) -> sp.Symbol:
        expr = sp.sympify(expr)
        name = self.prefix + name
        sym = self.prog.assign(name, expr)
        deps = sorted((u for u in expr.free_symbols if u in self.first), key=str)
        grad = {u: sp.diff(expr, u) for u in deps}
        d1 = sp.Add(*[grad[u] * self.first[u] for u in deps])
        d2 = sp.Add(*[sp.diff(grad[u], v) * self.first[u] * self.first[v]
                      for u in deps for v in deps],
                    *[grad[u] * self.second[u] for u in deps])
        self.first[sym] = self.prog.assign(f"{name}_d", d1)
        self.second[sym] = self.prog.assign(f"{name}_dd", d2)
        return sym

    def d(self, sym):
        return self.first[sym]

    def dd(self, sym):
        return self.second[sym]


def inline(expr, definitions: dict):
    """Substitute program definitions until only inputs remain (explicit formula)."""
    for _ in range(len(definitions) + 1):
        new = expr.xreplace(definitions)
        if new == expr:
            return expr
        expr = new
    return expr


def hoist_invariants(prepare: Program, sample: Program, group: str = "derived") -> list[str]:
    """Move every parameter-only sub-expression of ``sample`` into ``prepare``.

    A kernel called per sample would otherwise recompute r/ko, lo*lu, 1/(lmax - l+), ... at
    every instant. Maximal sub-expressions whose symbols are all inputs other than the
    per-sample group (parameters and derived quantities), including parameter-only factors
    of a sum or product, become new symbols ``hoisted_k``: assigned in ``prepare`` and added
    to the ``group`` input of ``sample``. Booleans are left in place. Returns the new names.
    """
    names = {name for name, _ in sample.inputs}
    fixed = {s for name, group_syms in sample.inputs if name != "sample" for s in group_syms}
    table: dict[sp.Expr, sp.Symbol] = {}

    def invariant(e):
        return isinstance(e, sp.Expr) and not e.is_Atom and e.free_symbols and \
            e.free_symbols <= fixed

    def name_for(e):
        if e not in table:
            table[e] = sp.Symbol(f"hoisted_{len(table)}", real=True)
        return table[e]

    def visit(e):
        if e.is_Atom:
            return e
        if invariant(e):
            return name_for(e)
        if isinstance(e, (sp.Add, sp.Mul)):
            inv = [a for a in e.args if a.free_symbols and a.free_symbols <= fixed]
            rest = [visit(a) for a in e.args if a not in inv]
            if len(inv) > 1 or (inv and not inv[0].is_Atom):
                return e.func(name_for(e.func(*inv)), *rest)
            return e.func(*inv, *rest)
        return e.func(*[visit(a) for a in e.args])

    steps = []
    for step in sample.steps:
        if isinstance(step, Assign):
            steps.append(Assign(step.symbol, visit(step.expr)))
        else:
            steps.append(Newton(step.symbol, visit(step.residual), visit(step.slope),
                                visit(step.guess), step.steps))
    sample.steps = steps
    assert group in names
    for expr, sym in table.items():
        prepare.steps.append(Assign(sym, expr))
    sample.inputs = [(name, syms + list(table.values()) if name == group else syms)
                     for name, syms in sample.inputs]
    return [str(s) for s in table.values()]
