"""kneestab explore: the paper's question across a parameter space, on Dask.

``kneestab explore STUDY.toml`` reads and checks the study (before any work), starts a local
Dask cluster (one worker process per core) or connects to ``--scheduler``, screens every
parameter set of the study in chunks, stores the rows in ``--out``/rows as they come (Parquet),
and writes the report (explore.md, .html, .json and figures) from the stored rows. Run again
with the same study and ``--out``, it resumes where it stopped; ``--report-only`` rewrites the
report from what is stored. ``kneestab explore --example`` prints a study file to start from.
"""
from __future__ import annotations

import sys

from kneestab.cli._bar import Progress, note
from kneestab.cli._out import command_line

LABEL = "explore"


def add_arguments(parser) -> None:
    """The options of ``kneestab explore``."""
    parser.add_argument("study", nargs="?", help="study file (TOML; --example prints one)")
    parser.add_argument("--out", default="out/explore",
                        help="the study's folder: its rows (Parquet) and report; an "
                        "interrupted study run again into it resumes")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the rows of another study stored in --out")
    parser.add_argument("--scheduler", metavar="ADDRESS", nargs="?", const="",
                        help="run on the Dask cluster of this scheduler (tls://host:8786 or "
                        "tcp://host:8786; e.g. dask-jobqueue's cluster.scheduler_address) "
                        "instead of a local one; with no ADDRESS, the study file's "
                        "[scheduler] address. A scheduler is trusted code execution in both "
                        "directions (its workers run what this sends, this unpickles what "
                        "they return): use only a cluster you trust, and TLS across machines")
    tls = parser.add_argument_group("TLS to the scheduler (distributed.Security; tls:// "
                                    "addresses need them, default: the study file's "
                                    "[scheduler] table)")
    tls.add_argument("--tls-ca-file", metavar="PEM",
                     help="the CA that signed the cluster's certificates")
    tls.add_argument("--tls-cert", metavar="PEM", help="this client's certificate")
    tls.add_argument("--tls-key", metavar="PEM",
                     help="this client's private key (unless inside --tls-cert)")
    parser.add_argument("--workers", type=int,
                        help="worker processes of the local cluster (default: one per core)")
    parser.add_argument("--no-dashboard", action="store_true",
                        help="no Dask dashboard for the local cluster (default: served at "
                        "http://127.0.0.1:8787/status, or another free port)")
    parser.add_argument("--stop-after", type=int, metavar="CHUNKS",
                        help="compute at most this many chunks now (run again to go on)")
    parser.add_argument("--report-only", action="store_true",
                        help="write the report from the stored rows, computing nothing")
    parser.add_argument("--example", action="store_true",
                        help="print an example study file and exit")
    parser.add_argument("--format", action="extend", metavar="FORMAT",
                        type=lambda text: text.split(","),
                        help="figure format: png (300 dpi), svg or pdf (default png)")


EXAMPLE = """\
# kneestab explore study file: the four variants of the paper over the tier-A box
name = "tier A"
variants = ["hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi"]
method = "sobol"     # sobol | lhs | sobol_indices | morris | optimise
sets = 4096          # parameter sets (a power of 2 keeps Sobol' points balanced)
seed = 1
samples = 200        # samples per cycle of the knee bend
chunk = 256          # parameter sets per Dask task
tier = "A"           # the plausibility tier the report's statistics are over (A, B, C)

[parameters]
box = true           # every coordinate of the tier-A box (kneestab.core.parameter_space)
# fiso_e = [15000, 25000]                # absolute, SI
# rho_e = {relative = [0.8, 1.2]}        # times the default
# flexion_opt_e = {degrees = [40, 100]}  # an angle in degrees
# lo = 0.45                              # fixed

[trajectory]
# frequency = [1.2, 1.5]

[metrics]
floquet = false      # Floquet spectral radius of the whole-cycle candidates

[optimise]           # method = "optimise": the best set of one variant inside a tier
variant = "mcr_bi"
tier = "B"
maxiter = 40
popsize = 12

# [scheduler]        # used with `--scheduler` (no address); paths relative to this file
# address = "tls://head-node:8786"
# tls_ca_file = "certs/ca.pem"
# tls_client_cert = "certs/client.pem"
# tls_client_key = "certs/client-key.pem"
"""


