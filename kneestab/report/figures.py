"""Figures of a stability analysis and of the model itself, one function each, all returning a
``matplotlib.figure.Figure``; the drawing helpers the other figure modules share.

The figures are built on ``Figure`` objects, never through pyplot: kneestab selects no
backend and registers no figure with pyplot's global state, so it works the same in a
script, a notebook (the Figure displays itself) or a server; ``save_figure`` writes one
atomically, as PNG, SVG or PDF by the path's suffix. Every figure function is wrapped in
``style.styled`` (sizes, fonts, palette: see :mod:`kneestab.report.style`).

The paper's model figures are drawn from the model's own kinematics: ``knee_points`` takes the
femur-frame points the kinematics kernel returns (ankle, patella, tuberosity, ICR, tibial
ligament attachments) and adds the femur- and tibia-fixed points the parameters place
(hip, muscle origins and insertions), the tibia's pose being the rigid motion that carries its
ligament attachments (or, for the hinge, its axis) to where the kernel put them. So the sketch
is the geometry the stability analysis uses, not a drawing of it (a test checks that its
muscle paths change length exactly as the kernel's ``lme``, ``lmf``).

- Fig. 1 ``hinge_knee_figure``: the leg, the knee with patella, extensor and flexor paths,
  Ge and Gf against X; Fig. 2 ``fourbar_figure``: the same for the Menschik four-bar with the
  cruciate ligaments and the path of the instantaneous centre of rotation (ICR).
- Activations are drawn on their meaningful range [0, 1] (``plot_activation``): where a
  minimal solution leaves it (it reaches hundreds where Eq. 15 blows up) the line stops,
  triangles on the top edge mark the samples and the legend gives the maximum, instead of one
  spike flattening the course that matters.
- Eigenvalues span from about -3000 to +10 1/s: a symmetric-log axis, linear within
  ``EIGENVALUE_LINTHRESH`` of zero so the sign change (the stability boundary) stays legible.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from kneestab._files import atomic_write_bytes
from kneestab.core import ActivationRegion, Model, activation_region, runs
from kneestab.report import style
from kneestab.report.style import styled

#: y range of an activation axis: [0, 1] with a little margin (triangles mark values beyond)
ACTIVATION_LIMITS = (-0.03, 1.06)
#: symlog scale of eigenvalue axes: linear within +-10 1/s of zero
EIGENVALUE_LINTHRESH = 10.0


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, **kwargs):
    """``(Figure, axes)`` like ``pyplot.subplots``, without pyplot (constrained layout);
    ``figsize`` defaults to the double-column width."""
    fig = Figure(figsize=figsize or (style.DOUBLE, 0.6 * style.DOUBLE), layout="constrained")
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save_figure(fig, path, **kwargs) -> Path:
    """``fig.savefig`` through a temporary file in the same directory (never half a file).

    The format is the path's suffix (png, svg, pdf, ...); ``dpi`` defaults to ``style.DPI``
    (300) and SVG and PDF carry no creation date (the same figure gives the same bytes)."""
    buf = io.BytesIO()
    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    kwargs.setdefault("dpi", style.DPI)
    kwargs.setdefault("metadata", style.SAVE_METADATA.get(fmt))
    with style.context():
        fig.savefig(buf, format=fmt, **kwargs)
    return atomic_write_bytes(path, buf.getvalue())


# --- shared drawing helpers --------------------------------------------------------------------
def shade_spans(ax, x, mask, *, color=style.UNSTABLE, alpha=style.SPAN_ALPHA, label=None, **kw):
    """Shade the spans where ``mask`` holds (``label`` on the first, for the legend)."""
    for a, b in runs(mask):
        ax.axvspan(x[a], x[min(b + 1, len(x) - 1)], color=color, alpha=alpha, lw=0,
                   label=label, **kw)
        label = None


def activation_axes(ax, ylabel: str = "activation (1)") -> None:
    """Limit ``ax`` to the activations' range [0, 1] (a little margin), 1 dotted."""
    ax.set_ylim(*ACTIVATION_LIMITS)
    ax.axhline(1.0, color="k", lw=0.5, ls=":")
    ax.set_ylabel(ylabel)


