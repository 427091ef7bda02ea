r"""LaTeX of the analytical conditions of a variant, from the very expressions the kernels use.

Every condition is printed in three forms, all written into ``generated/<variant>.json`` (the
runtime's ``kneestab.latex``); the display form also makes ``generated/<variant>.tex``:

``latex``     one line, no math delimiters: to paste into an equation environment;
``display``   the same broken into lines for amsmath: the body of a ``multline*`` (lines
              separated by ``\\``) when it is too wide for one line of an article's text
              width, breaks at top-level + and - signs (a fraction whose numerator is a long
              sum is written ``\frac{1}{m}\biggl(... \biggr)`` and broken inside); long
              conditions of a ``cases`` table continue on rows of their own;
``mathtext``  the subset matplotlib's mathtext renders (figure titles, notebook output): no
              environments (a ``cases`` table becomes ``\left\{ v_1 \ \mathrm{if}\ c_1; \dots
              \right.``), ``\leq`` for ``\le``, ``\Vert`` for ``\lVert``,
              ``\Leftrightarrow`` for ``\iff``.

Multi-letter labels are upright (``A_{\mathrm{ecc},e}``, ``f_{\mathrm{iso},e}``, ``v_{\max}``);
the muscle indices ``e``, ``f`` and the paper's ``f_{me}``, ``l_{me}`` stay as the paper writes
them. Table 1 (the sign cases of S and B) is one flat four-row ``cases`` table, flattened from
the nested selects the kernels use.

Why not SymPy's ``breqn`` style automatic breaking (``dmath``)? It needs a package beyond
amsmath and breaks inside fractions and function arguments; breaking the SymPy expression at
its own top-level terms keeps every line a readable term.
"""
from __future__ import annotations

import re

import sympy as sp
from sympy.core.function import _coeff_isneg
from sympy.printing.latex import LatexPrinter

from . import muscle
from .program import Select
from .variant import Ee_sym, Ef_sym, Variant, X, minimal_activations, table1_case

FG, S, B, a1, a2, k = sp.symbols("F_G S B a_1 a_2 k_margin", real=True)
dGf_dX = sp.Symbol("dGf_dX", real=True)   # printed G_f' (defined in the condition)

FORMS = ("latex", "display", "mathtext")
#: longest line of the .tex source (cut at spaces; in math a line end is a space)
SOURCE_WIDTH = 100
#: widest display line, in the units of ``width`` (an italic letter with its share of the
#: spacing, about 8 pt at 10 pt: an article's 345 pt text width holds some 43 of them;
#: calibrated on the compiled documents, which tests/core/test_latex.py checks for overfull lines)
LINE_WIDTH = 40.0
#: labels that stay as the paper writes them (two single-letter indices, not a word)
PAPER_LABELS = {"me", "mf"}
#: subscripts printed as operators (upright by LaTeX itself)
OPERATOR_LABELS = {"max": r"\max", "min": r"\min"}


def upright_name(name: str) -> str | None:
    """LaTeX of a symbol name such as ``Aecc_e`` (``A_{\\mathrm{ecc},e}``) or ``f_iso``
    (``f_{\\mathrm{iso}}``) with its multi-letter labels upright; None when SymPy's own
    printing is right (single letters, Greek names)."""
    base, *subs = name.split("_")
    if re.fullmatch(r"[A-Za-z][a-z]{2,}", base) and base not in _GREEK:
        subs = [base[1:], *subs]          # Aecc -> A with the label ecc
        base = base[0]
    if not subs or len(base) != 1:
        return None
    labels = [OPERATOR_LABELS.get(s) or (s if len(s) == 1 or s in PAPER_LABELS
                                         else rf"\mathrm{{{s}}}") for s in subs]
    if labels == subs:
        return None
    return f"{base}_{{{','.join(labels)}}}"


