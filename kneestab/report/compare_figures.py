"""Figures of the four-variant comparison (``kneestab.studies.compare``): eigenvalues over the
cycle (cf. the paper's Fig. 6), activations, activation regions, Floquet multipliers,
perturbation responses and the sensitivity to the uncertain parameters."""
from __future__ import annotations

import numpy as np

from kneestab.core import activation_region
from kneestab.report.figures import shade_spans, subplots


def eigenvalue_figure(comparison):
    """Re and Im of both eigenvalues over the cycle for the four variants (paper Fig. 6)."""
    n = len(comparison.variants)
    fig, axes = subplots(n, 1, figsize=(9, 2.3 * n), sharex=True)
    for ax, v in zip(np.atleast_1d(axes), comparison.variants):
        r = v.result
        ax.plot(r.t, r.eig[:, 0].real, label=r"Re $\lambda_1$")
        ax.plot(r.t, r.eig[:, 1].real, label=r"Re $\lambda_2$", alpha=0.7)
        ax.plot(r.t, np.abs(r.eig[:, 0].imag), "k--", lw=0.8, label=r"|Im $\lambda$|")
        ax.axhline(0, color="k", lw=0.6)
        shade_spans(ax, r.t, ~v.ok, color="tab:red", alpha=0.12, lw=0)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylabel(r"$\lambda$ (1/s)")
        ax.set_title(f"{v.label}: stable and feasible {v.ok.mean():.0%} of the cycle "
                     "(red: not)", fontsize=10)
    np.atleast_1d(axes)[0].legend(loc="upper right", fontsize=8, ncol=3)
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    p = comparison.variants[0].model.params
    fig.suptitle("Eigenvalues of the linearised knee bend, minimal activations (cf. paper Fig. 6); "
                 f"m = {p['m']:g} kg, stiffness margin {p['stiffness_margin']:g} N/m, "
                 "other parameters default")
    return fig


def _variant_panels(n: int):
    """(Figure, axes 2-D) with a panel per variant: 2 x 2 for the paper's four, else a row."""
    rows, cols = (2, 2) if n == 4 else (1, n)
    return subplots(rows, cols, figsize=(5.5 * cols, 3.25 * rows + 0.5 * (rows == 1)),
                    sharex=True, sharey=True, squeeze=False)


def activation_figure(comparison):
    """Minimal activations Ee, Ef of each variant over the cycle."""
    fig, axes = _variant_panels(len(comparison.variants))
    for ax, v in zip(axes.ravel(), comparison.variants):
        r = v.result
        ax.plot(r.t, r.Ee, label="$E_e$")
        ax.plot(r.t, r.Ef, label="$E_f$")
        ax.axhline(1, color="k", lw=0.6, ls=":")
        shade_spans(ax, r.t, ~r.feasible, color="tab:red", alpha=0.12, lw=0)
        ax.set_title(v.label)
        ax.set_ylabel("activation (1)")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=8)
    fig.suptitle("Minimal stabilising activations (Eq. 15-16); red: infeasible")
    return fig


def uncertain_sweeps_figure(comparison):
    """Fraction of the cycle stable and feasible against each uncertain parameter (one panel
    per parameter kind, one line per variant)."""
    kinds = {"flexion_opt_e": "extensor optimum flexion", "flexion_opt_f": "flexor optimum flexion",
             "plateau_extensor": "extensor plateau width / default"}
    fig, axes = subplots(1, len(kinds) + 1, figsize=(4.2 * (len(kinds) + 1), 3.8), sharey=True)
    for v in comparison.variants:
        for ax, (name, label) in zip(axes, kinds.items()):
            r = v.sweeps[name]
            x = r.axes[0]
            if r.units.get(r.names[0]) == "rad":
                x, label = np.degrees(x), label + " (deg)"
            ax.plot(x, r.fraction_stable_and_feasible, marker="o", ms=3, label=v.label)
            ax.set_xlabel(label)
        flex = [n for n in v.sweeps if n.startswith(("kuf", "flexor_insertion_y"))]
        if flex:
            r = v.sweeps[flex[0]]
            axes[-1].plot(r.axes[0] / r.model.params[flex[0]], r.fraction_stable_and_feasible,
                          marker="o", ms=3, label=f"{v.label} ({flex[0]})")
    axes[-1].set_xlabel("flexor insertion / default (1)")
    axes[0].set_ylabel("fraction of the cycle stable and feasible")
    for ax in axes:
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].legend(fontsize=7)
    fig.suptitle("Sensitivity to the assumed parameters (default knee bend, minimal activations)")
    return fig


