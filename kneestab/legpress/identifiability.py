"""The statistics of a leg-press fit: the residual weights and the identifiability.

The noise of each channel estimated from the data (robust second differences, pooled per
channel, floored), the covariance of the estimates from the weighted Jacobian (the start
positions nuisance parameters), the condition number, weakest direction and variance
inflation factors of the relative sensitivities, and the flags: no information, collinear
(VIF above ``COLLINEAR_VIF``) or too wide an interval (above ``WIDE_INTERVAL``).
"""
from __future__ import annotations

import math

import numpy as np

from kneestab.legpress.model import START_UNIT

#: confidence level of the reported intervals
CONFIDENCE = 0.95
#: identifiability flags: a parameter's sensitivity explained to more than 99 % by the other
#: parameters' (variance inflation factor above this; a property of the trial design) ...
COLLINEAR_VIF = 100.0
#: ... or its interval half-width above this fraction of the estimate (too noisy)
WIDE_INTERVAL = 0.5
#: estimate correlations beyond this are listed in ``collinear_pairs``
COLLINEAR_CORRELATION = 0.99
#: noise floors (fraction of peak |F|, of the X range) when estimating the noise from data
_NOISE_FLOOR = 1e-4


def _robust_noise(y: np.ndarray) -> float:
    """Noise sd from second differences: sd(d2 y) = sqrt(6) sd(y) for white noise; the
    median absolute deviation makes it robust to the signal's own curvature at a few places."""
    d2 = np.diff(y, 2)
    if d2.size == 0:
        return 0.0
    return float(np.median(np.abs(d2 - np.median(d2))) / 0.6744897501960817 / math.sqrt(6))


def estimated_noise(trials) -> tuple[float, float]:
    """(sd_F, sd_X) from the data: second differences per trial, pooled per channel, floored
    at ``_NOISE_FLOOR`` of the channel's scale (peak |F|, largest X range)."""
    out = []
    for channel in ("F", "X"):
        parts = [np.asarray(getattr(tr, channel), float) for tr in trials
                 if channel == "F" or tr.kind == "concentric"]
        if not parts:
            out.append(math.nan)    # no position residuals (isometric trials only)
            continue
        sd = math.sqrt(float(np.mean([_robust_noise(a) ** 2 for a in parts])))
        scale = (float(max(np.max(np.abs(a)) for a in parts)) if channel == "F"
                 else float(max(np.ptp(a) for a in parts)))
        out.append(max(sd, _NOISE_FLOOR * scale, 1e-300))
    return out[0], out[1]


#: a Jacobian column (unit-scaled) below this fraction of the largest carries no information;
#: a singular value below this fraction of the largest is a direction without information
_NO_INFORMATION = 1e-8


