"""A model variant (knee geometry x flexor) as two kernels (paper Eq. 1-16).

``prepare(params) -> derived``: parameter-only work done once per parameter set (Hill
constants from fiso/vmax/pmax, eccentric constants, path lengths at the optimum angles,
the valid X range, parameter constraints).

``sample(sample, params, derived) -> out``: one instant of the trajectory: invert X(q),
geometric functions by virtual work, muscle forces, S, B, a1, a2, Table-1 case, minimal
(or prescribed) activations, eigenvalues, flags.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import muscle
from .flexor import FLEXORS
from .geometry import hinge, mcr
from .muscle import ForceLength, ForceLengthSlope, HillForceVelocity, HillForceVelocitySlope
from .parameters import ANALYSIS, BODY, EXTENSOR, FLEXOR, Parameter
from .program import UNDEFINED, Jets, Program, Select, as_flag, hoist_invariants

GEOMETRIES = {"hinge": hinge.Geometry, "mcr": mcr.Geometry}

#: per-sample inputs; ``prescribed`` = 1 uses Ee_in/Ef_in, 0 the minimal activations.
SAMPLE_INPUTS = ["X", "V", "FG", "Ee_in", "Ef_in", "prescribed"]

X, V, FG = sp.symbols("X V FG", real=True)
Ee_sym, Ef_sym = sp.symbols("E_e E_f", nonnegative=True)


def muscle_symbols(suffix):
    return {name: sp.Symbol(f"{name}_{suffix}", real=True)
            for name in ("a", "b", "c", "Aecc", "Becc", "Cecc")}


@dataclass
class Abstract:
    """The analytical conditions in terms of abstract G_e(X), G_f(X), l_m(X) (for LaTeX)."""
    Ge: sp.Function
    Gf: sp.Function
    lme: sp.Function
    lmf: sp.Function
    fme: sp.Expr
    fmf: sp.Expr
    rhs: sp.Expr
    S: sp.Expr
    B: sp.Expr
    a1: sp.Expr
    a2: sp.Expr


class Variant:
    def __init__(self, knee: str, flexor: str):
        self.knee, self.flexor_name = knee, flexor
        self.geometry = GEOMETRIES[knee]()
        self.flexor = FLEXORS[flexor]()
        self.name = f"{knee}_{flexor}"
        self.parameters: list[Parameter] = (BODY + self.geometry.parameters + EXTENSOR + FLEXOR
                                            + self.flexor.parameters + ANALYSIS)
        self.p = {prm.name: prm.symbol for prm in self.parameters}
        self.mus = {"e": muscle_symbols("e"), "f": muscle_symbols("f")}
        self.abstract = self._abstract()
        self.bi_condition = biarticular_condition(self.abstract, self.p["stiffness_margin"])
        self.prepare = self._prepare()
        self.sample = self._sample()
        # parameter-only work of the sample kernel is done once, in prepare
        n = len(self.derived_names)
        hoisted = hoist_invariants(self.prepare, self.sample)
        by_name = {str(s.symbol): s.symbol for s in self.prepare.steps}
        self.prepare.outputs[n:n] = [by_name[h] for h in hoisted]
        self.derived_names += hoisted
        self.kinematics = self._kinematics()

    # --- muscle curve arguments ------------------------------------------------------------
    def curve_args(self, s):
        p, q = self.p, self.mus[s]
        fl = (p[f"lmin_{s}"], p[f"lopt_{s}"], p[f"dlopt_{s}"], p[f"lmax_{s}"])
        fv = (q["a"], q["b"], q["c"], q["Aecc"], q["Becc"], q["Cecc"])
        return fl, fv

    # --- analytical conditions with abstract functions (Eq. 10-14) -------------------------
    def _abstract(self) -> Abstract:
        Ge, Gf = sp.Function("G_e", real=True)(X), sp.Function("G_f", real=True)(X)
        lme, lmf = sp.Function("l_me", real=True)(X), sp.Function("l_mf", real=True)(X)
        fl_e, fv_e = self.curve_args("e")
        fme = ForceLength(lme, *fl_e) * HillForceVelocity(Ge * V, *fv_e)
        fmf = self.flexor.force(Gf, lmf, V, self.curve_args("f"))
        m, g = self.p["m"], self.p["g"]
        rhs = (Ge * Ee_sym * fme - Gf * Ef_sym * fmf) / m - g           # Eq. 10
        S, B = sp.diff(Ge * fme, X), sp.diff(Gf * fmf, X)               # Sect. 2.5
        a2, a1 = sp.diff(rhs, X), sp.diff(rhs, V)                       # Eq. 11
        # Eq. 14 is m*a2 = Ee*S - Ef*B: check it holds identically.
        assert sp.expand(m * a2 - (Ee_sym * S - Ef_sym * B)) == 0
        return Abstract(Ge, Gf, lme, lmf, fme, fmf, rhs, S, B, a1, a2)

    def _concrete(self, expr, values):
        """Replace abstract functions and their X-derivatives by program symbols."""
        A = self.abstract
        derivs = {sp.Derivative(A.Ge, X): values["dGe_dX"], sp.Derivative(A.Gf, X): values["dGf_dX"],
                  sp.Derivative(A.lme, X): values["dlme_dX"], sp.Derivative(A.lmf, X): values["dlmf_dX"],
                  sp.Derivative(A.lmf, (X, 2)): values["d2lmf_dX2"]}
        funcs = {A.Ge: values["Ge"], A.Gf: values["Gf"], A.lme: values["lme"], A.lmf: values["lmf"]}
        return expr.xreplace(derivs).xreplace(funcs)

    # --- kernel 1: prepare -----------------------------------------------------------------
    def _prepare(self) -> Program:
        p = self.p
        prog = Program(f"{self.name}_prepare", [("params", list(p.values()))])
        derived = dict(self.geometry.prepare(prog))
        abc = muscle.abc_from_physiological()
        ecc = muscle.eccentric_constants()
        for s in ("e", "f"):
            phys = {muscle.fiso: p[f"fiso_{s}"], muscle.vmax: p[f"vmax_{s}"],
                    muscle.pmax: p[f"pmax_{s}"]}
            for n, e in zip("abc", abc):
                derived[f"{n}_{s}"] = prog.assign(f"{n}_{s}", e.subs(phys))
            hill = {muscle.a: derived[f"a_{s}"], muscle.b: derived[f"b_{s}"],
                    muscle.c: derived[f"c_{s}"], muscle.fecc: p[f"fecc_{s}"]}
            for n, e in zip(("Aecc", "Becc", "Cecc"), ecc):
                derived[f"{n}_{s}"] = prog.assign(f"{n}_{s}", e.subs(hill))
            q_opt = self.geometry.coordinate_from_flexion(
                prog, f"q_opt_{s}", p[f"flexion_opt_{s}"], derived)
            at_opt = self.geometry.build(q_opt, derived, prog.namer(f"opt_{s}"))
            if s == "e":
                path = at_opt["le"]
            else:
                derived.update(self.flexor.prepare(prog, self.geometry, q_opt, derived))
                path = self.flexor.path(at_opt, derived, lambda name, e: e)
            derived[f"lpath_opt_{s}"] = prog.assign(f"lpath_opt_{s}",
                                                    0 if path is None else path)
        self.derived_names = list(derived)
        x_range = [prog.assign(n, e) for n, e in zip(("X_min", "X_max"),
                                                      self.geometry.extension_range(prog))]
        checks = self.constraints(prog)
        order = list(p)
        self.constraints_meta = [
            {"message": msg, "strict": strict,
             "parameters": sorted((str(s) for s in prog.inputs_of(e) if str(s) in p),
                                  key=order.index)}
            for e, msg, strict in checks]
        prog.outputs = (list(derived.values()) + x_range
                        + [prog.assign(f"check_{i}", e) for i, (e, _, _) in enumerate(checks)])
        return prog

    def constraints(self, prog):
        """(expression, message, strict): expression > 0 (strict) or >= 0 must hold;
        impossible parameters are rejected."""
        p = self.p
        out = list(self.geometry.constraints(prog))
        for s, label in (("e", "extensor"), ("f", "flexor")):
            out += [
                (p[f"fiso_{s}"] * p[f"vmax_{s}"] / 4 - p[f"pmax_{s}"],
                 f"pmax_{s} < fiso_{s}*vmax_{s}/4 ({label} Hill curve must exist)", True),
                (p[f"fecc_{s}"] - 1, f"fecc_{s} > 1 ({label} eccentric force above isometric)", True),
                (p[f"lopt_{s}"] - p[f"dlopt_{s}"] / 2 - p[f"lmin_{s}"],
                 f"lmin_{s} < lopt_{s} - dlopt_{s}/2 ({label} ascending limb)", True),
                (p[f"lmax_{s}"] - p[f"lopt_{s}"] - p[f"dlopt_{s}"] / 2,
                 f"lmax_{s} > lopt_{s} + dlopt_{s}/2 ({label} descending limb)", True),
                (sp.pi - p[f"flexion_opt_{s}"],
                 f"flexion_opt_{s} < pi ({label} optimum inside the knee's range)", True),
            ]
        return out

    # --- kernel 3: knee kinematics -----------------------------------------------------------
    def _kinematics(self) -> Program:
        """Flexion, ICR, moment arms about it and the patella force ratio at each X."""
        Xs = sp.Symbol("X", real=True)
        dsym = {name: sp.Symbol(name, real=True) for name in self.derived_names}
        prog = Program(f"{self.name}_kinematics", [("sample", [Xs]),
                                                   ("params", list(self.p.values())),
                                                   ("derived", list(dsym.values()))])
        q = self.geometry.coordinate_from_extension(prog, Xs, dsym)
        kin = self.geometry.kinematics(q, dsym, prog.assign)
        kin["flexion"] = self.geometry.flexion(q)
        kin["effective_extensor_moment_arm"] = kin["patella_force_ratio"] * kin["tendon_moment_arm"]
        kin["newton_residual"] = self.geometry.build(q, dsym, prog.namer("inverse"))["X"] - Xs
        prog.outputs = [prog.assign(name, kin[name]) for name in KINEMATICS]
        return prog

    # --- kernel 2: one sample --------------------------------------------------------------
    def _sample(self) -> Program:
        p, geo = self.p, self.geometry
        sample = [sp.Symbol(n, real=True) for n in SAMPLE_INPUTS]
        Xs, Vs, FGs, Ee_in, Ef_in, prescribed = sample
        dsym = {name: sp.Symbol(name, real=True) for name in self.derived_names}
        derived_syms = list(dsym.values())
        prog = Program(f"{self.name}_sample",
                       [("sample", sample), ("params", list(p.values())), ("derived", derived_syms)])

        # Geometry by virtual work (G = -dl_e/dX, dl_f/dX), derivatives by the chain rule
        # through the knee coordinate q: d/dX = (d/dq)/(dX/dq).
        q = geo.coordinate_from_extension(prog, Xs, dsym)
        jets = Jets(prog, q)
        pts = geo.build(q, dsym, jets.assign)
        flexor_path = self.flexor.path(pts, dsym, jets.assign)
        X1, X2 = jets.d(pts["X"]), jets.dd(pts["X"])

        def per_X(v):
            v1, v2 = jets.d(v), jets.dd(v)
            return v1 / X1, (v2 * X1 - v1 * X2) / X1**3

        (dle, d2le), (dlf, d2lf) = per_X(pts["le"]), per_X(pts["lf"])
        out = {"Ge": prog.assign("Ge", -dle), "dGe_dX": prog.assign("dGe_dX", -d2le),
               "Gf": prog.assign("Gf", dlf), "dGf_dX": prog.assign("dGf_dX", d2lf),
               "dlme_dX": prog.assign("dlme_dX", dle)}
        if flexor_path is None:       # constant flexor length (biarticular approximation)
            lmf = p["lopt_f"]
            out["dlmf_dX"], out["d2lmf_dX2"] = sp.Integer(0), sp.Integer(0)
        else:
            lmf = p["lopt_f"] + flexor_path - dsym["lpath_opt_f"]
            dlp, d2lp = per_X(flexor_path)
            out["dlmf_dX"] = prog.assign("dlmf_dX", dlp)
            out["d2lmf_dX2"] = prog.assign("d2lmf_dX2", d2lp)
        qq = sp.Symbol("q", real=True)  # the same chain with abstract functions, for LaTeX
        Xf, lef = sp.Function("X")(qq), sp.Function("l_e")(qq)
        G_e = -sp.Derivative(lef, qq) / sp.Derivative(Xf, qq)
        self.virtual_work = {"Ge": G_e, "dGe_dX": sp.diff(G_e, qq) / sp.Derivative(Xf, qq)}

        out["knee_coordinate"] = prog.assign("knee_coordinate", q)
        out["knee_angle"] = prog.assign("knee_angle", sp.pi - geo.flexion(q))
        out["flexion"] = prog.assign("flexion", geo.flexion(q))
        out["newton_residual"] = prog.assign("newton_residual", pts["X"] - Xs)

        # Muscles (Eq. 6-9): rigid tendon, length offset from the optimum angle.
        out["lme"] = prog.assign("lme", p["lopt_e"] + pts["le"] - dsym["lpath_opt_e"])
        out["lmf"] = prog.assign("lmf", lmf)
        out["vme"] = prog.assign("vme", out["Ge"] * Vs)
        out["vmf"] = prog.assign("vmf", -out["dlmf_dX"] * Vs)
        for s, l, v in (("e", out["lme"], out["vme"]), ("f", out["lmf"], out["vmf"])):
            fl_args, fv_args = self.curve_args(s)
            out[f"fl{s}"] = prog.assign(f"fl{s}", ForceLength(l, *fl_args))
            out[f"fH{s}"] = prog.assign(f"fH{s}", HillForceVelocity(v, *fv_args))
        A = self.abstract
        to_values = {**out, "V": Vs}
        S = prog.assign("S", self._concrete(A.S, to_values).subs(V, Vs))
        B = prog.assign("B", self._concrete(A.B, to_values).subs(V, Vs))
        # which property contributes what to S and B (research questions b-d)
        for name, total in (("S", A.S), ("B", A.B)):
            for part, expr in split_terms(total).items():
                prog.assign(f"{name}_{part}", self._concrete(expr, to_values).subs(V, Vs))
        fme = prog.assign("fme", self._concrete(A.fme, to_values).subs(V, Vs))
        fmf = prog.assign("fmf", self._concrete(A.fmf, to_values).subs(V, Vs))
        Ge, Gf = out["Ge"], out["Gf"]

        k = p["stiffness_margin"]
        prog.assign("case", table1_case(S, B))
        ext_gain = prog.assign("extensor_gain", Ge * fme)        # dFG/dEe
        flex_gain = prog.assign("flexor_gain", Gf * fmf)         # -dFG/dEf
        act = minimal_activations(FGs, ext_gain, flex_gain, S, B, k, guarded=True)
        Ee_min = prog.assign("Ee_min", act["Ee"])
        Ef_min = prog.assign("Ef_min", act["Ef"].subs(act["Ee_symbol"], Ee_min))
        use_given = sp.Eq(prescribed, 1)
        solvable = sp.Or(use_given, act["solvable"])
        Ee = prog.assign("Ee", Select(use_given, Ee_in, Ee_min))
        Ef = prog.assign("Ef", Select(use_given, Ef_in, Ef_min))

        values = {**out, "fme": fme, "fmf": fmf}
        a1 = prog.assign("a1", self._concrete(A.a1, values).subs({V: Vs, Ee_sym: Ee, Ef_sym: Ef}))
        a2 = prog.assign("a2", (Ee * S - Ef * B) / p["m"])                  # Eq. 14
        in_unit = sp.And(Ee >= 0, Ee <= 1, Ef >= 0, Ef <= 1)
        prog.assign("solvable", as_flag(solvable))
        prog.assign("feasible", as_flag(sp.And(solvable, in_unit, sp.Or(use_given, act["admissible"]))))
        prog.assign("stable", as_flag(sp.And(a1 < 0, a2 < 0)))             # Eq. 13
        prog.assign("FG_model", Ge * Ee * fme - Gf * Ef * fmf)              # Eq. 1

        # Eigenvalues of [[0, 1], [a2, a1]] (Eq. 12), free of cancellation: the root of
        # larger magnitude from the formula with the sign of a1, the other from the product
        # lambda1*lambda2 = -a2. eig1 is the one with the larger real part.
        disc = prog.assign("discriminant", a1**2 / 4 + a2)
        real = disc >= 0
        root = sp.sqrt(sp.Max(disc, 0))
        far = prog.assign("lambda_far", Select(a1 > 0, a1 / 2 + root, a1 / 2 - root))
        near = prog.assign("lambda_near", Select(sp.Ne(far, 0), -a2 / Select(sp.Ne(far, 0), far, 1), 0))
        prog.assign("eig1_re", Select(real, sp.Max(far, near), a1 / 2))
        im = prog.assign("eig1_im", Select(real, 0, sp.sqrt(sp.Max(-disc, 0))))
        prog.assign("eig2_re", Select(real, sp.Min(far, near), a1 / 2))
        prog.assign("eig2_im", -im)

        names = ["knee_coordinate", "knee_angle", "flexion", "newton_residual",
                 "Ge", "Gf", "dGe_dX", "dGf_dX", "lme", "lmf", "vme", "vmf",
                 "fle", "flf", "fHe", "fHf", "fme", "fmf", "S", "B",
                 *[f"{n}_{t}" for n in ("S", "B") for t in TERMS], "case",
                 "Ee", "Ef", "a1", "a2", "solvable", "eig1_re", "eig1_im", "eig2_re", "eig2_im",
                 "feasible", "stable", "FG_model"]
        defined = {str(s.symbol): s.symbol for s in prog.steps}
        prog.outputs = [defined[n] for n in names]
        return prog


KINEMATICS = ["flexion", "icr_x", "icr_y", "icr_tibia_x", "icr_tibia_y",
              "tendon_moment_arm", "flexor_moment_arm",
              "grf_moment_arm", "patella_force_ratio", "effective_extensor_moment_arm",
              "newton_residual",
              *[f"{p}_{c}" for p in ("acl_tibia_pos", "pcl_tibia_pos", "patella", "tuberosity",
                                     "ankle") for c in "xy"]]


TERMS = ("geometry", "force_length", "force_velocity")


def split_terms(derivative) -> dict:
    """S or B split by the chain rule into its geometry term (dG/dX fl fH), force-length term
    (G fl' dl/dX fH) and force-velocity term (G fl fH' dv/dX)."""
    parts = {t: sp.Integer(0) for t in TERMS}
    for term in sp.Add.make_args(sp.expand(derivative)):
        if term.has(HillForceVelocitySlope):
            parts["force_velocity"] += term
        elif term.has(ForceLengthSlope):
            parts["force_length"] += term
        else:
            parts["geometry"] += term
    assert sp.expand(sum(parts.values()) - derivative) == 0
    return parts


def table1_case(S, B):
    """Table 1: 1 (S>0, B>0), 2 (S<=0, B>0), 3 (S>0, B<=0), 4 (S<=0, B<=0)."""
    return Select(S > 0, Select(B > 0, 1, 3), Select(B > 0, 2, 4))


def minimal_activations(FG, ext_gain, flex_gain, S, B, k, guarded):
    """Minimal activations (Eq. 15-16) with a stiffness margin k >= 0.

    Eq. 1 is FG = Ee*ext_gain - Ef*flex_gain (ext_gain = G_e f_me, flex_gain = G_f f_mf);
    Eq. 14 with margin is Ee*S - Ef*B <= -k. The extensor alone (Ef = 0) gives
    Ee0 = FG/ext_gain; if Ee0*S + k > 0 and B > 0 the flexor must co-activate with
    Ef = (Ee*S + k)/B, and Eq. 1 then gives Ee = (FG + flex_gain*k/B)/(ext_gain - flex_gain*S/B).
    k = 0 reproduces the paper exactly: case 1 co-activates (with a2 = 0), case 2 does not.

    Where no stabilising activation exists (B <= 0 with Ee0*S + k > 0, i.e. case 3, or a
    non-positive denominator above) the result is the extensor-only solution Ef = 0,
    Ee = Ee0: it reproduces FG and the eigenvalues then show the instability;
    ``admissible`` is false there. Without extensor force (ext_gain <= 0) no activation
    reproduces FG: Ee is UNDEFINED and ``solvable`` false.

    ``guarded`` protects every division for the kernels (both branches of ``if_else`` are
    evaluated); unguarded is the clean form for LaTeX.
    """
    def div(num, den, ok):
        return Select(ok, num / Select(ok, den, 1), UNDEFINED) if guarded else num / den

    Ee_sym = sp.Symbol("E_e", real=True)
    has_extensor = ext_gain > 0
    Ee_alone = div(FG, ext_gain, has_extensor)
    B_pos = B > 0
    B_safe = Select(B_pos, B, 1) if guarded else B
    denominator = ext_gain - flex_gain * S / B_safe
    coactivate = sp.And(B_pos, Ee_alone * S + k > 0, denominator > 0)
    Ee_co = div(FG + flex_gain * k / B_safe, denominator, denominator > 0)
    return {
        "Ee": Select(coactivate, Ee_co, Ee_alone),
        "Ef": Select(coactivate, (Ee_sym * S + k) / B_safe, 0),
        "Ee_symbol": Ee_sym,
        "solvable": has_extensor,
        "admissible": sp.Or(coactivate, Ee_alone * S + k <= 0),
        "denominator": denominator,
    }


@dataclass
class BiarticularCondition:
    """Eq. 15's case-1 denominator divided by the extensor gain, and what it reduces to.

    ``exists``: the flexor's force is constant (dfmf/dX = dfmf/dV = 0) and its strength
    cancels, leaving 1 - (d ln(Ge fme)/dX)/(d ln Gf/dX); otherwise ``flexor_symbols`` lists
    the flexor's symbols that stay in the ratio."""
    exists: bool
    ratio: sp.Expr                 # (Ge fme - Gf fmf S/B)/(Ge fme)
    log_extensor: sp.Expr          # d ln(Ge fme)/dX = S/(Ge fme)
    log_flexor: sp.Expr            # d ln Gf/dX = (dGf/dX)/Gf
    flexor_symbols: list


