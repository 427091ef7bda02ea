"""kneestab compare: the four variants of the paper and why they fail - on the default knee
bend or on one's own, with one's own subject.

The trajectory is, in this order: ``--trial`` (a measured knee bend, read and processed as
``kneestab analyze`` does, then cut to one cycle), ``--trajectory`` (a CSV of t, X, V, FG),
or the default sinusoidal knee bend.
"""
from __future__ import annotations

from kneestab.cli._bar import Progress, note
from kneestab.cli._out import add_out_arguments, command_line, prepare_out

LABEL = "compare"
#: measured on the project's 2-core machine with the defaults (600 samples, all four
#: variants, 2026-12-17): 85 s with two workers
NO_OPTIMUM_HELP = ("skip the optimal co-activation (IPOPT; measured on a 2-core machine at "
                   "600 samples: 8-18 s per variant; the comparison takes about 1.5 min on "
                   "two cores with it)")
#: the columns of --trajectory, with their units
TRAJECTORY_COLUMNS = {"t": "s", "X": "m", "V": "m/s", "FG": "N"}


def add_arguments(parser) -> None:
    """The options of ``kneestab compare``."""
    from kneestab.cli import analyze
    add_out_arguments(parser, "out/compare")
    parser.add_argument("--params", help="parameter file (.toml or .json) of the subject, "
                        "e.g. from kneestab fit; its values replace the defaults in every "
                        "variant that has them")
    parser.add_argument("--knee", choices=("hinge", "mcr"),
                        help="compare only the variants with this knee (default: both)")
    parser.add_argument("--flexor", choices=("mono", "bi"),
                        help="compare only the variants with this flexor (default: both)")
    source = parser.add_argument_group("trajectory (default: the default knee bend)")
    source.add_argument("--samples", type=int, default=600,
                        help="samples over one default knee bend")
    source.add_argument("--trajectory", help="CSV with the header line t,X,V,FG (SI units: "
                        "s, m, m/s, N; one cycle without its end point; further columns are "
                        "ignored, '#' lines are comments)")
    source.add_argument("--trial", help="knee-bend trial (.csv or .c3d), read and filtered "
                        "as kneestab analyze does; one cycle of it is compared (--cycle)")
    source.add_argument("--cycle", default="median",
                        help="with --trial: which cycle, a number (1, 2, ...) or 'median' (the "
                        "cycle of median duration: a typical bend, not an average that no "
                        "bend followed)")
    analyze.add_reading_arguments(parser.add_argument_group(
        "reading --trial (as kneestab analyze)"), emg=False)
    analyze.add_filter_arguments(parser.add_argument_group("filtering --trial"))
    study = parser.add_argument_group("study")
    study.add_argument("--no-dynamics", action="store_true",
                       help="skip the Floquet multipliers and perturbation responses")
    study.add_argument("--no-optimum", action="store_true", help=NO_OPTIMUM_HELP)
    study.add_argument("--workers", type=int, default=None,
                       help="processes that study the variants side by side (default: one "
                       "per core, at most one per variant)")


