"""Hand-written NumPy version of the hinge knee / monoarticular flexor kernel.

An independent reference for the generated kernels and a benchmark contender: the same
per-sample computation as ``Model(knee="hinge", flexor="mono").evaluate(X, V, FG)`` in
minimal-activation mode, written out by hand from the model in the README (no SymPy, no CasADi).

Conventions (as in ``derivations/variant.py``): knee angle ``alpha`` (pi = straight),
flexion = pi - alpha; the optimum angles are given as flexion; both Hill curves take the
muscle's shortening velocity (eccentric branch for v < 0); force-length corners belong to
the limb ``l < lmin -> 0``, ``l < l- -> ascending``, ``l <= l+ -> plateau``,
``l < lmax -> descending``, else 0.

Hand derivation of the geometry (patella angle beta, Eq. 3-4):

* ``alpha(beta) = 2 beta + asin(r/ko sin beta) + asin(r/ku sin beta)``;
  ``alpha'(beta) = 2 + r cos(beta) (1/wo + 1/wu)``, ``wo = sqrt(ko² - r² sin²beta)``.
* Triangle OKP (angle beta at P, asin(r/ko sin beta) at O): projecting on OP gives
  ``|OP| = r cos(beta) + wo``; likewise ``|PT| = r cos(beta) + wu``. Hence
  ``l_e(beta) = 2 r cos(beta) + wo + wu`` and ``dl_e/dalpha = -r sin(beta)`` (the moment arm).
* ``X² = lo² + lu² - 2 lo lu cos(alpha)``: ``X_a = dX/dalpha = lo lu sin(alpha)/X``,
  ``X_aa = (lo lu cos(alpha) - X_a²)/X``.
* ``Ge = r sin(beta)/X_a`` (Eq. 3); with ``h = r sin(beta)``, ``dh/dalpha = r cos(beta)/alpha'``:
  ``dGe/dX = (dh/dalpha X_a - h X_aa)/X_a³``.
* ``l_f² = kof² + kuf² - 2 kof kuf cos(alpha)``: ``Gf = kof kuf X/(lo lu l_f)`` (Eq. 4) and
  ``dGf/dX = kof kuf/(lo lu l_f) (1 - X Gf/l_f)``.
"""
from __future__ import annotations

import math

import numpy as np

#: the kernel's output fields, in the kernel's order (generated/hinge_mono.json)
OUTPUTS = ["knee_coordinate", "knee_angle", "flexion", "newton_residual",
           "Ge", "Gf", "dGe_dX", "dGf_dX", "lme", "lmf", "vme", "vmf",
           "fle", "flf", "fHe", "fHf", "fme", "fmf", "S", "B", "case",
           "Ee", "Ef", "a1", "a2", "solvable", "eig1_re", "eig1_im", "eig2_re", "eig2_im",
           "feasible", "stable", "FG_model"]

#: Newton steps: cold start (parameter-only angles), warm start on the chord (per sample)
STEPS_COLD, STEPS_WARM = 8, 3


# --- geometry ------------------------------------------------------------------------------

def knee_angle(beta, p):
    """alpha(beta) and d alpha/d beta for the point patella (sine rule in OKP and TKP)."""
    rs, rc = p["r"] * np.sin(beta), p["r"] * np.cos(beta)
    wo, wu = np.sqrt(p["ko"] ** 2 - rs * rs), np.sqrt(p["ku"] ** 2 - rs * rs)
    alpha = 2 * beta + np.arcsin(rs / p["ko"]) + np.arcsin(rs / p["ku"])
    return alpha, 2 + rc / wo + rc / wu


def patella_angle(alpha, p, guess, steps):
    """beta with alpha(beta) = alpha by ``steps`` Newton steps from ``guess``."""
    beta = guess
    for _ in range(steps):
        a, da = knee_angle(beta, p)
        beta = beta - (a - alpha) / da
    return beta


def extensor_path(beta, p):
    """|OP| + |PT| = 2 r cos(beta) + sqrt(ko² - r² sin²beta) + sqrt(ku² - r² sin²beta)."""
    rs = p["r"] * np.sin(beta)
    return 2 * p["r"] * np.cos(beta) + np.sqrt(p["ko"] ** 2 - rs * rs) + np.sqrt(p["ku"] ** 2 - rs * rs)


def extensor_path_cosine_rule(beta, p):
    """The same path by the law of cosines in OKP and TKP (a cross-check of the projection)."""
    r, out = p["r"], 0.0
    for k in (p["ko"], p["ku"]):
        phi = math.pi - beta - np.arcsin(r / k * np.sin(beta))  # angle at K
        out = out + np.sqrt(k * k + r * r - 2 * k * r * np.cos(phi))
    return out


