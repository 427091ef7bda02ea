"""kneestab: can muscles alone stabilise a knee bend? (Wagner & Blickhan 2003)

Subcommands: build, params, demo, compare, explore, analyze, fit, simulate-legpress, derive
(also ``python -m kneestab``). Errors end with a one-line message and exit status 2;
``--debug`` shows the traceback. Long work shows its progress on stderr (a bar on a
terminal, one line per step elsewhere); ``--quiet`` silences it.
"""
from __future__ import annotations

import argparse
import sys
import warnings

from kneestab.cli import (
    _bar,
    analyze,
    build,
    compare,
    demo,
    derive,
    explore,
    fit,
    params,
    simulate_legpress,
)
from kneestab.errors import KneestabError

#: (name, module with add_arguments and run, help in the list, description in its --help)
SUBCOMMANDS = (
    ("build", build, "compile every variant's kernels and dynamics (once, into the cache)",
     None),
    ("params", params, "table of parameters, defaults, units, sources", None),
    ("compare", compare, "the four variants of the paper and why they fail (about 6 min "
     "on 2 cores; under 1 min with --no-optimum)", None),
    ("explore", explore, "the paper's question across a parameter space (study file; "
     "Dask: a local cluster or --scheduler; resumable)", None),
    ("demo", demo, "the whole method on the shipped synthetic subject: fit -> analyze -> "
     "compare", None),
    ("analyze", analyze, "stability and EMG agreement of a measured knee-bend trial",
     "Read a knee-bend trial (CSV or C3D), filter and differentiate it, compute the minimal "
     "stabilising activations and eigenvalues (per cycle and mean ± SD), compare them with the "
     "EMG, and write analysis.md, analysis.json and figures into --out."),
    ("fit", fit, "identify fiso_e, vmax_e, pmax_e and the activation rate from leg-press trials",
     "Fit the leg-press model (Sust et al. 1997) to 1-8 trials at once (concentric pushes "
     "against several loads, isometric trials). Writes parameters.toml (readable by analyze "
     "--params), fit.md, fit.json and fit.png into --out. Exit status 3 if the fit did not "
     "converge."),
    ("simulate-legpress", simulate_legpress,
     "write a synthetic leg-press trial (CSV) of the identification model",
     "Simulate one leg-press trial with the subject's parameters (--params; defaults "
     "otherwise), with optional noise."),
    ("derive", derive, "regenerate generated/ from derivations/ (same as make derive; needs "
     "the derive extra)", None),
)

DEBUG_HELP = "show the traceback on errors"
QUIET_HELP = ("no progress and no notes on stderr (warnings and errors are still shown); "
              "the results on stdout are unchanged")


class _HelpFormatter(argparse.HelpFormatter):
    """--help shows every option's default; options without one (None, a flag's False) or
    whose text already states it show none."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (action.default not in (None, False, argparse.SUPPRESS) and "(default" not in text
                and action.option_strings):
            text += " (default: %(default)s)"
        return text


def build_parser() -> argparse.ArgumentParser:
    """The whole command line: ``--debug`` and ``--quiet`` (before or after the subcommand)
    and one subparser per entry of SUBCOMMANDS, its options added by its module."""
    parser = argparse.ArgumentParser(prog="kneestab", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    from kneestab.config import VERSION
    parser.add_argument("--version", action="version", version=f"kneestab {VERSION}")
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    parser.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    # the same flags after the subcommand; SUPPRESS keeps one given before it
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help=DEBUG_HELP)
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                        help=QUIET_HELP)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, module, help_text, description in SUBCOMMANDS:
        command = sub.add_parser(name, parents=[common], help=help_text,
                                 description=description, formatter_class=_HelpFormatter)
        module.add_arguments(command)
        command.set_defaults(func=module.run)
    return parser


def main(argv=None) -> int:
    """Run ``kneestab ARGV``; kneestab's own errors (a bad KNEESTAB_* setting included) and
    OSError end in one line ``kneestab: error: ...`` and exit status 2 (with --debug: the
    traceback)."""
    args = build_parser().parse_args(argv)
    _bar.QUIET = args.quiet
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return args.func(args)
    except (KneestabError, OSError) as exc:  # a clear one-line message, not a traceback
        if args.debug:
            raise
        print(f"kneestab: error: {exc}", file=sys.stderr)
        return 2


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Python warnings (a trial repaired, a fit that did not converge, ...) as the one line
    ``warning: ...`` on stderr, like every other warning of the command line."""
    _bar.write(f"warning: {message}")
