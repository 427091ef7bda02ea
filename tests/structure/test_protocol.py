"""Every result object follows one protocol (kneestab._protocol.Reported): ``summary()`` a
dict, ``to_dict()`` strict JSON, ``to_markdown()`` text, a one-line ``repr`` that never dumps
an array, and ``_repr_html_`` a small, valid HTML table for notebooks."""
from __future__ import annotations

import html.parser
import importlib
import inspect
import json
import pkgutil

import numpy as np
import pytest

import kneestab
from kneestab._protocol import Reported
from kneestab.core import extensor_for_flexor
from kneestab.errors import LegPressFitWarning


def _all_classes():
    for info in pkgutil.walk_packages(kneestab.__path__, "kneestab."):
        if info.name.startswith(("kneestab.cli", "kneestab.__main__", "kneestab.demo.__main__")):
            continue
        module = importlib.import_module(info.name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == module.__name__:
                yield cls


#: a result's HTML table stays small (a notebook cell, not a data dump)
HTML_BYTES = 12_000
VOID = {"br", "hr", "img", "meta", "col", "wbr"}


class _Checker(html.parser.HTMLParser):
    """Balanced tags and the text of the cells of an HTML fragment."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.errors, self.text, self.cells = [], [], [], 0

    def handle_starttag(self, tag, attrs):
        if tag not in VOID:
            self.stack.append(tag)
        self.cells += tag in ("td", "th")

    def handle_endtag(self, tag):
        if not self.stack or self.stack.pop() != tag:
            self.errors.append(f"unbalanced </{tag}>")

    def handle_data(self, data):
        self.text.append(data)


def check_html(text: str) -> _Checker:
    checker = _Checker()
    checker.feed(text)
    checker.close()
    assert not checker.errors and not checker.stack, (checker.errors, checker.stack)
    return checker


def test_every_class_with_a_summary_is_reported():
    """No result type outside the protocol (a new one must join it)."""
    loose = [f"{c.__module__}.{c.__name__}" for c in _all_classes()
             if callable(getattr(c, "summary", None)) and not issubclass(c, Reported)]
    assert not loose, loose


@pytest.fixture(scope="module")
def results():
    from kneestab import data, dynamics, legpress
    from kneestab.demo import data_dir
    from kneestab.studies import analysis, compare, cycle, optimal, sensitivity, sweeps
    t, X, V, FG = kneestab.knee_bend(200)
    mcr = kneestab.Model("mcr", "bi")
    res = mcr.evaluate(X, V, FG, t=t)
    Ef = np.full_like(X, 0.05)
    Ee = extensor_for_flexor(res).extensor(Ef)
    flo = kneestab.cycle_floquet(mcr, t, Ee, Ef, (X[0], V[0]))
    trial = data.read_trial(data_dir() / "bends.csv")
    press = legpress.simulate_legpress({}, 50.0, np.radians(30), 0.6, 0.8, 200.0, seed=3,
                                       noise=(5.0, 5e-4))
    with pytest.warns(LegPressFitWarning, match="not identifiable"):   # one trial only
        fit = legpress.fit_legpress([press], start={"fiso_e": 15000.0})
    hinge = kneestab.Model()
    out = {
        "Result": res, "ActivationRegion": kneestab.activation_region(res),
        "FloquetResult": kneestab.floquet_multipliers(lambda s: -np.eye(2), 1.0),
        "CycleFloquet": flo,
        "Simulation": dynamics.simulate(mcr, t, Ee, Ef, flo.start, 0.2),
        "Response": kneestab.perturbation_response(
            mcr, t, Ee, Ef, flo.start, kneestab.Perturbation("X", 1e-5), cycles=2),
        "SweepResult": sweeps.sweep(hinge, {"kuf": [0.03, 0.04]}, X[::10], V[::10], FG[::10]),
        "Sensitivity": sensitivity.stability_sensitivities(hinge, X, V, FG, parameters=["lo"]),
        "CycleStudy": cycle.study(mcr, res, perturbations=(), optimum=False),
        "Comparison": compare.compare(t, X, V, FG, sweeps=False, dynamics=False),
        "Analysis": analysis.analyze(trial, mcr),
        "LegPressFit": fit, "TrialFit": fit.trials[0],
    }
    out["Plausibility"] = mcr.plausibility(t, X, V, FG)
    out["VariantComparison"] = out["Comparison"].variants[0]
    out["Kinematics"] = out["Analysis"].kinematics
    out["ForceConsistency"] = out["Kinematics"].consistency
    out["Agreement"] = out["Analysis"].agreements[0]
    small = kneestab.knee_bend(120, mean=0.82, amplitude=0.03)
    out["OptimalActivations"] = optimal.frozen_time_closed_form(mcr, *small, verify=False)
    return out


#: one of each result class, as the ``results`` fixture builds them
RESULTS = ["Result", "ActivationRegion", "FloquetResult", "CycleFloquet", "Simulation",
           "Response", "SweepResult", "Sensitivity", "CycleStudy", "Comparison",
           "VariantComparison", "Analysis", "LegPressFit", "TrialFit", "Kinematics",
           "ForceConsistency", "Agreement", "OptimalActivations", "Plausibility"]


@pytest.mark.parametrize("name", RESULTS)
def test_protocol(results, name):
    obj = results[name]
    assert isinstance(obj, Reported) and type(obj).__name__.endswith(name)
    summary = obj.summary()
    assert isinstance(summary, dict) and summary
    json.dumps(obj.to_dict(), allow_nan=False)          # strict JSON
    text = obj.to_markdown()
    assert isinstance(text, str) and text.startswith(("|", "```"))
    shown = repr(obj)
    assert "\n" not in shown and len(shown) < 400 and "array(" not in shown, shown


@pytest.mark.parametrize("name", RESULTS)
def test_html_repr(results, name):
    """A small, well-formed table headed by the class name; no array dumps, no raw text."""
    obj = results[name]
    text = obj._repr_html_()
    assert text.startswith("<table") and text.endswith("</table>")
    assert len(text.encode()) < HTML_BYTES, len(text.encode())
    checker = check_html(text)
    content = "".join(checker.text)
    assert type(obj).__name__ in content and checker.cells >= 4
    assert "array(" not in content and "[[" not in content
    assert not any(len(part) > 300 for part in checker.text), "a cell holds a dump"


def test_html_repr_escapes_and_bounds():
    """Text is escaped, the verdict comes first, long lists are counted and many rows cut."""
    class Dummy(Reported):
        """Something computed. More words."""

        def summary(self):
            return {"samples": 3, "verdict": "<script>alert(1)</script> & more",
                    "curve": list(range(1000)), "range": (0.123456789, 2.0),
                    "nested": {"a": {"b": 1.5, "c": None}, "flag": True},
                    **{f"k{i}": float(i) for i in range(80)}}

    text = Dummy()._repr_html_()
    check_html(text)
    assert "<script>" not in text and "&lt;script&gt;" in text and "&amp; more" in text
    body = text.split("<tbody>")[1]
    assert body.index("verdict") < body.index("samples")
    assert "1000 items" in text and "[0.1235, 2]" in text
    assert "nested.a.b" in text and "nested.flag" in text and "Something computed" in text
    assert "more (see summary())" in text and len(text) < HTML_BYTES
