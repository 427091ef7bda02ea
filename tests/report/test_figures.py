"""Every report figure, checked for what can be checked without looking at it (issue 13 §1):
it is non-empty; every axis that shows tick labels has a label with a unit in parentheses or
brackets ("(1)" for a pure number); no text lies outside the figure; legends cover no axes;
activation axes stay on [0, 1] with a small margin. Plus: the sketches of Figs. 1-2 are the
kernels' geometry, and saving is reproducible in every format."""
from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

import kneestab
from kneestab.report import (
    activation_figure,
    consistency_figure,
    eigenvalue_figure,
    emg_figure,
    geometric_functions_figure,
    legpress_figure,
    multiplier_figure,
    perturbation_figure,
    region_figure,
    regions_figure,
    save_figure,
    style,
    sweep_map_figure,
    trajectory_figure,
    uncertain_sweeps_figure,
)
from kneestab.report.figures import (
    ACTIVATION_LIMITS,
    fourbar_figure,
    hinge_knee_figure,
    knee_points,
)
from kneestab.studies.compare import compare

UNIT = re.compile(r"\(.+\)|\[.+\]")
PX = 1.0   # tolerance (pixels) of the extent checks


@pytest.fixture(scope="module")
def comparison():
    return compare(samples=60, coactivation=(0.0,), sweeps=True, dynamics=False)


@pytest.fixture(scope="module")
def studies(comparison):
    """One real cycle study (MCR bi) and a stand-in with a huge multiplier and a failure."""
    from kneestab.studies import cycle
    v = comparison.variants[-1]
    real = cycle.study(v.model, v.result, perturbations=cycle.DEFAULT_PERTURBATIONS[:1],
                       cycles=2, optimum=False)
    response = real.responses[0]
    failed = SimpleNamespace(t=response.t[:10], deviation=response.deviation[:10] * 1e3,
                             failure="left the range", perturbation=response.perturbation)
    huge = SimpleNamespace(floquet=SimpleNamespace(multipliers=np.array([2.5e3, -0.4 + 0.2j]),
                                                   spectral_radius=2.5e3),
                           floquet_optimum=None, responses=[failed], optimal_responses=[])
    return {v.label: real, "stand-in": huge}


@pytest.fixture(scope="module")
def spiky():
    """MCR mono's minimal activations reach several hundred over the default bend."""
    t, X, V, FG = kneestab.knee_bend(120)
    return kneestab.Model("mcr", "mono").evaluate(X, V, FG, t=t)


@pytest.fixture(scope="module")
def analysis():
    from kneestab.data.emg import mvc_amplitude
    from kneestab.demo import synthetic
    from kneestab.studies.analysis import analyze
    model = kneestab.Model("mcr", "bi")
    trial = synthetic.knee_bend_trial(model, cycles=2, emg_delay=0.06)
    mvcs = {m: synthetic.mvc_recording(m) for m in trial.emg}
    amp = {m: mvc_amplitude(r.emg[m], r.rate, (0.7, 2.3)) for m, r in mvcs.items()}
    return analyze(trial, model, mvc=amp)


@pytest.fixture(scope="module")
def fit():
    from kneestab.legpress import fit_legpress, simulate_legpress
    truth = {"fiso_e": 18000.0, "vmax_e": 0.8, "pmax_e": 1825.0, "activation_rate": 7.0}
    trials = [simulate_legpress(truth, 25.0, math.pi / 4, 0.60, 1.0, 500.0, noise=(5.0, 2e-4),
                                seed=1),
              simulate_legpress(truth, 85.0, math.pi / 4, 0.65, 0.5, 500.0, kind="isometric",
                                noise=(5.0, 0.0), seed=3)]
    return fit_legpress(trials, start=truth)