def plot_activation(ax, t, E, *, label: str, **kw):
    """Plot the activation ``E`` over ``t`` on an activation axis: where it exceeds 1 the line
    stops, triangles on the top edge mark those samples and ``label`` gains the maximum."""
    E = np.asarray(E, dtype=float)
    over = E > 1.0
    if over.any():
        label = f"{label}, ▲ > 1 (max {np.nanmax(E):.3g})"
    line, = ax.plot(t, np.where(over, np.nan, E), label=label, **kw)
    if over.any():
        ax.plot(np.asarray(t)[over], np.ones(over.sum()), "^", ms=3, color=line.get_color(),
                transform=ax.get_xaxis_transform(), clip_on=False)
    return line


def plot_eigenvalues(ax, t, res) -> None:
    """Re of both eigenvalues over ``t`` on a symlog axis, unstable spans (Eq. 13 violated)
    shaded, stable but infeasible ones grey."""
    ax.plot(t, res.eig[:, 0].real, color=style.CYCLE[0], label=r"Re $\lambda_1$")
    ax.plot(t, res.eig[:, 1].real, color=style.CYCLE[2], ls="--", label=r"Re $\lambda_2$")
    ax.axhline(0.0, color="k", lw=0.6)
    shade_spans(ax, t, ~res.stable, label="unstable")
    shade_spans(ax, t, res.stable & ~res.feasible, color=style.INFEASIBLE,
                label="stable, activation outside [0, 1]")
    ax.set_yscale("symlog", linthresh=EIGENVALUE_LINTHRESH)
    ax.set_ylabel(r"Re $\lambda$ (1/s)")


def _time(res):
    return (res.t, "t (s)") if res.t is not None else (np.arange(len(res)), "sample (1)")


# --- one analysis --------------------------------------------------------------------------------
@styled
def trajectory_figure(res, title: str | None = None):
    """X, V, FG; Ge, Gf vs X; Ee, Ef on [0, 1]; Re(lambda) over the cycle (unstable spans
    shaded)."""
    t, tlabel = _time(res)
    fig, axes = subplots(2, 2, figsize=(style.DOUBLE, 5.4))
    ax = axes[0, 0]
    ax.plot(t, res.X, label="X")
    ax.plot(t, res.V, label="V")
    ax.set_xlabel(tlabel)
    ax.set_ylabel("X (m), V (m/s)")
    ax2 = ax.twinx()
    ax2.plot(t, res.FG, color=style.CYCLE[3], label="FG (right axis)")
    ax2.set_ylabel("FG (N)")
    ax.set_title("trajectory (V > 0: extending)")

    ax = axes[0, 1]
    order = np.argsort(res.X)
    ax.plot(res.X[order], res.Ge[order], color=style.EXTENSOR, label="$G_e$ (Eq. 3)")
    ax.plot(res.X[order], res.Gf[order], color=style.FLEXOR, ls="-.", label="$G_f$ (Eq. 4)")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("geometric function (1)")
    ax.set_title("geometric functions")

    ax = axes[1, 0]
    activation_axes(ax)
    plot_activation(ax, t, res.Ee, color=style.EXTENSOR, label="$E_e$")
    plot_activation(ax, t, res.Ef, color=style.FLEXOR, label="$E_f$")
    shade_spans(ax, t, ~res.feasible, color=style.INFEASIBLE, label="infeasible")
    ax.set_xlabel(tlabel)
    ax.set_title("activations, " + ("prescribed" if res.prescribed else "minimal (Eq. 15-16)"))

    ax = axes[1, 1]
    plot_eigenvalues(ax, t, res)
    ax.set_xlabel(tlabel)
    ax.set_title("eigenvalues (Eq. 12)")
    style.figure_legend(fig, ncols=5)
    m = res.model
    fig.suptitle(title or f"knee={m.knee}, flexor={m.flexor}, m = {m.params['m']:g} kg, "
                 f"stiffness margin {m.params['stiffness_margin']:g} N/m")
    return fig


@styled
def region_figure(res, region: ActivationRegion | None = None, title: str | None = None):
    """The admissible Ef interval over the cycle with the minimal solution."""
    region = region or activation_region(res)
    t, tlabel = _time(res)
    fig, ax = subplots(figsize=(style.DOUBLE, 2.8))
    draw_region(ax, t, res, region)
    ax.set_xlabel(tlabel)
    style.figure_legend(fig, loc="outside right upper", ncols=1)
    m = res.model
    ax.set_title(title or f"Stabilising activations: knee={m.knee}, flexor={m.flexor}, "
                 f"margin {m.params['stiffness_margin']:g} N/m")
    return fig