def covariance(Jw: np.ndarray, z: np.ndarray, n_par: int, s2: float, names: list[str]):
    """Covariance and collinearity diagnostics of the fitted parameters.

    ``Jw``: Jacobian of the weighted residuals with respect to z = (fitted parameters, start
    positions). The covariance s^2 (J^T J)^-1 of the fitted parameters is their block of the
    full inverse (the start positions are nuisance parameters), through the SVD of the Jacobian
    with columns scaled to unit length; a parameter with a component in a direction without
    information gets infinite variance.

    Collinearity, independent of the noise level: the fitted parameters' columns with respect
    to relative changes, the start positions' influence projected out, scaled to unit length:
    their condition number, the weakest direction (combination of relative changes that
    changes the fit least) and each parameter's variance inflation factor
    VIF = 1 / (1 - R^2), R^2 of its column regressed on the others' (1: independent;
    > ``COLLINEAR_VIF``: not separable from the others by these trials)."""
    scale = np.r_[z[:n_par], np.full(z.size - n_par, START_UNIT)]
    Js = Jw * scale[None, :]
    norms = np.linalg.norm(Js, axis=0)
    notes, singular = [], []
    informative = norms > _NO_INFORMATION * norms.max()
    for i, n in enumerate(names):
        if not informative[i]:
            notes.append(f"{n}: these trials carry no information on it (zero sensitivity)")
            singular.append(n)
    safe = np.where(informative, norms, 1.0)
    Jn = Js / safe[None, :]
    _, sv, Vt = np.linalg.svd(Jn, full_matrices=False)
    keep = sv > _NO_INFORMATION * sv[0]
    cov_n = (Vt[keep].T / sv[keep] ** 2) @ Vt[keep]
    blind = (np.abs(Vt[~keep]).max(axis=0) > 1e-6) if (~keep).any() else \
        np.zeros(z.size, bool)
    blind |= ~informative
    cov_n[blind, :] = np.inf
    cov_n[:, blind] = np.inf
    for i, n in enumerate(names):
        if blind[i] and n not in singular:
            singular.append(n)
    if (~keep).any() and blind[:n_par].any():
        notes.append("the Jacobian is rank deficient: "
                     f"{', '.join(n for i, n in enumerate(names) if blind[i])} cannot be "
                     "determined (separately) from these trials")
    c = (scale / safe)[:n_par]
    with np.errstate(invalid="ignore"):
        cov = s2 * cov_n[:n_par, :n_par] * c[:, None] * c[None, :]

    theta_cols = Js[:, :n_par]
    if z.size > n_par:
        Q, _ = np.linalg.qr(Js[:, n_par:])
        theta_cols = theta_cols - Q @ (Q.T @ theta_cols)
    pnorm = np.linalg.norm(theta_cols, axis=0)
    ok = pnorm > _NO_INFORMATION * max(pnorm.max(), 1e-300)
    cols = theta_cols / np.where(ok, pnorm, 1.0)[None, :]
    _, sv_t, Vt_t = np.linalg.svd(cols, full_matrices=False)
    cond = float(sv_t[0] / sv_t[-1]) if sv_t[-1] > _NO_INFORMATION * sv_t[0] else math.inf
    with np.errstate(divide="ignore"):
        inv = np.where(sv_t > _NO_INFORMATION * sv_t[0], 1 / sv_t ** 2, np.inf)
    with np.errstate(invalid="ignore"):
        vif = np.nansum(np.where(Vt_t ** 2 > 0, Vt_t ** 2 * inv[:, None], 0.0), axis=0)
    vif[~ok] = np.inf
    weakest = Vt_t[-1] * np.sign(Vt_t[-1][np.argmax(np.abs(Vt_t[-1]))])
    return (cov, cond, notes, singular, {n: float(w) for n, w in zip(names, weakest)},
            {n: float(v) for n, v in zip(names, vif)})


def identifiability(theta, se, q, corr, vif, names, singular):
    """Flags: no information at all, a sensitivity not separable from the others' (variance
    inflation above ``COLLINEAR_VIF``: noise-independent, a property of the trial design), or
    a ``confidence`` interval wider than ``WIDE_INTERVAL`` of the estimate (too noisy).
    ``pairs``: estimate correlations beyond ``COLLINEAR_CORRELATION``."""
    identifiable, pairs, notes = {}, [], []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            c = corr[i, j]
            if np.isfinite(c) and abs(c) > COLLINEAR_CORRELATION:
                pairs.append((names[i], names[j], float(c)))
    for i, n in enumerate(names):
        if n in singular:
            identifiable[n] = False
            continue
        rel = q * se[i] / abs(theta[i]) if np.isfinite(se[i]) else math.inf
        wide = not rel <= WIDE_INTERVAL
        collinear = not vif[n] <= COLLINEAR_VIF
        if collinear:
            others = [j for j in range(len(names)) if j != i and np.isfinite(corr[i, j])]
            partner = max(others, key=lambda j: abs(corr[i, j])) if others else None
            with_ = (f"; most correlated with {names[partner]} (r = {corr[i, partner]:+.4f})"
                     if partner is not None else "")
            notes.append(f"{n}: its sensitivity is {1 - 1 / vif[n]:.2%} explained by the other "
                         f"parameters' (variance inflation {vif[n]:.3g}){with_}: these trials "
                         "do not separate it")
        if wide:
            notes.append(f"{n}: the interval is ±{rel:.0%} of the estimate (not determined "
                         "by these trials)")
        identifiable[n] = not (wide or collinear)
    return identifiable, pairs, notes
