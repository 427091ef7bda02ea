"""kneestab: can muscles alone (zero-delay preflexes) stabilise a knee bend?

Wagner & Blickhan (2003), Biol. Cybern. 89:71-79, implemented from SymPy derivations
compiled to C kernels. ``Model(...).evaluate(X, V, FG)`` along a trajectory; ``latex(...)``
for the analytical conditions. The subpackages, lowest layer first: ``kernels`` (the
generated kernels), ``core`` (one instant: Eq. 1-16), ``dynamics`` (simulation, Floquet,
perturbations), ``data`` (measured trials), ``legpress`` (identification), ``studies``
(comparison, sweeps, sensitivities, optimal co-activation, trial analysis), ``report``
(figures and reports), ``demo``, ``cli``.
"""
from __future__ import annotations

from kneestab.config import VERSION as __version__
from kneestab.core import Model, Result, activation_region, knee_bend, latex, latex_names
from kneestab.dynamics import (
    FloquetResult,
    Perturbation,
    cycle_floquet,
    floquet_multipliers,
    perturbation_response,
)
from kneestab.errors import (
    ArtefactError,
    BackendWarning,
    InputError,
    IntegrationError,
    KernelError,
    KneestabError,
    NoCycleError,
    ParameterError,
    RangeError,
)

__all__ = ["Model", "Result", "latex", "latex_names", "knee_bend", "KNEES", "FLEXORS",
           "floquet_multipliers", "FloquetResult", "IntegrationError", "cycle_floquet",
           "NoCycleError", "Perturbation", "perturbation_response", "activation_region",
           "KneestabError", "InputError", "ParameterError", "RangeError", "KernelError",
           "ArtefactError", "BackendWarning", "__version__"]


def __getattr__(name: str):
    """``KNEES``, ``FLEXORS``: the variant names, read from the generated metadata when first
    asked for (importing kneestab reads no generated file)."""
    if name in ("KNEES", "FLEXORS"):
        from kneestab import core
        return getattr(core, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