class Printer(LatexPrinter):
    """SymPy's LaTeX printer in one of the ``FORMS``: upright labels, ``\\mathrm{d}``
    derivatives, ``\\arcsin``, flat ``cases`` tables (broken rows in ``display``, inline in
    ``mathtext``)."""

    def __init__(self, form: str, names: dict):
        super().__init__({"symbol_names": names, "diff_operator": "rd",
                          "inv_trig_style": "full"})
        self.form = form

    def _print_Symbol(self, expr, style="plain"):
        if expr in self._settings["symbol_names"]:
            return super()._print_Symbol(expr, style)
        return upright_name(expr.name) or super()._print_Symbol(expr, style)

    def _print_Piecewise(self, expr):
        rows = []
        for value, cond in expr.args:
            conds = [] if cond is sp.true else list(cond.args if isinstance(cond, sp.And)
                                                   else [cond])
            rows.append((value, conds))
        return self.cases(rows)

    def condition(self, conds) -> list[str]:
        """A row's conditions as one or more pieces (``display`` breaks long ones)."""
        if not conds:
            return [r"\text{otherwise}"]
        texs = [self._print(c) for c in conds]
        if self.form != "display" or width(", ".join(texs)) <= LINE_WIDTH * 0.6:
            return [r"\text{if } " + r",\ ".join(texs)]
        return ([r"\text{if } " + texs[0] + ","] + [r"\quad " + t + "," for t in texs[1:-1]]
                + [r"\quad " + texs[-1]])

    def cases(self, rows) -> str:
        """A flat table of (value, [conditions]) rows."""
        if self.form == "mathtext":
            parts = [self._print(v) + (r"\ \mathrm{if}\ " + r",\ ".join(map(self._print, conds))
                                       if conds else r"\ \mathrm{otherwise}")
                     for v, conds in rows]
            return r"\left\{ " + r";\quad ".join(parts) + r" \right."
        lines = []
        for value, conds in rows:
            first, *more = self.condition(conds)
            lines.append(f"{self._print(value)} & {first}")
            lines += [f"& {m}" for m in more]
        sep = " \\\\\n" if self.form == "display" else r" \\ "    # display: a row a line
        return r"\begin{cases} " + sep.join(lines) + r" \end{cases}"


# --- width of LaTeX, for line breaking ---------------------------------------------------

_TOKEN = re.compile(r"\\[A-Za-z]+|\\.|[{}^_]|[^\\{}^_]")
_WIDE = {r"\quad": 2.0, r"\qquad": 4.0, r"\iff": 4.0, r"\,": 0.3, r"\;": 0.4, r"\:": 0.35,
         r"\ ": 0.5}
_ZERO = {r"\left", r"\right", r"\mathrm", r"\biggl", r"\biggr", r"\operatorname", r"\text",
         r"\displaystyle"}
_BINARY = set("+-=<>") | {r"\pm", r"\le", r"\leq", r"\geq", r"\ge", r"\wedge", r"\cdot"}


def width(tex: str) -> float:
    """Rough width of LaTeX math in italic-letter widths: fractions as wide as their wider
    part, scripts at 0.7, binary operators with their spacing, a ``cases`` table as wide as
    its widest row. Good enough to choose line breaks; the compile test
    (tests/core/test_latex.py) checks for overfull lines."""
    found = re.search(r"\\begin\{cases\}(.*?)\\end\{cases\}", tex, re.S)
    if found:
        rows = found.group(1).split("\\\\")
        table = max(_width(row.replace("&", r"\quad")) for row in rows) + 1.0
        return width(tex[:found.start()]) + table + width(tex[found.end():])
    return _width(tex)


def _width(tex: str) -> float:
    tokens = _TOKEN.findall(tex)
    pos = 0

    def group() -> float:
        nonlocal pos
        if pos >= len(tokens):
            return 0.0
        tok = tokens[pos]
        pos += 1
        if tok == "{":
            total = 0.0
            while pos < len(tokens) and tokens[pos] != "}":
                total += item()
            pos += 1
            return total
        return atom(tok)

    def atom(tok) -> float:
        if tok == r"\frac":
            return max(group(), group()) + 0.4
        if tok == r"\sqrt":
            return group() + 1.0
        if tok in ("^", "_"):
            return 0.7 * group()
        if tok in _WIDE:
            return _WIDE[tok]
        if tok in _ZERO or tok == "}":
            return 0.0
        if tok in _BINARY:
            return 2.0
        if tok.startswith("\\") and len(tok) > 2:
            return 1.0 if tok[1:] in _GREEK else 0.6 * (len(tok) - 1)
        if tok in "()[],.;:|'&":
            return 0.5
        if tok == " ":
            return 0.0
        return 1.0

    def item() -> float:
        nonlocal pos
        tok = tokens[pos]
        pos += 1
        if tok == "{":
            pos -= 1
            return group()
        return atom(tok)

    total = 0.0
    while pos < len(tokens):
        total += item()
    return total


