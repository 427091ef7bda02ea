"""Progress a user can follow (issue 13, section 3): the library names each step of long work
and its variant through ``progress(done, total, message)``, with the total known up front and
the steps weighted by their cost; only the command line draws (a tqdm bar on a terminal, one
line per step elsewhere, nothing with --quiet), and the library never imports tqdm."""
from __future__ import annotations

import ast
import io
import subprocess
import sys
from pathlib import Path

import pytest

from kneestab import cli
from kneestab.cli import _bar
from kneestab.errors import InfeasibleError, InputError, LegPressFitWarning

PACKAGE = Path(__file__).resolve().parents[2] / "kneestab"


def recorder():
    calls = []
    return calls, lambda d, n, m: calls.append((d, n, m))


def consistent(calls) -> int:
    """One total, done monotone from 0 to it; returns the total."""
    totals = {n for _, n, _ in calls}
    assert len(totals) == 1, totals
    total = totals.pop()
    done = [d for d, _, _ in calls]
    assert done == sorted(done) and done[0] == 0 and done[-1] == total
    return total


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def fake_solvers(monkeypatch):
    """IPOPT's two solves replaced by a few reported iterations and no solution: the step
    names and counts are this file's subject, the solutions tests/studies/test_optimal.py's."""
    import kneestab.studies.optimal.comparison as comparison

    def solver(name):
        def solve(*args, progress=None, **kwargs):
            for i in range(3):
                progress(i, 3000, f"IPOPT iteration {i}: J = 0.1 s")
            raise InfeasibleError(f"{name}: not solved here")
        return solve
    monkeypatch.setattr(comparison, "frozen_time_optimum", solver("frozen"))
    monkeypatch.setattr(comparison, "floquet_optimum", solver("floquet"))


@pytest.mark.slow
def test_compare_names_each_variant_and_step(fake_solvers):
    from kneestab.studies.compare import compare
    calls, fn = recorder()
    compare(samples=40, knee="hinge", flexor="bi", progress=fn)
    total = consistent(calls)
    messages = [m for _, _, m in calls]
    for variant in ("HJ bi (1/1)",):
        for step in ("sweeps", "activation region", "Floquet multipliers of the minimal course",
                     "perturbations of the minimal course", "effort of the minimal solution",
                     "frozen-time optimum (IPOPT)", "Floquet optimum (IPOPT)",
                     "sensitivities of max Re lambda"):
            assert any(m.startswith(f"{variant}: ") and step in m for m in messages), \
                (variant, step)
    # IPOPT's iterations are details of their step: its count, its message extended
    starts = {m: d for d, _, m in calls}
    step = "HJ bi (1/1): Floquet optimum (IPOPT)"
    details = [(d, m) for d, _, m in calls if m.startswith(step + ": IPOPT iteration")]
    assert len(details) == 3 and {d for d, _ in details} == {starts[step]}
    # the Floquet optimum dominates the measured cost, and so the count
    steps = [(d, m) for d, _, m in calls if "IPOPT iteration" not in m]
    spans = {m: b - a for (a, m), (b, _) in zip(steps, steps[1:])}
    assert max(spans, key=spans.get).endswith("Floquet optimum (IPOPT)")
    assert spans[step] > 0.3 * total


def test_compare_without_dynamics_counts_to_its_total():
    from kneestab.studies.compare import compare
    calls, fn = recorder()
    compare(samples=40, dynamics=False, progress=fn)
    consistent(calls)
    assert [m for _, _, m in calls][1:3] == [
        "HJ mono (1/4): sweeps (force-length, plateau, uncertain parameters)",
        "HJ bi (2/4): sweeps (force-length, plateau, uncertain parameters)"]


def test_the_leg_press_fit_reports_its_iterations():
    from kneestab import demo, legpress
    from kneestab.data import read_trial
    trials = [read_trial(demo.data_dir() / "press_25kg.csv")]
    calls, fn = recorder()
    with pytest.warns(LegPressFitWarning, match="did not converge"):
        legpress.fit_legpress(trials, progress=fn, max_iterations=3)
    consistent(calls)
    assert calls[0][2] == "leg-press fit of 1 trial(s)"
    assert any(m.startswith("leg-press fit of 1 trial(s): iteration ") for _, _, m in calls)


