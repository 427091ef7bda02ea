"""The equation of motion (Eq. 10) as a first-order ODE, for forward simulation (beyond the paper).

    dX/dt = V,   dV/dt = (FG_model + F_ext) / m - g,   FG_model = Ge Ee fme - Gf Ef fmf  (Eq. 1)

with state x = (X, V), inputs u = (Ee, Ef, F_ext) and the variant's parameters and derived
quantities. FG_model comes from the sample kernel run with prescribed activations, so the
ODE is the same SymPy derivation the stability analysis uses; F_ext is an external vertical
force on the mass (a perturbation: the paper's "stone or pothole").

Besides the ODE itself, the C holds the derivatives an implicit integrator with forward
sensitivities asks for: the Jacobian, the forward derivative and the forward derivative of
that (CVODES's Jacobian-times-vector of the sensitivity system). CasADi's ``external`` finds
them by name (``jac_<f>``, ``fwd1_<f>``, ``fwd1_fwd1_<f>``).
"""
from __future__ import annotations

import casadi as ca

STATE = ["X", "V"]
INPUTS = ["Ee", "Ef", "F_ext"]


def dynamics_function(variant, sample_fn: ca.Function) -> ca.Function:
    """Eq. 10 from the sample kernel: (x, u, params, derived) -> dx/dt."""
    params = list(variant.p)
    x = ca.SX.sym("x", len(STATE))
    u = ca.SX.sym("u", len(INPUTS))
    p = ca.SX.sym("p", len(params))
    d = ca.SX.sym("d", len(variant.derived_names))
    # prescribed = 1: the activation selection folds away, only Eq. 1's path remains
    out = sample_fn(ca.vertcat(x[0], x[1], 0, u[0], u[1], 1), p, d)
    FG = out[variant.sample.output_names.index("FG_model")]
    m, g = p[params.index("m")], p[params.index("g")]
    xdot = ca.vertcat(x[1], (FG + u[2]) / m - g)
    return ca.Function(f"{variant.name}_dynamics", [x, u, p, d], [xdot],
                       ["x", "u", "params", "derived"], ["xdot"])


def with_derivatives(f: ca.Function) -> list[ca.Function]:
    """The ODE and the derivatives CVODES uses with forward sensitivities."""
    fwd = f.forward(1)
    return [f, f.jacobian(), fwd, fwd.forward(1)]


def _forward_jacobian(y, x):
    """d y / d x by forward mode: the kernels guard divisions and square roots with if_else,
    and reverse mode multiplies the untaken branch's infinite partials by zero (NaN)."""
    return ca.jtimes(y, x, ca.DM.eye(x.numel()))


#: CasADi's comparisons: each one becomes a mode in ``with_modes``
COMPARISONS = (ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE)


def with_modes(f: ca.Function) -> tuple[ca.Function, ca.Function]:
    """``f`` with its branches fixed from outside: ``(fixed, modes)`` where ``fixed`` has an
    extra last input, the value (0 or 1) of each comparison in ``f`` in the order of its
    algorithm, and ``modes`` (the inputs of ``f``) computes those values.

    ``fixed(..., modes(...)) = f(...)``; with the modes held, ``fixed`` is smooth in the
    state: each piecewise law (the force-length segment of Eq. 8, concentric or eccentric)
    continues its branch's formula beyond the switch. The algorithm is rebuilt instruction by
    instruction twice, once with the comparisons as symbols and once as they are."""
    inputs = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    nonzeros = [[x[j] for j in range(x.numel())] for x in inputs]
    outputs = [ca.SX.zeros(f.sparsity_out(i)) for i in range(f.n_out())]
    held, true = [None] * f.sz_w(), [None] * f.sz_w()   # the two work vectors
    symbols, comparisons = [], []
    for k in range(f.n_instructions()):
        op, out = f.instruction_id(k), f.instruction_output(k)
        if op == ca.OP_CONST:
            held[out[0]] = true[out[0]] = ca.SX(f.instruction_constant(k))
        elif op == ca.OP_INPUT:
            group, nz = f.instruction_input(k)
            held[out[0]] = true[out[0]] = nonzeros[group][nz]
        elif op == ca.OP_OUTPUT:
            outputs[out[0]][out[1]] = held[f.instruction_input(k)[0]]
        else:
            args = f.instruction_input(k)
            apply = ca.SX.unary if len(args) == 1 else ca.SX.binary
            true[out[0]] = apply(op, *(true[i] for i in args))
            if op in COMPARISONS:
                comparisons.append(true[out[0]])
                symbols.append(ca.SX.sym(f"mode_{len(symbols)}"))
                held[out[0]] = symbols[-1]
            else:
                held[out[0]] = apply(op, *(held[i] for i in args))
    modes = ca.vertcat(*symbols)
    fixed = ca.Function(f"{f.name()}_held", [*inputs, modes], outputs,
                        [*f.name_in(), "modes"], f.name_out())
    return fixed, ca.Function(f"{f.name()}_modes", inputs, [ca.vertcat(*comparisons)],
                              f.name_in(), ["modes"])


def variational_functions(f: ca.Function) -> list[ca.Function]:
    """Eq. 10 with its variational equation at one instant, for the collocation form of the
    Floquet problem: with ``y = (x, vec Phi, Ee, Ef)`` (F_ext = 0) and the branches of the
    piecewise laws held at ``modes`` (``with_modes``: the NLP is smooth on its mesh),

        <variant>_variational(y, modes, params, derived)   -> (dx/dt, vec(A Phi)), A = df/dx
        <variant>_variational_jacobian(y, modes, params, derived)  -> d rhs / d y
        <variant>_variational_hessian(y, modes, lam, params, derived)
                                                      -> upper triangle of d2 (lam . rhs) / dy2
        <variant>_variational_modes(y, params, derived)    -> the modes at y

    all by forward mode."""
    name = f.name().removesuffix("_dynamics")
    held, modes_of = with_modes(f)
    y = ca.SX.sym("y", len(STATE) + len(STATE) ** 2 + 2)
    modes = ca.SX.sym("modes", held.size1_in(4))
    p, d = ca.SX.sym("p", f.size1_in(2)), ca.SX.sym("d", f.size1_in(3))
    n = len(STATE)
    x, phi = y[:n], ca.reshape(y[n:n + n * n], n, n)
    u = ca.vertcat(y[n + n * n:], 0)
    xdot = held(x, u, p, d, modes)
    rhs = ca.vertcat(xdot, ca.vec(ca.mtimes(_forward_jacobian(xdot, x), phi)))
    jac = ca.sparsify(_forward_jacobian(rhs, y))   # drop the structural zeros
    lam = ca.SX.sym("lam", rhs.numel())
    hess = ca.sparsify(ca.triu(_forward_jacobian(ca.mtimes(jac.T, lam), y)))
    return [ca.Function(f"{name}_variational", [y, modes, p, d], [rhs],
                        ["y", "modes", "params", "derived"], ["rhs"]),
            ca.Function(f"{name}_variational_jacobian", [y, modes, p, d], [jac],
                        ["y", "modes", "params", "derived"], ["jacobian"]),
            ca.Function(f"{name}_variational_hessian", [y, modes, lam, p, d], [hess],
                        ["y", "modes", "lam", "params", "derived"], ["hessian"]),
            ca.Function(f"{name}_variational_modes", [y, p, d], [modes_of(x, u, p, d)],
                        ["y", "params", "derived"], ["modes"])]
