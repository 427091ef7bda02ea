"""Figures of a parameter sweep (``kneestab.studies.sweeps.SweepResult``): a heat map of a 2-D
grid, a line plot of a 1-D sweep.

Both are one journal column and a half wide (the heat map needs room for its colour bar), in
the common style (:mod:`kneestab.report.style`): the fractions on [0, 1], the perceptually
uniform viridis map, legends below the axes; max Re lambda shares the symmetric-log scale of
the eigenvalue figures.
"""
from __future__ import annotations

import numpy as np
from matplotlib import colormaps

from kneestab.errors import InputError
from kneestab.report import style
from kneestab.report.figures import EIGENVALUE_LINTHRESH, subplots
from kneestab.report.style import styled

#: figure width (in): one column and a half
WIDTH = 1.5 * style.SINGLE


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres x (midpoints; half a step beyond the ends)."""
    if x.size == 1:
        half = 0.5 * (abs(x[0]) or 1.0) * 0.1
        return np.array([x[0] - half, x[0] + half])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _axis_label(result, name: str) -> str:
    return f"{result.labels.get(name, name)} ({result.units.get(name) or '1'})"


@styled
def sweep_map_figure(result, title: str | None = None):
    """Figure of a sweep: heat map for a 2-D grid, line plot for a 1-D sweep.

    2-D: the fraction of the cycle stable and feasible over the two swept names (first name
    on the x axis), cells whose whole cycle is stable and feasible marked with a white dot, impossible sets grey with a cross. 1-D: the fractions stable, feasible and both
    against the swept value, whole-cycle stable spans shaded, max Re(lambda) on a second
    axis. Returns a ``matplotlib.figure.Figure`` (save it with ``kneestab.report.save_figure``).
    """
    model = result.model
    title = title or (f"sweep: knee={model.knee}, flexor={model.flexor}, "
                      f"{result.samples} samples")
    if result.is_grid and len(result.shape) == 2 and min(result.shape) > 1:
        return _map_2d(result, title)
    if result.is_grid and sum(n > 1 for n in result.shape) > 1:
        raise InputError(f"sweep_map_figure draws 1-D and 2-D sweeps; this grid has shape "
                         f"{result.shape}")
    return _line_1d(result, title)


def _map_2d(result, title: str):
    xa, ya = result.axes
    ix, iy = np.argsort(xa), np.argsort(ya)
    xs, ys = xa[ix], ya[iy]
    frac = result.fraction_stable_and_feasible[np.ix_(ix, iy)]
    whole = result.whole_cycle_stable_and_feasible[np.ix_(ix, iy)]
    bad = ~result.ok[np.ix_(ix, iy)]
    fig, ax = subplots(figsize=(WIDTH, 4.4))
    cmap = colormaps["viridis"].with_extremes(bad="0.75")
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(frac).T, cmap=cmap,
                         vmin=0.0, vmax=1.0, shading="flat")
    cbar = fig.colorbar(mesh, ax=ax)
    cbar.set_label("stable and feasible (fraction of the cycle, 1)")
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    if whole.any():
        ax.scatter(X[whole], Y[whole], s=22, facecolors="white", edgecolors="black",
                   linewidths=0.8, label="whole cycle stable and feasible")
    if bad.any():
        ax.scatter(X[bad], Y[bad], s=22, marker="x", color="0.35", linewidths=1.0,
                   label="impossible parameters")
    style.figure_legend(fig, ncols=1)
    ax.set_xlabel(_axis_label(result, result.names[0]))
    ax.set_ylabel(_axis_label(result, result.names[1]))
    ax.set_title(title)
    return fig


def _line_1d(result, title: str):
    if len(result.names) == 1 or result.is_grid:
        name = result.swept_name("a line plot")
        x = result.values[name].ravel()
        xlabel = _axis_label(result, name)
    else:  # a list over several names: by set index
        x = np.arange(result.size, dtype=float)
        name, xlabel = None, "parameter set (1)"
    order = np.argsort(x, kind="stable")
    x = x[order]
    fig, ax = subplots(figsize=(WIDTH, 3.4))
    for metric, label in (("fraction_stable", "stable"), ("fraction_feasible", "feasible"),
                          ("fraction_stable_and_feasible", "stable and feasible")):
        ax.plot(x, getattr(result, metric).ravel()[order], marker="o", ms=2.5, label=label)
    if name is not None:
        for i, (lo, hi) in enumerate(result.stable_ranges(name)):
            ax.axvspan(lo, hi, color=style.STABLE, alpha=style.SPAN_ALPHA, lw=0,
                       label=None if i else "whole cycle stable and feasible")
    bad = ~result.ok.ravel()[order]
    if bad.any():
        ax.plot(x[bad], np.zeros(bad.sum()), "x", color="0.35", label="impossible parameters")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction of the cycle (1)")
    ax2 = ax.twinx()
    ax2.plot(x, result.max_real_eigenvalue.ravel()[order], color="k", ls="--", lw=0.9,
             label=r"max Re $\lambda$ (right axis)")
    ax2.set_ylabel(r"max Re $\lambda$ (1/s)")
    ax2.set_yscale("symlog", linthresh=EIGENVALUE_LINTHRESH)
    style.figure_legend(fig, ncols=2)
    ax.set_title(title)
    return fig
