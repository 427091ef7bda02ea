"""kneestab params: the table of parameters, defaults, units and sources."""
from __future__ import annotations


def add_arguments(parser) -> None:
    """The options of ``kneestab params``."""
    parser.add_argument("--knee", default="hinge")
    parser.add_argument("--flexor", default="mono")


def run(args) -> int:
    """Run ``kneestab params``; returns the exit status."""
    from kneestab.report import parameter_table
    print(parameter_table(args.knee, args.flexor))
    return 0