def draw_region(ax, t, res, region) -> None:
    """The stabilising Ef interval (green), where none exists (grey), the minimal solution."""
    activation_axes(ax, "flexor activation $E_f$ (1)")
    ax.fill_between(t, region.Ef_low, region.Ef_high, where=region.exists, color=style.STABLE,
                    alpha=0.35, step="mid", lw=0, label="stabilising $E_f$ ($E_e$ from Eq. 1)")
    shade_spans(ax, t, ~region.exists, color=style.INFEASIBLE, label="no stabilising activation")
    ax.plot(t, np.where(res.feasible, res.Ef, np.nan), "k-", lw=1, label="minimal solution")


# --- the model: Figs. 1 and 2 ---------------------------------------------------------------------
def _xy(k, name):
    return np.c_[k[f"{name}_x"], k[f"{name}_y"]]


def knee_points(model, X) -> dict[str, np.ndarray]:
    """The points of the leg at leg extensions ``X`` in the femur frame (x anterior, y
    proximal, knee at the origin): name -> array (len(X), 2), SI.

    From the kinematics kernel: ``ankle``, ``patella``, ``tuberosity``, ``icr``; for the
    four-bar also ``acl_tibia``, ``pcl_tibia``. From the parameters: ``hip`` (0, lo),
    ``extensor_origin``, ``flexor_origin``, ``flexor_insertion`` (tibia-fixed: carried by the
    tibia's pose), ``tibia_origin``; for the four-bar ``acl_femur``, ``pcl_femur`` and
    ``trochlea`` (the centre of the patella's circle)."""
    X = np.atleast_1d(np.asarray(X, dtype=float))
    k = model.kinematics(X)
    p = model.params
    n = X.size
    pts = {"hip": np.tile([0.0, p["lo"]], (n, 1)), "ankle": _xy(k, "ankle"),
           "patella": _xy(k, "patella"), "tuberosity": _xy(k, "tuberosity"), "icr": _xy(k, "icr")}
    if model.knee == "hinge":   # origins and insertions on the segment axes (Sust et al. 1997)
        shank = pts["ankle"] / p["lu"]
        pts.update(extensor_origin=np.tile([0.0, p["ko"]], (n, 1)),
                   flexor_origin=np.tile([0.0, p["kof"]], (n, 1)),
                   flexor_insertion=p["kuf"] * shank, tibia_origin=np.zeros((n, 2)))
        return pts
    # four-bar: the tibia's pose from its two ligament attachments (tibia frame -> femur frame)
    at, pt = (np.array([p[f"{c}_tibia_x"], p[f"{c}_tibia_y"]]) for c in ("acl", "pcl"))
    pts["acl_tibia"], pts["pcl_tibia"] = _xy(k, "acl_tibia_pos"), _xy(k, "pcl_tibia_pos")
    d = pts["pcl_tibia"] - pts["acl_tibia"]
    turn = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(*(pt - at)[::-1])
    c, s = np.cos(turn)[:, None], np.sin(turn)[:, None]

    def to_femur(q):
        q = np.asarray(q) - at
        return pts["acl_tibia"] + np.c_[c[:, 0] * q[0] - s[:, 0] * q[1],
                                        s[:, 0] * q[0] + c[:, 0] * q[1]]

    def fixed(name):
        return np.tile([p[f"{name}_x"], p[f"{name}_y"]], (n, 1))

    pts.update(extensor_origin=fixed("quadriceps_origin"), flexor_origin=fixed("flexor_origin"),
               flexor_insertion=to_femur([p["flexor_insertion_x"], p["flexor_insertion_y"]]),
               tibia_origin=to_femur([0.0, 0.0]), acl_femur=fixed("acl_femur"),
               pcl_femur=fixed("pcl_femur"), trochlea=fixed("trochlea"))
    return pts


def _grid(model, n: int = 400, end: float = 0.01) -> np.ndarray:
    """X over the valid range, ``end`` of its width short of the straight knee (Ge -> inf)."""
    lo, hi = model.valid_range
    return np.linspace(lo + 1e-3 * (hi - lo), hi - end * (hi - lo), n)


def extension_at_flexion(model, degrees) -> np.ndarray:
    """Leg extension X (m) at knee flexions ``degrees`` (interpolated on a dense grid; clipped
    to the valid range)."""
    X = _grid(model, 2000, end=1e-4)
    flex = np.degrees(model.kinematics(X)["flexion"])      # decreasing in X
    return np.interp(np.asarray(degrees, dtype=float), flex[::-1], X[::-1])


