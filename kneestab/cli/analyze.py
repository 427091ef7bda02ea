"""kneestab analyze: stability and EMG agreement of a measured knee-bend trial.

Everything ``read_trial`` can be told is an option here, so that a lab's own C3D or CSV file
can be read as it was recorded. The body mass is, in this order, ``--mass``, the trial's own
(C3D ``SUBJECT:MASS``, CSV ``# mass:``), the parameter file's ``m`` (README, Measured trials).
"""
from __future__ import annotations

import argparse
import sys

from kneestab.cli._out import add_out_arguments, command_line, prepare_out

#: options that only C3D files can take (flag -> attribute, value meaning "not given")
C3D_ONLY = {"--hip": ("hip", None), "--ankle": ("ankle", None), "--vertical": ("vertical", "auto"),
            "--horizontal": ("horizontal", "auto"), "--force": ("force", "auto"),
            "--emg": ("emg", None), "--max-gap": ("max_gap", None)}


def add_arguments(parser) -> None:
    """The options of ``kneestab analyze``."""
    parser.add_argument("trial", help="knee-bend trial (.csv or .c3d)")
    model = parser.add_argument_group("model")
    model.add_argument("--knee", choices=_variants()[0],
                       help="knee model (default: the parameter file's, else hinge)")
    model.add_argument("--flexor", choices=_variants()[1],
                       help="flexor model (default: the parameter file's, else mono)")
    model.add_argument("--params", help="parameter file (.toml or .json), e.g. from "
                       "kneestab fit")
    add_out_arguments(parser, "out/analyze")

    add_reading_arguments(parser.add_argument_group("reading the trial"))

    emg = parser.add_argument_group("EMG")
    emg.add_argument("--emg-group", action="append", metavar="MUSCLE=GROUP",
                     help="extensor or flexor, for an EMG channel whose name does not say it "
                     "(repeatable); channels of no group are left out with a warning")
    emg.add_argument("--mvc", action="append", metavar="MUSCLE=FILE",
                     help="MVC recording of one muscle (repeatable); EMG without one is "
                     "normalised to its own peak, with a warning")
    emg.add_argument("--mvc-interval", type=_interval, default=1.0,
                     help="MVC interval START,STOP (s), or a duration: the best window of "
                     "that length")

    add_filter_arguments(parser.add_argument_group("filters"))


def add_reading_arguments(trial, emg: bool = True) -> None:
    """The options of read_trial (C3D and CSV) on the argument group ``trial``."""
    from kneestab.data.processing import MAX_GAP_FRAMES
    trial.add_argument("--mass", type=float, help="body mass (kg); overrides the trial's and "
                       "the parameter file's")
    trial.add_argument("--start", type=float, help="analyse from this time (s, the file's "
                       "time base)")
    trial.add_argument("--end", type=float, help="analyse up to this time (s)")
    trial.add_argument("--force-sign", choices=("auto", "1", "-1"), default="auto",
                       help="sign of the vertical force: auto makes its median positive")
    trial.add_argument("--hip", help="C3D: hip marker label")
    trial.add_argument("--ankle", help="C3D: ankle marker label")
    trial.add_argument("--vertical", choices=("auto", "x", "y", "z"), default="auto",
                       help="C3D: vertical axis; auto finds it from gravity (the force "
                       "platforms' weight, else hip above ankle), a given one is checked")
    trial.add_argument("--horizontal", choices=("auto", "x", "y", "z"), default="auto",
                       help="C3D: horizontal axis of the sagittal plane; auto: the one of the "
                       "larger hip sway")
    trial.add_argument("--force", default="auto",
                       help="C3D: vertical force: auto (every force platform summed, else an "
                       "analog channel named Fz...), sum, platform number(s) such as 2 or 1,2 "
                       "(summed), or an analog channel label")
    if emg:
        trial.add_argument("--emg", action="append", metavar="MUSCLE=LABEL",
                           help="C3D: EMG channel of a muscle (repeatable); without it every "
                           "channel labelled EMG... or named after a knee muscle is read")
    trial.add_argument("--max-gap", type=int, metavar="FRAMES",
                       help=f"C3D: longest marker gap filled by spline (default "
                       f"{MAX_GAP_FRAMES} frames)")


def add_filter_arguments(filters) -> None:
    """The low-pass cut-offs of the trial's processing on the argument group ``filters``."""
    from kneestab.data.processing import CUTOFF_FORCE, CUTOFF_MARKERS
    filters.add_argument("--cutoff-markers", type=float, default=CUTOFF_MARKERS,
                         help="low-pass cut-off for markers / leg extension (Hz)")
    filters.add_argument("--cutoff-force", type=float, default=CUTOFF_FORCE,
                         help="low-pass cut-off for the force (Hz)")


def _variants():
    from kneestab.core import FLEXORS, KNEES
    return KNEES, FLEXORS


