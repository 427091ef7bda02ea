"""Run a ``Program`` with ``sympy.lambdify``: NumPy (vectorised) or mpmath (high precision).

The reference the tests compare the kernels with, and the ``lambdify`` contender of the
benchmark: the very same SymPy expressions, the same Newton inversion, CSE per step.
"""
from __future__ import annotations

import functools

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from .muscle import CURVES
from .program import UNDEFINED, Assign, Program, Select


def _expand(expr):
    """Curves and Select to Piecewise: lambdify prints Piecewise for both modules."""
    return expr.replace(lambda e: isinstance(e, CURVES + (Select,)), lambda e: e.doit(deep=False))


class _WherePrinter(NumPyPrinter):
    """Piecewise as nested ``numpy.where``: ``numpy.select`` rejects scalar conditions."""

    def _print_Piecewise(self, expr):
        out = None
        for value, cond in reversed(expr.args):
            if out is None:
                out = self._print(value)
            else:
                out = (f"numpy.where({self._print(cond)}, {self._print(value)}, {out})")
        return out


def _lambdify(args, expr, module, cse):
    if module == "numpy":
        return sp.lambdify(args, expr, modules=[{"functools": functools}, "numpy"], cse=cse,
                           printer=_WherePrinter)
    return sp.lambdify(args, expr, modules=module, cse=cse)


class Lambdified:
    """A program compiled step by step with ``lambdify`` for one module."""

    def __init__(self, program: Program, module: str = "numpy", cse: bool = True):
        self.program, self.module = program, module
        self.steps = []
        known = [UNDEFINED] + [s for _, group in program.inputs for s in group]
        for step in program.steps:
            if isinstance(step, Assign):
                fn = _lambdify(known, _expand(step.expr), module, cse)
                self.steps.append(("assign", step.symbol, fn, None, None))
            else:
                args = known + [step.symbol]
                guess = _lambdify(known, _expand(step.guess), module, cse)
                res = _lambdify(args, _expand(step.residual), module, cse)
                slope = _lambdify(args, _expand(step.slope), module, cse)
                self.steps.append(("newton", step.symbol, guess, (res, slope), step.steps))
            known.append(step.symbol)

    def __call__(self, **groups):
        """``groups``: input group name -> sequence of values (arrays or mpf) in symbol order.
        Returns the output vector (list, one entry per output)."""
        values = [float("nan") if self.module == "numpy" else _mp_nan()]
        values += _flat_inputs(self.program, groups)
        env = {}
        for kind, sym, fn, extra, steps in self.steps:
            if kind == "assign":
                val = fn(*values)
            else:
                res, slope = extra
                val = fn(*values)
                for _ in range(steps):
                    val = val - res(*values, val) / slope(*values, val)
            if self.module == "numpy":
                val = np.broadcast_to(np.asarray(val, dtype=float), np.shape(values[1])).copy() \
                    if np.ndim(values[1]) else val
            values.append(val)
            env[sym] = val
        return [env[s] if s in env else values[1 + _input_index(self.program, s)]
                for s in self.program.outputs]


def _flat_inputs(program: Program, groups: dict) -> list:
    """The input groups' values, checked and concatenated in the program's order."""
    values = []
    for name, symbols in program.inputs:
        given = list(groups[name])
        if len(given) != len(symbols):
            raise ValueError(f"{name}: expected {len(symbols)} values, got {len(given)}")
        values += given
    return values


def _input_index(program, sym):
    flat = [s for _, group in program.inputs for s in group]
    return flat.index(sym)


def _mp_nan():
    import mpmath
    return mpmath.mpf("nan")


@functools.cache
def lambdified(variant_key: tuple[str, str], kernel: str, module: str = "numpy",
               cse: bool = True) -> Lambdified:
    from .variant import Variant
    variant = Variant(*variant_key)
    return Lambdified(getattr(variant, kernel), module, cse)


class ProgramFunction:
    """A whole program printed as one Python function (SymPy's printers, one ``exec``).

    Much cheaper to build than one ``lambdify`` per step for programs of thousands of steps
    (the moving-centre knee); used for the high-precision mpmath references of the tests.
    """

    def __init__(self, program: Program, module: str = "mpmath"):
        import mpmath
        from sympy.printing.pycode import MpmathPrinter

        self.program = program
        printer = MpmathPrinter({"fully_qualified_modules": True}) if module == "mpmath" \
            else _WherePrinter({"fully_qualified_modules": True})
        inputs = [s for _, group in program.inputs for s in group]
        names = {UNDEFINED: sp.Symbol("v_undefined", real=True)}
        for i, s in enumerate(inputs):
            names[s] = sp.Symbol(f"v_in{i}", real=True)
        lines = []
        temporaries = sp.numbered_symbols("t_", real=True)

        def emit(expr, indent="    "):
            """Print ``expr`` after common-subexpression elimination (a big expression
            printed as one line is slow for Python to compile); returns the final text."""
            reps, (reduced,) = sp.cse(_expand(expr).xreplace(names), symbols=temporaries)
            for sym, sub in reps:
                lines.append(f"{indent}{sym} = {printer.doprint(sub)}")
            return printer.doprint(reduced)

        for k, step in enumerate(program.steps):
            target = sp.Symbol(f"v_{k}", real=True)
            if isinstance(step, Assign):
                lines.append(f"    {target} = {emit(step.expr)}")
            else:
                lines.append(f"    {target} = {emit(step.guess)}")
                lines.append(f"    for _ in range({step.steps}):")
                names[step.symbol] = target
                res, slope = emit(step.residual, " " * 8), emit(step.slope, " " * 8)
                lines.append(f"        {target} = {target} - ({res}) / ({slope})")
            names[step.symbol] = target
        args = ", ".join(str(names[s]) for s in inputs)
        outs = ", ".join(str(names[s]) for s in program.outputs)
        nan = "mpmath.mpf('nan')" if module == "mpmath" else "float('nan')"
        source = (f"def program({args}):\n    v_undefined = {nan}\n" + "\n".join(lines)
                  + f"\n    return [{outs}]\n")
        namespace = {"mpmath": mpmath, "numpy": np, "functools": functools}
        exec(compile(source, f"<{program.name}>", "exec"), namespace)
        self._fn = namespace["program"]

    def __call__(self, **groups):
        return self._fn(*_flat_inputs(self.program, groups))


@functools.cache
def program_function(variant_key: tuple[str, str], kernel: str, module: str = "mpmath"):
    from .variant import Variant
    return ProgramFunction(getattr(Variant(*variant_key), kernel), module)
