"""Leg-press model for identifying the extensor's parameters (Sust et al. 1997; paper Sect. 2.1).

A maximal voluntary push of a sledge of mass ``m_load`` on a rail inclined by ``incl``,
the leg massless, the knee the hinge with patella of ``geometry.hinge``
(public re-implementation: github.com/haripen/KneeExt):

    dX/dt = V,   dV/dt = -g sin(incl) + F / m_load,   F = G(X) A(t) fl fH(G(X) V)

- ``G(X)`` is the extensor's geometric function Ge of Eq. 3, by virtual work exactly as in
  the knee-bend kernels: G = -(dl_e/dbeta)/(dX/dbeta), beta from X by the same Newton.
- ``fH(v) = c/(v + b) - a`` is the concentric Hill curve (Eq. 6) with (a, b, c) from
  (fiso_e, vmax_e, pmax_e) by ``muscle.abc_from_physiological``; ``fl`` is the trapezoidal
  force-length factor of Eq. 8 when the switch ``force_length`` is 1, else 1 (default).
- ``A(t) = 1 - exp(-S_act (t - tau))`` with tau such that A(0) = A0 (``initial_activation``):
  concentric trials start from the load held at rest (A0 = ``holding_activation`` at X(0),
  the root of dV/dt = 0 at V = 0), isometric trials from rest (A0 = 0).
- F is the force measured at the feet (massless leg: the muscle's force through G).

One kernel ``legpress_sample(x, t, params)`` with every intermediate quantity as an output,
and from it ``legpress_dynamics(x, t, params) -> xdot`` and ``legpress_force(x, t, params) -> F``
(the runtime builds CVODES integrators on them with the fitted parameters symbolic, so
sensitivities come from CasADi). Parameters are kernel inputs, never folded in.
"""
from __future__ import annotations

import math

import casadi as ca
import sympy as sp

from . import muscle
from .geometry import hinge
from .muscle import ForceLength
from .parameters import BODY, EXTENSOR, Parameter, by_name
from .program import Jets, Program, Select
from .to_casadi import casadi_function, to_casadi

NAME = "legpress"
STATE = ["X", "V"]

_extensor, _hinge, _body = by_name(EXTENSOR), by_name(hinge.PARAMETERS), by_name(BODY)

#: the parameters a leg-press identification estimates, in this order (the first inputs)
FITTED = [
    _extensor["fiso_e"], _extensor["vmax_e"], _extensor["pmax_e"],
    Parameter("activation_rate", 7.0, "1/s",
              "rate constant S_act of the activation A(t) = 1 - exp(-S_act (t - tau))",
              "KneeExt.m default (S = 7 1/s)", r"S_{\mathrm{act}}"),
]
#: known knee geometry (the hinge's; the flexor plays no part in a leg press)
GEOMETRY = [_hinge[n] for n in ("lo", "lu", "ko", "ku", "r")]
TRIAL = [
    Parameter("load_mass", 85.0, "kg", "mass of the sledge and load moved by the push",
              "[P] Sect. 2.1 (25 and 85 kg)", r"m_{\mathrm{load}}"),
    Parameter("inclination", math.pi / 2, "rad",
              "inclination of the leg-press rail against the horizontal (pi/2: vertical)",
              "KneeExt.m default (90 deg)", r"\alpha_{\mathrm{incl}}", domain="nonnegative"),
    _body["g"],
    Parameter("initial_activation", 0.0, "1",
              "A0 = A(0): holding_activation at X(0) for a concentric push, 0 for an "
              "isometric trial from rest", "model definition", r"A_0", domain="nonnegative"),
]
FORCE_LENGTH = [
    Parameter("force_length", 0.0, "1",
              "1: multiply fH by the extensor's force-length factor fl (Eq. 8); 0: fl = 1",
              "model option (off as in KneeExt)", r"s_{fl}", domain="nonnegative"),
    *[_extensor[n] for n in ("lopt_e", "dlopt_e", "lmin_e", "lmax_e", "flexion_opt_e")],
]
PARAMETERS = FITTED + GEOMETRY + TRIAL + FORCE_LENGTH

OUTPUTS = ["G", "knee_angle", "flexion", "newton_residual", "muscle_length",
           "force_length_factor", "muscle_velocity", "hill_force", "activation", "F", "dVdt",
           "holding_activation", "X_min", "X_max"]


def activation_course():
    """A(t) with the onset tau fixed by A(0) = A0: returns (A(t) free of tau, tau).

    tau = log(1 - A0)/S_act exists only for A0 < 1; the closed form 1 - (1 - A0) exp(-S t)
    it reduces to is what the kernel evaluates (defined for any A0; A0 < 1 is checked at
    run time)."""
    t, tau = sp.symbols("t tau", real=True)
    S, A0 = sp.symbols("S_act A_0", positive=True)
    A = 1 - sp.exp(-S * (t - tau))
    tau_value, = sp.solve(sp.Eq(A.subs(t, 0), A0), tau)
    closed = sp.expand(sp.powsimp(sp.expand(A.subs(tau, tau_value), power_exp=True)))
    assert sp.simplify(closed - (1 - (1 - A0) * sp.exp(-S * t))) == 0
    return (t, S, A0), closed, tau_value


def _without_flexor(let):
    """The hinge builds the flexor path too: not part of this model, kept out of the kernel."""
    return lambda name, expr: expr if name == "lf_q" else let(name, expr)


