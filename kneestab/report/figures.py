"""Figures of a stability analysis, one function each, all returning a
``matplotlib.figure.Figure``.

The figures are built on ``Figure`` objects, never through pyplot: kneestab selects no
backend and registers no figure with pyplot's global state, so it works the same in a
script, a notebook (the Figure displays itself) or a server; ``save_figure`` writes one
atomically. This package is the only one that imports matplotlib.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from kneestab._files import atomic_write_bytes
from kneestab.core import ActivationRegion, activation_region, runs


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, **kwargs):
    """``(Figure, axes)`` like ``pyplot.subplots``, without pyplot (constrained layout)."""
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save_figure(fig, path, **kwargs) -> Path:
    """``fig.savefig`` through a temporary file in the same directory (never half a file)."""
    buf = io.BytesIO()
    fmt = Path(path).suffix.lstrip(".") or "png"
    fig.savefig(buf, format=fmt, **kwargs)
    return atomic_write_bytes(path, buf.getvalue())


def shade_spans(ax, x, mask, **kw):
    """Shade the spans where ``mask`` holds."""
    for a, b in runs(mask):
        ax.axvspan(x[a], x[min(b + 1, len(x) - 1)], **kw)


def trajectory_figure(res, title: str | None = None):
    """X, V, FG; Ge, Gf vs X; Ee, Ef; Re(lambda) over the cycle (unstable spans shaded)."""
    t = res.t if res.t is not None else np.arange(len(res))
    tlabel = "t (s)" if res.t is not None else "sample"
    fig, axes = subplots(2, 2, figsize=(11, 7.5))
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
    shade_spans(ax, t, ~res.feasible, color="tab:red", alpha=0.12, lw=0)
    ax.set_xlabel(tlabel)
    ax.set_ylabel("activation (1)")
    ax.legend()
    ax.set_title("activations " + ("(prescribed)" if res.prescribed
                                   else "(minimal, Eq. 15-16); red: infeasible"))

    ax = axes[1, 1]
    ax.plot(t, res.eig[:, 0].real, label=r"Re $\lambda_1$")
    ax.plot(t, res.eig[:, 1].real, label=r"Re $\lambda_2$", alpha=0.7)
    ax.axhline(0.0, color="k", lw=0.8)
    shade_spans(ax, t, ~res.stable, color="tab:red", alpha=0.12, lw=0)
    ax.set_xlabel(tlabel)
    ax.set_ylabel(r"Re $\lambda$ (1/s)")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.legend()
    ax.set_title("eigenvalues (Eq. 12); red: unstable")
    m = res.model
    fig.suptitle(title or f"kneestab: knee={m.knee}, flexor={m.flexor}, m={m.params['m']:g} kg, "
                 f"stiffness margin {m.params['stiffness_margin']:g} N/m")
    return fig


def geometric_functions_figure(models):
    """Ge and Gf against X for each knee (paper Figs. 1-2)."""
    fig, axes = subplots(1, len(models), figsize=(5.5 * len(models), 4))
    for ax, model in zip(np.atleast_1d(axes), models):
        lo, hi = model.valid_range
        X = np.linspace(lo + 1e-3 * (hi - lo), hi - 0.01 * (hi - lo), 400)
        r = model.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))
        ax.plot(X, r.Ge, label="$G_e$ (extensor)")
        ax.plot(X, r.Gf, "-.", label="$G_f$ (monoarticular flexor)")
        ax.set_yscale("log")
        ax.set_xlabel("leg extension X (m)")
        ax.set_ylabel("geometric function (1)")
        ax.set_title({"hinge": "hinge joint with patella", "mcr": "moving centre of rotation"}
                     [model.knee] + f" (lo = {model.params['lo']:g} m, lu = {model.params['lu']:g} m)",
                     fontsize=10)
        ax.legend()
    return fig


def fourbar_figure(model, flexion_degrees=(1, 20, 40, 60, 80, 100)):
    """The knee drawn at several flexion angles (femur frame) with the path of the ICR."""
    lo, hi = model.valid_range
    X = np.linspace(lo, hi, 300)
    path = model.kinematics(X)
    flex = np.degrees(path["flexion"])
    fig, ax = subplots(figsize=(7, 7))
    p = model.params
    Af = np.array([p["acl_femur_x"], p["acl_femur_y"]])
    Pf = np.array([p["pcl_femur_x"], p["pcl_femur_y"]])
    colours = colormaps["viridis"](np.linspace(0, 1, len(flexion_degrees)))
    for deg, colour in zip(flexion_degrees, colours):
        i = int(np.argmin(np.abs(flex - deg)))
        k = {name: values[i] for name, values in path.items()}
        At = np.array([k["acl_tibia_pos_x"], k["acl_tibia_pos_y"]])
        Pt = np.array([k["pcl_tibia_pos_x"], k["pcl_tibia_pos_y"]])
        ax.plot(*np.c_[Af, At], color=colour, lw=2)           # ACL
        ax.plot(*np.c_[Pf, Pt], color=colour, lw=2, ls="--")  # PCL
        ax.plot(*np.c_[At, Pt], color=colour, lw=1)           # tibial plateau link
        ax.plot(k["patella_x"], k["patella_y"], "o", color=colour)
        ax.plot([k["patella_x"], k["tuberosity_x"]], [k["patella_y"], k["tuberosity_y"]],
                color=colour, lw=0.8, ls=":")
        ax.plot(k["icr_x"], k["icr_y"], "x", color=colour, ms=8,
                label=f"{flex[i]:.0f} deg flexion")
    ax.plot(path["icr_x"], path["icr_y"], "k-", lw=0.8, label="ICR path (femur frame)")
    ax.plot(*np.c_[Af, Pf], "k-", lw=2)
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(p["trochlea_x"] + p["trochlea_radius"] * np.cos(t),
            p["trochlea_y"] + p["trochlea_radius"] * np.sin(t), color="0.7", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x, anterior (m)")
    ax.set_ylabel("y, proximal (m)")
    ax.set_title("Menschik four-bar: ACL (solid), PCL (dashed), patella (dot), ICR (x)")
    ax.legend(fontsize=8, loc="lower left")
    return fig


def region_figure(res, region: ActivationRegion | None = None, title: str | None = None):
    """The admissible Ef interval over the cycle with the minimal solution."""
    region = region or activation_region(res)
    t = res.t if res.t is not None else np.arange(len(res))
    fig, ax = subplots(figsize=(9, 4))
    ax.fill_between(t, region.Ef_low, region.Ef_high, where=region.exists, color="tab:green",
                    alpha=0.3, step="mid", label="stabilising Ef (Ee from Eq. 1)")
    ax.plot(t, np.where(res.feasible, res.Ef, np.nan), "k-", lw=1, label="minimal solution")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("t (s)" if res.t is not None else "sample")
    ax.set_ylabel("flexor activation Ef (1)")
    m = res.model
    ax.set_title(title or f"Region of stabilising activations: knee={m.knee}, flexor={m.flexor}, "
                 f"margin {m.params['stiffness_margin']:g} N/m")
    ax.legend(fontsize=8)
    return fig
