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

from kneestab._progress import ProgressFn, Steps, checked

#: measured cost in seconds of the demo's own steps (2-core machine; the fit and the analysis
#: with their reports; the comparison's report without the dynamics' figures, a lower
#: bound), the progress weights; the comparison's are its own
#: (``kneestab.studies.compare.cost``)
COST = {"fit": 4.8, "analyze": 3.9, "report": 7.2}


def data_dir() -> Path:
    """The folder of the shipped demo subject's files."""
    return Path(str(resources.files("kneestab.demo").joinpath("data")))


def run(out, *, samples: int = 400, progress: ProgressFn | None = None, formats=None,
        command: str | None = None, workers: int | None = None) -> dict:
    """fit -> analyze -> compare on the shipped subject; reports into ``out``.

    ``progress(done, total, message)`` hears of each step, those of the comparison named as
    :func:`kneestab.studies.compare.compare` names them, weighted by their measured cost.
    ``formats``: the figures' formats (png, svg, pdf; default png); ``command``: the command
    line the reports name as their maker; ``workers``: the comparison's processes
    (:func:`kneestab.studies.compare.compare`; default: one per core).
    Returns ``{"fit", "analysis", "comparison"}``; :func:`narrative` says what they found."""
    from kneestab import legpress
    from kneestab.core import Model
    from kneestab.data import read_emg_csv, read_trial
    from kneestab.data.emg import mvc_amplitude
    from kneestab.data.paramfile import read_params
    from kneestab.demo.subject import ANALYSIS_VARIANT, LEG_PRESS
    from kneestab.report import write_analysis_report, write_comparison_report, write_fit_report
    from kneestab.studies.analysis import analyze
    from kneestab.studies.compare import compare, cost

    data, out = data_dir(), Path(out)
    subject, _ = read_params(data / "subject.toml")
    geometry = {k: v for k, v in subject.items() if k != "m"}

    plan = Steps(checked(progress), [("fit", COST["fit"]), ("analyze", COST["analyze"]),
                                     ("compare", cost()),
                                     ("report", COST["report"])])
    plan.start("fit", "1/3 fit: leg-press identification")
    trials = [read_trial(data / f"{name}.csv") for name, *_ in LEG_PRESS]
    start = {k: 0.6 * v["default"] for k, v in legpress.parameter_info().items()
             if k in legpress.fitted_names()}  # 40 % off, to show it converges
    fit = legpress.fit_legpress(trials, start=start, fixed=geometry)
    fitted_file = write_fit_report(fit, out / "fit", subject, "kneestab demo fit",
                                   formats=formats, command=command)["parameters"]

    plan.start("analyze", "2/3 analyze: the knee-bend trial")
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
    write_analysis_report(analysis, out / "analyze", formats=formats, command=command)
    muscles = {k: v for k, v in params.items() if k in ("m", "fiso_e", "vmax_e", "pmax_e")}
    comparison = compare(samples=samples, params=muscles, workers=workers,
                         progress=plan.within("compare", "3/3 compare: "))
    plan.start("report", "3/3 compare: writing the report")
    write_comparison_report(comparison, out / "compare", formats=formats, command=command)
    plan.finish("demo done")
    return {"fit": fit, "analysis": analysis, "comparison": comparison}


def narrative(results: dict) -> list[str]:
    """What :func:`run` found, one line of text per entry (the fit's table one entry)."""
    fit, analysis, comparison = results["fit"], results["analysis"], results["comparison"]
    s = analysis.result.summary()
    lines = ["1/3 fit: leg-press identification of fiso_e, vmax_e, pmax_e, activation rate",
             fit.table(),
             "2/3 analyze: the knee-bend trial with the fitted muscle parameters",
             f"   {analysis.model!r}: stable and feasible "
             f"{s['fraction_stable_and_feasible']:.0%} of the trial "
             f"({analysis.plausibility.short()}), {len(analysis.cycles)} cycles; "
             + "; ".join(f"EMG {a.muscle}: {a}" for a in analysis.agreements)]
    lines += [f"   warning: {w}" for w in analysis.warnings]
    lines += ["3/3 compare: the four variants on the default knee bend, with the fitted "
              "muscle parameters", "   " + comparison.headline()["statement"]]
    for v in comparison.variants:
        flo = v.cycle.floquet if v.cycle else None
        lines.append(f"   {v.label:9s} stable and feasible {v.ok.mean():5.1%}; Floquet "
                     f"spectral radius {flo.spectral_radius if flo else float('nan'):.3g}; "
                     f"{v.plausibility.short()}")
    return lines
