"""Command line: ``kneestab build | params | demo | compare`` (also ``python -m kneestab``)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _build(args) -> int:
    from . import backend
    for variant in backend.artefacts().variants:
        be = backend.backend_for(variant)
        where = getattr(be, "library", None)
        print(f"{variant:20s} {be.name}" + (f" ({where})" if where else ""), flush=True)
        backend.dynamics_for(variant)  # Eq. 10 for simulation, compiled likewise
    return 0


def _format_summary(model, s: dict) -> str:
    lo_e, hi_e = s["Ee_range"]
    lo_f, hi_f = s["Ef_range"]
    cases = ", ".join(f"{c}: {f:.0%}" for c, f in s["fraction_case"].items())
    return "\n".join([
        f"{model!r}, {s['samples']} samples over the cycle",
        f"  stable (a1 < 0, a2 < 0)        {s['fraction_stable']:6.1%}",
        f"  feasible (activations in [0,1]) {s['fraction_feasible']:6.1%}",
        f"  stable and feasible            {s['fraction_stable_and_feasible']:6.1%}",
        f"  Table 1 cases                  {cases}",
        f"  Ee range                       {lo_e:.3f} .. {hi_e:.3f}",
        f"  Ef range                       {lo_f:.3f} .. {hi_f:.3f}",
        f"  max Re(lambda)                 {s['max_real_eigenvalue']:.3g} 1/s",
    ])


def _demo(args) -> int:
    from . import Model, knee_bend
    from .io import atomic_write_json, save_figure
    from .plots import trajectory_figure

    model = Model(knee="hinge", flexor="mono")
    t, X, V, FG = knee_bend(args.samples, m=model.params["m"], g=model.params["g"])
    res = model.evaluate(X, V, FG, t=t)
    summary = res.summary()
    print("default knee bend X = 0.76 - 0.09 cos(2 pi 1.5 t) m, FG = m (Xddot + g)")
    print(_format_summary(model, summary))
    out = Path(args.out)
    fig = trajectory_figure(res)
    fig_path = save_figure(fig, out / "demo_hinge_mono.png", dpi=120)
    json_path = atomic_write_json(out / "demo_hinge_mono.json",
                                  {"model": repr(model), "params": dict(model.params),
                                   "summary": {k: v for k, v in summary.items()}})
    print(f"figure: {fig_path}\nsummary: {json_path}")
    return 0


def parameter_table(knee: str = "hinge", flexor: str = "mono") -> str:
    """Markdown table of every parameter: name, default, unit, meaning, source."""
    from . import Model
    rows = ["| name | default | unit | meaning | source |", "|---|---|---|---|---|"]
    for info in Model(knee, flexor).parameter_info.values():
        rows.append(f"| `{info.name}` | {info.default:.6g} | {info.unit} | {info.description} "
                    f"| {info.source} |")
    return "\n".join(rows)


def _params(args) -> int:
    print(parameter_table(args.knee, args.flexor))
    return 0


def _compare(args) -> int:
    import numpy as np

    from functools import partial

    from .compare import compare, write_report
    from .errors import InputError
    from .sweeps import print_progress

    options = {"dynamics": not args.no_dynamics,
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="kneestab", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("build", help="compile every variant's kernels and dynamics (once, into the cache)").set_defaults(
        func=_build)
    params = sub.add_parser("params", help="table of parameters, defaults, units, sources")
    params.add_argument("--knee", default="hinge")
    params.add_argument("--flexor", default="mono")
    params.set_defaults(func=_params)
    cmp = sub.add_parser("compare", help="the four variants of the paper and why they fail")
    cmp.add_argument("--out", default="out/compare", help="output folder (default out/compare)")
    cmp.add_argument("--samples", type=int, default=600,
                     help="samples over one default knee bend (without --trajectory)")
    cmp.add_argument("--trajectory", help="CSV with a header line t,X,V,FG (SI units; one "
                     "cycle without its end point)")
    cmp.add_argument("--no-dynamics", action="store_true",
                     help="skip the Floquet multipliers and perturbation responses")
    cmp.set_defaults(func=_compare)
    demo = sub.add_parser("demo", help="default knee bend with the hinge model")
    demo.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    demo.add_argument("--samples", type=int, default=600, help="samples over one cycle")
    demo.set_defaults(func=_demo)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except Exception as exc:  # a clear one-line message, not a traceback, for users
        from .errors import KneestabError
        if isinstance(exc, KneestabError):
            print(f"kneestab: error: {exc}", file=sys.stderr)
            return 2
        raise
