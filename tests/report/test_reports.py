"""The reports of analyze, compare and fit (issue 13 §2): one self-contained HTML page beside
the JSON and a Markdown version linking its figures, the verdict first, the parameters with
units and sources, the command line and version that made it, figures in the formats asked
for, tables as tables, failures in words, and the stiffness margin in the headline."""
from __future__ import annotations

import fnmatch
import json
import math
import re
import warnings
from html.parser import HTMLParser

import numpy as np
import pytest

import kneestab
from kneestab.cli import build_parser
from kneestab.config import VERSION
from kneestab.demo import synthetic
from kneestab.errors import InputError
from kneestab.legpress import fit_legpress, simulate_legpress
from kneestab.report import analysis as analysis_report
from kneestab.report import compare as compare_report
from kneestab.report import legpress as fit_report
from kneestab.report.bundle import figure_formats
from kneestab.report.compare import failure_sentence
from kneestab.report.html import markdown_to_html
from kneestab.studies.analysis import analyze
from kneestab.studies.compare import compare

COMMAND = "kneestab compare --out r --format png"
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")


@pytest.fixture(scope="module")
def comparison():
    """The four variants without the expensive studies (the report's own work is tested)."""
    return compare(samples=80, coactivation=(0.0, 0.1), sweeps=False, dynamics=False)


@pytest.fixture(scope="module")
def analysis():
    model = kneestab.Model("mcr", "bi")
    return analyze(synthetic.knee_bend_trial(model, cycles=2), model)


