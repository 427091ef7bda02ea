"""kneestab fit: identify the extensor's muscle parameters and activation rate from leg-press
trials (exit status 3 if the fit did not converge)."""
from __future__ import annotations

from kneestab.cli._bar import Progress
from kneestab.cli._out import add_out_arguments, command_line, prepare_out


def add_arguments(parser) -> None:
    """The options of ``kneestab fit``."""
    parser.add_argument("trials", nargs="+", help="leg-press trials (.csv or .c3d)")
    parser.add_argument("--params", help="parameter file with the subject's hinge geometry "
                        "(lo, lu, ko, ku, r) and optional starting values")
    add_out_arguments(parser, "out/fit")
    parser.add_argument("--max-iterations", type=int, default=100,
                        help="bound on the optimiser's evaluations")


def run(args) -> int:
    """Run ``kneestab fit``; returns the exit status."""
    from kneestab import legpress
    from kneestab.data import read_params, read_trial
    from kneestab.report.legpress import FILES, write_report

    out = prepare_out(args.out, FILES, args.overwrite)
    params = read_params(args.params)[0] if args.params else {}
    names = set(legpress.parameter_info())
    fitted = legpress.fitted_names()
    start = {k: v for k, v in params.items() if k in fitted}
    fixed = {k: v for k, v in params.items() if k in names and k not in fitted
             and k not in ("load_mass", "inclination", "initial_activation")}
    # a knee-bend file is refused by its kind, before it is read, naming the file
    trials = [read_trial(path, expect="leg_press") for path in args.trials]
    with Progress(f"fit: {', '.join(fitted)}") as progress:
        fit = legpress.fit_legpress(trials, start=start, fixed=fixed,
                                    max_iterations=args.max_iterations, progress=progress)
    geometry = {k: v for k, v in fixed.items() if k in ("lo", "lu", "ko", "ku", "r", "g")}
    paths = write_report(fit, out, geometry, formats=args.format, command=command_line())
    print(fit.table())
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0 if fit.converged else 3
