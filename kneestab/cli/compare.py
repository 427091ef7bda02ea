"""kneestab compare: the four variants of the paper and why they fail - on the default knee
bend or on one's own, with one's own subject.

The trajectory is, in this order: ``--trial`` (a measured knee bend, read and processed as
``kneestab analyze`` does, then cut to one cycle), ``--trajectory`` (a CSV of t, X, V, FG),
or the default sinusoidal knee bend.
"""
from __future__ import annotations

import sys

from kneestab._progress import print_progress
from kneestab.cli._out import add_out_arguments, prepare_out

LABEL = "compare: variant studies"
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
    study.add_argument("--no-optimum", action="store_true",
                       help="skip the optimal co-activation (IPOPT, about 10-20 s per variant)")


def progress(done: int, total: int, message: str) -> None:
    """The study's progress as one line of stderr, rewritten in place:
    ``compare: variant studies 3/8 (38%)`` (each step's ``message`` goes to the log)."""
    print_progress(done, total, LABEL)


def run(args) -> int:
    """Run ``kneestab compare``; returns the exit status."""
    import numpy as np

    from kneestab.errors import InputError
    from kneestab.report.compare import FILES, write_report
    from kneestab.studies.compare import compare

    out = prepare_out(args.out, FILES, args.overwrite)
    if args.trial and args.trajectory:
        raise InputError("give --trial or --trajectory, not both")
    params = _params(args.params)
    options = {"dynamics": not args.no_dynamics, "optimum": not args.no_optimum,
               "knee": args.knee, "flexor": args.flexor, "params": params,
               "progress": progress}
    if args.trial:
        t, X, V, FG, mass, how = trial_cycle(args, params)
        print(f"compare: {how}", file=sys.stderr)
        options["params"] = {**params, "m": mass}   # the trial's, by analyze's precedence
        comparison = compare(t, X, V, FG, **options)
    elif args.trajectory:
        comparison = compare(*read_trajectory(args.trajectory), **options)
    else:
        comparison = compare(samples=args.samples, **options)
    paths = write_report(comparison, out)
    print(comparison.headline()["statement"])
    for v in comparison.variants:
        print(f"  {v.label:9s} stable and feasible {v.ok.mean():6.1%} of the cycle, "
              f"max Re(lambda) {np.nanmax(v.result.eig[:, 0].real):.3g} 1/s")
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _params(path) -> dict:
    """The parameter file's values (leg-press-only entries and the [model] table left out)."""
    if not path:
        return {}
    from kneestab.data import legpress_only_names, read_params
    params, _ = read_params(path)
    return {k: v for k, v in params.items() if k not in legpress_only_names()}


def trial_cycle(args, params: dict):
    """t, X, V, FG of one cycle of ``--trial`` (read and filtered as analyze does), the body
    mass, and a sentence saying which cycle and why."""
    import numpy as np

    from kneestab.cli.analyze import trial_options
    from kneestab.data import read_trial
    from kneestab.data.processing import detect_cycles, knee_bend_kinematics
    from kneestab.errors import InputError, NoCycleError
    trial = read_trial(args.trial, expect="knee_bend", **trial_options(args, params.get("m")))
    g = params.get("g", 9.81)
    kin = knee_bend_kinematics(trial, args.cutoff_markers, args.cutoff_force, g=g)
    cycles = detect_cycles(kin.t, kin.X)
    if not cycles:
        raise NoCycleError(f"{args.trial}: no complete knee-bend cycle found; compare needs one")
    durations = [kin.t[b] - kin.t[a] for a, b in cycles]
    if args.cycle == "median":
        k = int(np.argsort(durations)[(len(cycles) - 1) // 2])
        why = "the cycle of median duration"
    else:
        try:
            k = int(args.cycle) - 1
        except ValueError:
            raise InputError(f"--cycle {args.cycle!r}: give a number or 'median'") from None
        if not 0 <= k < len(cycles):
            raise InputError(f"--cycle {args.cycle}: {args.trial} has {len(cycles)} cycle(s), "
                             "numbered from 1")
        why = "as asked (--cycle)"
    a, b = cycles[k]
    sl = slice(a, b)            # one cycle without its end point, as --trajectory
    how = (f"{trial.name}: cycle {k + 1} of {len(cycles)} ({why}), "
           f"{kin.t[a]:.3g}-{kin.t[b]:.3g} s, {durations[k]:.3g} s long, body mass "
           f"{kin.mass:g} kg ({trial.source.details.get('mass', 'the trial')})")
    return kin.t[sl] - kin.t[a], kin.X[sl], kin.V[sl], kin.FG[sl], kin.mass, how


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
