"""Strings a file chose, planted in every place they reach a report (issue 16 §2): a trial's
name and metadata, CSV EMG column names, C3D marker and analog labels, leg-press trial names.
The HTML shows them as text (no markup or script of theirs survives), every Markdown table row
keeps its header's number of cells, a CSV cell never starts a spreadsheet formula, the JSON
holds the raw strings, and the figures draw them (no mathtext parsed from them)."""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
import warnings
from html.parser import HTMLParser

import numpy as np
import pytest

import kneestab
from kneestab import cli
from kneestab.data import read_trial, write_csv, write_knee_bend_c3d
from kneestab.data.csv_files import metadata_text, metadata_value, read_knee_bend_csv
from kneestab.demo import synthetic
from kneestab.report.escape import figure_text, markdown_code, markdown_text
from kneestab.report.html import inline, markdown_to_html

SCRIPT = "<script>alert(1)</script>"
BARS = "a|b|c"
FORMULA = '=HYPERLINK("http://x","y")'
#: a pair of $ that Matplotlib's mathtext cannot parse (it raises when the figure is drawn)
MATH = r"$\notacommand{$"
NAME = f"{SCRIPT} {BARS} {MATH} {FORMULA} **bold** `code` [link](http://x) &lt;"
METADATA = {"lab": BARS, "note": FORMULA, "plus": "+1 555", "at": "@SUM(A1)", "minus": "-x",
            "lines": "first line\nsecond, =line;\tthird\r\n", "padded": "  kept  ",
            "looks_like_a_number": "007", "looks_like_a_bool": "true", "quoted": '"q"',
            "nested": {"who": SCRIPT, "where": "x,y"}, "unicode": "Müller\u2028, J."}


def _trial(name=NAME, metadata=None):
    model = kneestab.Model("mcr", "bi")
    trial = synthetic.knee_bend_trial(model, cycles=2)
    return dataclasses.replace(trial, name=name, metadata=dict(
        metadata if metadata is not None else METADATA))


# --- the escapers -----------------------------------------------------------------------------
@pytest.mark.parametrize("text", [SCRIPT, BARS, FORMULA, NAME, "a\\|b", "end\\", "x\ny\r\nz",
                                  "* - # 1. > ~~s~~ $x$ &amp; _u_"])
def test_markdown_text_shows_the_text_literally_in_html(text):
    shown = inline(markdown_text(text))
    assert "<" not in shown.replace("&lt;", "")          # no tag at all
    assert _text_of(shown) == re.sub(r"[\r\n]+", " ", text)


def test_markdown_code_keeps_a_span_only_where_it_cannot_break():
    assert markdown_code("kneestab analyze t.csv") == "`kneestab analyze t.csv`"
    assert inline(markdown_code("a ` <b> | c")) == "a ` &lt;b&gt; | c"


def test_figure_text_escapes_every_dollar():
    assert figure_text(MATH) == r"\$\notacommand{\$"


def test_a_table_cell_with_escaped_bars_stays_one_cell():
    backslash = markdown_text("x\\")
    md = f"| a | b |\n|---|---|\n| {markdown_text(BARS)} | {backslash} |\n"
    page = markdown_to_html(md)
    assert "<td>a|b|c</td><td>x\\</td>" in page


# --- CSV metadata: round trip, no new rows, cells or formulas ---------------------------------
def test_write_csv_metadata_reads_back_and_stays_one_cell_per_line(tmp_path):
    trial = _trial()
    path = write_csv(trial, tmp_path / "t.csv")
    back = read_knee_bend_csv(path)
    assert back.name == NAME
    expected = {k: v for k, v in METADATA.items() if k != "nested"}
    expected.update({"nested.who": SCRIPT, "nested.where": "x,y"})
    assert back.metadata == expected
    lines = path.read_text(encoding="utf-8").splitlines()
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    # one line per metadata entry: no line break got through
    assert header == 1 + 2 + len(expected)   # the comment, name and mass, the entries
    for delimiter in (",", ";", "\t"):
        for row in csv.reader(lines[:header], delimiter=delimiter):
            assert len(row) == 1 and row[0].startswith("#"), (delimiter, row)
    assert not _formula_cells(path)