def flexor_path(alpha, p):
    """Straight flexor: l_f² = kof² + kuf² - 2 kof kuf cos(alpha)."""
    return np.sqrt(p["kof"] ** 2 + p["kuf"] ** 2 - 2 * p["kof"] * p["kuf"] * np.cos(alpha))


# --- muscle --------------------------------------------------------------------------------

def hill_constants(fiso, vmax, pmax, fecc):
    """Hill a, b, c from fiso, vmax, pmax via kappa (README: The model) and the eccentric A, B, C.

    rho = pmax/(fiso vmax), s = sqrt(rho)/(1 - sqrt(rho)), kappa = s²/(1 - s²);
    a = kappa fiso, b = kappa vmax, c = kappa (1 + kappa) fiso vmax;
    A = fecc fiso, B = (A - fiso) b²/c, C = (A - fiso)² b²/c (value and slope continuous).
    """
    sr = math.sqrt(pmax / (fiso * vmax))
    s = sr / (1 - sr)
    kappa = s * s / (1 - s * s)
    a, b, c = kappa * fiso, kappa * vmax, kappa * (1 + kappa) * fiso * vmax
    A = fecc * fiso
    return {"a": a, "b": b, "c": c, "A": A, "B": (A - fiso) * b * b / c,
            "C": (A - fiso) ** 2 * b * b / c}


def force_length(l, lmin, lopt, dlopt, lmax):
    """Trapezoid (Eq. 8) and its slope d fl/d l."""
    lminus, lplus = lopt - dlopt / 2, lopt + dlopt / 2
    up, down = 1 / (lminus - lmin), -1 / (lmax - lplus)
    ascending, plateau = (l >= lmin) & (l < lminus), (l >= lminus) & (l <= lplus)
    descending = (l > lplus) & (l < lmax)
    fl = np.where(ascending, (l - lmin) * up,
                  np.where(plateau, 1.0, np.where(descending, (l - lmax) * down, 0.0)))
    slope = np.where(ascending, up, np.where(descending, down, 0.0))
    return fl, slope


def force_velocity(v, h):
    """Hill curve fH(v) (Eq. 6, v >= 0; Eq. 7, v < 0) and its slope d fH/d v."""
    concentric = v >= 0
    den = np.where(concentric, v + h["b"], h["B"] - v)
    num = np.where(concentric, h["c"], h["C"])
    q = num / den
    fH = np.where(concentric, q - h["a"], h["A"] - q)
    return fH, -q / den


def eigenvalues(a1, a2):
    """Eigenvalues of [[0, 1], [a2, a1]] (Eq. 12) without cancellation.

    Real pair: the root of larger magnitude, a1/2 + sign(a1) sqrt(disc), from the formula,
    the other from the product lambda1 lambda2 = -a2; eig1 is the one with the larger real
    part. ``fmax``/``fmin`` as C's (a NaN argument gives the other one), as in the kernels.
    """
    disc = a1 * a1 / 4 + a2
    real = disc >= 0
    root = np.sqrt(np.fmax(disc, 0.0))
    far = np.where(a1 > 0, a1 / 2 + root, a1 / 2 - root)
    near = np.where(far != 0, -a2 / np.where(far != 0, far, 1.0), 0.0)
    im = np.where(real, 0.0, np.sqrt(np.fmax(-disc, 0.0)))
    return {"eig1_re": np.where(real, np.fmax(far, near), a1 / 2), "eig1_im": im,
            "eig2_re": np.where(real, np.fmin(far, near), a1 / 2), "eig2_im": -im}


# --- the two kernels -----------------------------------------------------------------------

def prepare(params):
    """Parameter-only work: beta of the straight knee, Hill constants, optimum path lengths."""
    p = dict(params)
    r, ko, ku = p["r"], p["ko"], p["ku"]
    beta_straight = float(patella_angle(math.pi, p, math.pi / (2 + r / ko + r / ku), STEPS_COLD))
    out = {"params": p, "beta_straight": beta_straight}
    for s in ("e", "f"):
        out[f"hill_{s}"] = hill_constants(p[f"fiso_{s}"], p[f"vmax_{s}"], p[f"pmax_{s}"],
                                          p[f"fecc_{s}"])
    alpha_e = math.pi - p["flexion_opt_e"]
    beta_e = float(patella_angle(alpha_e, p, beta_straight * alpha_e / math.pi, STEPS_COLD))
    out["lpath_opt_e"] = float(extensor_path(beta_e, p))
    out["lpath_opt_f"] = float(flexor_path(math.pi - p["flexion_opt_f"], p))
    return out


