"""The command line: one module per subcommand, the parser from build_parser(), one-line
errors (a bad KNEESTAB_* setting included), a light start-up, the progress callbacks and the
source checkout that ``kneestab derive`` needs."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import kneestab
from kneestab import cli
from kneestab.cli import _bar, compare, derive, params
from kneestab.errors import ConfigError, InputError

SUBCOMMANDS = ["build", "params", "demo", "compare", "explore", "analyze", "fit",
               "simulate-legpress", "derive"]
#: the tree under test, also in subprocesses (an installed kneestab may point elsewhere)
TREE = Path(kneestab.__file__).resolve().parents[1]


def _env(**settings) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("KNEESTAB_")
           or k == "KNEESTAB_CACHE"}
    env["PYTHONPATH"] = os.pathsep.join([str(TREE), *filter(None, [env.get("PYTHONPATH")])])
    return {**env, **settings}


def _kneestab(*args, cwd, **settings):
    return subprocess.run([sys.executable, "-m", "kneestab", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd, env=_env(**settings))


def _subparsers(parser):
    (action,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    return action.choices


def test_build_parser_has_exactly_the_subcommands():
    assert sorted(_subparsers(cli.build_parser())) == sorted(SUBCOMMANDS)
    assert sorted(name for name, *_ in cli.SUBCOMMANDS) == sorted(SUBCOMMANDS)
    for name, module, help_text, _ in cli.SUBCOMMANDS:
        assert callable(module.add_arguments) and callable(module.run) and help_text, name


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_every_subcommand_help_exits_0(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: kneestab {command}")


def test_debug_before_and_after_the_subcommand():
    parser = cli.build_parser()
    assert parser.parse_args(["params"]).debug is False
    assert parser.parse_args(["--debug", "params"]).debug is True
    assert parser.parse_args(["params", "--debug"]).debug is True
    assert parser.parse_args(["params"]).func is params.run


@pytest.mark.parametrize("error", [ConfigError("KNEESTAB_THREADS='x' must be a positive "
                                               "integer"),
                                   InputError("bad input"), OSError("disk full")])
def test_errors_end_in_one_line_and_status_2(error, monkeypatch, capsys):
    def fail(args):
        raise error
    monkeypatch.setattr(params, "run", fail)
    assert cli.main(["params"]) == 2
    captured = capsys.readouterr()
    assert captured.err == f"kneestab: error: {error}\n" and captured.out == ""
    with pytest.raises(type(error)):
        cli.main(["params", "--debug"])


def test_other_exceptions_are_not_hidden(monkeypatch):
    def fail(args):
        raise ZeroDivisionError("a bug")
    monkeypatch.setattr(params, "run", fail)
    with pytest.raises(ZeroDivisionError):
        cli.main(["params"])


COMPARE = ("compare", "--no-dynamics", "--no-optimum", "--samples", "50", "--out", "out")


@pytest.mark.parametrize("command, name, value", [
    (COMPARE, "KNEESTAB_THREADS", "abc"), (COMPARE, "KNEESTAB_THREADS", "0"),
    (COMPARE, "KNEESTAB_BACKEND", "gpu"), (("build",), "KNEESTAB_BACKEND", "gpu")])
def test_bad_setting_is_one_line_and_status_2(command, name, value, tmp_path):
    """A bad KNEESTAB_THREADS / KNEESTAB_BACKEND (read when the kernels are first used, so in
    a fresh process) is a ConfigError: one line, exit status 2, no traceback."""
    out = _kneestab(*command, cwd=tmp_path, **{name: value})
    assert out.returncode == 2, out.stderr
    lines = out.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"kneestab: error: {name}"), out.stderr
    assert value in lines[0] and not (tmp_path / "out").exists()


def test_help_does_not_import_the_heavy_modules():
    code = ("import sys, kneestab.cli as c\n"
            "for argv in [['--help']] + [[name, '--help'] for name, *_ in c.SUBCOMMANDS]:\n"
            "    try:\n"
            "        c.main(argv)\n"
            "    except SystemExit as exc:\n"
            "        assert exc.code == 0, argv\n"
            "print(*(m in sys.modules for m in ('casadi', 'matplotlib', 'scipy', 'ezc3d')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env=_env())
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1] == "False False False False"


def test_derive_finds_the_source_checkout():
    root = derive.source_root()
    assert root == TREE
    assert (root / "derivations" / "__main__.py").is_file()
    assert (root / "kneestab" / "cli" / "derive.py").is_file()


def test_derive_outside_a_checkout_is_an_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(derive, "source_root", lambda: tmp_path)
    assert cli.main(["derive"]) == 2
    assert capsys.readouterr().err.startswith("kneestab: error: kneestab derive needs a "
                                              "source checkout")


def test_compare_progress_lines_off_a_terminal(monkeypatch, capsys):
    """capsys's stderr is no terminal: a line per step when it is done, with its time, its
    share and the time left (tests/cli/test_progress.py has the bar)."""
    monkeypatch.setattr(_bar, "LINE_AFTER", 0.0)        # every step, however quick
    with _bar.Progress(compare.LABEL) as progress:
        progress(0, 8, "HJ bi (2/4): sweeps")
        progress(3, 8, "MCR bi (4/4): Floquet optimum (IPOPT)")
        progress(3, 8, "MCR bi (4/4): Floquet optimum (IPOPT): IPOPT iteration 4")
        progress(8, 8, "done")
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("compare: HJ bi (2/4): sweeps  (0.0 s; 38%, ~")
    assert lines[1].startswith("compare: MCR bi (4/4): Floquet optimum (IPOPT)  (0.0 s; 100%)")
    assert lines[2].startswith("compare: done (") and len(lines) == 3


def test_compare_passes_its_progress_to_the_study(monkeypatch, capsys):
    import kneestab.studies.compare as study
    seen = {}

    def fake(*args, progress, **options):
        seen.update(options)
        progress(0, 2, "HJ mono (1/4): sweeps")
        raise InputError("stop here")
    monkeypatch.setattr(study, "compare", fake)
    assert cli.main(["compare", "--no-dynamics", "--samples", "7"]) == 2
    assert seen == {
        "samples": 7, "dynamics": False, "optimum": True, "knee": None, "flexor": None,
        "params": {}, "workers": None}
    # the step under way when the error came is not written: the error is the one line
    assert capsys.readouterr().err == "kneestab: error: stop here\n"


def test_demo_shows_its_steps_on_stderr_and_its_findings_on_stdout(monkeypatch, capsys,
                                                                    tmp_path):
    import kneestab.demo as shipped
    monkeypatch.setattr(_bar, "LINE_AFTER", 0.0)
    def fake(out, *, samples, progress, **options):
        assert (out, samples) == (str(tmp_path), 40)
        progress(0, 3, "1/3 fit: leg-press identification")
        progress(1, 3, "2/3 analyze: the knee-bend trial")
        progress(3, 3, "demo done")
        return {"found": ["1/3 fit: ...", "table"]}
    monkeypatch.setattr(shipped, "run", fake)
    monkeypatch.setattr(shipped, "narrative", lambda results: results["found"])
    assert cli.main(["demo", "--out", str(tmp_path), "--samples", "40"]) == 0
    out = capsys.readouterr()
    lines = out.out.splitlines()
    assert lines[0].startswith("kneestab demo: the synthetic subject in ")
    assert lines[1:3] == ["1/3 fit: ...", "table"]
    assert lines[3].startswith("reports: ")
    assert [line.split("  (")[0].split(" (")[0] for line in out.err.splitlines()] == [
        "demo: 1/3 fit: leg-press identification", "demo: 2/3 analyze: the knee-bend trial",
        "demo: demo done"]