@pytest.mark.parametrize("text", ["", " ", "plain text", "3", "1e3", "nan", "false", '"',
                                  '"x"', "\\", "a\x00b\x1cc\x85d", FORMULA, NAME])
def test_metadata_text_round_trip(text):
    written = metadata_text(text)
    assert metadata_value(written) == text
    assert len(written.splitlines()) == 1 and not set(written) & set(",;\t\r\n")


def _formula_cells(path) -> list[str]:
    """Cells of a CSV file (as a spreadsheet splits it at commas) that start with = + - @
    and are not numbers."""
    out = []
    with open(path, encoding="utf-8", newline="") as fh:
        for row in csv.reader(fh):
            for cell in row:
                if cell[:1] in ("=", "+", "-", "@"):
                    try:
                        float(cell)
                    except ValueError:
                        out.append(cell)
    return out


# --- kneestab analyze of a planted CSV trial --------------------------------------------------
MUSCLES = {"vastus_lateralis": f"vastus_lateralis{SCRIPT}{BARS}",
           "biceps_femoris": 'biceps_femoris=HYPERLINK("http://x";"y")'}


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """``kneestab analyze`` of a CSV trial with the planted name, metadata and EMG columns
    (the EMG names written into the header by hand: write_csv refuses them)."""
    folder = tmp_path_factory.mktemp("planted")
    path = write_csv(_trial(), folder / "trial.csv")
    text = path.read_text(encoding="utf-8")
    for muscle, planted in MUSCLES.items():
        text = text.replace(f"emg_{muscle}", f"emg_{planted}")
    path.write_text(text, encoding="utf-8")
    out = folder / "report"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # the channels' own-peak normalisation
        assert cli.main(["analyze", str(path), "--out", str(out)]) == 0
    return out


def test_analyze_html_shows_the_planted_strings_as_text(analysed):
    page = (analysed / "analysis.html").read_text(encoding="utf-8")
    parsed = _Page()
    parsed.feed(page)
    assert "script" not in parsed.tags and "a" not in parsed.tags
    assert "<script" not in page.lower()
    text = "".join(parsed.text)
    assert NAME in text                          # the title and the verdict show it as it is
    for planted in MUSCLES.values():
        assert planted in text                   # the EMG table


def test_analyze_markdown_tables_keep_their_cells(analysed):
    md = (analysed / "analysis.md").read_text(encoding="utf-8")
    assert SCRIPT not in md and "\\<script\\>" in md
    tables = _tables(md)
    assert any(MUSCLES["vastus_lateralis"] in _unescaped(row) for t in tables for row in t)
    for table in tables:
        for row in table:
            assert len(_md_cells(row)) == len(_md_cells(table[0])), (table[0], row)


def test_analyze_json_holds_the_raw_strings(analysed):
    d = json.loads((analysed / "analysis.json").read_text(encoding="utf-8"))
    assert d["inputs"]["trial"] == NAME
    assert sorted(d["inputs"]["emg_channels"]) == sorted(MUSCLES.values())
    assert {a["muscle"] for a in d["emg"]["agreement"]} == set(MUSCLES.values())


def test_analyze_csv_and_figures(analysed):
    assert not _formula_cells(analysed / "samples.csv")
    for name in ("trajectory", "force_consistency", "emg"):
        assert (analysed / f"{name}.png").stat().st_size > 10_000


def test_a_figure_title_from_a_file_would_raise_unescaped():
    """The check that the figures' escape matters: the planted name as a raw title fails
    when drawn (if this Matplotlib ever parses it, the test above proves nothing)."""
    import io

    from kneestab.report.figures import subplots
    fig, ax = subplots()
    ax.set_title(MATH)
    with pytest.raises(ValueError):
        fig.savefig(io.BytesIO(), format="png")
    ax.set_title(figure_text(MATH))
    fig.savefig(io.BytesIO(), format="png")


