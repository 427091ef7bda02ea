"""Figures of the four-variant comparison (``kneestab.studies.compare``): eigenvalues over the
cycle (the paper's Fig. 6), activations, activation regions, Floquet multipliers,
perturbation responses and the sensitivity to the uncertain parameters.

The variants are compared panel by panel, so the panels share their axes: Fig. 6 puts the four
variants on one symmetric-log scale of Re lambda (a scale per panel would make a -3000 1/s
eigenvalue look like a -20 one), activations share [0, 1]. The Floquet multipliers are drawn
on linear, equal-aspect axes around the unit circle; multipliers too large for that view are
drawn on its edge, in their direction, with their modulus written beside them.
"""
from __future__ import annotations

import numpy as np

from kneestab.core import activation_region
from kneestab.report import style
from kneestab.report.figures import (
    activation_axes,
    draw_region,
    plot_activation,
    plot_eigenvalues,
    shade_spans,
    subplots,
)
from kneestab.report.style import styled

#: multipliers up to this modulus are drawn where they are; larger ones on the view's edge
MULTIPLIER_VIEW = 3.0


@styled
def eigenvalue_figure(comparison):
    """Re of both eigenvalues over the cycle for the variants on one shared scale, unstable
    spans shaded (paper Fig. 6)."""
    n = len(comparison.variants)
    fig, axes = subplots(n, 1, figsize=(style.DOUBLE, 1.25 * n + 0.9), sharex=True,
                         sharey=True, squeeze=False)
    for ax, v in zip(axes[:, 0], comparison.variants):
        plot_eigenvalues(ax, v.result.t, v.result)
        ax.set_title(f"{v.label}: stable and feasible {v.ok.mean():.0%} of the cycle",
                     loc="left")
    axes[-1, 0].set_xlabel("t (s)")
    style.figure_legend(fig)
    p = comparison.variants[0].model.params
    fig.suptitle("Eigenvalues with the minimal activations (cf. paper Fig. 6); "
                 f"m = {p['m']:g} kg, stiffness margin {p['stiffness_margin']:g} N/m")
    return fig


def _variant_panels(n: int):
    """(Figure, axes 2-D) with a panel per variant: 2 x 2 for the paper's four, else a row."""
    rows, cols = (2, 2) if n == 4 else (1, n)
    fig, axes = subplots(rows, cols, figsize=(style.DOUBLE, 2.1 * rows + 1.0), sharex=True,
                         sharey=True, squeeze=False)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    return fig, axes


@styled
def activation_figure(comparison):
    """Minimal activations Ee, Ef of each variant over the cycle on [0, 1] (values beyond 1
    marked on the top edge, infeasible spans grey)."""
    fig, axes = _variant_panels(len(comparison.variants))
    for ax, v in zip(axes.ravel(), comparison.variants):
        r = v.result
        activation_axes(ax)
        plot_activation(ax, r.t, r.Ee, color=style.EXTENSOR, label="$E_e$")
        plot_activation(ax, r.t, r.Ef, color=style.FLEXOR, label="$E_f$")
        shade_spans(ax, r.t, ~r.feasible, color=style.INFEASIBLE, label="infeasible")
        # a legend per panel (the maxima differ), above the panel: it covers no data
        ax.legend(title=v.label, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=2,
                  borderaxespad=0.2)
    fig.suptitle("Minimal stabilising activations (Eq. 15-16)")
    return fig


@styled
def uncertain_sweeps_figure(comparison):
    """Fraction of the cycle stable and feasible against each uncertain parameter (one panel
    per parameter kind, one line per variant; the last panel: the flexor insertion, ``kuf``
    for the hinge, ``flexor_insertion_y`` for the four-bar, relative to its default)."""
    kinds = {"flexion_opt_e": "extensor optimum flexion", "flexion_opt_f": "flexor optimum flexion",
             "plateau_extensor": "extensor plateau width / default"}
    fig, axes = subplots(1, len(kinds) + 1, figsize=(style.DOUBLE, 2.6), sharey=True)
    for v in comparison.variants:
        for ax, (name, label) in zip(axes, kinds.items()):
            r = v.sweeps[name]
            x, unit = r.axes[0], r.units.get(r.names[0]) or "1"
            if unit == "rad":
                x, unit = np.degrees(x), "deg"
            ax.plot(x, r.fraction_stable_and_feasible, marker="o", ms=2.5, label=v.label)
            ax.set_xlabel(f"{label} ({unit})")
        flex = [n for n in v.sweeps if n.startswith(("kuf", "flexor_insertion_y"))]
        if flex:
            r = v.sweeps[flex[0]]
            axes[-1].plot(r.axes[0] / r.model.params[flex[0]], r.fraction_stable_and_feasible,
                          marker="o", ms=2.5, label=v.label)
    axes[-1].set_xlabel("flexor insertion / default (1)")
    axes[0].set_ylabel("stable and feasible (1)")
    for ax in axes:
        ax.set_ylim(-0.02, 1.02)
        ax.grid(True)
    style.figure_legend(fig)
    fig.suptitle("Sensitivity to the assumed parameters (default knee bend, minimal "
                 "activations)")
    return fig


