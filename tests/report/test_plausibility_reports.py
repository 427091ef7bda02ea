"""Every stability verdict carries its knee (issue 14 §1): the compare and analyze reports
(Markdown, HTML, JSON) show each variant's plausibility table, and the verdict sentences,
the CLI's printed lines among them, say "with this knee"."""
from __future__ import annotations

import json

import pytest

import kneestab
from kneestab.core.plausibility import Plausibility
from kneestab.demo import synthetic
from kneestab.report import analysis as analysis_report
from kneestab.report import compare as compare_report
from kneestab.studies.analysis import analyze
from kneestab.studies.compare import compare

TABLE = "| quantity | value | band | source | tier | met |"


@pytest.fixture(scope="module")
def comparison():
    return compare(samples=80, coactivation=(0.0,), sweeps=False, dynamics=False)


@pytest.fixture(scope="module")
def analysis():
    model = kneestab.Model("mcr", "bi")
    return analyze(synthetic.knee_bend_trial(model, cycles=2), model)


def test_the_comparison_carries_each_variant_s_knee(comparison):
    for v in comparison.variants + comparison.checks:
        assert isinstance(v.plausibility, Plausibility)
        assert v.plausibility.top == pytest.approx(float(v.result.X.max()))
        assert v.summary()["plausibility"]["verdict"] == v.plausibility.short()
    labels = {v.label: v.plausibility.tier for v in comparison.variants}
    assert labels == {"HJ mono": "A", "HJ bi": "A", "MCR mono": "C", "MCR bi": "C"}
    h = comparison.headline()
    best = max(comparison.variants, key=lambda v: v.ok.mean())
    assert f"({best.plausibility.short()})" in h["statement"]
    assert h["plausibility"] == {v.label: v.plausibility.short() for v in comparison.variants}


def test_the_compare_report_has_the_plausibility_tables(tmp_path, comparison):
    text = compare_report.write_report(comparison, tmp_path)["markdown"].read_text()
    assert "## Is this knee plausible?" in text
    assert text.count(TABLE) == len(comparison.variants)
    assert "| Fpt/Fq at 70° | 1.00 | 0.5-0.85 | Buff 1988 cadaver 0.65 | B | no |" in text
    assert "**MCR bi**: with this knee: tier C met." in text
    assert "knee plausibility tier |" in text and "| A (B not met) |" in text
    for v in comparison.variants:           # the per-variant stability lines
        assert f"of the cycle ({v.plausibility.short()})." in text
    html = (tmp_path / "compare.html").read_text()
    assert "Is this knee plausible?" in html and "<th>band</th>" in html
    data = json.loads((tmp_path / "compare.json").read_text())
    plaus = data["variants"]["mcr_bi"]["plausibility"]
    assert plaus["tier"] == "C" and plaus["values"]["fpt_fq_10"] == pytest.approx(1.12, abs=5e-3)
    # the report is rebuilt from its JSON alone
    assert Plausibility.from_dict(plaus).to_markdown() in text


def test_the_analyze_report_has_the_plausibility_table(tmp_path, analysis):
    assert analysis.plausibility.tier == "C"
    assert analysis.plausibility.top == pytest.approx(float(analysis.kinematics.X.max()))
    assert analysis.summary()["with_this_knee"] == "with this knee: tier C met"
    analysis_report.write_report(analysis, tmp_path)
    text = (tmp_path / "analysis.md").read_text()
    verdict = next(line for line in text.splitlines() if line.startswith("**Stable"))
    assert "with this knee: tier C met" in verdict
    assert "## Is this knee plausible?" in text and text.count(TABLE) == 1
    assert "| ACL length | 35.6 mm | 26-38 mm | Cone 2019 | A | yes |" in text
    data = json.loads((tmp_path / "analysis.json").read_text())
    assert data["plausibility"]["verdict"] == analysis.plausibility.short()
    assert "Is this knee plausible?" in (tmp_path / "analysis.html").read_text()


def test_a_report_from_before_the_plausibility_still_renders(analysis, comparison):
    d = analysis.to_dict()
    d.pop("plausibility")
    assert "Is this knee plausible?" not in analysis_report._markdown(d)
    c = compare_report._data(comparison)
    for v in c["variants"].values():
        v.pop("plausibility")
    assert "Is this knee plausible?" not in compare_report._markdown(c)


def test_the_plausibility_round_trips_through_json():
    for model in (kneestab.Model("hinge", "mono"),
                  kneestab.Model("mcr", "bi", flexion_max=1.45)):
        p = model.plausibility()
        q = Plausibility.from_dict(json.loads(json.dumps(p.to_dict(), allow_nan=False)))
        assert (q.to_markdown(), q.short(), q.tier, repr(q)) == \
            (p.to_markdown(), p.short(), p.tier, repr(p))