# --- C3D labels -------------------------------------------------------------------------------
def test_analyze_c3d_with_planted_labels(tmp_path):
    trial = _trial(metadata={"note": FORMULA})
    path = write_knee_bend_c3d(trial, tmp_path / "t.c3d", hip=SCRIPT, ankle=BARS,
                               force=FORMULA, emg_prefix="EMG_")
    assert read_trial(path, hip=SCRIPT, ankle=BARS, force=FORMULA).name == NAME
    out = tmp_path / "report"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert cli.main(["analyze", str(path), "--out", str(out), "--hip", SCRIPT,
                         "--ankle", BARS, "--force", FORMULA]) == 0
    page = (out / "analysis.html").read_text(encoding="utf-8")
    parsed = _Page()
    parsed.feed(page)
    assert "script" not in parsed.tags and "<script" not in page.lower()
    text = "".join(parsed.text)
    assert f"hip marker: {SCRIPT}" in text and f"ankle marker: {BARS}" in text
    md = (out / "analysis.md").read_text(encoding="utf-8")
    assert SCRIPT not in md
    for table in _tables(md):
        for row in table:
            assert len(_md_cells(row)) == len(_md_cells(table[0]))
    d = json.loads((out / "analysis.json").read_text(encoding="utf-8"))
    assert d["inputs"]["read_as"]["hip"] == SCRIPT and d["inputs"]["read_as"]["ankle"] == BARS


# --- the fit report (Python writer) -----------------------------------------------------------
def test_fit_report_with_planted_trial_names(tmp_path):
    from kneestab.legpress import fit_legpress, simulate_legpress
    from kneestab.report.legpress import write_report
    names = [NAME, FORMULA]
    trials = [simulate_legpress({}, 85.0, math.pi / 2, X0, 1.0, 300.0, kind="isometric",
                                noise=(5.0, 0.0), seed=i + 1, name=name)
              for i, (X0, name) in enumerate(zip((0.6, 0.7), names))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = fit_legpress(trials)
    paths = write_report(fit, tmp_path, command=f"kneestab fit {SCRIPT}.csv `x` | y")
    page = paths["html"].read_text(encoding="utf-8")
    parsed = _Page()
    parsed.feed(page)
    assert "script" not in parsed.tags and "<script" not in page.lower()
    assert NAME in "".join(parsed.text) and FORMULA in "".join(parsed.text)
    md = paths["markdown"].read_text(encoding="utf-8")
    for table in _tables(md):
        for row in table:
            assert len(_md_cells(row)) == len(_md_cells(table[0]))
    d = json.loads(paths["json"].read_text(encoding="utf-8"))
    assert [t["name"] for t in d["trials"]] == names
    assert paths["figure"].stat().st_size > 10_000


# --- helpers ----------------------------------------------------------------------------------
class _Page(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags, self.text = set(), []

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)

    def handle_data(self, data):
        self.text.append(data)


def _text_of(fragment: str) -> str:
    p = _Page()
    p.feed(fragment)
    p.close()
    return "".join(p.text)


def _tables(md: str) -> list[list[str]]:
    tables, current = [], []
    for line in md.splitlines() + [""]:
        if line.strip().startswith("|"):
            current.append(line)
        elif current:
            tables.append(current)
            current = []
    return tables


def _md_cells(row: str) -> list[str]:
    """A GFM table row's cells: split at bars not escaped (an odd run of backslashes)."""
    body = row.strip()
    parts = re.split(r"(?<!\\)((?:\\\\)*)\|", body)
    # re.split with a group: text, backslashes, text, ...; glue the backslash runs back
    cells, cell = [], parts[0]
    for i in range(1, len(parts), 2):
        cells.append(cell + parts[i])
        cell = parts[i + 1]
    cells.append(cell)
    return cells[1:-1] if body.endswith("|") else cells[1:]


def _unescaped(row: str) -> str:
    return re.sub(r"\\(.)", r"\1", row)


def test_md_cells_helper():
    assert _md_cells("| a | b\\|c | d\\\\ |") == [" a ", " b\\|c ", " d\\\\ "]
    assert np.all([len(_md_cells(r)) == 2 for r in ("| x | y |", "|---|---:|")])