def _edge_point(mu: complex, r: float) -> tuple[float, float]:
    """Where the ray from 0 to ``mu`` leaves the square view [-r, r]^2."""
    d = np.array([mu.real, mu.imag]) / abs(mu)
    return tuple(d * r / np.abs(d).max())


@styled
def multiplier_figure(studies: dict):
    """Floquet multipliers of each variant's cycle in the complex plane with the unit circle
    (inside: the cycle is asymptotically stable), on linear, equal-aspect axes.
    ``studies``: label -> CycleStudy. Multipliers beyond ``MULTIPLIER_VIEW`` sit on the edge
    of the view, in their direction, with their modulus written beside them."""
    sets = []        # (label, multipliers, marker, colour, filled): a colour per variant
    for (label, s), marker, colour in zip(studies.items(), "osD^v<>", style.CYCLE):
        if s.floquet is not None:
            sets.append((f"{label}, minimal course: ρ = {s.floquet.spectral_radius:.3g}",
                         np.asarray(s.floquet.multipliers), marker, colour, False))
        best = getattr(s, "floquet_optimum", None)
        if best is not None:  # filled: the Floquet-optimal course's cycle
            sets.append((f"{label}, Floquet optimum: ρ = {best.floquet.spectral_radius:.3g}",
                         np.asarray(best.floquet.multipliers), marker, colour, True))
    inside = [abs(z) for _, mu, *_ in sets for z in mu if abs(z) <= MULTIPLIER_VIEW]
    lim = 1.15 * max([1.0, *inside])
    fig, ax = subplots(figsize=(style.SINGLE, style.SINGLE + 0.25 * len(sets) + 0.6))
    phi = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(phi), np.sin(phi), "k-", lw=0.8, label="unit circle")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    for label, mu, marker, colour, filled in sets:
        near = np.abs(mu) <= MULTIPLIER_VIEW
        kw = {"color": colour, "mfc": colour if filled else "none", "mew": 1.2, "ms": 6,
              "ls": "none"}
        ax.plot(mu.real[near], mu.imag[near], marker, label=label, **kw)
        for z in mu[~near]:          # on the edge, pointing outwards, |mu| written inside
            x, y = _edge_point(z, lim)
            ax.plot(x, y, marker, clip_on=False, **kw)
            ax.annotate(f"|μ| = {abs(z):.3g}", (x, y), xytext=(-np.sign(x) * 6 or 6,
                                                              -np.sign(y) * 8 or 8),
                        textcoords="offset points", color=colour, fontsize=style.SMALL,
                        ha="right" if x > 0 else "left", va="center")
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("Re μ (1)")
    ax.set_ylabel("Im μ (1)")
    ax.set_title("Floquet multipliers of the cycle")
    style.figure_legend(fig, ncols=1)
    return fig


@styled
def perturbation_figure(studies: dict):
    """Deviation from the unperturbed cycle over time after each perturbation, per variant
    (log scale; a line that ends early, with a cross, left the knee's range)."""
    n = len(studies)
    rows = [("minimal course", "responses")]
    if any(s.optimal_responses for s in studies.values()):
        rows.append(("Floquet optimum", "optimal_responses"))
    fig, axes = subplots(len(rows), n, figsize=(style.DOUBLE, 2.2 * len(rows) + 0.9),
                         sharey=True, squeeze=False)
    for row, (what, attr) in zip(axes, rows):
        for ax, (label, s) in zip(row, studies.items()):
            if not getattr(s, attr):
                ax.text(0.5, 0.5, "no verified\nFloquet optimum" if attr == "optimal_responses"
                        else "no simulation", ha="center", va="center", transform=ax.transAxes)
            for i, r in enumerate(getattr(s, attr)):
                d = np.where(r.deviation > 0, r.deviation, np.nan)  # an impulse starts at 0
                ax.semilogy(r.t, d, color=style.CYCLE[i], label=str(r.perturbation))
                if r.failure is not None:
                    ax.plot(r.t[-1], d[-1], "x", color=style.CYCLE[i], ms=6,
                            label="left the knee's range")
            ax.set_title(f"{label}: {what}")
            ax.set_xlabel("time after the perturbation (s)")
            ax.grid(True, which="major")
        row[0].set_ylabel("deviation √(ΔX² + (ΔV/ω)²) (m)")
    style.figure_legend(fig, ncols=2)
    fig.suptitle("Perturbed cycles: decaying lines return to the cycle")
    return fig


@styled
def regions_figure(comparison):
    """The region of stabilising flexor activations over the cycle, one panel per variant."""
    fig, axes = _variant_panels(len(comparison.variants))
    for ax, v in zip(axes.ravel(), comparison.variants):
        region = activation_region(v.result)
        draw_region(ax, v.result.t, v.result, region)
        ax.set_title(f"{v.label}: region exists over {region.exists.mean():.0%}")
    style.figure_legend(fig, ncols=3)
    fig.suptitle("Flexor activations that reproduce FG with Ee from Eq. 1, keep both in [0, 1] "
                 "and satisfy Eq. 14")
    return fig
