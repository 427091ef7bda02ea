"""The demo subject and the whole method on it, offline: fit -> analyze -> compare.

The subject is synthetic, made by kneestab itself from the default parameters with noise
(``kneestab.demo.subject``; ``python -m kneestab.demo`` regenerates the shipped files in
``kneestab/demo/data/``): three leg-press trials (25 kg and 85 kg concentric, one isometric)
and a knee-bend trial with EMG of an extensor and a flexor, each in CSV and C3D, and an MVC
recording of each muscle. Because the EMG is generated from the model's own activations, its agreement
with the prediction shows the pipeline working, not the model being right.
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from kneestab._progress import ProgressFn, report


def data_dir() -> Path:
    """The folder of the shipped demo subject's files."""
    return Path(str(resources.files("kneestab.demo").joinpath("data")))


def run(out, *, samples: int = 400, progress: ProgressFn | None = None) -> dict:
    """fit -> analyze -> compare on the shipped subject; reports into ``out``.

    ``progress(done, total, message)`` hears of each step (``total`` 3) and its results, one
    line of text per ``message``."""
    def say(done: int, message: str) -> None:
        report(progress, done, 3, message)

    from kneestab import legpress
    from kneestab.core import Model
    from kneestab.data import read_emg_csv, read_trial
    from kneestab.data.emg import mvc_amplitude
    from kneestab.data.paramfile import read_params
    from kneestab.demo.subject import ANALYSIS_VARIANT, LEG_PRESS
    from kneestab.report import write_analysis_report, write_comparison_report, write_fit_report
    from kneestab.studies.analysis import analyze
    from kneestab.studies.compare import compare

    data, out = data_dir(), Path(out)
    subject, _ = read_params(data / "subject.toml")
    geometry = {k: v for k, v in subject.items() if k != "m"}

    say(0, "1/3 fit: leg-press identification of fiso_e, vmax_e, pmax_e, activation rate")
    trials = [read_trial(data / f"{name}.csv") for name, *_ in LEG_PRESS]
    start = {k: 0.6 * v["default"] for k, v in legpress.parameter_info().items()
             if k in legpress.fitted_names()}  # 40 % off, to show it converges
    fit = legpress.fit_legpress(trials, start=start, fixed=geometry)
    say(1, fit.table())
    fitted_file = write_fit_report(fit, out / "fit", subject,
                                        "kneestab demo fit")["parameters"]

    say(1, "2/3 analyze: the knee-bend trial with the fitted muscle parameters")
    params, _ = read_params(fitted_file)
    # the leg press's hinge geometry and activation rate are not parameters of MCR-bi
    model = Model(*ANALYSIS_VARIANT)
    model = model.with_params(**{k: v for k, v in params.items() if k in model.params})
    bends = read_trial(data / "bends.c3d")
    mvc = {}
    for muscle in bends.emg:
        rec = read_emg_csv(data / f"mvc_{muscle}.csv")
        mvc[muscle] = mvc_amplitude(rec.emg[muscle], rec.rate, 1.0, t0=float(rec.t[0]))
    analysis = analyze(bends, model, mvc=mvc)
    write_analysis_report(analysis, out / "analyze")
    s = analysis.result.summary()
    say(2, f"   {model!r}: stable and feasible {s['fraction_stable_and_feasible']:.0%} of "
             f"the trial, {len(analysis.cycles)} cycles; " + "; ".join(
                 f"EMG {a.muscle}: {a}"
                 for a in analysis.agreements))
    for w in analysis.warnings:
        say(2, f"   warning: {w}")

    say(2, "3/3 compare: the four variants on the default knee bend, with the fitted "
             "muscle parameters")
    muscles = {k: v for k, v in params.items() if k in ("m", "fiso_e", "vmax_e", "pmax_e")}
    comparison = compare(samples=samples, params=muscles,
                         progress=lambda i, n, _: say(2, f"   variant study {i}/{n}"))
    write_comparison_report(comparison, out / "compare")
    say(3, "   " + comparison.headline()["statement"])
    for v in comparison.variants:
        flo = v.cycle.floquet if v.cycle else None
        say(3, f"   {v.label:9s} stable and feasible {v.ok.mean():5.1%}; Floquet spectral "
                 f"radius {flo.spectral_radius if flo else float('nan'):.3g}")
    return {"fit": fit, "analysis": analysis, "comparison": comparison}
