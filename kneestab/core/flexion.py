"""Knee kinematics at given flexion angles: ``Model.kinematics`` takes X, this inverts it.

``kinematics(X)`` gives the flexion as a function of X (decreasing). ``kinematics_at_flexion``
finds X for many target angles at once: the first kinematics call is at the hinge-equivalent
guesses psi = theta, psi(X) the law-of-cosines angle of the hip-ankle distance, exact for the
hinge, which needs no other call. For the four-bar psi - theta is a few degrees and smooth:
cubic Hermite interpolation of psi(theta) through what the first call reached (slope
dpsi/dtheta = X h_F / (lo lu sin psi), h_F the ground reaction force's moment arm about the ICR,
since dX/dtheta = -h_F) lands within 1e-8 rad on the defaults (6e-7 rad anywhere in the
parameter box), and one Newton step brings every angle to :data:`FLEXION_TOLERANCE`: three
kinematics calls (scipy's brentq per angle would need some 40). ``core.plausibility`` asks it
for the angles of its bands.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from kneestab.core.parameter_space import DEG
from kneestab.errors import KernelError

if TYPE_CHECKING:
    from kneestab.core.model import Model

#: |flexion reached - target| accepted after the Newton steps (rad): the flexion is
#: rounded to about eps X / h_F, some 1e-14 rad at 10 deg
FLEXION_TOLERANCE = 1e-12
#: Newton steps at most (one kinematics call each)
NEWTON_STEPS = 5
#: the guesses stop at this hinge-equivalent flexion (the hinge's range reaches the folded
#: leg at 180 deg, which no knee bend comes near) and stay this far inside an open range
TABLE_END, OPEN_INSET = 150 * DEG, 0.05 * DEG
#: spacing of a grid of target angles (plausibility's interval extrema); the first call also
#: guesses two steps of it beyond the first and the last angle, to settle which angles lie
#: beyond a range end
FLEXION_STEP = 2.5 * DEG


def shown_degrees(x: float) -> str:
    """An angle (rad) as ``"10°"``."""
    return f"{x / DEG:.4g}°"


def _psi(X, lo: float, lu: float):
    """Hinge-equivalent flexion of leg extension X (the law-of-cosines angle)."""
    s = ((lo + lu) ** 2 - X * X) / (4 * lo * lu)
    return 2 * np.arcsin(np.sqrt(np.minimum(np.maximum(s, 0.0), 1.0)))


def _psi_scalar(X: float, lo: float, lu: float) -> float:
    s = ((lo + lu) ** 2 - X * X) / (4 * lo * lu)
    return 2 * math.asin(math.sqrt(min(max(s, 0.0), 1.0)))


def _extension(psi, lo: float, lu: float):
    """Leg extension of hinge-equivalent flexion psi (< pi)."""
    return np.sqrt(lo * lo + lu * lu + 2 * lo * lu * np.cos(psi))


def _hermite(x, nodes, y, dy):
    """Cubic Hermite interpolation of y(nodes) with slopes dy at x (nodes increasing;
    beyond the ends the end intervals' cubics)."""
    k = np.minimum(np.maximum(np.searchsorted(nodes, x, side="right") - 1, 0), nodes.size - 2)
    h = nodes[k + 1] - nodes[k]
    s = (x - nodes[k]) / h
    r = 1 - s
    return (r * r * ((1 + 2 * s) * y[k] + s * h * dy[k])
            + s * s * ((3 - 2 * s) * y[k + 1] - r * h * dy[k + 1]))


def kinematics_at_flexion(model: Model, flexion) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                           tuple[float, float]]:
    """``model.kinematics`` at flexion angles (rad, increasing): the kinematics, with ``X``,
    at the angles inside the valid range; the mask of those angles; the flexion at the
    range's ends (rad) where an angle lay beyond one, else NaN.

    The first kinematics call is at the hinge-equivalent guesses psi = theta (exact for the
    hinge) and two :data:`FLEXION_STEP` s beyond the first and the last angle, each clipped
    into the range (an open end :data:`OPEN_INSET` inside it, the far end at most
    :data:`TABLE_END`): a guess clipped onto an end gives that end's flexion, which
    settles which angles lie beyond it. Cubic Hermite interpolation of psi(theta) through
    what the call reached (slope dpsi/dtheta = X h_F / (lo lu sin psi), as dX/dtheta =
    -h_F) gives the next guesses, Newton steps the ones after, every angle at once, until
    the flexion reached is within :data:`FLEXION_TOLERANCE` of the target. ``KernelError``
    if it is not after :data:`NEWTON_STEPS` steps, or if the flexion does not fall with X.
    The range's ends are evaluated only when an angle lies near or beyond them."""
    theta = np.asarray(flexion, dtype=np.float64)
    p = model.params
    lo, lu = float(p["lo"]), float(p["lu"])
    X_lo, X_hi = model.valid_range
    psi_a, psi_b = _psi_scalar(X_hi, lo, lu), _psi_scalar(X_lo, lo, lu)
    if not model.metadata["range"]["closed"]:
        psi_a, psi_b = psi_a + OPEN_INSET, psi_b - OPEN_INSET
    psi_b = min(psi_b, TABLE_END)
    s = FLEXION_STEP
    guess = np.concatenate(([theta[0] - 2 * s, theta[0] - s], theta,
                            [theta[-1] + s, theta[-1] + 2 * s]))
    psi = np.minimum(np.maximum(guess, psi_a), psi_b)
    X = np.minimum(np.maximum(_extension(psi, lo, lu), X_lo), X_hi)
    kin = model.kinematics(X)
    reached = kin["flexion"]
    ends = (float(reached[0]) if guess[0] <= psi_a else math.nan,
            float(reached[-1]) if guess[-1] >= psi_b else math.nan)
    tol = FLEXION_TOLERANCE                              # an angle on an end is inside
    inside = ~((theta < ends[0] - tol) | (theta > ends[1] + tol))    # NaN: no end near
    found = np.flatnonzero(inside)                       # one block: the angles increase
    rows = slice(int(found[0]) + 2, int(found[-1]) + 3) if found.size else slice(0, 0)
    target = theta[rows.start - 2:rows.stop - 2] if found.size else theta[:0]
    if target.size == 0 or float(np.max(np.abs(reached[rows] - target))) <= tol:
        return {**{k: v[rows] for k, v in kin.items()}, "X": X[rows]}, inside, ends
    step = np.diff(reached)
    if np.any(step < 0):
        raise KernelError(f"{model!r}: the flexion does not decrease monotonically with X "
                          "over the valid range; cannot invert it")
    psi = _psi(X, lo, lu)
    slope = X * kin["grf_moment_arm"] / (lo * lu * np.sin(psi))
    keep = np.concatenate(([True], step > 0))            # guesses clipped onto an end: once
    psi = np.minimum(np.maximum(_hermite(target, reached[keep], psi[keep], slope[keep]),
                                psi_a), psi_b)
    for _ in range(NEWTON_STEPS):
        X = np.minimum(np.maximum(_extension(psi, lo, lu), X_lo), X_hi)
        kin = model.kinematics(X)
        miss = kin["flexion"] - target
        if float(np.max(np.abs(miss))) <= FLEXION_TOLERANCE:
            return {**kin, "X": X}, inside, ends
        psi = np.minimum(np.maximum(
            psi - miss * X * kin["grf_moment_arm"] / (lo * lu * np.sin(psi)), psi_a), psi_b)
    i = int(np.argmax(np.abs(miss)))
    raise KernelError(f"{model!r}: the flexion {shown_degrees(target[i])} was not reached "
                      f"(off by {abs(miss[i]):.3g} rad after {NEWTON_STEPS} Newton steps)")
