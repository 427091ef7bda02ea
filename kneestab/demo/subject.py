"""The demo subject's files, made by kneestab itself from the default parameters with noise
(deterministic: fixed seeds): three leg-press trials (25 kg and 85 kg concentric, one
isometric), a knee-bend trial with EMG of an extensor and a flexor, each in CSV and C3D, an MVC
recording of each muscle, and the subject's parameter file. ``python -m kneestab.demo``
rewrites the shipped copies in ``kneestab/demo/data/``; a test checks they are what this
module makes.
"""
from __future__ import annotations

import math
from pathlib import Path

#: the demo subject: default geometry and muscles, 75 kg; leg press on a vertical sledge
SUBJECT = {"mass": 75.0, "inclination_deg": 90.0, "rate_legpress": 500.0,
           "rate_bends": 1000.0, "cycles": 5, "noise_force": 5.0, "noise_position": 5e-4}
LEG_PRESS = (("press_25kg", 25.0, "concentric", 0.60), ("press_85kg", 85.0, "concentric", 0.60),
             ("press_isometric", 85.0, "isometric", 0.70))
ANALYSIS_VARIANT = ("mcr", "bi")


def make_subject(out) -> dict[str, Path]:
    """Write the demo subject's files into ``out`` (deterministic: fixed seeds)."""
    from kneestab import legpress
    from kneestab.core import Model
    from kneestab.data import write_csv, write_emg_csv, write_knee_bend_c3d, write_leg_press_c3d
    from kneestab.data.paramfile import write_params
    from kneestab.demo import synthetic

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
