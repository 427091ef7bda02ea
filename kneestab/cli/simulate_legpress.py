"""kneestab simulate-legpress: a synthetic leg-press trial (CSV) of the identification model."""
from __future__ import annotations

from pathlib import Path


def add_arguments(parser) -> None:
    """The options of ``kneestab simulate-legpress``."""
    parser.add_argument("--load", type=float, default=85.0, help="load mass (kg)")
    parser.add_argument("--inclination-deg", type=float, default=90.0,
                        help="inclination of the sledge (deg; 90: vertical)")
    parser.add_argument("--kind", choices=("concentric", "isometric"), default="concentric")
    parser.add_argument("--x0", type=float, default=0.6, help="start leg extension (m)")
    parser.add_argument("--duration", type=float, default=1.5, help="at most this long (s)")
    parser.add_argument("--rate", type=float, default=500.0, help="sampling rate (Hz)")
    parser.add_argument("--noise-force", type=float, default=0.0, help="force noise SD (N)")
    parser.add_argument("--noise-position", type=float, default=0.0,
                        help="position noise SD (m)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise")
    parser.add_argument("--params", help="parameter file (.toml or .json)")
    parser.add_argument("--out", required=True, help="CSV file to write")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace --out if it exists")


def run(args) -> int:
    """Run ``kneestab simulate-legpress``; returns the exit status."""
    import math

    from kneestab import legpress
    from kneestab.cli._out import prepare_out_file
    from kneestab.data import read_params, write_csv

    prepare_out_file(args.out, args.overwrite)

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
