"""kneestab compare: the four variants of the paper and why they fail."""
from __future__ import annotations

from kneestab._progress import print_progress

LABEL = "compare: variant studies"


def add_arguments(parser) -> None:
    """The options of ``kneestab compare``."""
    parser.add_argument("--out", default="out/compare",
                        help="output folder (default out/compare)")
    parser.add_argument("--samples", type=int, default=600,
                        help="samples over one default knee bend (without --trajectory)")
    parser.add_argument("--trajectory", help="CSV with a header line t,X,V,FG (SI units; one "
                        "cycle without its end point)")
    parser.add_argument("--no-dynamics", action="store_true",
                        help="skip the Floquet multipliers and perturbation responses")
    parser.add_argument("--no-optimum", action="store_true",
                        help="skip the optimal co-activation (IPOPT, about 10-20 s per variant)")


def progress(done: int, total: int, message: str) -> None:
    """The study's progress as one line of stderr, rewritten in place:
    ``compare: variant studies 3/8 (38%)`` (each step's ``message`` goes to the log)."""
    print_progress(done, total, LABEL)


def run(args) -> int:
    """Run ``kneestab compare``; returns the exit status."""
    import numpy as np

    from kneestab.errors import InputError
    from kneestab.report.compare import write_report
    from kneestab.studies.compare import compare

    options = {"dynamics": not args.no_dynamics, "optimum": not args.no_optimum,
               "progress": progress}

    if args.trajectory:
        try:
            data = np.genfromtxt(args.trajectory, delimiter=",", names=True)
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read trajectory {args.trajectory}: {exc}") from None
        missing = [c for c in ("t", "X", "V", "FG") if data.dtype.names is None
                   or c not in data.dtype.names]
        if missing:
            raise InputError(f"trajectory {args.trajectory} lacks the column(s) "
                             f"{', '.join(missing)} (header line: t,X,V,FG; SI units)")
        comparison = compare(data["t"], data["X"], data["V"], data["FG"], **options)
    else:
        comparison = compare(samples=args.samples, **options)
    paths = write_report(comparison, args.out)
    print(comparison.headline()["statement"])
    for v in comparison.variants:
        print(f"  {v.label:9s} stable and feasible {v.ok.mean():6.1%} of the cycle, "
              f"max Re(lambda) {np.nanmax(v.result.eig[:, 0].real):.3g} 1/s")
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0