def scheduler_of(args, study):
    """The ``Remote`` to run on (``--scheduler``, ``--tls-*``, the study's ``[scheduler]``),
    or None for a local cluster."""
    from kneestab.errors import InputError
    from kneestab.studies.explore.run import remote
    from kneestab.studies.explore.study import TLS_OPTIONS
    table = study.scheduler
    given = dict(zip(TLS_OPTIONS, (args.tls_ca_file, args.tls_cert, args.tls_key)))
    given = {k: v for k, v in given.items() if v is not None}
    address = args.scheduler
    if address is None:
        if given:
            raise InputError("--tls-ca-file, --tls-cert and --tls-key are for --scheduler "
                             "tls://host:port")
        if table is not None and table.address:
            note(f"explore: the study file names the scheduler {table.address}; running on "
                 "a local cluster (give --scheduler to use it)")
        return None
    if address == "":
        if table is None or not table.address:
            raise InputError("--scheduler without an address takes the study file's "
                             "[scheduler] address, and it has none: give --scheduler "
                             "tls://host:port")
        address = table.address
    return remote(address, **(given or (table.tls if table is not None else {})))


def run(args) -> int:
    """Run ``kneestab explore``; returns the exit status."""
    from kneestab.errors import InputError
    from kneestab.report.bundle import figure_formats
    from kneestab.report.explore import write_report
    from kneestab.studies.explore import explore, read_store_study, read_study
    from kneestab.studies.explore.analysis import analyse
    if args.example:
        sys.stdout.write(EXAMPLE)
        return 0
    formats = figure_formats(args.format) if args.format else None
    if args.report_only:
        study = read_store_study(args.out)
        if args.study and read_study(args.study).digest != study.digest:
            raise InputError(f"--report-only: {args.out} holds the rows of another study than "
                             f"{args.study}; give that study's --out, or leave out the file")
    elif not args.study:
        raise InputError("give a study file (kneestab explore --example prints one), or "
                         "--report-only to report what --out holds")
    else:
        study = read_study(args.study)
    if args.workers is not None and args.scheduler is not None:
        raise InputError("--workers sizes the local cluster; with --scheduler the cluster "
                         "is the scheduler's")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: give at least 1")
    scheduler = None if args.report_only else scheduler_of(args, study)
    if not args.report_only:
        if study.method == "optimise":
            from kneestab.cli._out import prepare_out
            from kneestab.report.explore import OPTIMUM_FILES, write_optimum_report
            from kneestab.studies.explore.optimise import optimise
            out = prepare_out(args.out, OPTIMUM_FILES, args.overwrite)
            with Progress(LABEL) as progress:
                best = optimise(study, scheduler=scheduler, workers=args.workers,
                                dashboard=not args.no_dashboard, progress=progress)
            paths = write_optimum_report(best, out, formats=formats, command=command_line())
            print(best.statement())
            print("report: " + ", ".join(str(p) for p in paths.values()))
            return 0
        with Progress(LABEL) as progress:
            info = explore(study, args.out, scheduler=scheduler, workers=args.workers,
                           dashboard=not args.no_dashboard, overwrite=args.overwrite,
                           progress=progress, stop_after=args.stop_after)
        note(f"explore: {info.computed} chunk(s) computed, {info.resumed} found stored, "
             f"{info.seconds:.1f} s on {info.workers} worker(s)")
    analysis = analyse(args.out)
    paths = write_report(analysis, args.out, formats=formats, command=command_line())
    print(analysis.statement())
    if not analysis.complete:
        print(f"incomplete: {analysis.sets} of the study's sets are stored; run the same "
              "command again to go on")
    print("report: " + ", ".join(str(p) for p in paths.values()))
    return 0