_GREEK = {"alpha", "beta", "gamma", "delta", "Delta", "theta", "kappa", "lambda", "rho",
          "sigma", "varphi", "phi", "omega", "mu", "partial", "infty", "dot", "Vert", "lVert",
          "rVert", "dots"}


def mathtext(tex: str) -> str:
    """The few LaTeX tokens matplotlib's mathtext lacks, replaced by ones it has."""
    tex = re.sub(r"\\le(?![A-Za-z])", r"\\leq", tex)
    tex = re.sub(r"\\ge(?![A-Za-z])", r"\\geq", tex)
    tex = re.sub(r"\\iff(?![A-Za-z])", r"\\Leftrightarrow", tex)
    return tex.replace(r"\lVert", r"\Vert").replace(r"\rVert", r"\Vert")


# --- conditions: specs (text and SymPy expressions), printed in each form ---------------

def chunks(expr, printer: Printer) -> list[str]:
    """The expression as pieces between which a line may break (display form only)."""
    tex = printer.doprint(expr)
    if printer.form != "display" or width(tex) <= LINE_WIDTH:
        return [tex]
    if expr.is_Add:
        out = []
        for i, term in enumerate(printer._as_ordered_terms(expr)):
            sign = "" if i == 0 else ("- " if _coeff_isneg(term) else "+ ")
            part = chunks(-term if sign == "- " else term, printer)
            out += [sign + part[0], *part[1:]]
        return out
    num, den = sp.fraction(expr)
    if den != 1 and num.is_Add:
        inner = chunks(num, printer)
        if len(inner) > 1:
            head = r"\frac{1}{" + printer.doprint(den) + r"} \biggl("
            return [f"{head} {inner[0]}", *inner[1:-1], inner[-1] + r" \biggr)"]
    return [tex]


def render(spec, printer: Printer) -> str:
    """One condition in the printer's form: a spec is a list of LaTeX text and SymPy
    expressions (``Table`` for Table 1); the display form is a whole ``equation*`` block, or
    a ``multline*`` block broken at + and - signs when one line is too wide."""
    pieces = []
    for item in spec:
        if isinstance(item, str):
            pieces.append(mathtext(item) if printer.form == "mathtext" else item)
        elif isinstance(item, Table):
            pieces.append(printer.cases(item.rows))
        else:
            pieces += chunks(item, printer)
    if printer.form == "mathtext":
        return mathtext(" ".join(pieces))
    if printer.form == "latex":
        return " ".join(pieces)
    lines, line = [], ""
    for piece in pieces:
        if line and width(line + " " + piece) > LINE_WIDTH:
            lines.append(line.removesuffix(r"\quad").rstrip())
            line = piece
        else:
            line = f"{line} {piece}" if line else piece
    lines.append(line)
    env = "multline*" if len(lines) > 1 else "equation*"
    return "\n".join([rf"\begin{{{env}}}", " \\\\\n".join(lines), rf"\end{{{env}}}"])


class Table:
    """Table 1 as flat rows (value, [conditions]), flattened from nested ``Select``s."""

    def __init__(self, select):
        self.rows = sorted(self.flatten(select, []), key=lambda row: row[0])

    @classmethod
    def flatten(cls, expr, conds):
        if isinstance(expr, Select):
            cond, a, b = expr.args
            return cls.flatten(a, [*conds, cond]) + cls.flatten(b, [*conds, ~cond])
        return [(expr, conds)]


def geometry_conditions(geo, q) -> dict[str, list]:
    """X and the geometric functions: the virtual-work definition, and for the hinge the
    paper's Eq. 3-4 it equals (written with alpha and X where they appear)."""
    coord = sp.latex(q)
    out = {
        "Ge": [r"G_e = -\frac{\mathrm{d} l_e/\mathrm{d}" + coord + r"}{\mathrm{d}X/\mathrm{d}"
               + coord + "}"],
        "Gf": [r"G_f = \frac{\mathrm{d} l_f/\mathrm{d}" + coord + r"}{\mathrm{d}X/\mathrm{d}"
               + coord + "}"],
    }
    if not hasattr(geo, "paper_forms"):
        out["X"] = [r"X = \lVert H - A(" + coord + r") \rVert"]
        return out
    alpha, X = sp.Symbol("alpha", real=True), sp.Symbol("X", positive=True)
    angle = {geo.knee_angle(q): alpha}
    X_of_alpha = geo.leg_extension(q).subs(angle)
    compact = {**angle, sp.sqrt(sp.trigsimp(sp.expand(X_of_alpha**2))): X}
    paper = {k: sp.simplify(v.subs(angle)).subs(compact) for k, v in geo.paper_forms(q).items()}
    out["alpha"] = [r"\alpha =", geo.knee_angle(q)]
    out["X"] = [r"X =", X_of_alpha]
    out["Ge"] += ["=", paper["Ge"]]
    out["Gf"] += ["=", paper["Gf"]]
    return out


