"""kneestab params: the table of parameters, defaults, units and sources."""
from __future__ import annotations


def add_arguments(parser) -> None:
    parser.add_argument("--knee", default="hinge")
    parser.add_argument("--flexor", default="mono")


def run(args) -> int:
    from kneestab.report import parameter_table
    print(parameter_table(args.knee, args.flexor))
    return 0
