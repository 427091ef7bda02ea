"""Trial files (issue 5 §2): CSV and C3D round trips, examples, every corrupt-file case."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import kneestab
from kneestab import InputError, RangeError
from kneestab.data import (
    EmgRecording,
    KneeBendTrial,
    LegPressTrial,
    check_range,
    read_emg_csv,
    read_knee_bend_c3d,
    read_knee_bend_csv,
    read_leg_press_c3d,
    read_leg_press_csv,
    read_trial,
    write_csv,
    write_emg_csv,
    write_knee_bend_c3d,
    write_leg_press_c3d,
)
from kneestab.errors import TrialError, TrialRangeError

ezc3d = pytest.importorskip("ezc3d")

RATE = 1000.0


@pytest.fixture
def bend():
    """Two knee bends at 1 kHz (2001 samples) with two EMG channels and metadata."""
    rng = np.random.default_rng(5)
    n = 2001
    t = np.arange(n) / RATE
    _, X, _, FG = kneestab.knee_bend(n, cycles=n * 1.5 / RATE)
    emg = {"vastus_lateralis": rng.normal(0, 2e-4, n), "biceps_femoris": rng.normal(0, 5e-5, n)}
    return KneeBendTrial("s1_bend", t, X, FG, 75.5, emg,
                         {"subject": "S1", "session": 3, "height": 1.82, "barefoot": True})


@pytest.fixture
def press():
    t = np.arange(500) / RATE
    X = 0.62 + 0.2 * (1 - np.cos(np.pi * t / t[-1])) / 2
    F = 1500 + 300 * np.sin(3 * t)
    return LegPressTrial("press85", t, X, F, 85.0, math.radians(30.0), "concentric",
                         {"leg": "both"})


# --- CSV round trips --------------------------------------------------------------------------
def test_knee_bend_csv_round_trip_is_exact(bend, tmp_path):
    path = write_csv(bend, tmp_path / "bend.csv")
    back = read_trial(path)
    assert isinstance(back, KneeBendTrial)
    assert back.name == bend.name and back.mass == bend.mass
    assert back.metadata == bend.metadata
    assert isinstance(back.metadata["session"], int) and isinstance(back.metadata["height"], float)
    for a, b in ((back.t, bend.t), (back.X, bend.X), (back.FG, bend.FG)):
        assert np.array_equal(a, b)
    assert list(back.emg) == list(bend.emg)
    for m in bend.emg:
        assert np.array_equal(back.emg[m], bend.emg[m])
    assert back.source.format == "csv" and back.source.x_from == "leg_extension"
    assert back.metadata["barefoot"] is True
    assert back.source.lines[0] == 9  # comment, 6 metadata lines (name, mass, 4), header


def test_csv_round_trip_with_precision(bend, tmp_path):
    back = read_knee_bend_csv(write_csv(bend, tmp_path / "b.csv", precision=6))
    np.testing.assert_allclose(back.X, bend.X, rtol=5e-6)
    np.testing.assert_allclose(back.FG, bend.FG, rtol=5e-6)
    assert not np.array_equal(back.FG, bend.FG)  # really rounded


def test_leg_press_csv_round_trip(press, tmp_path):
    path = write_csv(press, tmp_path / "press.csv")
    text = path.read_text()
    assert "# inclination_deg: 30.0" in text and "# kind: concentric" in text
    back = read_trial(path)
    assert isinstance(back, LegPressTrial)
    assert (back.name, back.kind, back.load_mass) == ("press85", "concentric", 85.0)
    assert back.inclination == pytest.approx(math.radians(30.0), rel=1e-15)
    assert back.metadata == {"leg": "both"}
    assert np.array_equal(back.t, press.t) and np.array_equal(back.X, press.X)
    assert np.array_equal(back.F, press.F)
    assert read_leg_press_csv(path).kind == "concentric"


def test_nested_metadata_is_written_as_dotted_keys(press, tmp_path):
    press.metadata = {"truth": {"fiso_e": 3000.0, "vmax_e": 1.5}, "seed": 4}
    back = read_trial(write_csv(press, tmp_path / "p.csv"))
    assert back.metadata == {"truth.fiso_e": 3000.0, "truth.vmax_e": 1.5, "seed": 4}
    press.metadata["X_exact"] = press.X
    with pytest.raises(InputError, match="metadata 'X_exact' .* skip_arrays=True"):
        write_csv(press, tmp_path / "q.csv")
    assert "seed" in read_trial(write_csv(press, tmp_path / "q.csv", skip_arrays=True)).metadata


def test_emg_recording_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    rec = EmgRecording("mvc_vl", np.arange(300) / RATE, {"vl": rng.normal(0, 1e-3, 300)})
    back = read_emg_csv(write_emg_csv(rec, tmp_path / "mvc.csv"))
    assert back.name == "mvc_vl" and np.array_equal(back.emg["vl"], rec.emg["vl"])
    assert back.rate == pytest.approx(RATE)


def test_writer_rejects_bad_trials(bend, tmp_path):
    bad = KneeBendTrial("b", bend.t, bend.X, bend.FG[:-1], 75.0)
    with pytest.raises(InputError, match="FG has length 2000"):
        write_csv(bad, tmp_path / "x.csv")
    nan = KneeBendTrial("b", bend.t, bend.X.copy(), bend.FG, 75.0)
    nan.X[3] = np.nan
    with pytest.raises(InputError, match=r"trial 'b': X\[3\] = nan is not finite"):
        write_csv(nan, tmp_path / "x.csv")
    with pytest.raises(InputError, match="metadata 'obj' cannot be written .* list is not"):
        write_csv(KneeBendTrial("b", bend.t, bend.X, bend.FG, 75.0, metadata={"obj": [1]}),
                  tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()


# --- the README examples ----------------------------------------------------------------------
KNEE_BEND_EXAMPLE = """\
# kneestab knee-bend trial
# name: S1_bends_1
# mass: 75.2
# subject: S1
time,hip_x,hip_z,ankle_x,ankle_z,force_z,emg_vastus_lateralis,emg_biceps_femoris
0.000,0.112,0.842,0.100,0.080,737.9,0.000012,-0.000004
0.001,0.112,0.841,0.100,0.080,739.6,-0.000031,0.000007
0.002,0.113,0.840,0.100,0.080,741.8,0.000025,0.000002
"""
#: the README's example is three rows long; a trial needs enough samples to be filtered
KNEE_BEND_ROWS = "".join(f"{0.003 + 0.001 * i:.3f},0.113,0.840,0.100,0.080,741.8,0.0,0.0\n"
                         for i in range(16))

LEG_PRESS_EXAMPLE = """\
# kneestab leg-press trial
# name: press_85kg_1
# load_mass: 85
# inclination_deg: 30
# kind: concentric
time,leg_extension,force
0.000,0.6200,1250.0
0.001,0.6200,1262.5
0.002,0.6201,1281.0
"""


def test_readme_examples_read(tmp_path):
    (tmp_path / "short.csv").write_text(KNEE_BEND_EXAMPLE)
    with pytest.raises(TrialError, match=r"short\.csv: has 3 samples; filtering a trial .* "
                       "needs at least 16: the recording is too short"):
        read_trial(tmp_path / "short.csv")
    (tmp_path / "bend.csv").write_text(KNEE_BEND_EXAMPLE + KNEE_BEND_ROWS)
    (tmp_path / "press.csv").write_text(LEG_PRESS_EXAMPLE)
    b = read_trial(tmp_path / "bend.csv")
    assert b.name == "S1_bends_1" and b.mass == 75.2 and b.metadata == {"subject": "S1"}
    assert b.X[:3] == pytest.approx(np.hypot([0.012, 0.012, 0.013], [0.762, 0.761, 0.760]))
    assert list(b.emg) == ["vastus_lateralis", "biceps_femoris"]
    assert b.source.x_from == "hip_x, hip_z, ankle_x, ankle_z"
    p = read_trial(tmp_path / "press.csv")
    assert p.inclination == pytest.approx(math.pi / 6) and p.load_mass == 85.0


def test_extra_columns_are_listed_not_used(tmp_path):
    text = (KNEE_BEND_EXAMPLE + KNEE_BEND_ROWS).replace("force_z,", "force_z,force_x,").replace(
        "737.9,", "737.9,1.0,").replace("739.6,", "739.6,2.0,").replace("741.8,", "741.8,3.0,")
    (tmp_path / "b.csv").write_text(text)
    assert read_trial(tmp_path / "b.csv").source.ignored_columns == ("force_x",)


# --- corrupt CSV ------------------------------------------------------------------------------
BASE = """\
# mass: 75
time,leg_extension,force_z,emg_vl
0.000,0.70,700.0,0.001
0.001,0.71,710.0,0.002
0.002,0.72,720.0,0.003
0.003,0.73,730.0,0.004
""" + "".join(f"{0.004 + 0.001 * i:.3f},0.73,730.0,0.004\n" for i in range(16))
# data rows are lines 3-22 (the edits below are in lines 3-6)


def _edit(line: int, new: str | None) -> str:
    lines = BASE.splitlines()
    if new is None:
        del lines[line - 1]
    else:
        lines[line - 1] = new
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("text,match,line,column", [
    (BASE.replace(",force_z", ",force_y"), r"neither a 'force_z' column", 2, None),
    (BASE.replace("leg_extension", "hip_x,hip_z,ankle_x").replace(",0.70,", ",0,0.7,0,")
     .replace(",0.71,", ",0,0.71,0,").replace(",0.72,", ",0,0.72,0,")
     .replace(",0.73,", ",0,0.73,0,"), r"missing marker column 'ankle_z'", 2, "ankle_z"),
    (BASE.replace("leg_extension", "knee"), r"missing column 'leg_extension'.*columns are: "
     r"time, knee, force_z, emg_vl", 2, "leg_extension"),
    (_edit(5, "0.0005,0.72,720.0,0.003"), r"time 0.0005 s does not increase after 0.001 s on "
     r"line 4", 5, "time"),
    (_edit(6, "0.002,0.73,730.0,0.004"), r"does not increase", 6, "time"),
    (_edit(4, "0.001,,710.0,0.002"), r"empty value \(a gap", 4, "leg_extension"),
    (_edit(5, "0.002,0.72,NaN,0.003"), r"'NaN': NaN \(a gap", 5, "force_z"),
    (_edit(6, "0.003,0.73,730.0,abc"), r"'abc' is not a number", 6, "emg_vl"),
    (_edit(4, "0.001,inf,710.0,0.002"), r"not finite", 4, "leg_extension"),
    (_edit(5, "0.002,0.72,720.0"), r"has 3 fields, but the header \(line 2\) has 4", 5, None),
    (_edit(5, "# mass: 80"), r"comment line inside the data", 5, None),
    (_edit(1, "# weight: 75"), r"missing metadata 'mass' \(kg\)", None, None),
    (_edit(1, "# mass: heavy"), r"metadata 'mass' must be a finite number", 1, None),
    (_edit(1, "# mass: -75"), r"metadata 'mass' must be > 0 kg", 1, None),
    (BASE.replace("emg_vl", "force_z"), r"column name appears twice", 2, "force_z"),
    (BASE.replace("emg_vl", "emg_"), r"EMG column needs a muscle name", 2, "emg_"),
    ("# mass: 75\n# mass: 76\n" + BASE.split("\n", 1)[1], r"metadata 'mass' given twice", 2,
     None),
    ("# mass: 75\ntime,leg_extension,force_z\n", r"header but no data rows", 2, None),
    ("# mass: 75\ntime,leg_extension,force_z\n0,0.7,700\n", r"only one data row", 3, None),
    (BASE.replace(",", ";"), r"header is separated by semicolons", 2, None),
    ("# only comments\n", r"no header row", None, None),
    ("", r"no header row", None, None),
])
def test_corrupt_knee_bend_csv(tmp_path, text, match, line, column):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(TrialError, match=match) as info:
        read_trial(path)
    err = info.value
    assert err.file == str(path) and str(path) in str(err)
    assert err.line == line and err.column == column
    if line is not None:
        assert f"line {line}" in str(err)
    if column is not None:
        assert repr(column) in str(err)
    assert isinstance(err, InputError) and isinstance(err, ValueError)


def test_leg_extension_in_mm_is_rejected_with_its_line(tmp_path):
    path = tmp_path / "mm.csv"
    path.write_text(BASE.replace("0.72,720.0", "720.0,720.0"))
    with pytest.raises(TrialRangeError, match=r"line 5, column 'leg_extension': leg extension "
                       r"X = 720 m .* in mm instead of m\?") as info:
        read_trial(path)
    assert isinstance(info.value, RangeError)


LEG = LEG_PRESS_EXAMPLE


@pytest.mark.parametrize("text,match,line", [
    (LEG.replace("# kind: concentric\n", ""), r"missing metadata 'kind'", None),
    (LEG.replace("kind: concentric", "kind: eccentric"),
     r"'kind' must be concentric or isometric, got 'eccentric'", 5),
    (LEG.replace("# load_mass: 85\n", ""), r"missing metadata 'load_mass'", None),
    (LEG.replace("# inclination_deg: 30\n", ""), r"missing metadata 'inclination_deg'", None),
    (LEG.replace("inclination_deg: 30", "inclination_deg: 120"),
     r"'inclination_deg' must lie in \[-90, 90\] degrees, got 120", 4),
    (LEG.replace("leg_extension", "x"), r"missing column 'leg_extension'", 6),
    (LEG.replace("0.001,0.6200,1262.5", "0.001,0.6200,"), r"empty value", 8),
])
def test_corrupt_leg_press_csv(tmp_path, text, match, line):
    path = tmp_path / "press.csv"
    path.write_text(text)
    with pytest.raises(TrialError, match=match) as info:
        read_trial(path)
    assert info.value.line == line and str(path) in str(info.value)


def test_dispatch_and_unreadable_files(tmp_path):
    both = tmp_path / "both.csv"
    both.write_text(BASE.replace("emg_vl", "force"))
    with pytest.raises(TrialError, match="both 'force_z' .* and 'force'"):
        read_trial(both)
    bend = _write(tmp_path / "bend.csv", BASE)
    with pytest.raises(InputError, match=r"bend\.csv: option\(s\) hip do not apply to a "
                       r"knee-bend CSV \(a 'force_z' column\); options: end, fallback_mass, "
                       "force_sign, mass, model, start"):
        read_trial(bend, hip="RHIP")
    with pytest.raises(TrialError, match=r"unknown trial format '.txt'"):
        read_trial(tmp_path / "trial.txt")
    with pytest.raises(TrialError, match=r"missing\.csv: no such file"):
        read_trial(tmp_path / "missing.csv")
    with pytest.raises(TrialError, match="is a directory"):
        read_knee_bend_csv(tmp_path)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00\x81time")
    with pytest.raises(TrialError, match="not a UTF-8 text file"):
        read_trial(binary)
    with pytest.raises(TrialError, match="no 'emg_<muscle>' column"):
        read_emg_csv(_write(tmp_path / "e.csv", "time,x\n0,1\n0.001,2\n"))


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# --- range against the model ------------------------------------------------------------------
def test_check_range_names_line_and_value(model, tmp_path):
    lo, hi = model.valid_range
    path = _write(tmp_path / "far.csv", BASE.replace("0.72,720.0", f"{hi + 0.01:.3f},720.0"))
    read_trial(path)  # plausible in metres: only the model's range rejects it
    with pytest.raises(TrialRangeError, match=rf"line 5, column 'leg_extension': X = "
                       rf"{hi + 0.01:g} m .* outside the hinge knee's valid range .* more "
                       r"extended than the knee geometry allows") as info:
        read_trial(path, model=model)
    assert info.value.line == 5


def test_check_range_suggests_mm(model, bend):
    mm = KneeBendTrial("mm", bend.t, bend.X * 1000, bend.FG, 75.0)
    with pytest.raises(RangeError, match=r"trial 'mm', sample 0: X = 670 m .* in mm instead of m"):
        check_range(mm, model)
    cm = KneeBendTrial("cm", bend.t, bend.X * 100, bend.FG, 75.0)
    with pytest.raises(RangeError, match=r"X = 67 m .* in cm instead of m"):
        check_range(cm, model)
    check_range(bend, model)  # in range: no error


# --- C3D ----------------------------------------------------------------------------------------
def test_c3d_round_trip_force_platform(bend, tmp_path):
    path = write_knee_bend_c3d(bend, tmp_path / "bend.c3d", point_rate=200.0)
    back = read_trial(path)
    n = bend.t.size  # 2001 = 400 frames x 5 + 1: lossless length
    assert back.t.size == n and back.name == bend.name and back.mass == bend.mass
    assert back.metadata == bend.metadata
    np.testing.assert_allclose(back.t, bend.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.X, bend.X, rtol=1e-7, atol=0)      # float32, mm
    np.testing.assert_allclose(back.FG, bend.FG, rtol=1e-6, atol=0)
    for m in bend.emg:
        np.testing.assert_allclose(back.emg[m], bend.emg[m], rtol=1e-6, atol=1e-12)
    assert back.source.details["force_sign"] == -1.0  # Fz1 is the force on the plate
    assert back.source.details["force"].startswith("force platform 1")
    pts = read_trial(path, rate="points")
    assert pts.t.size == 401
    np.testing.assert_allclose(pts.X, bend.X[::5], rtol=1e-7)


def test_c3d_round_trip_analog_force(bend, tmp_path):
    path = write_knee_bend_c3d(bend, tmp_path / "a.c3d", point_rate=100.0, force="Fz",
                               hip="RHIP", ankle="RANK")
    back = read_knee_bend_c3d(path)  # auto: no platform -> analog 'Fz'; RHIP/RANK defaults
    assert back.source.details == {**back.source.details, "hip": "RHIP", "ankle": "RANK",
                                   "force": "analog 'Fz'", "force_sign": 1.0}
    np.testing.assert_allclose(back.FG, bend.FG, rtol=1e-6)
    assert set(back.emg) == set(bend.emg)
    with pytest.raises(TrialError, match="has no force platform .* analog labels: 'Fz', "
                       "'EMG_vastus_lateralis'"):
        read_knee_bend_c3d(path, force="platform")


def _raw_c3d(path, *, labels=("Subj:RHIP", "Subj:RANK"), units="mm", point_rate=100.0,
             ratio=10, n=300, analog=("Force.Fz1", "EMG VL", "EMG-BF"),
             analog_units=("kN", "mV", "V"), gap=None, mass=70.0, scale=1.0):
    """A C3D built directly with ezc3d (not through kneestab's writer): the hip sways
    horizontally and sits off the ankle mediolaterally; force in kN, EMG in mV and V."""
    t = np.arange(n) / point_rate
    X = 0.78 - 0.08 * np.cos(2 * np.pi * 1.5 * t)
    dx = 0.05 * np.sin(2 * np.pi * 1.5 * t)                  # sagittal offset, m
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([point_rate])
    c["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    pts = np.zeros((4, len(labels), n))
    pts[3] = 1
    s = 1000.0 * scale                                         # m -> file units
    pts[0, 0] = (0.2 + dx) * s
    pts[1, 0] = 0.3 * s                                        # mediolateral: ignored
    pts[2, 0] = (0.08 + np.sqrt(X ** 2 - dx ** 2)) * s
    pts[0, 1], pts[1, 1], pts[2, 1] = 0.2 * s, 0.1 * s, 0.08 * s
    if gap is not None:
        pts[:3, 0, gap] = np.nan
    c["data"]["points"] = pts
    ta = np.arange(n * ratio) / (point_rate * ratio)
    rng = np.random.default_rng(3)
    chans = {"Force.Fz1": 0.7 + 0.1 * np.sin(ta), "EMG VL": rng.normal(0, 0.2, ta.size),
             "EMG-BF": rng.normal(0, 1e-4, ta.size), "Fz": 700 + 0 * ta}
    c["parameters"]["ANALOG"]["RATE"]["value"] = np.array([point_rate * ratio])
    c["parameters"]["ANALOG"]["LABELS"]["value"] = list(analog)
    c["parameters"]["ANALOG"]["UNITS"]["value"] = list(analog_units)
    c["data"]["analogs"] = np.array([[chans.get(a, chans["EMG-BF"]) for a in analog]])
    if mass is not None:
        c.add_parameter("SUBJECT", "MASS", [mass])
    c.write(str(path))
    return t, X, ta, chans


def test_c3d_built_with_ezc3d(tmp_path):
    path = tmp_path / "raw.c3d"
    t, X, ta, chans = _raw_c3d(path)
    trial = read_trial(path, hip="RHIP", ankle="subj:rank", force="Force.Fz1")
    n = (t.size - 1) * 10 + 1
    np.testing.assert_allclose(trial.t, ta[:n], atol=1e-12)
    np.testing.assert_allclose(trial.X[::10], X, rtol=1e-6)   # mm -> m, sagittal x-z distance
    X_fine = 0.78 - 0.08 * np.cos(2 * np.pi * 1.5 * trial.t)  # cubic spline between frames
    np.testing.assert_allclose(trial.X, X_fine, atol=2e-5)
    np.testing.assert_allclose(trial.FG, 1000 * chans["Force.Fz1"][:n], rtol=1e-6)   # kN -> N
    assert set(trial.emg) == {"VL", "BF"}
    np.testing.assert_allclose(trial.emg["VL"], 1e-3 * chans["EMG VL"][:n], rtol=1e-6)
    assert trial.mass == 70.0 and trial.name == "raw"
    chosen = read_trial(path, hip="RHIP", ankle="RANK", force="Force.Fz1", emg={"vl": "EMG VL"},
                        mass=80.0)
    assert list(chosen.emg) == ["vl"] and chosen.mass == 80.0
    assert read_trial(path, hip="RHIP", ankle="RANK", force="Force.Fz1", emg=None).emg == {}


@pytest.mark.parametrize("build,options,error,match", [
    ({}, dict(hip="LHIP"), TrialError, r"label 'LHIP': unknown hip label \(option hip\); labels "
     r"in the file: 'Subj:RHIP', 'Subj:RANK'"),
    ({}, dict(force="Fz9"), TrialError, r"label 'Fz9': unknown force analog label .* "
     r"'Force.Fz1', 'EMG VL', 'EMG-BF'"),
    ({}, dict(force="Force.Fz1", emg={"vl": "EMG_VASTUS"}), TrialError,
     r"label 'EMG_VASTUS': unknown EMG analog label"),
    (dict(analog=("EMG VL", "EMG-BF"), analog_units=("mV", "V")), {}, TrialError,
     r"no force platform and no analog channel labelled Fz, .*; give the vertical force as "
     r"force=<analog label>; analog labels: 'EMG VL', 'EMG-BF'"),
    (dict(labels=("LHIP", "RHIP", "RANK")), dict(force="Force.Fz1"), TrialError,
     r"several hip markers match the default labels \(LHIP, RHIP\); choose one with hip="),
    (dict(labels=("GT", "MAL")), dict(force="Force.Fz1"), TrialError,
     r"no hip marker found by the default labels .* labels in the file: 'GT', 'MAL'"),
    (dict(gap=slice(40, 60)), dict(force="Force.Fz1"), TrialError,
     r"frame 41, label 'Subj:RHIP': marker data missing \(NaN\) for 20 frames \(frames 41-60, "
     r"0.4-0.59 s; the recording spans 0-2.99 s\): longer than the 10 frames filled by spline; "
     r"analyse the part without the gap with end=0.39 \(before it\) or start=0.6 \(after it\)"),
    (dict(gap=slice(0, 3)), dict(force="Force.Fz1"), TrialError,
     r"frame 1, .* for 3 frames \(frames 1-3, .*\): at the start of the recording, where there "
     r"is nothing to interpolate from; .* with start=0.03 \(after it\)"),
    (dict(mass=None), dict(force="Force.Fz1"), TrialError,
     r"missing metadata 'mass' \(kg\): the file has no SUBJECT:MASS; give mass="),
    (dict(units="furlong"), dict(force="Force.Fz1"), TrialError,
     r"POINT unit 'furlong' is not supported"),
    (dict(units="m"), dict(force="Force.Fz1"), TrialRangeError,
     r"frame 1, label 'Subj:RHIP-Subj:RANK': leg extension X = 700 m \(from markers "
     r"Subj:RHIP-Subj:RANK\) .* in mm instead of m\?"),
    (dict(analog_units=("V", "mV", "V")), dict(force="Force.Fz1"), TrialError,
     r"label 'Force.Fz1': force unit 'V' is not supported"),
])
def test_corrupt_c3d(tmp_path, build, options, error, match):
    path = tmp_path / "raw.c3d"
    _raw_c3d(path, **build)
    with pytest.raises(error, match=match) as info:
        read_trial(path, **options)
    assert str(path) in str(info.value)


def test_c3d_range_error_names_frame(model, tmp_path):
    path = tmp_path / "raw.c3d"
    _raw_c3d(path, scale=1.12)  # hip higher: X up to about 0.96 m, beyond the hinge range
    with pytest.raises(TrialRangeError, match=r"frame \d+, label 'Subj:RHIP-Subj:RANK': X = .* "
                       r"outside the hinge knee's valid range") as info:
        read_trial(path, force="Force.Fz1", model=model)
    assert info.value.frame > 1


def test_unreadable_c3d_is_a_trial_error_without_library_traceback(bend, tmp_path):
    junk = tmp_path / "junk.c3d"
    junk.write_bytes(np.random.default_rng(0).bytes(3000))
    with pytest.raises(TrialError, match=r"junk\.c3d: is not a readable C3D file") as info:
        read_trial(junk)
    assert info.value.__cause__ is None and info.value.__suppress_context__
    good = write_knee_bend_c3d(bend, tmp_path / "good.c3d")
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(good.read_bytes()[:1500])
    with pytest.raises(TrialError, match=r"cut\.c3d: is not a readable C3D file"):
        read_trial(cut)
    with pytest.raises(TrialError, match=r"nothere\.c3d: no such file"):
        read_trial(tmp_path / "nothere.c3d")


def test_c3d_writer_needs_whole_rate_ratio(bend, tmp_path):
    with pytest.raises(InputError, match="whole multiple of point_rate=300"):
        write_knee_bend_c3d(bend, tmp_path / "x.c3d", point_rate=300.0)
    assert not (tmp_path / "x.c3d").exists()


def test_c3d_keeps_a_time_offset_and_drops_only_the_unframed_tail(bend, tmp_path):
    n = 1003  # (n - 1) is not a multiple of 5: the last 2 samples lie beyond the last frame
    late = KneeBendTrial("late", 1.0 + bend.t[:n], bend.X[:n], bend.FG[:n], 70.0)
    path = write_knee_bend_c3d(late, tmp_path / "late.c3d")
    with pytest.raises(TrialError, match=r"late\.c3d: the mean vertical force .* is -7\d\d.\d N, "
                       r"-10\d.\d% of the body weight .* the force points down: is it the force "
                       r"on the plate\? give force_sign=-1"):
        read_trial(path, force_sign=1)      # the plate's own sign, as asked: refused
    back = read_trial(path, force_sign=-1)
    assert back.t.size == 1001 and back.t[0] == 1.0
    np.testing.assert_allclose(back.t, late.t[:1001], atol=1e-12)
    np.testing.assert_allclose(back.FG, late.FG[:1001], rtol=1e-6)


# --- leg press in C3D -------------------------------------------------------------------------
def test_leg_press_c3d_round_trip_force_platform(press, tmp_path):
    press.load_mass = 85.3   # not a float32: read back as the shortest decimal
    path = write_leg_press_c3d(press, tmp_path / "press.c3d")
    back = read_trial(path)
    assert isinstance(back, LegPressTrial)
    assert (back.name, back.kind, back.load_mass) == ("press85", "concentric", 85.3)
    assert back.inclination == pytest.approx(math.radians(30.0), rel=1e-15)
    assert back.metadata == {"leg": "both"}
    assert back.t.size == press.t.size            # point_rate default: one frame per sample
    np.testing.assert_allclose(back.t, press.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.X, press.X, rtol=2e-7, atol=0)     # float32, mm
    np.testing.assert_allclose(back.F, press.F, rtol=2e-7, atol=0)
    d = back.source.details
    assert d["force"] == "force platform 1, component along hip-ankle" and d["force_sign"] == 1.0
    # the plate force in the lab frame is F along the rail (cos 30, 0, sin 30)
    c = ezc3d.c3d(str(path))
    plate = ezc3d.c3d.PlatForm(ezc3d.ezc3d.ForcePlatforms(c.c3d_swig).forcePlatforms()[0])
    np.testing.assert_allclose(plate["force"][:, 0],
                               press.F[0] * np.array([math.sqrt(3) / 2, 0, 0.5]), rtol=1e-6,
                               atol=1e-3)
    p = c["parameters"]["LEGPRESS"]
    assert p["KIND"]["value"] == ["concentric"] and p["INCLINATION"]["value"][0] == 30.0
    res = read_leg_press_c3d(path, force_component="resultant")
    np.testing.assert_allclose(res.F, press.F, rtol=2e-7)


def test_leg_press_c3d_analog_force_and_point_rate(press, tmp_path):
    press.kind, press.inclination = "isometric", math.radians(-20.0)
    path = write_leg_press_c3d(press, tmp_path / "a.c3d", point_rate=100.0, force="force",
                               hip="RHIP", ankle="RANK")
    back = read_leg_press_c3d(path)   # auto: no platform -> analog 'force'; RHIP/RANK defaults
    assert back.kind == "isometric" and back.inclination == pytest.approx(math.radians(-20))
    assert back.source.details["force"] == "analog 'force'"
    n = 491                           # 50 frames x 10 + 1: the unframed tail is dropped
    assert back.t.size == n
    np.testing.assert_allclose(back.F, press.F[:n], rtol=2e-7)
    np.testing.assert_allclose(back.X[::10], press.X[:n:10], rtol=2e-7)
    pts = read_trial(path, rate="points")
    assert pts.t.size == 50 and np.allclose(pts.X, press.X[:n:10], rtol=2e-7)
    with pytest.raises(TrialError, match="has no force platform .* analog labels: 'force'"):
        read_leg_press_c3d(path, force="platform")
    over = read_trial(path, load_mass=40.0, kind="concentric", inclination_deg=45)
    assert (over.load_mass, over.kind, over.inclination) == (40.0, "concentric", math.pi / 4)
    with pytest.raises(InputError, match=r"option\(s\) mass do not apply: the file is read as "
                       r"a leg-press trial"):
        read_trial(path, mass=70.0)


def _raw_press_c3d(path, *, n=200, gap=None, leg_press=None):
    """A leg-press C3D built directly with ezc3d: the leg is not in a lab plane (3-D X), the
    force is an analog channel 'Force' in kN, markers carry a subject prefix."""
    t = np.arange(n) / 100.0
    X = 0.6 + 0.25 * t / t[-1]
    e = np.array([0.6, 0.48, 0.64])                     # unit vector, all three components
    c = ezc3d.c3d()
    P = c["parameters"]
    P["POINT"]["RATE"]["value"] = np.array([100.0])
    P["POINT"]["LABELS"]["value"] = ["S:RHIP", "S:RANK", "S:RKNE"]
    P["POINT"]["UNITS"]["value"] = ["mm"]
    pts = np.zeros((4, 3, n))
    pts[3] = 1
    pts[:3, 0] = np.array([[100.0], [50.0], [400.0]])
    pts[:3, 1] = pts[:3, 0] + 1000 * e[:, None] * X
    pts[:3, 2] = (pts[:3, 0] + pts[:3, 1]) / 2
    if gap is not None:
        pts[:3, 1, gap] = np.nan
    c["data"]["points"] = pts
    F = 1.2 + 0.3 * np.sin(2 * t)
    P["ANALOG"]["RATE"]["value"] = np.array([100.0])
    P["ANALOG"]["LABELS"]["value"] = ["Force", "EMG VL"]
    P["ANALOG"]["UNITS"]["value"] = ["kN", "V"]
    c["data"]["analogs"] = np.array([[F, 0 * F]])
    for key, value in (leg_press or {}).items():
        c.add_parameter("LEGPRESS", key, value)
    c.write(str(path))
    return t, X, 1000 * F


def test_leg_press_c3d_built_with_ezc3d(tmp_path):
    path = tmp_path / "raw.c3d"
    t, X, F = _raw_press_c3d(path, leg_press={"LOAD_MASS": [60.0], "INCLINATION": [45.0],
                                              "KIND": "Concentric"})
    back = read_trial(path)
    assert isinstance(back, LegPressTrial) and back.name == "raw" and back.kind == "concentric"
    assert (back.load_mass, back.inclination) == (60.0, math.pi / 4)
    np.testing.assert_allclose(back.X, X, rtol=1e-6)       # 3-D distance, mm -> m
    np.testing.assert_allclose(back.F, F, rtol=1e-6)       # kN -> N
    assert back.source.x_from == "S:RHIP-S:RANK"


@pytest.mark.parametrize("build,options,match", [
    ({}, {}, r"raw\.c3d: missing metadata 'load_mass' \(kg\): the file has no "
     r"LEGPRESS:LOAD_MASS; give load_mass=<kg>"),
    ({}, dict(load_mass=60.0), r"missing metadata 'inclination_deg' \(degrees\)"),
    ({}, dict(load_mass=60.0, inclination_deg=45.0), r"missing metadata 'kind' "
     r"\(concentric or isometric\): the file has no LEGPRESS:KIND; give kind="),
    (dict(leg_press={"LOAD_MASS": [60.0], "INCLINATION": [120.0], "KIND": "concentric"}), {},
     r"inclination_deg \(LEGPRESS:INCLINATION\) must lie in \[-90, 90\] degrees, got 120"),
    (dict(leg_press={"LOAD_MASS": [60.0], "INCLINATION": [0.0], "KIND": "eccentric"}), {},
     r"kind \(LEGPRESS:KIND\) must be concentric or isometric, got 'eccentric'"),
])
def test_leg_press_c3d_metadata_errors(tmp_path, build, options, match):
    path = tmp_path / "raw.c3d"
    _raw_press_c3d(path, **build)
    with pytest.raises(TrialError, match=match):
        read_leg_press_c3d(path, **options)
    if "LEGPRESS" not in str(build) and options:
        with pytest.raises(TrialError, match=match):   # load_mass= makes read_trial a leg press
            read_trial(path, **options)


META = dict(load_mass=60.0, inclination_deg=45.0, kind="concentric")


@pytest.mark.parametrize("build,options,match", [
    ({}, dict(hip="LHIP"), r"label 'LHIP': unknown hip label \(option hip\); labels in the "
     r"file: 'S:RHIP', 'S:RANK', 'S:RKNE'"),
    ({}, dict(force="Fz9"), r"label 'Fz9': unknown force analog label .* 'Force', 'EMG VL'"),
    ({}, dict(force="platform"), r"has no force platform .* analog labels: 'Force', 'EMG VL'"),
    (dict(gap=slice(60, 65)), {}, r"raw\.c3d, frame 61, label 'S:RANK': marker data missing "
     r"\(NaN\) for 5 frames \(frames 61-65\)"),
    ({}, dict(force_component="normal"), r"force_component must be 'leg' or 'resultant'"),
])
def test_corrupt_leg_press_c3d(tmp_path, build, options, match):
    path = tmp_path / "raw.c3d"
    _raw_press_c3d(path, **build)
    error = InputError if "force_component" in options else TrialError
    with pytest.raises(error, match=match) as info:
        read_leg_press_c3d(path, **META, **options)
    if error is TrialError:
        assert info.value.file == str(path)
    if build.get("gap"):
        assert (info.value.frame, info.value.label) == (61, "S:RANK")


def test_knee_bend_c3d_is_not_a_leg_press(bend, tmp_path):
    path = write_knee_bend_c3d(bend, tmp_path / "bend.c3d")
    assert isinstance(read_trial(path), KneeBendTrial)
    with pytest.raises(InputError, match=r"option\(s\) kindd do not apply: .* knee-bend trial"):
        read_trial(path, kindd="concentric")


def test_leg_press_c3d_writer_rejects_bad_trials(press, tmp_path):
    with pytest.raises(InputError, match="whole multiple of point_rate=300"):
        write_leg_press_c3d(press, tmp_path / "x.c3d", point_rate=300.0)
    press.kind = "eccentric"
    with pytest.raises(InputError, match="kind must be concentric or isometric"):
        write_leg_press_c3d(press, tmp_path / "x.c3d")
    assert not (tmp_path / "x.c3d").exists()


def test_fit_legpress_accepts_trials_read_from_c3d(tmp_path):
    from kneestab.legpress import fit_legpress, simulate_legpress
    back = []
    for seed, load in ((11, 25.0), (12, 85.0)):
        tr = simulate_legpress(None, load, math.radians(90), 0.6, 1.5, 500.0,
                               noise=(5.0, 5e-4), seed=seed)
        with pytest.raises(InputError, match="skip_arrays=True"):
            write_leg_press_c3d(tr, tmp_path / "x.c3d")
        path = write_leg_press_c3d(tr, tmp_path / f"p{load:g}.c3d", skip_arrays=True)
        got = read_trial(path)
        assert got.metadata["truth.fiso_e"] == tr.metadata["truth"]["fiso_e"]
        np.testing.assert_allclose(got.X, tr.X, rtol=2e-7)
        back.append(got)
    fit = fit_legpress(back)
    assert fit.converged
    assert fit.params["fiso_e"] == pytest.approx(18000.0, rel=0.02), fit.table()
