"""A measured knee-bend trial end to end: kinematics, stability per cycle, EMG agreement,
report and command line (issue 5, §3-4)."""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

import kneestab
from kneestab.data import write_csv, write_emg_csv
from kneestab.data.emg import mvc_amplitude
from kneestab.demo import synthetic
from kneestab.errors import InputError
from kneestab.report.analysis import markdown, write_report
from kneestab.studies.analysis import analyze


@pytest.fixture(scope="module")
def subject():
    model = kneestab.Model("mcr", "bi")
    trial = synthetic.knee_bend_trial(model, cycles=4, emg_delay=0.06)
    mvcs = {m: synthetic.mvc_recording(m) for m in trial.emg}
    return model, trial, mvcs


def test_analysis_of_a_synthetic_trial(subject):
    model, trial, mvcs = subject
    amp = {m: mvc_amplitude(r.emg[m], r.rate, (0.7, 2.3)) for m, r in mvcs.items()}
    a = analyze(trial, model, mvc=amp)
    # the filtered kinematics reproduce the noise-free bend the trial was made from
    t, X, V, FG = kneestab.knee_bend(trial.t.size, cycles=4)
    inner = slice(300, -300)                               # away from the filter's edges
    assert np.abs(a.kinematics.X - X)[inner].max() < 1e-3
    assert np.abs(a.kinematics.V - V)[inner].max() < 0.02
    assert not a.kinematics.consistency.flagged
    # per-cycle stability equals the model's on the noise-free bend
    clean = model.evaluate(X, V, FG)
    d = a.to_dict()
    assert d["cycles"]["count"] >= 2
    frac = d["cycles"]["mean_sd"]["fraction_stable_and_feasible"]
    assert frac["mean"] == pytest.approx((clean.stable & clean.feasible).mean(), abs=0.03)
    # EMG: the extensor's envelope leads the prediction by about the delay it was made with
    ext = next(x for x in a.agreements if x.group == "extensor")
    assert 0.03 <= ext.best_lag <= 0.09 and ext.r_at_best_lag > 0.8
    assert all("%MVC" in how for how in d["emg"]["normalisation"].values())
    json.dumps(d, allow_nan=True)
    assert "## Predicted activation vs EMG" in markdown(a)


def test_warnings_say_what_is_doubtful(subject):
    model, trial, _ = subject
    a = analyze(trial, model.with_params(m=90.0))
    assert any(f"body mass 90 kg differs from the trial's {trial.mass:g} kg" in w
               and "the trial's is used" in w for w in a.warnings)
    assert a.model.params["m"] == trial.mass
    heavy = analyze(replace(trial, mass=90.0), model)   # FG carries 75 kg, not 90
    assert any("FG vs m(A+g)" in w or "force consistency" in w for w in heavy.warnings)
    assert any("no MVC recording" in w for w in a.warnings)


def test_emg_channels_of_no_muscle_group_are_left_out_with_a_warning(subject):
    model, trial, _ = subject
    emg = {**trial.emg, "1": trial.emg["vastus_lateralis"], "2": trial.emg["biceps_femoris"]}
    a = analyze(replace(trial, emg=emg), model)
    assert {x.muscle for x in a.agreements} == {"vastus_lateralis", "biceps_femoris"}
    assert "EMG 1, 2: the names say neither extensor nor flexor; left out (give the group: "\
           "groups={'1': 'extensor'}, --emg-group 1=extensor)" in a.warnings
    grouped = analyze(replace(trial, emg=emg), model, groups={"1": "extensor", "2": "flexor"})
    by_name = {x.muscle: x for x in grouped.agreements}
    assert by_name["1"].group == "extensor" and by_name["2"].group == "flexor"
    assert by_name["1"].pearson_r == pytest.approx(by_name["vastus_lateralis"].pearson_r)
    with pytest.raises(InputError, match=r"a muscle group given for muscle\(s\) soleus that "
                       "the trial has no EMG of"):
        analyze(trial, model, groups={"soleus": "flexor"})
    with pytest.raises(InputError, match="must be 'extensor' or 'flexor'"):
        analyze(trial, model, groups={"vastus_lateralis": "agonist"})


def test_report_files(subject, tmp_path):
    model, trial, _ = subject
    paths = write_report(analyze(trial, model), tmp_path)
    data = json.loads(paths["json"].read_text())
    assert {"inputs", "model", "stability", "cycles", "emg", "warnings",
            "force_consistency"} <= set(data)
    for name in ("trajectory", "force_consistency", "emg"):
        assert paths[name].read_bytes()[:4] == b"\x89PNG"


def test_analyze_command_end_to_end(subject, tmp_path):
    model, trial, mvcs = subject
    write_csv(trial, tmp_path / "bend.csv")
    args = [sys.executable, "-m", "kneestab", "analyze", str(tmp_path / "bend.csv"),
            "--knee", "mcr", "--flexor", "bi", "--out", str(tmp_path / "r"),
            "--mvc-interval", "0.7,2.3"]
    for m, rec in mvcs.items():
        write_emg_csv(rec, tmp_path / f"mvc_{m}.csv")
        args += ["--mvc", f"{m}={tmp_path / f'mvc_{m}.csv'}"]
    out = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "EMG vastus_lateralis (extensor)" in out.stdout
    data = json.loads((tmp_path / "r" / "analysis.json").read_text())
    assert data["model"]["knee"] == "mcr" and len(data["emg"]["agreement"]) == 2
    bad = subprocess.run([sys.executable, "-m", "kneestab", "analyze", str(tmp_path / "nope.csv")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("kneestab: error:")
    assert "Traceback" not in bad.stderr
    debug = subprocess.run([sys.executable, "-m", "kneestab", "--debug", "analyze",
                            str(tmp_path / "nope.csv")], capture_output=True, text=True,
                           timeout=120)
    assert debug.returncode != 0 and "Traceback" in debug.stderr