#: Figs. 1-2 draw Ge and Gf up to this flexion (deg): the hinge's range goes on to the folded knee
MAX_FLEXION_DRAWN = 120.0


def _plot_geometric_functions(ax, model, mark=None) -> None:
    X = _grid(model)
    X = X[X >= extension_at_flexion(model, MAX_FLEXION_DRAWN)]
    r = model.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))
    ax.plot(X, r.Ge, color=style.EXTENSOR, label="$G_e$ (extensor)")
    ax.plot(X, r.Gf, color=style.FLEXOR, ls="-.", label="$G_f$ (monoarticular flexor)")
    for x in np.atleast_1d(mark if mark is not None else []):
        ax.axvline(x, color="0.6", lw=0.6, ls=":")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("leg extension X (m)")
    ax.set_ylabel("geometric function (1)")


def _segment(ax, a, b, **kw):
    return ax.plot([a[0], b[0]], [a[1], b[1]], **kw)[0]


def _draw_muscles(ax, q, *, labels: bool, **kw) -> None:
    """Extensor (origin - patella - tuberosity) and flexor paths of one pose ``q``."""
    _segment(ax, q["extensor_origin"], q["patella"], color=style.EXTENSOR,
             label="extensor (quadriceps)" if labels else None, **kw)
    _segment(ax, q["patella"], q["tuberosity"], color=style.EXTENSOR, ls=(0, (4, 1.5)),
             label="patellar tendon" if labels else None, **kw)
    _segment(ax, q["flexor_origin"], q["flexor_insertion"], color=style.FLEXOR,
             label="flexor" if labels else None, **kw)
    ax.plot(*q["patella"], "o", color=style.EXTENSOR, ms=4, mfc="white",
            label="patella" if labels else None)


def _draw_leg(ax, model, X: float) -> None:
    """The whole leg at X, turned so that the hip stands above the ankle (as in the bend)."""
    pts = {name: v[0] for name, v in knee_points(model, [X]).items()}
    up = pts["hip"] - pts["ankle"]
    turn = np.pi / 2 - np.arctan2(up[1], up[0])
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    q = {name: rot @ (v - pts["ankle"]) for name, v in pts.items()}
    _segment(ax, q["hip"], [0.0, 0.0], color="0.75", lw=0.8, ls="--")
    _segment(ax, q["hip"], rot @ -pts["ankle"], color="k", lw=2.2, solid_capstyle="round")
    _segment(ax, q["tibia_origin"], q["ankle"], color="k", lw=2.2, solid_capstyle="round")
    _draw_muscles(ax, q, labels=True, lw=1.2)
    ax.plot(*q["icr"], "x", color="k", ms=5, mew=1.2,
            label="knee centre" if model.knee == "hinge" else "ICR")
    for name, dy in (("hip", 4), ("ankle", -4)):
        ax.annotate(name, q[name], xytext=(4, dy), textcoords="offset points", va="center",
                    fontsize=style.SMALL)
    ax.annotate("X", 0.5 * q["hip"], xytext=(-3, 0), textcoords="offset points", va="center",
                ha="right", fontsize=style.SMALL, color="0.4")
    right = max(v[0] for v in q.values())
    ax.set_xlim(-0.12, right + 0.06)
    ax.set_ylim(-0.06, q["hip"][1] + 0.06)
    ax.set_aspect("equal")
    ax.set_xlabel("horizontal (m)")
    ax.set_ylabel("vertical (m)")