@pytest.fixture(scope="module")
def fit():
    """Two isometric trials: fiso_e and the activation rate estimated, vmax_e, pmax_e held."""
    trials = [simulate_legpress({}, 85.0, math.pi / 2, X0, 1.0, 500.0, kind="isometric",
                                noise=(5.0, 0.0), seed=i + 1, name=f"iso{i}")
              for i, X0 in enumerate((0.6, 0.7))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # the not-identifiable warning: expected here
        return fit_legpress(trials)


class _Page(HTMLParser):
    """Every tag's attributes, and the text in order."""

    def __init__(self):
        super().__init__()
        self.tags, self.text = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


def _page(path) -> _Page:
    page = _Page()
    page.feed(path.read_text())
    return page


def _reports(tmp_path, comparison, analysis, fit, formats=None):
    """The three reports into tmp_path/<name>: name -> (paths, FILES)."""
    return {
        "compare": (compare_report.write_report(comparison, tmp_path / "compare",
                                                formats=formats, command=COMMAND),
                    compare_report.FILES),
        "analysis": (analysis_report.write_report(analysis, tmp_path / "analysis",
                                                  formats=formats, command=COMMAND),
                     analysis_report.FILES),
        "fit": (fit_report.write_report(fit, tmp_path / "fit", formats=formats,
                                        command=COMMAND), fit_report.FILES),
    }


@pytest.fixture(scope="module")
def written(tmp_path_factory, comparison, analysis, fit):
    """The three reports with PNG figures, written once for the tests that only read them."""
    tmp_path = tmp_path_factory.mktemp("reports")
    return tmp_path, _reports(tmp_path, comparison, analysis, fit)


def test_html_is_self_contained_verdict_first_with_version_command_and_parameters(
        written, comparison):
    tmp_path, reports = written
    for name, (paths, _) in reports.items():
        page = _page(paths["html"])
        for tag, attrs in page.tags:
            for key in ("src", "href"):
                if key in attrs:
                    assert attrs[key].startswith(("data:", "#")), (name, tag, attrs[key])
            assert tag not in ("script", "link", "iframe"), (name, tag)
        images = [a for t, a in page.tags if t == "img"]
        assert images and all(a["src"].startswith("data:image/png;base64,") for a in images)
        # the verdict is the first paragraph, right after the title
        order = [t for t, _ in page.tags if t in ("h1", "h2", "p", "table")]
        assert order[:2] == ["h1", "p"]
        first_p = next(a for t, a in page.tags if t == "p")
        assert first_p.get("class") == "verdict"
        text = "".join(page.text)
        assert f"kneestab {VERSION}" in text and COMMAND in text
        assert "Parameters" in text and "| parameter |" not in text   # a table, not text
        data = json.loads(paths["json"].read_text())
        assert data["made_by"] == {"kneestab_version": VERSION, "command": COMMAND}
    html = paths["html"].read_text()
    assert re.search(r"<td><code>fiso_e</code></td><td>N</td>", html)
    verdict = _page(tmp_path / "compare" / "compare.html")
    assert comparison.headline()["statement"].split(":")[0] in "".join(verdict.text)


def test_markdown_links_the_figures_written_and_the_verdict_comes_first(written):
    for name, (paths, _) in written[1].items():
        md = paths["markdown"].read_text()
        lines = [line for line in md.splitlines() if line.strip()]
        assert lines[0].startswith("# ") and lines[1].startswith("**"), name
        linked = IMAGE.findall(md)
        assert linked, name
        for file in linked:
            path = paths["markdown"].parent / file
            assert path.is_file() and path.stat().st_size > 0, (name, file)
        figures = {p.name for k, p in paths.items() if p.suffix == ".png"}
        assert figures == set(linked), name
        assert "| parameter | unit |" in md and f"kneestab {VERSION}" in md


@pytest.mark.parametrize("formats", [("svg", "pdf"), ("png", "svg")])
def test_formats_produce_the_files(tmp_path, analysis, formats):
    paths = analysis_report.write_report(analysis, tmp_path, formats=formats)
    for fig in ("trajectory", "force_consistency"):
        for fmt in ("png", "svg", "pdf"):
            assert (tmp_path / f"{fig}.{fmt}").exists() == (fmt in formats), (fig, fmt)
    assert (tmp_path / "trajectory.svg").read_text().lstrip().startswith("<?xml")
    if "pdf" in formats:
        assert (tmp_path / "trajectory.pdf").read_bytes()[:4] == b"%PDF"
    linked = IMAGE.findall(paths["markdown"].read_text())
    assert "trajectory.png" in linked if "png" in formats else "trajectory.svg" in linked
    mime = "svg+xml" if "svg" in formats else "png"      # the vector figure when there is one
    assert f'src="data:image/{mime};base64,' in paths["html"].read_text()


def test_format_option_and_its_values():
    parser = build_parser()
    args = parser.parse_args(["compare", "--format", "png", "--format", "svg,pdf"])
    assert args.format == ["png", "svg", "pdf"]
    assert parser.parse_args(["analyze", "t.csv", "--format", "svg"]).format == ["svg"]
    assert parser.parse_args(["fit", "a.csv"]).format is None
    assert parser.parse_args(["demo", "--format", "pdf"]).format == ["pdf"]
    with pytest.raises(SystemExit):
        parser.parse_args(["compare", "--format", "jpg"])
    assert figure_formats(None) == ("png",)
    assert figure_formats("SVG, png,svg") == ("svg", "png")
    with pytest.raises(InputError, match="figure format 'jpg'"):
        figure_formats(["jpg"])


def test_fit_estimates_are_a_table_with_units_errors_intervals_and_flags(tmp_path, fit):
    paths = fit_report.write_report(fit, tmp_path)
    md = paths["markdown"].read_text()
    assert "```" not in md                                  # no console text
    assert "| parameter | unit | estimate | standard error | 95 % interval | VIF | status |" in md
    row = next(line for line in md.splitlines() if line.startswith("| `fiso_e` | N |"))
    lo, hi = fit.ci["fiso_e"]
    assert f"[{lo:.5g}, {hi:.5g}]" in row and "identifiable" in row
    for held in ("vmax_e", "pmax_e"):
        assert "HELD at its start value" in next(
            line for line in md.splitlines() if line.startswith(f"| `{held}` |"))
    assert "| `activation_rate` | 1/s |" in md
    html = paths["html"].read_text()
    assert re.search(r"<th[^>]*>standard error</th>", html) and "95 % interval" in html


def test_headline_states_the_stiffness_margin_and_the_exact_k0(comparison):
    h = comparison.headline()
    assert h["stiffness_margin_N_per_m"] == 100.0
    assert "k = 100 N/m" in h["statement"] and "At k = 0" in h["statement"]
    zero = h["zero_margin"]
    assert zero["reproduced"] == (zero["whole_cycle_stable"] == ["MCR bi"])
    assert ("holds at k = 0" if zero["reproduced"] else "does not hold at k = 0") \
        in h["statement"]
    for v in comparison.variants:
        r = v.model.with_params(stiffness_margin=0).evaluate(comparison.X, comparison.V,
                                                             comparison.FG, t=comparison.t)
        z = zero["variants"][v.label]
        assert z["fraction_feasible"] == pytest.approx(r.feasible.mean())
        # the strict test, plus the instants exactly on the boundary a2 = 0
        strict = float((r.stable & r.feasible).mean())
        assert strict - 1e-12 <= z["fraction_stable_and_feasible"] <= z["fraction_feasible"]
        assert z["fraction_stable_and_feasible"] <= strict + z["fraction_on_boundary"] + 1e-12
        assert f"{v.label} {z['fraction_stable_and_feasible']:.0%}" in zero["statement"]
    md = compare_report.markdown(comparison)
    assert "## The stiffness margin and the paper's exact k = 0" in md
    assert md.index("k = 100 N/m") < md.index("## The stiffness margin")   # in the verdict


def test_every_file_written_matches_a_files_pattern(tmp_path, comparison, analysis, fit):
    for name, (_, patterns) in _reports(tmp_path, comparison, analysis, fit,
                                        formats=("png", "svg", "pdf")).items():
        written = [p.name for p in (tmp_path / name).iterdir()]
        assert any(w.endswith(".html") for w in written)
        for file in written:
            assert any(fnmatch.fnmatch(file, pattern) for pattern in patterns), (name, file)


def test_failures_in_words():
    left = ("the perturbed motion could not be followed: X = 0.8123 m left the knee's range "
            "[0.45, 0.8] m at t = 2.25 s")
    assert failure_sentence(left, "the perturbed motion") == (
        "the perturbed motion left the knee's valid range at t = 2.25 s (X = 0.8123 m, "
        "outside 0.45-0.8 m)")
    cvodes = "CVODES failed after t = 1.5 s (CV_TOO_MUCH_WORK; did X leave the knee's range?)"
    assert failure_sentence(cvodes).startswith(
        "the motion could not be followed after t = 1.5 s: the integrator (CVODES) stopped, "
        "too many steps")
    ref = ("the unperturbed cycle itself cannot be followed, so there is nothing to return "
           "to: X = 0.9 m left the knee's range [0.45, 0.8] m at t = 0.5 s")
    assert failure_sentence(ref).startswith("the unperturbed cycle itself left the knee's")
    assert failure_sentence(None) == "" and failure_sentence("no periodic orbit.") == \
        "no periodic orbit"


def test_perturbation_failure_is_a_sentence_in_the_report():
    d = {"perturbation": "step +0.0005 m in X at phase 0.25", "peak_deviation_m": 0.01,
         "factor_per_cycle": None, "returned": False, "time_to_return_s": None,
         "failure": "the perturbed motion could not be followed: X = 0.8123 m left the "
                    "knee's range [0.45, 0.8] m at t = 2.25 s"}
    row = compare_report._perturbation_rows("HJ mono", [d])[0]
    assert "no (simulation stopped)" in row
    assert "left the knee's valid range at t = 2.25 s" in row


def test_markdown_to_html_subset():
    md = ("# T\n\n**verdict <b>**\n\nText with `a|b` and *em*.\n\n| a | b |\n|---|---:|\n"
          "| 1 \\| 2 | 3 |\n\n- one\n- two\n\n![cap](f.png)\n\n![gone](g.png)\n")
    page = markdown_to_html(md, {"f.png": "data:image/png;base64,AAAA"})
    assert '<p class="verdict"><strong>verdict &lt;b&gt;</strong></p>' in page
    assert "<code>a|b</code>" in page and "<em>em</em>" in page
    assert '<td>1 | 2</td><td style="text-align:right">3</td>' in page
    assert "<li>one</li>" in page and 'src="data:image/png;base64,AAAA"' in page
    assert "g.png" not in page                # no reference to a file that is not embedded
    assert np.char.count(page, "<img").item() == 1
