"""Figures of a stability analysis (matplotlib, no screen needed)."""
from __future__ import annotations

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


def _shade(ax, x, mask, **kw):
    """Shade the spans where ``mask`` holds."""
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(x[a], x[min(b, len(x) - 1)], **kw)


def trajectory_figure(res, title: str | None = None):
    """X, V, FG; Ge, Gf vs X; Ee, Ef; Re(lambda) over the cycle (unstable spans shaded)."""
    plt = _pyplot()
    t = res.t if res.t is not None else np.arange(len(res))
    tlabel = "t (s)" if res.t is not None else "sample"
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True)
    ax = axes[0, 0]
    ax.plot(t, res.X, label="X (m)")
    ax.plot(t, res.V, label="V (m/s)")
    ax.set_xlabel(tlabel)
    ax.set_ylabel("X (m), V (m/s)")
    ax2 = ax.twinx()
    ax2.plot(t, res.FG, color="tab:red", label="FG (N)")
    ax2.set_ylabel("FG (N)", color="tab:red")
    ax.legend(loc="upper left")
    ax.set_title("trajectory (V > 0: extending)")

    ax = axes[0, 1]
    order = np.argsort(res.X)
    ax.plot(res.X[order], res.Ge[order], label="$G_e$ (Eq. 3)")
    ax.plot(res.X[order], res.Gf[order], label="$G_f$ (Eq. 4)")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("geometric function (1)")
    ax.legend()
    ax.set_title("geometric functions")

    ax = axes[1, 0]
    ax.plot(t, res.Ee, label="$E_e$")
    ax.plot(t, res.Ef, label="$E_f$")
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    _shade(ax, t, ~res.feasible, color="tab:red", alpha=0.12, lw=0)
    ax.set_xlabel(tlabel)
    ax.set_ylabel("activation (1)")
    ax.legend()
    ax.set_title("activations " + ("(prescribed)" if res.prescribed
                                   else "(minimal, Eq. 15-16); red: infeasible"))

    ax = axes[1, 1]
    ax.plot(t, res.eig[:, 0].real, label=r"Re $\lambda_1$")
    ax.plot(t, res.eig[:, 1].real, label=r"Re $\lambda_2$", alpha=0.7)
    ax.axhline(0.0, color="k", lw=0.8)
    _shade(ax, t, ~res.stable, color="tab:red", alpha=0.12, lw=0)
    ax.set_xlabel(tlabel)
    ax.set_ylabel(r"Re $\lambda$ (1/s)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.legend()
    ax.set_title("eigenvalues (Eq. 12); red: unstable")
    m = res.model
    fig.suptitle(title or f"kneestab: knee={m.knee}, flexor={m.flexor}, m={m.params['m']:g} kg, "
                 f"stiffness margin {m.params['stiffness_margin']:g} N/m")
    return fig
