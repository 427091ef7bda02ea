"""Optimal coactivation: the least-effort activations that reproduce a cycle and keep it stable.

Along a periodic trajectory ``t, X, V, FG`` (one cycle sampled without its end point), Eq. 1,
``FG = Ge Ee fme - Gf Ef fmf``, fixes the extensor activation once the flexor activation is
chosen: ``Ee(Ef) = (FG + Gf fmf Ef)/(Ge fme)``. The flexor activation ``Ef(t)`` is the free
choice, and the effort of a choice is

    J = integral over one cycle of (Ee^2 + Ef^2) dt = dt * sum_i (Ee_i^2 + Ef_i^2)

(the trapezoid rule of a periodic integrand on an equally spaced grid is this plain sum).
Two notions of stability give two problems, both solved by IPOPT through ``casadi.nlpsol``:

**Frozen-time** (``frozen_time_optimum``): at every sample both activations lie in [0, 1] and
Eq. 14 holds with the model's stiffness margin k, ``Ee S - Ef B <= -k`` (so that
``m a2 <= -k < 0``; ``a1 < 0`` follows from the force-velocity damping and is checked at the
solution). Every condition is linear in ``Ef`` and the instants decouple: the admissible set
is the interval ``[Ef_low, Ef_high]`` of ``kneestab.core.region.activation_region``. The objective
per instant, ``Ee(Ef)^2 + Ef^2``, is a convex parabola in ``Ef``, so the optimum is the
projection of its vertex ``-p q/(1 + q^2)`` (``p = FG/(Ge fme)``, ``q = Gf fmf/(Ge fme)``) onto
the interval (``frozen_time_closed_form``). The vertex never lies inside: at it
``Ee = p/(1 + q^2)``, so for ``FG >= 0`` it has ``Ef <= 0`` and for ``FG < 0`` it has ``Ee < 0``;
the optimum is therefore always the lower end ``Ef_low``, which is the paper's minimal
solution (Eq. 15-16 with the margin) wherever that is feasible: under frozen-time stability
minimal activation and minimal effort coincide. Where the interval is empty at some instant
no stabilising activation exists there and ``InfeasibleError`` is raised.

**Floquet** (``floquet_optimum``): instead of Eq. 14 at every instant, the cycle as a whole
must be stable: every Floquet multiplier (eigenvalue of the monodromy matrix
``Phi = dx(T)/dx(0)`` of Eq. 10 over one period) has ``|mu| <= bound``, on a periodic orbit:
its state ``s`` at t[0] is a decision variable (within ``ORBIT_OFFSET`` of the trajectory's
``(X[0], V[0])``) constrained by ``x(T; s) = s``. Without that constraint the bound can be met
by the monodromy of a motion that does not close and drifts away.
``Ef`` is parametrised by its values at ``knots`` equally spaced knots (periodic linear
interpolation to the samples; ``0 <= Ef <= 1`` then holds iff it holds at the knots), ``Ee`` by
Eq. 1 with ``0 <= Ee <= 1`` at every sample. For a 2x2 ``Phi`` the spectral radius is at most
``r`` iff (Jury)

    |det Phi| <= r^2   and   |tr Phi| <= r + det Phi / r,

smooth constraints used instead of the eigenvalues.

The NLP is in collocation form (``collocation``): Eq. 10 with its variational equation
``Phi' = (df/dx) Phi``, ``Phi(0) = I``, is collocated at 3 Gauss-Legendre points per mesh
interval, so the orbit and ``Phi`` along it are variables and periodicity and the Jury
conditions are constraints on the last mesh state; the activations at the points are the cubic
B-splines of ``kneestab.dynamics.Activations`` through the sample values, affine in the knots.
IPOPT runs with the exact Hessian, assembled from the variant's compiled per-point Jacobian and
Hessian (``generated/<variant>_variational.c``). The mesh is the sample intervals cut at every
switch of the right-hand side (a muscle length at a corner of its force-length trapezoid,
where ``A`` jumps; V = 0, where the force-velocity relation's curvature does): first the
trajectory's, then up to ``floquet.REMESH`` times the solution orbit's own, each re-meshed
solve started from the previous solution. Without the cuts ``|mu|`` comes out 0.5 % off. After
the solve the multipliers are recomputed independently by ``kneestab.dynamics.cycle_floquet``
(CVODES) and one cycle is simulated to measure how well the activations reproduce the
trajectory (``max_deviation``). The start is chosen by CVODES monodromies
(``floquet.monodromy_function``), through ``KnotActivations``.

Implementation note: CasADi 3.8's B-spline interpolant with *parametric* values returns
correct values but zero derivatives with respect to them. B-spline interpolation is linear in
the data, so the spline is a fixed combination of numeric splines through basis columns:
``Activations.at`` does this per sample; this module per knot (``KnotActivations``, K splines
instead of one per sample); the tests check that it equals ``Activations.at`` and that its
derivatives match finite differences.

Cost: IPOPT's sparse linear algebra (MUMPS, about 30,000 variables at 600 samples) dominates;
an evaluation of the constraints and their derivatives takes 10-40 ms. Measured on the
default bend (``kneestab.knee_bend(600)``, 20 knots, a 2-core machine, two variants at a time,
2026-12-17), re-meshed solves included: 8.6 s for HJ mono (31 IPOPT iterations over 2 solves),
8.2 s HJ bi (32), 18.3 s MCR mono (55 over 3), 18.2 s MCR bi (59 over 3); the CVODES shooting
form this replaced took 23-140 s.
``timings`` records build, solve and verification; ``comparison.FLOQUET_COST`` keeps these as
progress weights. The problem is not convex: where it stops can depend on the path (HJ mono
on the default bend of 400 samples: J = 0.1265 s on the trajectory's mesh, 0.1171 s once the
mesh follows the orbit), and either optimum is checked by CVODES. The frozen-time problems
take milliseconds.

Errors: bad input raises ``kneestab.InputError``; an empty frozen-time region raises
``InfeasibleError``; a solver that stops without converging returns a result with
``converged=False`` whose ``verdict`` says so and whose ``require_converged()`` raises
``OptimisationError``.

Example (not a doctest: a Floquet solve takes seconds)::

    import kneestab
    from kneestab import optimal
    model = kneestab.Model("mcr", "bi")
    t, X, V, FG = kneestab.knee_bend(200)
    flo = optimal.floquet_optimum(model, t, X, V, FG, bound=0.9, progress=True)
    flo.require_converged().effort, flo.spectral_radius, flo.frozen_stable_fraction
    optimal.frozen_time_optimum(model, t, X, V, FG)   # InfeasibleError on this bend
    print(optimal.effort_comparison(model, t, X, V, FG).to_markdown())
"""
from kneestab.errors import InfeasibleError, OptimisationError
from kneestab.studies.optimal.comparison import COST, effort_comparison
from kneestab.studies.optimal.comparison import steps as effort_steps
from kneestab.studies.optimal.floquet import ODE_TOLERANCE, floquet_optimum, knot_matrix
from kneestab.studies.optimal.frozen import frozen_time_closed_form, frozen_time_optimum
from kneestab.studies.optimal.results import (
    DEFAULT_BOUND,
    DEFAULT_KNOTS,
    VERIFY_TOLERANCE,
    EffortComparison,
    OptimalActivations,
    effort,
)

__all__ = ["InfeasibleError", "OptimisationError", "OptimalActivations", "EffortComparison",
           "effort", "frozen_time_closed_form", "frozen_time_optimum", "floquet_optimum",
           "effort_comparison", "knot_matrix", "DEFAULT_BOUND", "DEFAULT_KNOTS",
           "VERIFY_TOLERANCE", "ODE_TOLERANCE", "COST",
           "effort_steps"]
