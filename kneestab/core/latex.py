"""The analytical conditions as LaTeX, printed by ``make derive`` from the very expressions
the kernels are built from (``generated/<variant>.json``; ``generated/<variant>.tex`` is the
same in a document).

Three forms of each condition: one line of LaTeX (to paste into an equation), a display block
(``equation*``, or ``multline*`` broken at top-level + and - signs, amsmath only), and
matplotlib mathtext (figure titles, notebook output: no environments, ``$...$`` included).
Table 1 (``"case"``) is one flat four-row ``cases`` table; multi-letter labels are upright
(``A_{\\mathrm{ecc},e}``, ``f_{\\mathrm{iso},e}``).
"""
from __future__ import annotations

from kneestab._validate import suggestion
from kneestab.core.model import variant_metadata
from kneestab.errors import InputError
from kneestab.kernels import artefacts

#: metadata key of each form
FORMS = {"latex": "latex", "display": "latex_display", "mathtext": "mathtext"}


def latex_names(knee: str = "hinge", flexor: str = "mono") -> list[str]:
    """Names accepted by ``latex``."""
    return list(variant_metadata(knee, flexor)["latex"])


def latex(name: str, knee: str = "hinge", flexor: str = "mono", *, display: bool = False,
          mathtext: bool = False) -> str:
    """LaTeX of an analytical condition, e.g. ``latex("a2")``.

    Parameters
    ----------
    name : str
        X, Ge, Gf, dGe_dX, fme, fmf, S, B, a1, a2, eom, eq14, case (Table 1), eigenvalues,
        Ee, Ef, fH, fl, eccentric_constants, hill_constants (see ``latex_names``); for the
        biarticular flexor ``flexor="bi"`` also bi_condition (a stabilising co-activation
        exists only where d ln(Ge fme)/dX < d ln Gf/dX, independent of the flexor's
        strength; ``kneestab.core.biarticular_condition`` evaluates it). A name another
        variant has but this one lacks raises an error saying why.
    knee, flexor : str
        The variant.
    display : bool
        A display block for a document with amsmath: ``\\begin{equation*} ...`` or, for a
        long condition, ``\\begin{multline*}`` with line breaks at top-level + and - signs.
    mathtext : bool
        The form matplotlib's mathtext renders, with its ``$`` delimiters: for
        ``ax.set_title(latex("a2", mathtext=True))`` or a figure text (cases tables are
        written inline: ``{ v1 if c1; v2 otherwise``).

    Returns
    -------
    str
        Without ``display`` or ``mathtext``: one line of LaTeX, no math delimiters.
    """
    if display and mathtext:
        raise InputError("latex: choose display=True or mathtext=True, not both")
    meta = variant_metadata(knee, flexor)
    conds = meta[FORMS["display" if display else "mathtext" if mathtext else "latex"]]
    if name in meta["conditions_unavailable"]:
        raise InputError(unavailable_message(name, knee, flexor, f"latex({name!r})"))
    if name not in conds:
        known = [*conds, *meta["conditions_unavailable"]]
        raise InputError(f"no LaTeX condition {name!r}{suggestion(name, known)}; available: "
                         f"{', '.join(conds)}")
    return f"${conds[name]}$" if mathtext else conds[name]


def unavailable_message(name: str, knee: str, flexor: str, what: str) -> str:
    """Why the condition ``name`` does not exist for the variant (the generated metadata's
    reason, derived by ``make derive``) and the flexors of this knee that have it."""
    reason = variant_metadata(knee, flexor)["conditions_unavailable"][name]
    having = [meta["flexor"] for meta in artefacts().variants.values()
              if meta["knee"] == knee and name not in meta["conditions_unavailable"]]
    hint = f" (did you mean flexor={' or '.join(map(repr, having))}?)" if having else ""
    return f"{what}: no {name!r} for knee={knee!r}, flexor={flexor!r}: {reason}{hint}"
