"""Notebook use (issue 13, section 4): results show as HTML tables (tests/structure/
test_protocol.py), and ``Result``, ``Comparison`` and ``SweepResult`` have ``.plot()``
returning a matplotlib Figure, while importing core and studies loads no matplotlib (plot()
imports kneestab.report only when called: the layering test's one documented exception)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

import kneestab
from kneestab.errors import InputError
from kneestab.studies import compare, sweeps


def test_core_and_studies_import_no_matplotlib():
    code = ("import sys, kneestab, kneestab.core, kneestab.dynamics, kneestab.studies, "
            "kneestab.studies.compare, kneestab.studies.sweeps, kneestab.core.result\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib' "
            "or m.startswith('kneestab.report'))\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)


@pytest.fixture(scope="module")
def trajectory():
    return kneestab.knee_bend(60)


def _drawn(fig) -> Figure:
    assert isinstance(fig, Figure) and fig.axes
    fig.canvas.draw()                      # lays out and renders (Agg), catching mathtext errors
    return fig


def test_result_plot(trajectory):
    t, X, V, FG = trajectory
    _drawn(kneestab.Model("mcr", "bi").evaluate(X, V, FG, t=t).plot())


def test_comparison_plot(trajectory):
    comparison = compare.compare(*trajectory, sweeps=False, dynamics=False, optimum=False,
                                 knee="mcr")
    for kind in ("eigenvalues", "activations", "regions"):
        _drawn(comparison.plot(kind))
    with pytest.raises(InputError, match="draws 'eigenvalues'"):
        comparison.plot("bode")


@pytest.mark.parametrize("grid", [{"kuf": [0.03, 0.04, 0.05]},
                                  {"kuf": [0.03, 0.05], "kof": [0.03, 0.05]}])
def test_sweep_plot(trajectory, grid):
    _, X, V, FG = trajectory
    result = sweeps.sweep(kneestab.Model(), grid, X[::4], V[::4], FG[::4])
    fig = _drawn(result.plot(title="a sweep"))
    assert np.isfinite(result.fraction_stable_and_feasible).any() and fig.get_axes()