def hill_constants() -> list:
    """(a, b, c) of Eq. 6 from (fiso, vmax, pmax) through the intermediate ratios of
    ``muscle.abc_from_physiological`` (checked to be the same expressions)."""
    rho, s, kappa = sp.symbols("rho s kappa", positive=True)
    fiso, vmax, pmax = muscle.fiso, muscle.vmax, muscle.pmax
    abc = (kappa * fiso, kappa * vmax, kappa * (1 + kappa) * fiso * vmax)
    chain = {kappa: s**2 / (1 - s**2), s: sp.sqrt(rho) / (1 - sp.sqrt(rho)),
             rho: pmax / (fiso * vmax)}
    expanded = [e.subs(kappa, chain[kappa]).subs(s, chain[s]).subs(rho, chain[rho])
                for e in abc]
    assert all(sp.simplify(x - y) == 0
               for x, y in zip(expanded, muscle.abc_from_physiological())), "Hill constants"
    names = {fiso: r"f_{\mathrm{iso}}", vmax: r"v_{\max}", pmax: r"p_{\max}"}
    tex = lambda e: sp.latex(e, symbol_names=names)  # noqa: E731
    return [r"a = " + tex(abc[0]) + r",\quad", r"b = " + tex(abc[1]) + r",\quad",
            r"c = " + tex(abc[2]) + r",\quad", r"\kappa = " + tex(chain[kappa]) + r",\quad",
            r"s = " + tex(chain[s]) + r",\quad", r"\rho = " + tex(chain[rho])]


def specs(variant: Variant) -> dict[str, list]:
    """name -> the condition as a list of LaTeX text and SymPy expressions."""
    A = variant.abstract
    geo = variant.geometry
    q = sp.Symbol(geo.coordinate_name, real=True)
    vw = variant.virtual_work
    out = geometry_conditions(geo, q)
    out.update({
        "dGe_dX": [r"\frac{\partial G_e}{\partial X} =", vw["dGe_dX"]],
        "fme": [r"f_{me} =", A.fme],
        "fmf": [r"f_{mf} =", A.fmf],
        "S": [r"S = \frac{\partial (G_e f_{me})}{\partial X} =", A.S],
        "B": [r"B = \frac{\partial (G_f f_{mf})}{\partial X} =", A.B],
        "a1": [r"a_1 = \frac{\partial \dot V}{\partial V} =", A.a1],
        "a2": [r"a_2 = \frac{\partial \dot V}{\partial X} =",
               (Ee_sym * S - Ef_sym * B) / variant.p["m"]],
        "eom": [r"\dot V =", A.rhs],
        "eq14": [sp.latex(sp.Add(Ee_sym * S, -Ef_sym * B, evaluate=False), order="none")
                 + r" < 0" + r"\quad\text{(with margin: } \le -k_{\mathrm{margin}}\text{)}"],
        "case": [r"\text{case} =", Table(table1_case(S, B))],
        "eigenvalues": [r"\lambda_{1,2} = \frac{a_1}{2} \pm \sqrt{\frac{a_1^2}{4} + a_2}"],
    })
    g_e, g_f = sp.symbols("G_e G_f", positive=True)
    fme, fmf = sp.symbols("f_me f_mf", real=True)
    act = minimal_activations(FG, g_e * fme, g_f * fmf, S, B, k, guarded=False)
    out["Ee"] = [r"E_e =", act["Ee"]]
    out["Ef"] = [r"E_f =", act["Ef"]]
    v = sp.Symbol("v", real=True)
    l = sp.Symbol("l", real=True)
    fl_args, fv_args = variant.curve_args("e")
    out["fH"] = [r"f_H(v) =", muscle.HillForceVelocity(v, *fv_args).doit()]
    out["fl"] = [r"f_l(l) =", muscle.ForceLength(l, *fl_args).doit()]
    A_ecc, B_ecc, C_ecc = muscle.eccentric_constants()
    ecc = Printer("latex", {muscle.fecc: r"f_{\mathrm{ecc}}"})
    out["eccentric_constants"] = [r"A = " + ecc.doprint(A_ecc) + r",\quad",
                                  r"B = " + ecc.doprint(B_ecc) + r",\quad",
                                  r"C = " + ecc.doprint(C_ecc)]
    out["hill_constants"] = hill_constants()
    if variant.bi_condition.exists:
        out["bi_condition"] = bi_condition(variant, g_e, g_f, fme, fmf)
    return out