def run(args) -> int:
    """Run ``kneestab analyze``; returns the exit status."""
    from kneestab.data import read_trial
    from kneestab.report.analysis import FILES, write_report
    from kneestab.studies.analysis import analyze

    out = prepare_out(args.out, FILES, args.overwrite)
    model, params_mass = model_from(args.params, args.knee, args.flexor)
    trial = read_trial(args.trial, expect="knee_bend", model=model,
                       **trial_options(args, params_mass))
    groups = pairs(args.emg_group, "--emg-group", "MUSCLE=GROUP", "vastus_lateralis=extensor")
    print(f"analysing {trial.name} ({trial.t.size} samples, {len(trial.emg)} EMG channels) "
          f"with {model!r} ...", file=sys.stderr, flush=True)
    result = analyze(trial, model, mvc=_mvc_amplitudes(args, trial.emg), groups=groups,
                     cutoff_markers=args.cutoff_markers, cutoff_force=args.cutoff_force)
    paths = write_report(result, out, formats=args.format, command=command_line())
    s = result.result.summary()
    print(f"{trial.name}: stable and feasible {s['fraction_stable_and_feasible']:.1%} of the "
          f"trial ({result.plausibility.short()}), {len(result.cycles)} cycles, "
          f"{len(result.warnings)} warning(s)")
    for a in result.agreements:
        print(f"  EMG {a.muscle} ({a.group}): {a}")
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0


def trial_options(args, fallback_mass) -> dict:
    """read_trial's options from the command line (the C3D-only ones refused for CSV)."""
    from kneestab.errors import InputError
    options = {"mass": args.mass, "fallback_mass": fallback_mass, "start": args.start,
               "end": args.end,
               "force_sign": args.force_sign if args.force_sign == "auto"
               else int(args.force_sign)}
    if not str(args.trial).lower().endswith(".c3d"):
        given = [flag for flag, (attr, unset) in C3D_ONLY.items()
                 if getattr(args, attr, unset) != unset]
        if given:
            raise InputError(f"{', '.join(given)} apply to C3D files only; {args.trial} is "
                             "read as CSV (columns time, leg_extension or hip_x, hip_z, "
                             "ankle_x, ankle_z, force_z, emg_<muscle>)")
        return options
    emg = pairs(getattr(args, "emg", None), "--emg", "MUSCLE=LABEL",
                "vastus_lateralis='EMG 3'")
    return {**options, "hip": args.hip, "ankle": args.ankle, "vertical": args.vertical,
            "horizontal": args.horizontal, "force": args.force,
            "emg": emg if emg else "auto",
            **({"max_gap": args.max_gap} if args.max_gap is not None else {})}


def pairs(items, option: str, form: str, example: str) -> dict:
    """``KEY=VALUE`` items of a repeatable option -> dict (a bad one names the option)."""
    from kneestab.errors import InputError
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip().strip("'\"")
        if not sep or not key or not value:
            raise InputError(f"{option} {item!r}: use {option} {form} (e.g. {example})")
        out[key] = value
    return out


def model_from(params_file, knee, flexor):
    """The Model of --knee/--flexor/--params (the file's [model] table unless overridden) and
    the parameter file's body mass m (None without one)."""
    from kneestab.core import Model
    from kneestab.data import all_parameter_names, legpress_only_names, read_params
    params, model = read_params(params_file) if params_file else ({}, {})
    knee = knee or model.get("knee", "hinge")
    flexor = flexor or model.get("flexor", "mono")
    params = {k: v for k, v in params.items() if k not in legpress_only_names()}
    known = Model(knee, flexor).params
    unused = sorted(k for k in params if k not in known and k in all_parameter_names())
    if unused:  # e.g. hinge geometry from a leg-press fit, analysed with the MCR knee
        print(f"note: {params_file}: parameters of other variants not used by knee={knee}, "
              f"flexor={flexor}: {', '.join(unused)}", file=sys.stderr)
    params = {k: v for k, v in params.items() if k not in unused}
    return Model(knee, flexor, **params), params.get("m")


def _mvc_amplitudes(args, muscles) -> dict:
    from kneestab.data import read_emg_csv, read_trial
    from kneestab.data.emg import mvc_amplitude
    from kneestab.errors import InputError
    out = {}
    for muscle, path in pairs(args.mvc, "--mvc", "MUSCLE=FILE",
                              "vastus_lateralis=mvc_vl.csv").items():
        rec = read_emg_csv(path) if path.lower().endswith(".csv") else read_trial(path)
        if muscle not in rec.emg:
            raise InputError(f"--mvc {muscle}={path}: {path} has no EMG of {muscle!r} (it has "
                             f"{', '.join(rec.emg) or 'none'})")
        out[muscle] = mvc_amplitude(rec.emg[muscle], rec.rate, args.mvc_interval,
                                    t0=float(rec.t[0]))
    return out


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
