"""One instant of the knee bend: the paper's Eq. 1-16 on the generated kernels.

``Model`` (a variant with one parameter set) and its ``Result``; Eq. 1 solved for the extensor
and the biarticular flexor's co-activation condition (``activation``), the region of
stabilising activations (``region``), the LaTeX of the conditions, prescribed trajectories."""
from kneestab.core import model as _model
from kneestab.core.activation import (
    ExtensorForFlexor,
    biarticular_condition,
    extensor_for_flexor,
)
from kneestab.core.latex import latex, latex_names
from kneestab.core.model import Model, ParameterInfo, variant_metadata
from kneestab.core.plausibility import Plausibility
from kneestab.core.region import ActivationRegion, activation_region
from kneestab.core.result import INPUT_UNITS, Result, finite_range, runs
from kneestab.core.trajectories import cycle_duration, knee_bend

__all__ = ["ExtensorForFlexor", "extensor_for_flexor", "biarticular_condition", "latex",
           "latex_names", "FLEXORS", "KNEES", "Model", "ParameterInfo", "variant_metadata",
           "Plausibility", "ActivationRegion", "activation_region", "INPUT_UNITS", "Result", "finite_range",
           "runs", "cycle_duration", "knee_bend"]


def __getattr__(name: str):
    """``KNEES``, ``FLEXORS``: the variant names, read from the generated metadata."""
    return getattr(_model, name)