def biarticular_condition(A: Abstract, k) -> BiarticularCondition:
    """Where a stabilising co-activation can exist, derived from Eq. 1, 14 and 15.

    With FG > 0 and a flexor that must co-activate (Ee S + k > 0, k >= 0), Eq. 14 needs
    B > 0 and Ef >= (Ee S + k)/B; Eq. 1 then gives
    Ee (Ge fme - Gf fmf S/B) >= FG + Gf fmf k/B > 0, so the case-1 denominator of Eq. 15
    must be positive. For a flexor of constant force (the biarticular approximation,
    dfmf/dX = dfmf/dV = 0) B = fmf dGf/dX and fmf cancels from the denominator:

        (Ge fme - Gf fmf S/B)/(Ge fme) = 1 - (Gf/(dGf/dX)) S/(Ge fme)
                                       = 1 - (d ln(Ge fme)/dX)/(d ln Gf/dX),

    which with Ge fme > 0, Gf > 0 and dGf/dX > 0 (B > 0) is positive exactly where
    d ln(Ge fme)/dX < d ln Gf/dX: a condition on the extensor and the knee geometry alone,
    independent of the flexor's strength (fiso_f, vmax_f, pmax_f, its force-length factor).
    It is necessary; whether the activations also stay <= 1 still depends on the strength.

    The identities are checked here on the very expressions the kernels are built from (the
    abstract S, B, fme, fmf and ``minimal_activations``); for a flexor whose force varies
    with X or V the ratio is formed too and shown to keep the flexor's symbols.
    """
    Ge, Gf, fme, fmf, S, B = A.Ge, A.Gf, A.fme, A.fmf, A.S, A.B
    ext_gain = Ge * fme
    denominator = minimal_activations(FG, ext_gain, Gf * fmf, S, B, k,
                                      guarded=False)["denominator"]
    ratio = sp.expand(denominator / ext_gain)
    log_extensor, log_flexor = sp.diff(sp.log(ext_gain), X), sp.diff(sp.log(Gf), X)
    dGf = sp.Derivative(Gf, X)
    assert sp.expand(log_extensor - S / ext_gain) == 0, "d ln(Ge fme)/dX = S/(Ge fme)"
    assert sp.expand(log_flexor - dGf / Gf) == 0, "d ln Gf/dX = (dGf/dX)/Gf"
    strength = fmf.free_symbols - {X, V}          # the flexor's curve constants
    remaining = sorted(ratio.free_symbols & strength, key=str)
    constant = sp.diff(fmf, X) == 0 and sp.diff(fmf, V) == 0
    if constant:
        assert sp.expand(B - fmf * dGf) == 0, "B = fmf dGf/dX"
        assert sp.expand(ratio - (1 - Gf / dGf * S / ext_gain)) == 0, "denominator/(Ge fme)"
        assert sp.expand(ratio * log_flexor - (log_flexor - log_extensor)) == 0, \
            "denominator/(Ge fme) = 1 - (d ln(Ge fme)/dX)/(d ln Gf/dX)"
        assert strength and not remaining, f"the flexor's strength stays in: {remaining}"
    else:
        assert remaining, "a flexor of varying force whose strength cancels: derive its condition"
    return BiarticularCondition(constant, ratio, log_extensor, log_flexor, remaining)
