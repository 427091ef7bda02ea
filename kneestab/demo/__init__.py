"""The demo subject and the whole method on it, offline: fit -> analyze -> compare.

The subject is synthetic, made by kneestab itself from the default parameters with noise
(``make_subject``; ``python -m kneestab.demo`` regenerates the shipped files in
``kneestab/demo/data/``): three leg-press trials (25 kg and 85 kg concentric, one isometric)
and a knee-bend trial with EMG of an extensor and a flexor, each in CSV and C3D, and an MVC
recording of each muscle. Because the EMG is generated from the model's own activations, its agreement
with the prediction shows the pipeline working, not the model being right.
"""
from __future__ import annotations

import math
import sys
from importlib import resources
from pathlib import Path

#: the demo subject: default geometry and muscles, 75 kg; leg press on a vertical sledge
SUBJECT = {"mass": 75.0, "inclination_deg": 90.0, "rate_legpress": 500.0,
           "rate_bends": 1000.0, "cycles": 5, "noise_force": 5.0, "noise_position": 5e-4}
LEG_PRESS = (("press_25kg", 25.0, "concentric", 0.60), ("press_85kg", 85.0, "concentric", 0.60),
             ("press_isometric", 85.0, "isometric", 0.70))
ANALYSIS_VARIANT = ("mcr", "bi")


def data_dir() -> Path:
    return Path(str(resources.files("kneestab.demo").joinpath("data")))


def make_subject(out) -> dict[str, Path]:
    """Write the demo subject's files into ``out`` (deterministic: fixed seeds)."""
    from kneestab import legpress
    from kneestab.demo import synthetic
    from kneestab.core import Model
    from kneestab.data.paramfile import write_params
    from kneestab.data import write_csv, write_emg_csv, write_knee_bend_c3d, write_leg_press_c3d

    out = Path(out)
    paths = {}
    geometry = {k: Model().params[k] for k in ("lo", "lu", "ko", "ku", "r")}
    paths["subject"] = write_params(out / "subject.toml", {**geometry, "m": SUBJECT["mass"]},
                                    provenance={"source": "kneestab.demo: synthetic subject, "
                                                "default parameters"})
    for seed, (name, load, kind, X0) in enumerate(LEG_PRESS, start=1):
        trial = legpress.simulate_legpress(
            geometry, load, math.radians(SUBJECT["inclination_deg"]), X0,
            1.0 if kind == "isometric" else 1.5, SUBJECT["rate_legpress"], kind=kind,
            noise=(SUBJECT["noise_force"], SUBJECT["noise_position"]), seed=seed, name=name)
        paths[name] = write_csv(trial, out / f"{name}.csv", precision=7, skip_arrays=True)
        paths[f"{name}_c3d"] = write_leg_press_c3d(trial, out / f"{name}.c3d", skip_arrays=True)
    model = Model(*ANALYSIS_VARIANT, m=SUBJECT["mass"])
    bends = synthetic.knee_bend_trial(model, cycles=SUBJECT["cycles"],
                                      rate=SUBJECT["rate_bends"], seed=7, name="bends")
    paths["bends_csv"] = write_csv(bends, out / "bends.csv", precision=7)
    paths["bends_c3d"] = write_knee_bend_c3d(bends, out / "bends.c3d")
    for muscle in bends.emg:
        paths[f"mvc_{muscle}"] = write_emg_csv(synthetic.mvc_recording(muscle),
                                               out / f"mvc_{muscle}.csv", precision=7)
    return paths


def run(out, *, samples: int = 400, progress=print) -> dict:
    """fit -> analyze -> compare on the shipped subject; reports into ``out``."""
    from kneestab import legpress
    from kneestab.report import write_analysis_report, write_comparison_report, write_fit_report
    from kneestab.studies.analysis import analyze
    from kneestab.studies.compare import compare
    from kneestab.core import Model
    from kneestab.data.paramfile import read_params
    from kneestab.data.processing import mvc_amplitude
    from kneestab.data import read_emg_csv, read_trial

    data, out = data_dir(), Path(out)
    subject, _ = read_params(data / "subject.toml")
    geometry = {k: v for k, v in subject.items() if k != "m"}

    progress("1/3 fit: leg-press identification of fiso_e, vmax_e, pmax_e, activation rate")
    trials = [read_trial(data / f"{name}.csv") for name, *_ in LEG_PRESS]
    start = {k: 0.6 * v["default"] for k, v in legpress.parameter_info().items()
             if k in legpress.fitted_names()}  # 40 % off, to show it converges
    fit = legpress.fit_legpress(trials, start=start, fixed=geometry)
    progress(fit.summary())
    fitted_file = write_fit_report(fit, out / "fit", subject,
                                        "kneestab demo fit")["parameters"]

    progress("2/3 analyze: the knee-bend trial with the fitted muscle parameters")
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
    progress(f"   {model!r}: stable and feasible {s['fraction_stable_and_feasible']:.0%} of "
             f"the trial, {len(analysis.cycles)} cycles; " + "; ".join(
                 f"EMG {a.muscle}: r = {a.r_at_best_lag:.2f} at {1000 * a.best_lag:.0f} ms"
                 for a in analysis.agreements))
    for w in analysis.warnings:
        progress(f"   warning: {w}")

    progress("3/3 compare: the four variants on the default knee bend, with the fitted "
             "muscle parameters")
    muscles = {k: v for k, v in params.items() if k in ("m", "fiso_e", "vmax_e", "pmax_e")}
    comparison = compare(samples=samples, params=muscles,
                         progress=lambda i, n: progress(f"   variant study {i}/{n}"))
    write_comparison_report(comparison, out / "compare")
    progress("   " + comparison.headline()["statement"])
    for v in comparison.variants:
        flo = v.cycle.floquet if v.cycle else None
        progress(f"   {v.label:9s} stable and feasible {v.ok.mean():5.1%}; Floquet spectral "
                 f"radius {flo.spectral_radius if flo else float('nan'):.3g}")
    return {"fit": fit, "analysis": analysis, "comparison": comparison}


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else data_dir()
    for path in make_subject(target).values():
        print(path)