def bi_condition(variant: Variant, g_e, g_f, fme, fmf) -> list:
    """The biarticular flexor's condition (``variant.bi_condition``: its identities are
    checked by ``variant.biarticular_condition``): d ln(Ge fme)/dX < d ln Gf/dX, the same with S and G_f', and
    Eq. 15's case-1 denominator > 0 as ``minimal_activations`` forms it with the variant's
    own B (its f_mf cancels when printed)."""
    A = variant.abstract
    B_bi = A.B.subs(A.fmf, fmf).subs(sp.Derivative(A.Gf, X), dGf_dX)
    assert B_bi.free_symbols <= {fmf, dGf_dX} and not B_bi.atoms(sp.Function), B_bi
    denominator = minimal_activations(FG, g_e * fme, g_f * fmf, S, B_bi, k,
                                      guarded=False)["denominator"]
    assert fmf not in denominator.free_symbols, denominator
    return [r"\frac{\partial \ln (G_e f_{me})}{\partial X} < \frac{\mathrm{d} \ln G_f}"
            r"{\mathrm{d} X}", r"\iff", sp.StrictLessThan(S / (g_e * fme), dGf_dX / g_f),
            r"\iff", sp.StrictGreaterThan(denominator, 0),
            r"\quad\text{for } G_e f_{me},\ G_f,\ G_f' = \mathrm{d} G_f/\mathrm{d} X > 0"]


def unavailable(variant: Variant) -> dict[str, str]:
    """name -> why a condition that other variants have does not exist for this one (the
    runtime's errors quote it)."""
    out = {}
    cond = variant.bi_condition
    if not cond.exists:
        out["bi_condition"] = (
            f"the {variant.flexor_name} flexor's force fmf varies with X and V, so "
            "B = d(Gf fmf)/dX is not fmf dGf/dX and the flexor's strength does not cancel "
            "from Eq. 15's case-1 denominator (its constants "
            f"{', '.join(map(str, cond.flexor_symbols))} stay in it): the strength-free "
            "condition d ln(Ge fme)/dX < d ln Gf/dX exists only for a flexor of constant "
            "force (dfmf/dX = dfmf/dV = 0)")
    return out


def conditions(variant: Variant) -> dict[str, dict[str, str]]:
    """form -> name -> the condition (without math delimiters), for every form of ``FORMS``."""
    names = {prm.symbol: prm.latex for prm in variant.parameters}
    names[k] = r"k_{\mathrm{margin}}"
    names[dGf_dX] = "G_f'"
    spec = specs(variant)
    return {form: {name: render(s, Printer(form, names)) for name, s in spec.items()}
            for form in FORMS}


def wrap_source(line: str, limit: int = SOURCE_WIDTH) -> list[str]:
    r"""A long source line cut at spaces (not at a control space ``\ ``) into lines of at
    most ``limit`` characters where possible: in math a line end is a space, so the
    typeset result is the same and the .tex stays readable."""
    words, out, current = re.split(r"(?<!\\) ", line), [], ""
    for word in words:
        if current and len(current) + 1 + len(word) > limit:
            out.append(current)
            current = word
        else:
            current = f"{current} {word}" if current else word
    return [*out, current]


def document(variant: Variant, display: dict[str, str]) -> str:
    """A standalone LaTeX document (amsmath only) listing every condition in display form."""
    lines = [r"\documentclass{article}", r"\usepackage{amsmath,amssymb}",
             r"\allowdisplaybreaks", r"\begin{document}",
             rf"\section*{{Analytical conditions: knee {variant.knee}, "
             rf"flexor {variant.flexor_name.replace('_', ' ')}}}",
             r"Generated by \texttt{make derive} from the expressions the kernels are built from."]
    for name, block in display.items():
        lines += [rf"\paragraph{{{name.replace('_', ' ')}}}",
                  *(wrapped for line in block.split("\n") for wrapped in wrap_source(line))]
    lines += [r"\end{document}", ""]
    return "\n".join(lines)
