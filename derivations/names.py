"""The vocabulary the runtime reads from the generated metadata: the meaning, unit and kind of
every kernel output, the names of the variants and of the chain-rule terms of S and B.

Written into ``generated/names.json`` and each ``<variant>.json`` by ``make derive``;
``kneestab`` reads it from there and restates none of it.
"""
from __future__ import annotations

from .variant import FLEXORS, GEOMETRIES, KINEMATICS, SAMPLE_INPUTS, TERMS

#: sample-kernel output -> (unit, meaning); every output is one number per sample
SAMPLE_FIELDS = {
    "knee_coordinate": ("rad", "knee coordinate q from the in-kernel Newton inversion of X(q) "
                               "(hinge: patella angle beta)"),
    "knee_angle": ("rad", "knee angle alpha (pi = straight)"),
    "flexion": ("rad", "knee flexion pi - alpha"),
    "newton_residual": ("m", "X(q) - X after the inversion"),
    "Ge": ("1", "extensor geometric function -dl_e/dX (Eq. 3)"),
    "Gf": ("1", "flexor geometric function dl_f/dX (Eq. 4)"),
    "dGe_dX": ("1/m", "dGe/dX (Eq. 5)"),
    "dGf_dX": ("1/m", "dGf/dX (Eq. 5)"),
    "lme": ("m", "extensor muscle length"),
    "lmf": ("m", "flexor muscle length"),
    "vme": ("m/s", "extensor shortening velocity Ge*V"),
    "vmf": ("m/s", "flexor shortening velocity"),
    "fle": ("1", "extensor force-length factor (Eq. 8)"),
    "flf": ("1", "flexor force-length factor (Eq. 8)"),
    "fHe": ("N", "extensor force-velocity force (Eq. 6-7)"),
    "fHf": ("N", "flexor force-velocity force (Eq. 6-7)"),
    "fme": ("N", "maximal extensor force fl*fH (Eq. 9)"),
    "fmf": ("N", "maximal flexor force fl*fH (Eq. 9)"),
    "S": ("N/m", "d(Ge*fme)/dX"),
    "B": ("N/m", "d(Gf*fmf)/dX"),
    **{f"{n}_{t}": ("N/m", f"{t.replace('_', '-')} term of {n}: {n} = geometry + "
                             "force_length + force_velocity")
       for n in ("S", "B") for t in TERMS},
    "case": ("", "Table 1 case 1..4"),
    "Ee": ("1", "extensor activation used"),
    "Ef": ("1", "flexor activation used"),
    "a1": ("1/s", "dVdot/dV (Eq. 11)"),
    "a2": ("1/s^2", "dVdot/dX (Eq. 11)"),
    "solvable": ("", "some finite activation reproduces FG (extensor force > 0)"),
    "eig1_re": ("1/s", "real part of the eigenvalue with the larger real part (Eq. 12)"),
    "eig1_im": ("1/s", "its imaginary part"),
    "eig2_re": ("1/s", "real part of the other eigenvalue (Eq. 12)"),
    "eig2_im": ("1/s", "its imaginary part"),
    "feasible": ("", "activations in [0, 1] and (minimal mode) the Eq. 14 margin met"),
    "stable": ("", "a1 < 0 and a2 < 0 (Eq. 13)"),
    "FG_model": ("N", "Ge*Ee*fme - Gf*Ef*fmf (Eq. 1)"),
}
#: outputs that are integers or flags (0/1) rather than real numbers
INTEGER_FIELDS = ("case",)
BOOLEAN_FIELDS = ("solvable", "feasible", "stable")
#: outputs that are NaN where no activation reproduces FG (``solvable`` 0)
UNDEFINED_WHERE_UNSOLVABLE = ("Ee", "Ef", "a1", "a2", "FG_model", "eig1_re", "eig1_im",
                              "eig2_re", "eig2_im")


def field_kind(name: str) -> str:
    return "integer" if name in INTEGER_FIELDS else "boolean" if name in BOOLEAN_FIELDS \
        else "real"


def sample_fields(output_names) -> dict:
    """name -> {unit, meaning, kind} for the sample kernel's outputs, in their order; every
    output must have an entry (a new output without a meaning is an error)."""
    missing = [n for n in output_names if n not in SAMPLE_FIELDS]
    if missing:
        raise KeyError(f"sample outputs without unit and meaning in names.py: {missing}")
    return {n: {"unit": SAMPLE_FIELDS[n][0], "meaning": SAMPLE_FIELDS[n][1],
                "kind": field_kind(n)} for n in output_names}


def vocabulary() -> dict:
    """The contents of ``names.json``."""
    return {"knees": list(GEOMETRIES), "flexors": list(FLEXORS),
            "variants": [f"{k}_{f}" for k in GEOMETRIES for f in FLEXORS],
            "terms": list(TERMS), "sample_inputs": list(SAMPLE_INPUTS),
            "kinematics_outputs": list(KINEMATICS),
            "undefined_where_unsolvable": list(UNDEFINED_WHERE_UNSOLVABLE)}