def multiplier_figure(studies: dict):
    """Floquet multipliers of each variant's cycle in the complex plane, with the unit
    circle (inside: the cycle is asymptotically stable). ``studies``: label -> CycleStudy."""
    fig, ax = subplots(figsize=(6.5, 5.5))
    phi = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(phi), np.sin(phi), "k-", lw=0.8, label="unit circle")
    radii = [1.0]
    for (label, s), marker in zip(studies.items(), "osD^v<>"):
        if s.floquet is not None:
            mu = s.floquet.multipliers
            radii.append(float(np.abs(mu).max()))
            line, = ax.plot(mu.real, mu.imag, marker, ms=8, mfc="none", mew=1.5,
                            label=f"{label}, minimal course: ρ = "
                                  f"{s.floquet.spectral_radius:.3g}")
        best = getattr(s, "floquet_optimum", None)
        if best is not None:  # filled: the Floquet-optimal course's cycle
            mu = best.floquet.multipliers
            ax.plot(mu.real, mu.imag, marker, ms=7, mew=1.5,
                    color=line.get_color() if s.floquet is not None else None,
                    label=f"{label}, Floquet optimum: ρ = {best.floquet.spectral_radius:.3g}")
    lim = 1.15 * max(radii)
    if lim > 3:  # large multipliers: a symmetric log scale keeps the unit circle visible
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.set_xlabel("Re μ")
    ax.set_ylabel("Im μ")
    ax.set_title("Floquet multipliers of the cycle")
    ax.legend(fontsize=8, loc="lower left")
    return fig


def perturbation_figure(studies: dict):
    """Deviation from the unperturbed cycle over time after each perturbation, per variant
    (log scale; a line that ends early left the knee's range)."""
    n = len(studies)
    rows = [("minimal course", "responses")]
    if any(s.optimal_responses for s in studies.values()):
        rows.append(("Floquet optimum", "optimal_responses"))
    fig, axes = subplots(len(rows), n, figsize=(3.6 * n, 3.4 * len(rows)), sharey=True,
                         squeeze=False)
    for row, (what, attr) in zip(axes, rows):
        for ax, (label, s) in zip(row, studies.items()):
            if not getattr(s, attr):
                ax.text(0.5, 0.5, "no verified Floquet optimum" if attr == "optimal_responses"
                        else "no simulation", ha="center", va="center", transform=ax.transAxes)
            for r in getattr(s, attr):
                d = np.where(r.deviation > 0, r.deviation, np.nan)  # an impulse starts at 0
                line, = ax.semilogy(r.t, d, lw=1, label=str(r.perturbation))
                if r.failure is not None:
                    ax.plot(r.t[-1], d[-1], "x", color=line.get_color(), ms=8)
            ax.set_title(f"{label}: {what}", fontsize=9)
            ax.set_xlabel("time after the perturbation (s)")
            ax.grid(True, which="major", lw=0.3)
        row[0].set_ylabel("deviation √(ΔX² + (ΔV/ω)²) (m)")
    axes[0, -1].legend(fontsize=7, loc="lower right")
    fig.suptitle("Perturbed cycles: decaying lines return; × = left the knee's range")
    return fig


def regions_figure(comparison):
    """The region of stabilising flexor activations over the cycle, one panel per variant."""
    fig, axes = _variant_panels(len(comparison.variants))
    for ax, v in zip(axes.ravel(), comparison.variants):
        res = v.result
        region = activation_region(res)
        ax.fill_between(res.t, region.Ef_low, region.Ef_high, where=region.exists,
                        color="tab:green", alpha=0.35, step="mid", label="stabilising Ef")
        ax.plot(res.t, np.where(res.feasible, res.Ef, np.nan), "k-", lw=1,
                label="minimal solution")
        ax.set_title(f"{v.label}: region exists over {region.exists.mean():.0%}")
        ax.set_ylim(-0.02, 1.02)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("flexor activation Ef (1)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Activation region: Ef (with Ee from Eq. 1) that reproduces FG, keeps both "
                 "activations in [0, 1] and satisfies Eq. 14 with the stiffness margin")
    return fig