def build_program() -> Program:
    p = {prm.name: prm.symbol for prm in PARAMETERS}
    Xs, Vs = (sp.Symbol(n, real=True) for n in STATE)
    ts = sp.Symbol("t", real=True)
    prog = Program(f"{NAME}_sample", [("x", [Xs, Vs]), ("t", [ts]),
                                      ("params", list(p.values()))])
    geo = hinge.Geometry()

    # G(X) = -dl_e/dX by virtual work through the patella angle beta (as variant._sample)
    derived = dict(geo.prepare(prog))
    q = geo.coordinate_from_extension(prog, Xs, derived)
    jets = Jets(prog, q)
    pts = geo.build(q, derived, _without_flexor(jets.assign))
    G = prog.assign("G", -jets.d(pts["le"]) / jets.d(pts["X"]))
    prog.assign("knee_angle", geo.knee_angle(q))
    prog.assign("flexion", geo.flexion(q))
    prog.assign("newton_residual", pts["X"] - Xs)

    # force-length factor (Eq. 8), rigid tendon, optimum at flexion_opt_e; off by default
    q_opt = geo.coordinate_from_flexion(prog, "q_opt_e", p["flexion_opt_e"], derived)
    at_opt = geo.build(q_opt, derived, _without_flexor(prog.namer("opt_e")))
    lme = prog.assign("muscle_length", p["lopt_e"] + pts["le"] - at_opt["le"])
    fl = prog.assign("force_length_factor", Select(
        p["force_length"] > sp.Rational(1, 2),
        ForceLength(lme, p["lmin_e"], p["lopt_e"], p["dlopt_e"], p["lmax_e"]), 1))

    # concentric Hill curve (Eq. 6), constants from (fiso, vmax, pmax)
    phys = {muscle.fiso: p["fiso_e"], muscle.vmax: p["vmax_e"], muscle.pmax: p["pmax_e"]}
    a, b, c = (prog.assign(f"hill_{n}", e.subs(phys))
               for n, e in zip("abc", muscle.abc_from_physiological()))
    v = prog.assign("muscle_velocity", G * Vs)
    fH = prog.assign("hill_force", muscle.concentric(v, a, b, c))

    (t, S, A0), A_of_t, _ = activation_course()
    A = prog.assign("activation", A_of_t.subs({t: ts, S: p["activation_rate"],
                                               A0: p["initial_activation"]}))
    force = prog.assign("F", G * A * fl * fH)
    m, g, incl = p["load_mass"], p["g"], p["inclination"]
    prog.assign("dVdt", -g * sp.sin(incl) + force / m)

    # the activation that holds the load at rest at this X: dV/dt = 0 at V = 0, A = A0
    hold = sp.Symbol("A_hold", real=True)
    at_rest = -g * sp.sin(incl) + G * hold * fl * muscle.concentric(0, a, b, c) / m
    hold_value, = sp.solve(sp.Eq(at_rest, 0), hold)
    prog.assign("holding_activation", hold_value)
    for name, e in zip(("X_min", "X_max"), geo.extension_range(prog)):
        prog.assign(name, e)

    defined = {str(s.symbol): s.symbol for s in prog.steps}
    prog.outputs = [defined[n] for n in OUTPUTS]
    return prog


def constraints():
    """(expression, message, strict) on the parameters, as the variants' prepare checks."""
    p = {prm.name: prm.symbol for prm in PARAMETERS}
    out = list(hinge.constraints())
    out.append((p["fiso_e"] * p["vmax_e"] / 4 - p["pmax_e"],
                "pmax_e < fiso_e*vmax_e/4 (extensor Hill curve must exist)", True))
    return out


def functions(prog: Program | None = None) -> list[ca.Function]:
    """legpress_sample, legpress_dynamics, legpress_force, legpress_checks (CasADi SX)."""
    prog = prog or build_program()
    sample = casadi_function(prog)
    x, t = ca.SX.sym("x", len(STATE)), ca.SX.sym("t")
    p = ca.SX.sym("p", len(PARAMETERS))
    out = sample(x, t, p)
    dynamics = ca.Function(f"{NAME}_dynamics", [x, t, p],
                           [ca.vertcat(x[1], out[OUTPUTS.index("dVdt")])],
                           ["x", "t", "params"], ["xdot"], {"cse": True})
    force = ca.Function(f"{NAME}_force", [x, t, p], [out[OUTPUTS.index("F")]],
                        ["x", "t", "params"], ["F"], {"cse": True})
    env = {prm.symbol: p[i] for i, prm in enumerate(PARAMETERS)}
    checks = ca.Function(f"{NAME}_checks", [p],
                         [ca.vertcat(*[to_casadi(e, env) for e, _, _ in constraints()])],
                         ["params"], ["checks"])
    return [sample, dynamics, force, checks]


def metadata(fns: list[ca.Function]) -> dict:
    sample, dynamics, force, checks = fns
    order = [prm.name for prm in PARAMETERS]
    return {
        "kernel": NAME,
        "knee": "hinge",
        "parameters": [{"name": prm.name, "default": prm.default, "unit": prm.unit,
                        "description": prm.description, "source": prm.source,
                        "domain": prm.domain} for prm in PARAMETERS],
        "fitted": [prm.name for prm in FITTED],
        "state": STATE,
        "sample": {"function": sample.name(), "inputs": ["x", "t", "params"],
                   "outputs": OUTPUTS, "n_instructions": sample.n_instructions()},
        "dynamics": {"function": dynamics.name(), "outputs": ["dX/dt", "dV/dt"]},
        "force": {"function": force.name()},
        "checks": {"function": checks.name(),
                   "constraints": [{"message": msg, "strict": strict,
                                    "parameters": sorted((str(s) for s in e.free_symbols),
                                                         key=order.index)}
                                   for e, msg, strict in constraints()]},
        "range": {"closed": False,
                  "note": "X in (X_min, X_max) = (|lo - lu|, lo + lu); "
                          "G -> inf at the straight leg"},
    }
