"""``kneestab.latex`` and ``generated/<variant>.tex`` (issue 13, section 4): Table 1 is one flat
four-row cases table, multi-letter labels are upright, long conditions are broken across
lines so the documents compile without overfull lines (checked with the LaTeX found on the
machine, skipped without one), and every condition's mathtext form renders in matplotlib."""
from __future__ import annotations

import itertools
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.mathtext import MathTextParser

import kneestab
from kneestab.errors import InputError

GENERATED = Path(__file__).resolve().parents[2] / "generated"
VARIANTS = list(itertools.product(kneestab.KNEES, kneestab.FLEXORS))
#: longest source line of a generated .tex (a proxy for overfull lines: the derivations
#: cut the source at 100 characters, a formula on one line ran to over 900)
SOURCE_LINE = 120
LATEX = shutil.which("pdflatex")
NO_LATEX = "pdflatex not installed: the compile checks need a LaTeX (TeX Live) on PATH"


def conditions():
    return [(knee, flexor, name) for knee, flexor in VARIANTS
            for name in kneestab.latex_names(knee, flexor)]


def tex_files():
    files = sorted(GENERATED.glob("*.tex"))
    assert len(files) == len(VARIANTS)
    return files


@pytest.mark.parametrize("knee, flexor", VARIANTS)
def test_every_mathtext_form_renders(knee, flexor):
    """matplotlib's mathtext parses every condition; a figure with them as texts draws."""
    parser = MathTextParser("path")
    fig = Figure(figsize=(8, 12))
    FigureCanvasAgg(fig)
    names = kneestab.latex_names(knee, flexor)
    for i, name in enumerate(names):
        text = kneestab.latex(name, knee, flexor, mathtext=True)
        assert text.startswith("$") and text.endswith("$") and r"\begin" not in text
        parser.parse(text)
        fig.text(0.01, 1 - (i + 1) / (len(names) + 1), text, fontsize=6)
    fig.suptitle(kneestab.latex("a2", knee, flexor, mathtext=True))
    fig.canvas.draw()


@pytest.mark.parametrize("knee, flexor", VARIANTS)
def test_table1_is_one_flat_four_row_cases_table(knee, flexor):
    for form in ({}, {"display": True}):
        tex = kneestab.latex("case", knee, flexor, **form)
        assert tex.count(r"\begin{cases}") == 1 and tex.count(r"\end{cases}") == 1
        body = tex.split(r"\begin{cases}")[1].split(r"\end{cases}")[0]
        rows = [r.strip() for r in body.split(r"\\")]
        assert [r.split("&")[0].strip() for r in rows] == ["1", "2", "3", "4"], rows
        signs = [re.findall(r"([SB]) (>|\\leq) 0", r) for r in rows]
        assert signs == [[("S", ">"), ("B", ">")], [("S", r"\leq"), ("B", ">")],
                         [("S", ">"), ("B", r"\leq")], [("S", r"\leq"), ("B", r"\leq")]]
    mathtext = kneestab.latex("case", knee, flexor, mathtext=True)
    assert mathtext.count(r"\mathrm{if}") == 4


@pytest.mark.parametrize("knee, flexor, name", conditions())
def test_labels_upright_and_forms_consistent(knee, flexor, name):
    one_line = kneestab.latex(name, knee, flexor)
    display = kneestab.latex(name, knee, flexor, display=True)
    for tex in (one_line, display, kneestab.latex(name, knee, flexor, mathtext=True)):
        for italic in ("Aecc", "Becc", "Cecc", "f_{iso", "f_{ecc", "p_{max", "v_{max",
                       r"\operatorname"):
            assert italic not in tex, (italic, tex)
    assert "\n" not in one_line
    env = re.fullmatch(r"\\begin\{(equation\*|multline\*)\}\n(.*)\n\\end\{\1\}", display,
                       re.S)
    assert env, display
    if env.group(1) == "multline*":
        assert "\\\\\n" in env.group(2)


def test_long_conditions_are_broken_and_labels_upright():
    for name in ("S", "B", "a1", "eom", "hill_constants"):
        assert kneestab.latex(name, display=True).startswith(r"\begin{multline*}"), name
    assert r"A_{\mathrm{ecc},e}" in kneestab.latex("fH")
    assert r"f_{\mathrm{iso}}" in kneestab.latex("hill_constants")
    assert r"\frac{\mathrm{d}}{\mathrm{d} X}" in kneestab.latex("S")
    with pytest.raises(InputError, match="not both"):
        kneestab.latex("S", display=True, mathtext=True)


@pytest.mark.parametrize("path", tex_files(), ids=lambda p: p.name)
def test_generated_tex_has_no_absurd_lines(path):
    lines = path.read_text().splitlines()
    longest = max(lines, key=len)
    assert len(longest) <= SOURCE_LINE, longest[:200]
    assert sum(r"\begin{cases}" in line for line in lines) == 5     # case, Ee, Ef, fH, fl


def _pdflatex(folder: Path, name: str) -> str:
    """Compile ``name``.tex in folder; the log (asserting no LaTeX error)."""
    run = subprocess.run([LATEX, "-interaction=nonstopmode", "-halt-on-error", f"{name}.tex"],
                         cwd=folder, capture_output=True, text=True, timeout=120)
    log = (folder / f"{name}.log").read_text(errors="replace")
    errors = [line for line in log.splitlines() if line.startswith("!")]
    assert run.returncode == 0 and not errors, (errors, run.stdout[-2000:])
    return log


@pytest.mark.skipif(LATEX is None, reason=NO_LATEX)
@pytest.mark.parametrize("path", tex_files(), ids=lambda p: p.name)
def test_generated_tex_compiles_without_overfull_lines(path, tmp_path):
    shutil.copy(path, tmp_path)
    log = _pdflatex(tmp_path, path.stem)
    overfull = [line for line in log.splitlines() if line.startswith("Overfull")]
    assert not overfull, overfull


@pytest.mark.skipif(LATEX is None, reason=NO_LATEX)
@pytest.mark.parametrize("knee, flexor", VARIANTS)
def test_every_one_line_form_compiles(knee, flexor, tmp_path):
    """The one-line forms (to paste into a paper) compile too (they may run wide)."""
    body = [rf"\[ {kneestab.latex(name, knee, flexor)} \]"
            for name in kneestab.latex_names(knee, flexor)]
    (tmp_path / "one.tex").write_text("\n".join([r"\documentclass{article}",
                                                 r"\usepackage{amsmath,amssymb}",
                                                 r"\begin{document}", *body,
                                                 r"\end{document}", ""]))
    _pdflatex(tmp_path, "one")