def run(args) -> int:
    """Run ``kneestab compare``; returns the exit status."""
    import numpy as np

    from kneestab.errors import InputError
    from kneestab.report.compare import FILES, write_report
    from kneestab.studies.compare import compare

    out = prepare_out(args.out, FILES, args.overwrite)
    if args.trial and args.trajectory:
        raise InputError("give --trial or --trajectory, not both")
    params = _params(args.params, args.knee, args.flexor)
    options = {"dynamics": not args.no_dynamics, "optimum": not args.no_optimum,
               "knee": args.knee, "flexor": args.flexor, "params": params,
               "progress": None, "workers": args.workers}
    if args.trial:
        t, X, V, FG, mass, how = trial_cycle(args, params)
        note(f"compare: {how}")
        options["params"] = {**params, "m": mass}   # the trial's, by analyze's precedence
    with Progress(LABEL) as options["progress"]:
        if args.trial:
            comparison = compare(t, X, V, FG, **options)
        elif args.trajectory:
            comparison = compare(*read_trajectory(args.trajectory), **options)
        else:
            comparison = compare(samples=args.samples, **options)
    paths = write_report(comparison, out, formats=args.format, command=command_line())
    print(comparison.headline()["statement"])
    for v in comparison.variants:
        print(f"  {v.label:9s} stable and feasible {v.ok.mean():6.1%} of the cycle, "
              f"max Re(lambda) {np.nanmax(v.result.eig[:, 0].real):.3g} 1/s; "
              f"{v.plausibility.short()}")
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _params(path, knee, flexor) -> dict:
    """The parameter file's values that the variants compared have (leg-press-only entries
    and the [model] table left out; those of other variants, e.g. the hinge's with --knee
    mcr, left out with a note)."""
    if not path:
        return {}
    from kneestab.core import Model
    from kneestab.data import legpress_only_names, read_params
    from kneestab.studies.compare import PAPER_VARIANTS
    params, _ = read_params(path)
    params = {k: v for k, v in params.items() if k not in legpress_only_names()}
    known = set().union(*(Model(*k).params for k in PAPER_VARIANTS
                          if knee in (None, k[0]) and flexor in (None, k[1])))
    unused = sorted(k for k in params if k not in known)
    if unused:
        note(f"note: {path}: parameters not used by the variants compared: "
             f"{', '.join(unused)}")
    return {k: v for k, v in params.items() if k in known}


def trial_cycle(args, params: dict):
    """One cycle of ``--trial`` (:func:`kneestab.studies.compare.trial_cycle`): t, X, V, FG,
    the body mass and a sentence saying which cycle and why."""
    from kneestab.cli.analyze import trial_options
    from kneestab.data import read_trial
    from kneestab.errors import InputError
    from kneestab.studies.compare import trial_cycle as cycle_of
    trial = read_trial(args.trial, expect="knee_bend", **trial_options(args, params.get("m")))
    cycle = args.cycle
    if cycle != "median":
        try:
            cycle = int(cycle)
        except ValueError:
            raise InputError(f"--cycle {args.cycle!r}: give a number or 'median'") from None
    c = cycle_of(trial, cycle, cutoff_markers=args.cutoff_markers,
                 cutoff_force=args.cutoff_force, g=params.get("g", 9.81))
    return c.t, c.X, c.V, c.FG, c.mass, c.description


def read_trajectory(path):
    """t, X, V, FG from a --trajectory CSV (:data:`TRAJECTORY_COLUMNS`), or one line saying
    what is wrong with it."""
    import warnings

    import numpy as np

    from kneestab.errors import InputError
    form = "a CSV with the header line t,X,V,FG (s, m, m/s, N)"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")   # NumPy's complaints become the one line below
            data = np.genfromtxt(path, delimiter=",", names=True, comments="#",
                                 invalid_raise=True)
    except OSError as exc:
        raise InputError(f"--trajectory {path}: cannot be read ({exc})") from None
    except (ValueError, UserWarning, RuntimeWarning) as exc:
        raise InputError(f"--trajectory {path}: is not {form} ({str(exc).splitlines()[0]})"
                         ) from None
    names = data.dtype.names or ()
    missing = [c for c in TRAJECTORY_COLUMNS if c not in names]
    if missing:
        raise InputError(f"--trajectory {path}: lacks the column(s) {', '.join(missing)}; "
                         f"give {form} (its header: {', '.join(names) or 'none'})")
    data = np.atleast_1d(data)
    columns = []
    for c, unit in TRAJECTORY_COLUMNS.items():
        values = np.asarray(data[c], dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            raise InputError(f"--trajectory {path}: column {c} ({unit}) is not a finite number "
                             f"in data row {int(np.argmax(bad)) + 1}")
        columns.append(values)
    if columns[0].size < 3:
        raise InputError(f"--trajectory {path}: has {columns[0].size} row(s); a cycle needs "
                         "many samples")
    return columns