FIGURES = {
    "hinge_knee (Fig. 1)": lambda c, s, r, a, f: hinge_knee_figure(),
    "fourbar (Fig. 2)": lambda c, s, r, a, f: fourbar_figure(),
    "eigenvalues (Fig. 6)": lambda c, s, r, a, f: eigenvalue_figure(c),
    "activations": lambda c, s, r, a, f: activation_figure(c),
    "activation_regions": lambda c, s, r, a, f: regions_figure(c),
    "geometric_functions": lambda c, s, r, a, f: geometric_functions_figure(
        [v.model for v in c.variants[::2]]),
    "sweeps_uncertain_parameters": lambda c, s, r, a, f: uncertain_sweeps_figure(c),
    "sweep_force_length": lambda c, s, r, a, f: sweep_map_figure(
        c.variants[0].sweeps["force_length_extensor"], "HJ mono: extensor force-length limbs"),
    "sweep_line": lambda c, s, r, a, f: sweep_map_figure(c.variants[0].sweeps["kuf"]),
    "floquet_multipliers": lambda c, s, r, a, f: multiplier_figure(s),
    "perturbations": lambda c, s, r, a, f: perturbation_figure(s),
    "trajectory": lambda c, s, r, a, f: trajectory_figure(r),
    "region": lambda c, s, r, a, f: region_figure(r),
    "analysis trajectory": lambda c, s, r, a, f: trajectory_figure(a.result, "trial: MCR bi"),
    "force_consistency": lambda c, s, r, a, f: consistency_figure(a.kinematics),
    "emg": lambda c, s, r, a, f: emg_figure(a.result, a.emg_percent, a.agreements),
    "fit": lambda c, s, r, a, f: legpress_figure(f),
}


def problems(fig) -> list[str]:
    """What is wrong with ``fig`` by the rules of this module (empty: nothing)."""
    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    box, out = fig.bbox, []
    if not fig.axes:
        return ["no axes"]
    sup = {"x": fig._supxlabel, "y": fig._supylabel}
    for i, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        if not (ax.lines or ax.collections or ax.patches or ax.images) and \
                not hasattr(ax, "_colorbar"):
            out.append(f"axes {i} is empty")
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            shown = axis.get_visible() and any(t.get_visible() and t.get_text()
                                               for t in axis.get_ticklabels())
            label = axis.get_label_text() or (sup[name].get_text() if sup[name] else "")
            if shown and not UNIT.search(label):
                out.append(f"axes {i} ({ax.get_title()!r}): {name} label {label!r} has no unit")
        if "activation" in ax.get_ylabel().lower():
            lo, hi = ax.get_ylim()
            if lo < -0.05 or hi > 1.1:
                out.append(f"axes {i}: activation axis on ({lo:.3g}, {hi:.3g})")
    # what is drawn: each axes with its titles, labels, tick labels and annotations, the
    # figure's own texts and legends
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    drawn = [(f"axes {i} ({ax.get_title()!r})", ax.get_tightbbox(renderer))
             for i, ax in enumerate(fig.axes) if ax.get_visible()]
    drawn += [(f"text {t.get_text()!r}", t.get_window_extent(renderer))
              for t in fig.texts + [fig._suptitle, fig._supxlabel, fig._supylabel]
              if t is not None and t.get_visible() and t.get_text().strip()]
    drawn += [("a legend", leg.get_window_extent(renderer)) for leg in legends]
    for what, e in drawn:
        if e.x0 < box.x0 - PX or e.y0 < box.y0 - PX or e.x1 > box.x1 + PX or \
                e.y1 > box.y1 + PX:
            out.append(f"{what} outside the figure: {e.bounds} in {box.bounds}")
    for leg in legends:
        e = leg.get_window_extent(renderer)
        for i, ax in enumerate(fig.axes):
            if hasattr(ax, "_colorbar") or not ax.get_visible():
                continue
            a = ax.bbox
            w = min(e.x1, a.x1) - max(e.x0, a.x0)
            h = min(e.y1, a.y1) - max(e.y0, a.y0)
            if w > PX and h > PX:
                out.append(f"a legend covers axes {i} ({ax.get_title()!r})")
    return out


@pytest.mark.parametrize("name", FIGURES)
def test_report_figure(name, comparison, studies, spiky, analysis, fit):
    fig = FIGURES[name](comparison, studies, spiky, analysis, fit)
    assert problems(fig) == []
    w, h = fig.get_size_inches()
    assert w <= style.DOUBLE + 1e-9 and h <= 9.0          # a journal page's width


def test_the_checks_can_fail():
    from kneestab.report.figures import subplots
    fig, ax = subplots(figsize=(3, 2))
    ax.plot([0, 1], [0, 700])
    ax.set_ylabel("activation")
    ax.set_title("a title far too long for a figure three inches wide, it runs off the page")
    ax.legend(["data"], loc="center")
    found = problems(fig)
    assert any("has no unit" in p for p in found)           # y label without unit, x none
    assert any("activation axis" in p for p in found)
    assert any("outside the figure" in p for p in found)
    assert any("legend covers" in p for p in found)


