"""Where the Jacobian of Eq. 10 jumps: the force-length trapezoid (Eq. 8) is only continuous
at its corners, so A(t) is discontinuous when a muscle length crosses one (the Floquet
sensitivities add a saltation term there, the collocation form of the Floquet optimum
cuts its mesh there)."""
from __future__ import annotations

#: the muscles whose trapezoid a model may have, by parameter suffix
MUSCLES = ("e", "f")


def force_length_corners(muscle: str):
    """(label, corner(params)) of the trapezoid of ``muscle`` ("e" or "f"): lmin, the plateau's
    ends lopt -+ dlopt/2, lmax (m)."""
    s = muscle
    return (f"lmin_{s}", lambda p: p[f"lmin_{s}"]), \
        (f"lopt_{s} - dlopt_{s}/2", lambda p: p[f"lopt_{s}"] - p[f"dlopt_{s}"] / 2), \
        (f"lopt_{s} + dlopt_{s}/2", lambda p: p[f"lopt_{s}"] + p[f"dlopt_{s}"] / 2), \
        (f"lmax_{s}", lambda p: p[f"lmax_{s}"])


def has_trapezoid(params, muscle: str) -> bool:
    """Whether the parameters define ``muscle``'s trapezoid."""
    return all(f"{k}_{muscle}" in params for k in ("lmin", "lopt", "dlopt", "lmax"))
