"""CVODES as kneestab uses it: options, status text, the integrator factory and the
variational system, for every time-varying computation (simulation, Floquet multipliers,
perturbations, sensitivities, the optimal co-activation, the leg press).

Tolerances are far below the activation splines' own error, so the kernels decide the
result; failures are reported as ``IntegrationError`` by the callers (with ``status`` naming
CVODES's reason), not printed by SUNDIALS or CasADi.
"""
from __future__ import annotations

import re

#: absolute and relative tolerance of every integration of Eq. 10
TOLERANCES = {"abstol": 1e-10, "reltol": 1e-10}
#: failures become exceptions, not console output
QUIET = {"show_eval_warnings": False, "disable_internal_warnings": True}
#: steps CVODES may take per output interval before it gives up (CV_TOO_MUCH_WORK)
MAX_STEPS = 100_000


def options(**extra) -> dict:
    """The integrator options: ``TOLERANCES``, ``QUIET``, ``MAX_STEPS``, then ``extra``."""
    return {**TOLERANCES, **QUIET, "max_num_steps": MAX_STEPS, **extra}


def integrator(name: str, dae: dict, t0, grid, **extra):
    """``casadi.integrator(name, "cvodes", dae, t0, grid, options(**extra))``."""
    import casadi as ca
    return ca.integrator(name, "cvodes", dae, t0, grid, options(**extra))


def status(exc: Exception) -> str:
    """CVODES's status name (e.g. CV_TOO_MUCH_WORK) from CasADi's error text."""
    found = re.findall(r'returned "(\w+)"', str(exc))
    return found[-1] if found else str(exc).strip().splitlines()[-1][-120:]


def forward_jacobian(y, x):
    """d y / d x by forward mode, one direction per entry of x. The kernels guard their
    divisions and square roots with if_else, and reverse mode multiplies the untaken
    branch's infinite partials by zero seeds (NaN); forward mode never does."""
    import casadi as ca
    return ca.jtimes(y, x, ca.DM.eye(x.numel()))


def variational_system(ode, x, jacobian=forward_jacobian):
    """The state of Eq. 10 with its variational equation: ``(z, rhs, A, Phi)`` with
    ``z = (x, vec Phi)``, ``rhs = (f, vec(A Phi))`` and ``A = df/dx``; integrated from
    ``Phi(t0) = I`` over one period it gives the monodromy matrix ``Phi(T)`` as an expression
    CasADi can differentiate further (adjoints of the constraints on Phi, dPhi/dp).
    ``jacobian(f, x)`` computes A."""
    import casadi as ca
    A = jacobian(ode, x)
    phi = ca.MX.sym("Phi", x.numel(), x.numel()) if isinstance(x, ca.MX) else \
        ca.SX.sym("Phi", x.numel(), x.numel())
    return ca.vertcat(x, ca.vec(phi)), ca.vertcat(ode, ca.vec(ca.mtimes(A, phi))), A, phi


IDENTITY_2 = (1.0, 0.0, 0.0, 1.0)   # vec(I) of a 2x2 Phi, column-major
