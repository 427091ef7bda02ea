"""The analytical conditions as LaTeX, printed by ``make derive`` from the very expressions
the kernels are built from (``generated/<variant>.json``)."""
from __future__ import annotations

from kneestab._validate import suggestion
from kneestab.core.model import variant_metadata
from kneestab.errors import InputError


def latex_names(knee: str = "hinge", flexor: str = "mono") -> list[str]:
    """Names accepted by ``latex``."""
    return list(variant_metadata(knee, flexor)["latex"])


def latex(name: str, knee: str = "hinge", flexor: str = "mono") -> str:
    """LaTeX (no math delimiters) of an analytical condition, e.g. ``latex("a2")``.

    Names: X, Ge, Gf, dGe_dX, fme, fmf, S, B, a1, a2, eom, eq14, case, eigenvalues, Ee, Ef,
    fH, fl, eccentric_constants, hill_constants (see ``latex_names``).
    """
    conds = variant_metadata(knee, flexor)["latex"]
    if name not in conds:
        raise InputError(f"no LaTeX condition {name!r}{suggestion(name, conds)}; available: "
                       f"{', '.join(conds)}")
    return conds[name]