def evaluate(X, V, FG, params=None, prepared=None):
    """All kernel outputs (``OUTPUTS``) for arrays X, V, FG; minimal activations (Eq. 15-16
    with ``stiffness_margin``). Give ``params`` (name -> value) or a ``prepare`` result."""
    prep = prepared if prepared is not None else prepare(params)
    p = prep["params"]
    X, V, FG = (np.asarray(a, dtype=np.float64) for a in (X, V, FG))
    lo, lu, r, m, k = p["lo"], p["lu"], p["r"], p["m"], p["stiffness_margin"]
    lolu = lo * lu
    with np.errstate(all="ignore"):
        # knee angle from X, patella angle by Newton from the chord guess
        alpha = np.arccos((lo * lo + lu * lu - X * X) / (2 * lolu))
        beta = patella_angle(alpha, p, prep["beta_straight"] / math.pi * alpha, STEPS_WARM)
        alpha_b, dalpha_db = knee_angle(beta, p)
        X_b = np.sqrt(lo * lo + lu * lu - 2 * lolu * np.cos(alpha_b))
        sa, ca = np.sin(alpha), np.cos(alpha)
        sb, cb = np.sin(beta), np.cos(beta)

        # geometric functions (Eq. 3-4) and their X-derivatives
        Xa = lolu * sa / X
        Xaa = (lolu * ca - Xa * Xa) / X
        arm = r * sb
        Ge = arm / Xa
        dGe = (r * cb / dalpha_db * Xa - arm * Xaa) / (Xa * Xa * Xa)
        lf = flexor_path(alpha, p)
        gf0 = p["kof"] * p["kuf"] / (lolu * lf)
        Gf = gf0 * X
        dGf = gf0 * (1 - X * Gf / lf)

        # muscles: rigid tendon, lengths offset from the optimum angle
        lme = p["lopt_e"] + extensor_path(beta, p) - prep["lpath_opt_e"]
        lmf = p["lopt_f"] + lf - prep["lpath_opt_f"]
        vme, vmf = Ge * V, -Gf * V
        fle, dfle = force_length(lme, p["lmin_e"], p["lopt_e"], p["dlopt_e"], p["lmax_e"])
        flf, dflf = force_length(lmf, p["lmin_f"], p["lopt_f"], p["dlopt_f"], p["lmax_f"])
        fHe, dfHe = force_velocity(vme, prep["hill_e"])
        fHf, dfHf = force_velocity(vmf, prep["hill_f"])
        fme, fmf = fle * fHe, flf * fHf
        S = dGe * fme + Ge * (dfle * -Ge * fHe + fle * dfHe * dGe * V)
        B = dGf * fmf + Gf * (dflf * Gf * fHf + flf * dfHf * -dGf * V)
        case = np.where(S > 0, np.where(B > 0, 1.0, 3.0), np.where(B > 0, 2.0, 4.0))

        # minimal activations (derivations.variant.minimal_activations, guarded)
        ext_gain, flex_gain = Ge * fme, Gf * fmf
        has_extensor = ext_gain > 0
        Ee_alone = np.where(has_extensor, FG / np.where(has_extensor, ext_gain, 1.0), np.nan)
        B_pos = B > 0
        B_safe = np.where(B_pos, B, 1.0)
        den = ext_gain - flex_gain * S / B_safe
        coactivate = B_pos & (Ee_alone * S + k > 0) & (den > 0)
        Ee_co = np.where(den > 0, (FG + flex_gain * k / B_safe) / np.where(den > 0, den, 1.0),
                         np.nan)
        Ee = np.where(coactivate, Ee_co, Ee_alone)
        Ef = np.where(coactivate, (Ee * S + k) / B_safe, 0.0)
        admissible = coactivate | (Ee_alone * S + k <= 0)

        # linearised dynamics (Eq. 11, 14)
        a1 = (Ee * Ge * Ge * fle * dfHe + Ef * Gf * Gf * flf * dfHf) / m
        a2 = (Ee * S - Ef * B) / m
        eig = eigenvalues(a1, a2)
        in_unit = (Ee >= 0) & (Ee <= 1) & (Ef >= 0) & (Ef <= 1)

        out = {
            "knee_coordinate": beta, "knee_angle": alpha_b, "flexion": math.pi - alpha_b,
            "newton_residual": X_b - X, "Ge": Ge, "Gf": Gf, "dGe_dX": dGe, "dGf_dX": dGf,
            "lme": lme, "lmf": lmf, "vme": vme, "vmf": vmf, "fle": fle, "flf": flf,
            "fHe": fHe, "fHf": fHf, "fme": fme, "fmf": fmf, "S": S, "B": B, "case": case,
            "Ee": Ee, "Ef": Ef, "a1": a1, "a2": a2, "solvable": has_extensor.astype(float),
            **eig,
            "feasible": (has_extensor & in_unit & admissible).astype(float),
            "stable": ((a1 < 0) & (a2 < 0)).astype(float),
            "FG_model": Ge * Ee * fme - Gf * Ef * fmf,
        }
    return out