def _draw_knee(ax, model, X) -> None:
    """The knee in the femur frame (mm) at several extensions X (darker: more flexed), with the
    paths of the patella and (four-bar) of the ICR over the valid range."""
    pts = {name: 1000 * v for name, v in knee_points(model, X).items()}
    flex = np.degrees(model.kinematics(X)["flexion"])
    trace = {name: 1000 * v for name, v in knee_points(model, _grid(model, 200, 1e-4)).items()}
    ax.plot(*trace["patella"].T, color="0.8", lw=0.8, label="patella path")
    _segment(ax, [0.0, 0.0], trace["hip"][0], color="k", lw=0.8, ls=(0, (1, 1.5)))  # femur axis
    if model.knee == "mcr":
        ax.plot(*trace["icr"].T, color=style.OKABE_ITO["reddish purple"], lw=1.6, zorder=3,
                label="ICR path")
        _segment(ax, pts["acl_femur"][0], pts["pcl_femur"][0], color="k", lw=2.4)
    for i, grey in enumerate(np.linspace(0.65, 0.0, len(X))):
        q = {name: v[i] for name, v in pts.items()}
        colour = str(grey)
        _segment(ax, q["tibia_origin"], q["ankle"], color=colour, lw=0.8, ls=(0, (1, 1.5)),
                 label=f"{flex[i]:.0f}° flexion")
        if model.knee == "mcr":
            _segment(ax, q["acl_femur"], q["acl_tibia"], color=colour, lw=1.3,
                     label="ACL" if i == 0 else None)
            _segment(ax, q["pcl_femur"], q["pcl_tibia"], color=colour, lw=1.3, ls="--",
                     label="PCL" if i == 0 else None)
            _segment(ax, q["acl_tibia"], q["pcl_tibia"], color=colour, lw=2.4)
        _draw_muscles(ax, q, labels=i == 0, lw=0.9)
        ax.plot(*q["icr"], "x", color=colour, ms=5, mew=1.2, zorder=4,
                label=("knee centre" if model.knee == "hinge" else "ICR") if i == 0 else None)
    near = np.concatenate([pts[n] for n in ("patella", "tuberosity", "flexor_insertion",
                                            "icr", "tibia_origin")] + [[[0.0, 0.0]]])
    lo, hi = near.min(axis=0) - 15, near.max(axis=0) + 15
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x, anterior (mm)")
    ax.set_ylabel("y, proximal (mm)")


@styled
def knee_figure(model, flexion_degrees=None, leg_flexion: float = 60.0):
    """The knee model of ``model`` (paper Fig. 1 for the hinge, Fig. 2 for the four-bar):
    (a) the leg at ``leg_flexion`` degrees with extensor, patella and flexor, (b) the knee in
    the femur frame at ``flexion_degrees`` (default 10, 50, 90), with the cruciate ligaments
    and the path of the ICR for the four-bar, (c) Ge and Gf against X."""
    fig = Figure(figsize=(style.DOUBLE, 3.3), layout="constrained")
    axes = fig.subplots(1, 3, width_ratios=(0.8, 1.2, 1.1))
    lo, hi = model.valid_range
    _draw_leg(axes[0], model, float(extension_at_flexion(model, leg_flexion)))
    axes[0].set_title(f"(a) leg at {leg_flexion:g}° flexion")
    X = extension_at_flexion(model, flexion_degrees or (10.0, 50.0, 90.0))
    _draw_knee(axes[1], model, X)
    axes[1].set_title("(b) knee, femur fixed")
    _plot_geometric_functions(axes[2], model, mark=X)
    axes[2].set_title("(c) geometric functions")
    style.figure_legend(fig, ncols=4)
    p = model.params
    fig.suptitle({"hinge": "Hinge knee with patella (Sust et al. 1997)",
                  "mcr": "Moving centre of rotation: Menschik four-bar with patella"}[model.knee]
                 + f"; lo = {p['lo']:g} m, lu = {p['lu']:g} m")
    return fig


def hinge_knee_figure(model=None, **kwargs):
    """Paper Fig. 1: the hinge knee with patella, extensor and flexor paths, Ge and Gf
    (``knee_figure`` of a hinge model, default ``Model("hinge")``)."""
    return knee_figure(model or Model("hinge"), **kwargs)


def fourbar_figure(model=None, **kwargs):
    """Paper Fig. 2: the Menschik four-bar with the cruciate ligaments, patella, muscles and
    the path of the ICR, Ge and Gf (``knee_figure`` of an MCR model, default
    ``Model("mcr")``)."""
    return knee_figure(model or Model("mcr"), **kwargs)


@styled
def geometric_functions_figure(models):
    """Ge and Gf against X for each knee (the right panels of paper Figs. 1-2)."""
    fig, axes = subplots(1, len(models), figsize=(style.DOUBLE, 2.8), sharey=True,
                         squeeze=False)
    for ax, model in zip(axes[0], models):
        _plot_geometric_functions(ax, model)
        ax.set_title({"hinge": "hinge joint with patella", "mcr": "moving centre of rotation"}
                     [model.knee] + f" (lo = {model.params['lo']:g} m, "
                     f"lu = {model.params['lu']:g} m)")
    style.figure_legend(fig, axes[0][:1])
    return fig
