"""Prototype: the dynamics with every comparison an input (its mode), so the rhs is smooth in
the state for fixed modes."""
import casadi as ca

from derivations.dynamics import _forward_jacobian

COMPARE = (ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE)


def mode_fixed(f):
    """(f with the comparisons as an extra input, the comparisons' values)."""
    ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    flat = [ca.vertcat(*[s[j] for j in range(s.numel())]) if s.numel() else s for s in ins]
    w = [None] * f.sz_w()      # the graph with the modes as symbols
    t = [None] * f.sz_w()      # the true graph, whose comparisons are the modes
    outs = [ca.SX.zeros(f.sparsity_out(i)) for i in range(f.n_out())]
    comps, modes_syms = [], []
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        o = f.instruction_output(k)
        if op == ca.OP_CONST:
            w[o[0]] = t[o[0]] = ca.SX(f.instruction_constant(k))
        elif op == ca.OP_INPUT:
            g, nz = f.instruction_input(k)
            w[o[0]] = t[o[0]] = flat[g][nz]
        elif op == ca.OP_OUTPUT:
            a = f.instruction_input(k)
            outs[o[0]][o[1]] = w[a[0]]
        else:
            a = [w[i] for i in f.instruction_input(k)]
            b = [t[i] for i in f.instruction_input(k)]
            if len(a) == 1:
                t[o[0]] = ca.SX.unary(op, b[0])
            else:
                t[o[0]] = ca.SX.binary(op, *b)
            if op in COMPARE:
                comps.append(t[o[0]])
                m = ca.SX.sym(f"m{len(modes_syms)}")
                modes_syms.append(m)
                w[o[0]] = m
            elif len(a) == 1:
                w[o[0]] = ca.SX.unary(op, a[0])
            else:
                w[o[0]] = ca.SX.binary(op, *a)
    modes = ca.vertcat(*modes_syms)
    fixed = ca.Function(f.name() + "_fixed", [*ins, modes], outs)
    which = ca.Function(f.name() + "_modes", ins, [ca.vertcat(*comps)])
    return fixed, which


def variational_with_modes(f):
    """The per-point rhs, Jacobian, Hessian with modes, and the modes of a point."""
    fixed, which = mode_fixed(f)
    nm = fixed.size1_in(4)
    n = 2
    y = ca.SX.sym("y", n + n * n + 2)
    m = ca.SX.sym("m", nm)
    p, d = ca.SX.sym("p", f.size1_in(2)), ca.SX.sym("d", f.size1_in(3))
    x, phi = y[:n], ca.reshape(y[n:n + n * n], n, n)
    xdot = fixed(x, ca.vertcat(y[n + n * n:], 0), p, d, m)
    rhs = ca.vertcat(xdot, ca.vec(ca.mtimes(_forward_jacobian(xdot, x), phi)))
    jac = ca.sparsify(_forward_jacobian(rhs, y))
    lam = ca.SX.sym("lam", rhs.numel())
    hess = ca.sparsify(ca.triu(_forward_jacobian(ca.mtimes(jac.T, lam), y)))
    modes = ca.Function("proto_modes", [y, p, d], [which(x, ca.vertcat(y[n + n * n:], 0), p, d)])
    return (ca.Function("proto_rhs", [y, m, p, d], [rhs]), ca.Function("proto_jac", [y, m, p, d], [jac]),
            ca.Function("proto_hess", [y, m, lam, p, d], [hess]), modes)