def test_a_bar_on_a_terminal_lines_elsewhere(monkeypatch):
    monkeypatch.setenv("COLUMNS", "160")   # the bar cuts its text to the terminal's width
    steps = [(0, 100, "HJ mono (1/4): sweeps"), (10, 100, "HJ mono (1/4): Floquet optimum"),
             (10, 100, "HJ mono (1/4): Floquet optimum: IPOPT iteration 3"),
             (60, 100, "HJ bi (2/4): sweeps"), (100, 100, "done")]
    term = FakeTerminal()
    with _bar.Progress("compare", stream=term, quiet=False, interval=0) as bar:
        for call in steps:
            bar(*call)
    drawn = term.getvalue()
    assert "\r" in drawn and "%|" in drawn                   # tqdm, rewritten in place
    assert "compare: HJ mono (1/4): Floquet optimum: IPOPT iteration 3" in drawn
    monkeypatch.setenv("COLUMNS", "60")
    narrow = FakeTerminal()
    with _bar.Progress("compare", stream=narrow, quiet=False, interval=0) as bar:
        for call in steps:
            bar(*call)
    assert max(len(line) for line in narrow.getvalue().split("\r")) <= 60
    plain = io.StringIO()
    with _bar.Progress("compare", stream=plain, quiet=False) as bar:
        for call in steps:
            bar(*call)
    lines = plain.getvalue().splitlines()
    assert "\r" not in plain.getvalue() and "|" not in plain.getvalue()
    assert lines == ["compare: done (0.0 s)"]        # quick steps are not written
    plain = io.StringIO()
    with _bar.Progress("compare", stream=plain, quiet=False) as bar:
        _bar.LINE_AFTER, before = 0.0, _bar.LINE_AFTER
        try:
            for call in steps:
                bar(*call)
        finally:
            _bar.LINE_AFTER = before
    lines = plain.getvalue().splitlines()
    assert [line.split("  (")[0] for line in lines] == [
        "compare: HJ mono (1/4): sweeps", "compare: HJ mono (1/4): Floquet optimum",
        "compare: HJ bi (2/4): sweeps", "compare: done (0.0 s)"]   # no detail lines
    assert lines[0].endswith("; 10%, ~1 s left)") and lines[1].endswith("; 60%, ~1 s left)")
    assert lines[2].endswith("; 100%)")
    quiet = FakeTerminal()
    with _bar.Progress("compare", stream=quiet, quiet=True) as bar:
        for call in steps:
            bar(*call)
    assert quiet.getvalue() == ""


def test_the_estimate_of_the_time_left():
    assert _bar.left(0.2) == "~1 s" and _bar.left(40) == "~40 s"
    assert _bar.left(180) == "~3 min"


@pytest.mark.parametrize("where", ["before", "after"])
def test_quiet_prints_nothing_on_stderr_but_errors(monkeypatch, capsys, where):
    import kneestab.studies.compare as study

    def fake(*args, progress, **options):
        progress(0, 2, "HJ mono (1/4): sweeps")
        progress(1, 2, "HJ bi (2/4): sweeps")
        raise InputError("stop here")
    monkeypatch.setattr(study, "compare", fake)
    argv = ["compare", "--no-dynamics", "--samples", "7"]
    argv = ["--quiet", *argv] if where == "before" else [*argv, "-q"]
    try:
        assert cli.main(argv) == 2
    finally:
        _bar.QUIET = False
    assert capsys.readouterr().err == "kneestab: error: stop here\n"


def test_build_quiet_has_only_its_results(capsys):
    try:
        assert cli.main(["build", "--quiet"]) == 0
    finally:
        _bar.QUIET = False
    out = capsys.readouterr()
    assert out.err == "" and "hinge_mono" in out.out


def test_only_the_command_line_imports_tqdm():
    """By the source (every module outside kneestab/cli/) and by running a study."""
    for path in sorted(PACKAGE.rglob("*.py")):
        if "cli" in path.relative_to(PACKAGE).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                assert name.split(".")[0] not in ("tqdm", "rich"), f"{path}: imports {name}"
    code = ("import sys, kneestab\n"
            "from kneestab.studies.compare import compare\n"
            "compare(samples=30, dynamics=False, progress=lambda d, n, m: None)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('tqdm', 'rich')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
