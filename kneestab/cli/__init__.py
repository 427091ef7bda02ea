"""kneestab: can muscles alone stabilise a knee bend? (Wagner & Blickhan 2003)

Subcommands: build, params, demo, compare, analyze, fit, simulate-legpress, derive
(also ``python -m kneestab``). Errors end with a one-line message and exit status 2;
``--debug`` shows the traceback.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _build(args) -> int:
    from kneestab.kernels import artefacts, backend_for, dynamics_for
    for variant in artefacts().variants:
        be = backend_for(variant)
        where = getattr(be, "library", None)
        print(f"{variant:20s} {be.name}" + (f" ({where})" if where else ""), flush=True)
        dynamics_for(variant)  # Eq. 10 for simulation, compiled likewise
    return 0


def _demo(args) -> int:
    """The whole method on the shipped synthetic subject: fit -> analyze -> compare."""
    from kneestab import demo

    print(f"kneestab demo: the synthetic subject in {demo.data_dir()}", flush=True)
    demo.run(args.out, samples=args.samples, progress=lambda msg: print(msg, flush=True))
    print(f"reports: {Path(args.out) / 'fit'}, {Path(args.out) / 'analyze'}, "
          f"{Path(args.out) / 'compare'}")
    return 0


def _params(args) -> int:
    from kneestab.report import parameter_table
    print(parameter_table(args.knee, args.flexor))
    return 0


def _compare(args) -> int:
    import numpy as np

    from functools import partial

    from kneestab.report.compare import write_report
    from kneestab.studies.compare import compare
    from kneestab.errors import InputError
    from kneestab.studies.sweeps import print_progress

    options = {"dynamics": not args.no_dynamics, "optimum": not args.no_optimum,
               "progress": partial(print_progress, label="compare: variant studies")}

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


def _model_from(args):
    """The Model of --knee/--flexor/--params (the file's [model] table unless overridden)."""
    from kneestab.core.model import Model
    from kneestab.data.paramfile import read_params
    from kneestab.data.paramfile import all_parameter_names, legpress_only_names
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
    from kneestab.errors import InputError
    from kneestab.data.processing import mvc_amplitude
    from kneestab.data.trials import read_trial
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
    from kneestab.data.trials import read_emg_csv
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


def _analyze(args) -> int:
    from kneestab.report.analysis import write_report
    from kneestab.studies.analysis import analyze
    from kneestab.data.trials import read_trial

    model, mass_in_params = _model_from(args)
    c3d = {k: v for k, v in (("hip", args.hip), ("ankle", args.ankle), ("force", args.force))
           if v is not None}
    trial = read_trial(args.trial, model=model, **c3d)
    if not hasattr(trial, "FG"):
        from kneestab.errors import InputError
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


def _fit(args) -> int:
    from kneestab import legpress
    from kneestab.errors import InputError
    from kneestab.data.paramfile import read_params
    from kneestab.data.trials import LegPressTrial, read_trial

    params = read_params(args.params)[0] if args.params else {}
    names = set(legpress.parameter_info())
    fitted = legpress.fitted_names()
    start = {k: v for k, v in params.items() if k in fitted}
    fixed = {k: v for k, v in params.items() if k in names and k not in fitted
             and k not in ("load_mass", "inclination", "initial_activation")}
    trials = []
    for path in args.trials:
        trial = read_trial(path)
        if not isinstance(trial, LegPressTrial):
            raise InputError(f"{path} is not a leg-press trial (columns time, leg_extension, "
                             "force; metadata load_mass, inclination_deg, kind)")
        trials.append(trial)
    print(f"fitting {', '.join(fitted)} to {len(trials)} trial(s) ...", file=sys.stderr,
          flush=True)
    fit = legpress.fit_legpress(trials, start=start, fixed=fixed,
                                max_iterations=args.max_iterations, verbose=True)
    geometry = {k: v for k, v in fixed.items() if k in ("lo", "lu", "ko", "ku", "r", "g")}
    from kneestab.report.legpress import write_report
    paths = write_report(fit, args.out, geometry)
    summary = fit.summary()
    print(summary)
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0 if fit.converged else 3


def _simulate_legpress(args) -> int:
    import math

    from kneestab import legpress
    from kneestab.data.paramfile import read_params
    from kneestab.data.trials import write_csv

    params = read_params(args.params)[0] if args.params else {}
    names = set(legpress.parameter_info())
    params = {k: v for k, v in params.items() if k in names}
    noise = None if args.noise_force == 0 and args.noise_position == 0 else (
        args.noise_force, args.noise_position)
    trial = legpress.simulate_legpress(params, args.load, math.radians(args.inclination_deg),
                                       args.x0, args.duration, args.rate, kind=args.kind,
                                       noise=noise, seed=args.seed, name=Path(args.out).stem)
    path = write_csv(trial, args.out, skip_arrays=True)
    print(f"{trial.kind} leg-press trial, {args.load:g} kg at {args.inclination_deg:g} deg: "
          f"{trial.t.size} samples over {trial.t[-1] - trial.t[0]:.3g} s -> {path}")
    return 0


def _derive(args) -> int:
    import os
    import subprocess
    from kneestab.errors import KneestabError
    root = Path(__file__).resolve().parents[1]
    if not (root / "derivations" / "__main__.py").exists():
        raise KneestabError("kneestab derive needs a source checkout: derivations/ is not "
                            "installed with the package")
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    return subprocess.run([sys.executable, "-m", "derivations", *args.out], cwd=root,
                          env=env).returncode


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="kneestab", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show the traceback on errors")
    # the same flag after the subcommand; SUPPRESS keeps one given before it
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the traceback on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("build", parents=[common], help="compile every variant's kernels and dynamics (once, into the cache)").set_defaults(
        func=_build)
    params = sub.add_parser("params", parents=[common], help="table of parameters, defaults, units, sources")
    params.add_argument("--knee", default="hinge")
    params.add_argument("--flexor", default="mono")
    params.set_defaults(func=_params)
    cmp = sub.add_parser("compare", parents=[common], help="the four variants of the paper and why they fail")
    cmp.add_argument("--out", default="out/compare", help="output folder (default out/compare)")
    cmp.add_argument("--samples", type=int, default=600,
                     help="samples over one default knee bend (without --trajectory)")
    cmp.add_argument("--trajectory", help="CSV with a header line t,X,V,FG (SI units; one "
                     "cycle without its end point)")
    cmp.add_argument("--no-dynamics", action="store_true",
                     help="skip the Floquet multipliers and perturbation responses")
    cmp.add_argument("--no-optimum", action="store_true",
                     help="skip the optimal co-activation (IPOPT, about 10-20 s per variant)")
    cmp.set_defaults(func=_compare)
    demo = sub.add_parser("demo", parents=[common], help="the whole method on the shipped "
                          "synthetic subject: fit -> analyze -> compare")
    demo.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    demo.add_argument("--samples", type=int, default=400,
                      help="samples over one default knee bend in the comparison")
    demo.set_defaults(func=_demo)
    an = sub.add_parser("analyze", parents=[common],
                        help="stability and EMG agreement of a measured knee-bend trial",
                        description="Read a knee-bend trial (CSV or C3D), filter and "
                        "differentiate it, compute the minimal stabilising activations and "
                        "eigenvalues (per cycle and mean ± SD), compare them with the EMG, and "
                        "write analysis.md, analysis.json and figures into --out.")
    an.add_argument("trial", help="knee-bend trial (.csv or .c3d)")
    an.add_argument("--knee", choices=("hinge", "mcr"), help="knee model (default: the "
                    "parameter file's, else hinge)")
    an.add_argument("--flexor", choices=("mono", "bi", "bi_geometric"),
                    help="flexor model (default: the parameter file's, else mono)")
    an.add_argument("--params", help="parameter file (.toml or .json), e.g. from kneestab fit")
    an.add_argument("--out", default="out/analyze", help="output folder (default out/analyze)")
    an.add_argument("--hip", help="C3D: hip marker label")
    an.add_argument("--ankle", help="C3D: ankle marker label")
    an.add_argument("--force", help="C3D: 'platform' or an analog channel label")
    an.add_argument("--mvc", action="append", metavar="MUSCLE=FILE",
                    help="MVC recording of one muscle (repeatable); EMG without one is "
                    "normalised to its own peak, with a warning")
    an.add_argument("--mvc-interval", type=_interval, default=1.0,
                    help="MVC interval START,STOP (s), or a duration: the best window of that "
                    "length (default 1.0)")
    an.add_argument("--cutoff-markers", type=float, default=6.0,
                    help="low-pass cut-off for markers / leg extension (Hz, default 6)")
    an.add_argument("--cutoff-force", type=float, default=20.0,
                    help="low-pass cut-off for the force (Hz, default 20)")
    an.set_defaults(func=_analyze)
    fit = sub.add_parser("fit", parents=[common],
                         help="identify fiso_e, vmax_e, pmax_e and the activation rate from "
                         "leg-press trials",
                         description="Fit the leg-press model (Sust et al. 1997) to 1-8 trials "
                         "at once (concentric pushes against several loads, isometric trials). "
                         "Writes parameters.toml (readable by analyze --params), fit.md, "
                         "fit.json and fit.png into --out. Exit status 3 if the fit did not "
                         "converge.")
    fit.add_argument("trials", nargs="+", help="leg-press trials (.csv or .c3d)")
    fit.add_argument("--params", help="parameter file with the subject's hinge geometry (lo, lu, "
                     "ko, ku, r) and optional starting values")
    fit.add_argument("--out", default="out/fit", help="output folder (default out/fit)")
    fit.add_argument("--max-iterations", type=int, default=100,
                     help="bound on the optimiser's evaluations (default 100)")
    fit.set_defaults(func=_fit)
    slp = sub.add_parser("simulate-legpress", parents=[common],
                         help="write a synthetic leg-press trial (CSV) of the identification "
                         "model", description="Simulate one leg-press trial with the subject's "
                         "parameters (--params; defaults otherwise), with optional noise.")
    slp.add_argument("--load", type=float, default=85.0, help="load mass (kg, default 85)")
    slp.add_argument("--inclination-deg", type=float, default=90.0,
                     help="inclination of the sledge (deg, default 90: vertical)")
    slp.add_argument("--kind", choices=("concentric", "isometric"), default="concentric")
    slp.add_argument("--x0", type=float, default=0.6, help="start leg extension (m, "
                     "default 0.6)")
    slp.add_argument("--duration", type=float, default=1.5, help="at most this long (s)")
    slp.add_argument("--rate", type=float, default=500.0, help="sampling rate (Hz)")
    slp.add_argument("--noise-force", type=float, default=0.0, help="force noise SD (N)")
    slp.add_argument("--noise-position", type=float, default=0.0, help="position noise SD (m)")
    slp.add_argument("--seed", type=int, default=0)
    slp.add_argument("--params", help="parameter file (.toml or .json)")
    slp.add_argument("--out", required=True, help="CSV file to write")
    slp.set_defaults(func=_simulate_legpress)
    der = sub.add_parser("derive", parents=[common], help="regenerate generated/ from "
                         "derivations/ (same as make derive; needs the derive extra)")
    der.add_argument("out", nargs="*", help="output folder (default: generated/)")
    der.set_defaults(func=_derive)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except Exception as exc:  # a clear one-line message, not a traceback, for users
        from kneestab.errors import KneestabError
        if args.debug:
            raise
        if isinstance(exc, (KneestabError, OSError)):
            print(f"kneestab: error: {exc}", file=sys.stderr)
            return 2
        raise
