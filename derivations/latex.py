"""LaTeX of the analytical conditions of a variant, from the very expressions the kernels use."""
from __future__ import annotations

import sympy as sp

from . import muscle
from .variant import Ee_sym, Ef_sym, Variant, minimal_activations, table1_case

FG, S, B, a1, a2, k = sp.symbols("F_G S B a_1 a_2 k_margin", real=True)


def _tex(expr, names) -> str:
    return sp.latex(expr, symbol_names=names)


def geometry_conditions(geo, q, names) -> dict[str, str]:
    """X and the geometric functions: the virtual-work definition, and for the hinge the
    paper's Eq. 3-4 it equals (written with alpha and X where they appear)."""
    coord = sp.latex(q)
    out = {
        "Ge": (r"G_e = -\frac{\mathrm{d} l_e/\mathrm{d}" + coord + r"}{\mathrm{d}X/\mathrm{d}"
               + coord + "}"),
        "Gf": (r"G_f = \frac{\mathrm{d} l_f/\mathrm{d}" + coord + r"}{\mathrm{d}X/\mathrm{d}"
               + coord + "}"),
    }
    if not hasattr(geo, "paper_forms"):
        out["X"] = r"X = \lVert H - A(" + coord + r") \rVert"
        return out
    alpha, X = sp.Symbol("alpha", real=True), sp.Symbol("X", positive=True)
    angle = {geo.knee_angle(q): alpha}
    X_of_alpha = geo.leg_extension(q).subs(angle)
    compact = {**angle, sp.sqrt(sp.trigsimp(sp.expand(X_of_alpha**2))): X}
    paper = {k: sp.simplify(v.subs(angle)).subs(compact) for k, v in geo.paper_forms(q).items()}
    out["alpha"] = r"\alpha = " + _tex(geo.knee_angle(q), names)
    out["X"] = r"X = " + _tex(X_of_alpha, names)
    out["Ge"] += " = " + _tex(paper["Ge"], names)
    out["Gf"] += " = " + _tex(paper["Gf"], names)
    return out


def conditions(variant: Variant) -> dict[str, str]:
    """name -> LaTeX equation (without math delimiters)."""
    names = {prm.symbol: prm.latex for prm in variant.parameters}
    names[k] = r"k_{\mathrm{margin}}"
    A = variant.abstract
    geo = variant.geometry
    q = sp.Symbol(geo.coordinate_name, real=True)
    vw = variant.virtual_work
    out = geometry_conditions(geo, q, names)
    out.update({
        "dGe_dX": r"\frac{\partial G_e}{\partial X} = " + _tex(vw["dGe_dX"], names),
        "fme": r"f_{me} = " + _tex(A.fme, names),
        "fmf": r"f_{mf} = " + _tex(A.fmf, names),
        "S": r"S = \frac{\partial (G_e f_{me})}{\partial X} = " + _tex(A.S, names),
        "B": r"B = \frac{\partial (G_f f_{mf})}{\partial X} = " + _tex(A.B, names),
        "a1": r"a_1 = \frac{\partial \dot V}{\partial V} = " + _tex(A.a1, names),
        "a2": r"a_2 = \frac{\partial \dot V}{\partial X} = " + _tex((Ee_sym * S - Ef_sym * B)
                                                                   / variant.p["m"], names),
        "eom": r"\dot V = " + _tex(A.rhs, names),
        "eq14": (sp.latex(sp.Add(Ee_sym * S, -Ef_sym * B, evaluate=False), order="none")
                 + r" < 0"
                 + r"\quad\text{(with margin: } \le -k_{\mathrm{margin}}\text{)}"),
        "case": r"\text{case} = " + _tex(table1_case(S, B), names),
        "eigenvalues": r"\lambda_{1,2} = \frac{a_1}{2} \pm \sqrt{\frac{a_1^2}{4} + a_2}",
    })
    g_e, g_f = sp.symbols("G_e G_f", positive=True)
    fme, fmf = sp.symbols("f_me f_mf", real=True)
    act = minimal_activations(FG, g_e * fme, g_f * fmf, S, B, k, guarded=False)
    out["Ee"] = r"E_e = " + _tex(act["Ee"], names)
    out["Ef"] = r"E_f = " + _tex(act["Ef"], names)
    v = sp.Symbol("v", real=True)
    l = sp.Symbol("l", real=True)
    fl_args, fv_args = variant.curve_args("e")
    out["fH"] = r"f_H(v) = " + _tex(muscle.HillForceVelocity(v, *fv_args).doit(), names)
    out["fl"] = r"f_l(l) = " + _tex(muscle.ForceLength(l, *fl_args).doit(), names)
    A_ecc, B_ecc, C_ecc = muscle.eccentric_constants()
    out["eccentric_constants"] = (r"A = " + sp.latex(A_ecc) + r",\quad B = " + sp.latex(B_ecc)
                                  + r",\quad C = " + sp.latex(C_ecc))
    a_, b_, c_ = muscle.abc_from_physiological()
    out["hill_constants"] = (r"a = " + sp.latex(a_) + r",\quad b = " + sp.latex(b_)
                             + r",\quad c = " + sp.latex(c_))
    return out


def document(variant: Variant, conds: dict[str, str]) -> str:
    """A standalone LaTeX document listing every condition."""
    lines = [r"\documentclass{article}", r"\usepackage{amsmath,amssymb}",
             r"\allowdisplaybreaks", r"\begin{document}",
             rf"\section*{{kneestab: analytical conditions, knee={variant.knee}, "
             rf"flexor={variant.flexor_name}}}"]
    for name, tex in conds.items():
        lines += [rf"\paragraph{{{name.replace('_', ' ')}}}", r"\begin{equation*}", tex,
                  r"\end{equation*}"]
    lines += [r"\end{document}", ""]
    return "\n".join(lines)
