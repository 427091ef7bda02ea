"""kneestab: can muscles alone (zero-delay preflexes) stabilise a knee bend?

Wagner & Blickhan (2003), Biol. Cybern. 89:71-79, implemented from SymPy derivations
compiled to C kernels. ``Model(...).evaluate(X, V, FG)`` along a trajectory; ``latex(...)``
for the analytical conditions.
"""
from __future__ import annotations

from .errors import (ArtefactError, BackendWarning, InputError, KernelError, KneestabError,
                     ParameterError, RangeError)
from .floquet import FloquetResult, IntegrationError, floquet_multipliers
from .model import FLEXORS, KNEES, Model
from .perturb import Perturbation, perturbation_response
from .region import activation_region
from .result import Result
from .simulate import NoCycleError, cycle_floquet
from .trajectories import knee_bend

__all__ = ["Model", "Result", "latex", "latex_names", "knee_bend", "KNEES", "FLEXORS",
           "floquet_multipliers", "FloquetResult", "IntegrationError", "cycle_floquet", "NoCycleError",
           "Perturbation", "perturbation_response", "activation_region",
           "KneestabError", "InputError", "ParameterError", "RangeError", "KernelError",
           "ArtefactError", "BackendWarning"]
__version__ = "0.1.0"


def _conditions(knee: str, flexor: str) -> dict:
    from .model import _variant_meta
    return _variant_meta(knee, flexor)["latex"]


def latex_names(knee: str = "hinge", flexor: str = "mono") -> list[str]:
    """Names accepted by ``latex``."""
    return list(_conditions(knee, flexor))


def latex(name: str, knee: str = "hinge", flexor: str = "mono") -> str:
    """LaTeX (no math delimiters) of an analytical condition, e.g. ``latex("a2")``.

    Names: X, Ge, Gf, dGe_dX, fme, fmf, S, B, a1, a2, eom, eq14, case, eigenvalues, Ee, Ef,
    fH, fl, eccentric_constants, hill_constants (see ``latex_names``).
    """
    conds = _conditions(knee, flexor)
    if name not in conds:
        raise KeyError(f"no LaTeX condition {name!r}; available: {', '.join(conds)}")
    return conds[name]
