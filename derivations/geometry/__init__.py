"""Knee geometries: the hinge (paper Fig. 1, ``hinge``) and the four-bar (Fig. 2, ``mcr``)."""
from __future__ import annotations

#: Largest length ratio the kernels take: thigh/shank either way and, for the four-bar, leg
#: per ligament length. Rounding in the knee angle recovered from X grows as eps * ratio
#: (measured against 50-digit mpmath: 2e-9 relative at 2.3e6, 6e-4 at 2.3e12), so beyond
#: this the results would keep fewer than ~9 digits; no leg comes anywhere near it.
MAX_LENGTH_RATIO = 10**6


def segment_constraints(lo, lu):
    """(expression, message, strict) keeping the thigh/shank ratio computable."""
    r = MAX_LENGTH_RATIO
    why = "beyond it the knee angle recovered from X keeps fewer than 9 digits"
    return [(r * lu - lo, f"lo <= 1e6*lu (thigh/shank ratio; {why})", False),
            (r * lo - lu, f"lu <= 1e6*lo (shank/thigh ratio; {why})", False)]
