"""The knee bend in time: CVODES on Eq. 10 with prescribed activation courses.

``cvodes`` (the one set-up of the integrator and the variational system), ``activations``
(spline courses), ``simulate``, ``floquet`` (multipliers of a periodic A(t) and of a simulated
cycle, on its periodic orbit) and ``perturb`` (steps and impulses, and the recovery)."""
from kneestab.dynamics.activations import Activations, check_periodic
from kneestab.dynamics.floquet import (
    ORBIT_OFFSET,
    CycleFloquet,
    FloquetResult,
    cycle_floquet,
    floquet_multipliers,
    monodromy,
)
from kneestab.dynamics.perturb import Perturbation, Response, perturbation_response
from kneestab.dynamics.simulate import Segments, Simulation, equation_of_motion, simulate

__all__ = ["ORBIT_OFFSET", "Activations", "check_periodic", "CycleFloquet", "FloquetResult",
           "cycle_floquet", "floquet_multipliers", "monodromy", "Perturbation", "Response",
           "perturbation_response", "Segments", "Simulation", "equation_of_motion", "simulate"]
