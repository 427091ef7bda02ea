"""kneestab demo: the whole method on the shipped synthetic subject (fit -> analyze ->
compare)."""
from __future__ import annotations

from pathlib import Path

from kneestab.cli._bar import Progress
from kneestab.cli._out import add_out_arguments, command_line, prepare_out


def add_arguments(parser) -> None:
    """The options of ``kneestab demo``."""
    add_out_arguments(parser, "out/demo")
    parser.add_argument("--samples", type=int, default=400,
                        help="samples over one default knee bend in the comparison")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes that study the compared variants side by side "
                        "(default: one per core, at most one per variant)")
    parser.add_argument("--data-dir", action="store_true",
                        help="print the folder of the shipped demo subject's files (trials in "
                        "CSV and C3D, MVC recordings, subject.toml) and exit")


def run(args) -> int:
    """Run ``kneestab demo``; returns the exit status."""
    from kneestab import demo

    if args.data_dir:
        print(demo.data_dir())
        return 0
    from kneestab.report import analysis, compare, legpress
    for folder, files in (("fit", legpress.FILES), ("analyze", analysis.FILES),
                          ("compare", compare.FILES)):
        prepare_out(Path(args.out) / folder, files, args.overwrite)
    print(f"kneestab demo: the synthetic subject in {demo.data_dir()}", flush=True)
    with Progress("demo") as progress:
        results = demo.run(args.out, samples=args.samples, progress=progress,
                           formats=args.format, command=command_line(), workers=args.workers)
    for line in demo.narrative(results):
        print(line, flush=True)
    print(f"reports: {Path(args.out) / 'fit'}, {Path(args.out) / 'analyze'}, "
          f"{Path(args.out) / 'compare'}")
    return 0