def test_activations_beyond_one_are_marked_not_plotted(spiky):
    fig = trajectory_figure(spiky)
    ax = next(a for a in fig.axes if "activation" in a.get_ylabel())
    assert ax.get_ylim() == ACTIVATION_LIMITS
    labels = [line.get_label() for line in ax.lines]
    assert any(f"max {np.nanmax(spiky.Ef):.3g}" in lab for lab in labels)
    assert any(line.get_marker() == "^" for line in ax.lines)


def test_eigenvalue_panels_share_one_scale(comparison):
    fig = eigenvalue_figure(comparison)
    limits = {ax.get_ylim() for ax in fig.axes}
    assert len(fig.axes) == 4 and len(limits) == 1
    assert {ax.get_yscale() for ax in fig.axes} == {"symlog"}
    lo, hi = limits.pop()
    low = min(np.nanmin(v.result.eig.real) for v in comparison.variants)
    assert lo <= low and hi > 0


def test_unit_circle_is_round(studies):
    fig = multiplier_figure(studies)
    ax = fig.axes[0]
    FigureCanvasAgg(fig).draw()
    assert ax.get_xscale() == ax.get_yscale() == "linear"
    assert ax.get_xlim() == ax.get_ylim()
    assert ax.bbox.width == pytest.approx(ax.bbox.height, rel=1e-3)
    assert any("2.5e+03" in t.get_text() for t in ax.texts)  # the huge one, on the edge


@pytest.mark.parametrize("knee", ["hinge", "mcr"])
def test_sketch_is_the_kernels_geometry(knee):
    """The muscle paths drawn change length as the kernels' muscle lengths (rigid tendons),
    and the hip-ankle line passes the ICR at the kernel's moment arm."""
    model = kneestab.Model(knee, "mono")
    lo, hi = model.valid_range
    X = np.linspace(max(lo, 0.6), hi - 0.01, 7)
    p = knee_points(model, X)
    res = model.evaluate(X, np.zeros_like(X), np.full_like(X, 700.0))

    def length(*names):
        return sum(np.hypot(*(p[b] - p[a]).T) for a, b in zip(names, names[1:]))

    extensor = (length("extensor_origin", "patella", "tuberosity") if knee == "hinge"
                else length("extensor_origin", "patella"))
    np.testing.assert_allclose(np.diff(extensor), np.diff(res.lme), atol=1e-12)
    np.testing.assert_allclose(np.diff(length("flexor_origin", "flexor_insertion")),
                               np.diff(res.lmf), atol=1e-12)
    np.testing.assert_allclose(np.hypot(*(p["ankle"] - p["hip"]).T), X, rtol=1e-12)
    d = p["ankle"] - p["hip"]
    r = p["icr"] - p["hip"]
    arm = np.abs(d[:, 0] * r[:, 1] - d[:, 1] * r[:, 0]) / np.hypot(*d.T)
    np.testing.assert_allclose(arm, model.kinematics(X)["grf_moment_arm"], rtol=1e-9)


@pytest.mark.parametrize("fmt", ["svg", "pdf", "png"])
def test_save_figure_formats_are_reproducible(fmt, tmp_path):
    """The same figure, made twice, gives the same bytes (no dates, salted SVG ids)."""
    fig = hinge_knee_figure()
    a = save_figure(fig, tmp_path / f"a.{fmt}").read_bytes()
    b = save_figure(hinge_knee_figure(), tmp_path / f"b.{fmt}").read_bytes()
    if fmt == "svg":   # clip ids hash the clip box: after other figures it can move by an ulp
        a, b = (re.sub(rb"\bp[0-9a-f]{10}\b", b"p-clip", x) for x in (a, b))
        assert b"<dc:date>" not in a
    assert a == b and len(a) > 5000
    if fmt == "png":                                          # 300 dpi by default
        width = int.from_bytes(a[16:20], "big")
        assert width == round(fig.get_size_inches()[0] * style.DPI)
    else:
        assert (a[:5] == b"%PDF-") if fmt == "pdf" else (b"<svg" in a[:2000])
