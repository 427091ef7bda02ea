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


def variational_functions(f: ca.Function) -> list[ca.Function]:
    """Eq. 10 with its variational equation at one instant, for the collocation form of the
    Floquet problem: with ``y = (x, vec Phi, Ee, Ef)`` (F_ext = 0),

        <variant>_variational(y, params, derived)           -> (dx/dt, vec(A Phi)), A = df/dx
        <variant>_variational_jacobian(y, params, derived)  -> d rhs / d y
        <variant>_variational_hessian(y, lam, params, derived)
                                                             -> upper triangle of d2 (lam . rhs) / dy2

    all by forward mode."""
    name = f.name().removesuffix("_dynamics")
    y = ca.SX.sym("y", len(STATE) + len(STATE) ** 2 + 2)
    p, d = ca.SX.sym("p", f.size1_in(2)), ca.SX.sym("d", f.size1_in(3))
    n = len(STATE)
    x, phi = y[:n], ca.reshape(y[n:n + n * n], n, n)
    xdot = f(x, ca.vertcat(y[n + n * n:], 0), p, d)
    rhs = ca.vertcat(xdot, ca.vec(ca.mtimes(_forward_jacobian(xdot, x), phi)))
    jac = ca.sparsify(_forward_jacobian(rhs, y))   # drop the structural zeros
    lam = ca.SX.sym("lam", rhs.numel())
    hess = ca.sparsify(ca.triu(_forward_jacobian(ca.mtimes(jac.T, lam), y)))
    return [ca.Function(f"{name}_variational", [y, p, d], [rhs],
                        ["y", "params", "derived"], ["rhs"]),
            ca.Function(f"{name}_variational_jacobian", [y, p, d], [jac],
                        ["y", "params", "derived"], ["jacobian"]),
            ca.Function(f"{name}_variational_hessian", [y, lam, p, d], [hess],
                        ["y", "lam", "params", "derived"], ["hessian"])]
