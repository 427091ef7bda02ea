"""kneestab analyze: stability and EMG agreement of a measured knee-bend trial."""
from __future__ import annotations

import argparse
import sys


def add_arguments(parser) -> None:
    """The options of ``kneestab analyze``."""
    parser.add_argument("trial", help="knee-bend trial (.csv or .c3d)")
    parser.add_argument("--knee", choices=("hinge", "mcr"), help="knee model (default: the "
                        "parameter file's, else hinge)")
    parser.add_argument("--flexor", choices=("mono", "bi", "bi_geometric"),
                        help="flexor model (default: the parameter file's, else mono)")
    parser.add_argument("--params", help="parameter file (.toml or .json), e.g. from "
                        "kneestab fit")
    parser.add_argument("--out", default="out/analyze",
                        help="output folder (default out/analyze)")
    parser.add_argument("--hip", help="C3D: hip marker label")
    parser.add_argument("--ankle", help="C3D: ankle marker label")
    parser.add_argument("--force", help="C3D: 'platform' or an analog channel label")
    parser.add_argument("--mvc", action="append", metavar="MUSCLE=FILE",
                        help="MVC recording of one muscle (repeatable); EMG without one is "
                        "normalised to its own peak, with a warning")
    parser.add_argument("--mvc-interval", type=_interval, default=1.0,
                        help="MVC interval START,STOP (s), or a duration: the best window of "
                        "that length (default 1.0)")
    parser.add_argument("--cutoff-markers", type=float, default=6.0,
                        help="low-pass cut-off for markers / leg extension (Hz, default 6)")
    parser.add_argument("--cutoff-force", type=float, default=20.0,
                        help="low-pass cut-off for the force (Hz, default 20)")


def run(args) -> int:
    """Run ``kneestab analyze``; returns the exit status."""
    from kneestab.data import read_trial
    from kneestab.errors import InputError
    from kneestab.report.analysis import write_report
    from kneestab.studies.analysis import analyze

    model, mass_in_params = _model_from(args)
    c3d = {k: v for k, v in (("hip", args.hip), ("ankle", args.ankle), ("force", args.force))
           if v is not None}
    trial = read_trial(args.trial, model=model, **c3d)
    if not hasattr(trial, "FG"):
        raise InputError(f"{args.trial} is a leg-press trial; analyze takes a knee-bend trial "
                         "(use kneestab fit for leg-press trials)")
    print(f"analysing {trial.name} ({trial.t.size} samples, {len(trial.emg)} EMG channels) "
          f"with {model!r} ...", file=sys.stderr, flush=True)
    result = analyze(trial, model, mvc=_mvc_amplitudes(args, trial.emg),
                     cutoff_markers=args.cutoff_markers, cutoff_force=args.cutoff_force,
                     mass_from_params=mass_in_params)
    paths = write_report(result, args.out)
    s = result.result.summary()
    print(f"{trial.name}: stable and feasible {s['fraction_stable_and_feasible']:.1%} of the "
          f"trial, {len(result.cycles)} cycles, {len(result.warnings)} warning(s)")
    for a in result.agreements:
        print(f"  EMG {a.muscle} ({a.group}): r = {a.pearson_r:.2f}, best lag "
              f"{1000 * a.best_lag:.0f} ms")
    for w in result.warnings:
        print(f"  warning: {w}")
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _model_from(args):
    """The Model of --knee/--flexor/--params (the file's [model] table unless overridden)."""
    from kneestab.core import Model
    from kneestab.data import all_parameter_names, legpress_only_names, read_params
    params, model = read_params(args.params) if args.params else ({}, {})
    knee = args.knee or model.get("knee", "hinge")
    flexor = args.flexor or model.get("flexor", "mono")
    params = {k: v for k, v in params.items() if k not in legpress_only_names()}
    known = Model(knee, flexor).params
    unused = sorted(k for k in params if k not in known and k in all_parameter_names())
    if unused:  # e.g. hinge geometry from a leg-press fit, analysed with the MCR knee
        print(f"note: {args.params}: parameters of other variants not used by knee={knee}, "
              f"flexor={flexor}: {', '.join(unused)}", file=sys.stderr)
    params = {k: v for k, v in params.items() if k not in unused}
    return Model(knee, flexor, **params), bool(args.params and "m" in params)


def _mvc_amplitudes(args, muscles) -> dict:
    from kneestab.data import read_trial
    from kneestab.data.emg import mvc_amplitude
    from kneestab.errors import InputError
    out = {}
    for item in args.mvc or []:
        muscle, sep, path = item.partition("=")
        if not sep or not muscle or not path:
            raise InputError(f"--mvc {item!r}: use --mvc MUSCLE=FILE (e.g. "
                             "vastus_lateralis=mvc_vl.csv)")
        rec = read_trial(path) if not path.lower().endswith(".csv") else _emg_csv(path)
        if muscle not in rec.emg:
            raise InputError(f"--mvc {item}: {path} has no EMG of {muscle!r} (it has "
                             f"{', '.join(rec.emg) or 'none'})")
        interval = args.mvc_interval
        out[muscle] = mvc_amplitude(rec.emg[muscle], rec.rate, interval, t0=float(rec.t[0]))
    return out


def _emg_csv(path):
    from kneestab.data import read_emg_csv
    return read_emg_csv(path)


def _interval(text: str):
    """'1.0,2.0' -> (1.0, 2.0); '0.5' -> 0.5 (the best window of that length)."""
    try:
        parts = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give START,STOP or a duration (s)") from None
    if len(parts) == 1:
        return parts[0]
    if len(parts) == 2:
        return tuple(parts)
    raise argparse.ArgumentTypeError(f"{text!r}: give START,STOP or a duration (s)")
