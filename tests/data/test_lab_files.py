"""What real labs record: several force platforms, other vertical axes, odd labels, gaps.

The five real C3D files are read from where ``tests/lab_files.py`` finds them (GPL-3 test data
of other labs, never copied into the project); their tests skip when they are absent. The two-plate
file is built here with ezc3d, so its truth is known.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from kneestab.data import read_trial
from kneestab.errors import TrialError, TrialWarning
from tests.lab_files import LAB_FILES, needs_lab_files

ezc3d = pytest.importorskip("ezc3d")

MASS, G = 70.0, 9.81


def _two_plate_c3d(path, *, up="z", n=400, rate=100.0, ratio=10, gap=None):
    """A knee bend (1.2 Hz) with one foot on each of two type-2 platforms, the share of the
    weight moving between them; markers in m, ``up`` the vertical axis. Returns t, X and the
    total vertical force m (g + A) on the analog time base."""
    t = np.arange(n) / rate
    w = 2 * np.pi * 1.2
    X = 0.76 - 0.08 * np.cos(w * t)
    c = ezc3d.c3d()
    P = c["parameters"]
    P["POINT"]["RATE"]["value"] = np.array([rate])
    P["POINT"]["LABELS"]["value"] = ["RHIP", "RANK"]
    P["POINT"]["UNITS"]["value"] = ["m"]
    v = "xyz".index(up)
    lateral = 3 - v                   # horizontal is x (0); the third axis is mediolateral
    pts = np.zeros((4, 2, n))
    pts[3] = 1
    pts[0, 0] = 0.02 * np.sin(w * t)  # a little sagittal sway, so X is a 2-D distance
    pts[v, 0] = 0.08 + np.sqrt(X ** 2 - pts[0, 0] ** 2)
    pts[v, 1] = 0.08
    pts[lateral, 0] = 0.1
    if gap is not None:
        pts[:3, 0, gap] = np.nan
    c["data"]["points"] = pts
    ta = np.arange(n * ratio) / (rate * ratio)
    total = MASS * (G + 0.08 * w ** 2 * np.cos(w * ta))
    share = 0.5 + 0.2 * np.sin(2 * np.pi * 0.3 * ta)
    labels, rows = [], []
    for k, part in ((1, share), (2, 1 - share)):
        for comp in ("Fx", "Fy", "Fz", "Mx", "My", "Mz"):
            labels.append(f"{comp}{k}")
            rows.append(-part * total if comp == "Fz" else 0 * ta)   # the force on the plate
    P["ANALOG"]["RATE"]["value"] = np.array([rate * ratio])
    P["ANALOG"]["LABELS"]["value"] = labels
    P["ANALOG"]["UNITS"]["value"] = ["N", "N", "N", "Nmm", "Nmm", "Nmm"] * 2
    c["data"]["analogs"] = np.array(rows)[None]
    fp = P["FORCE_PLATFORM"]
    fp["USED"]["value"] = np.array([2])
    fp["TYPE"]["value"] = np.array([2, 2])
    if up == "z":
        first = np.array([[600.0, 400, 0], [0, 400, 0], [0, 0, 0], [600, 0, 0]]).T
    else:  # the plate lies in the x-z plane, its normal along y
        first = np.array([[600.0, 0, -400], [0, 0, -400], [0, 0, 0], [600, 0, 0]]).T
    second = first.copy()
    second[0] += 700.0
    fp["CORNERS"]["value"] = np.stack([first, second], axis=2)
    fp["ORIGIN"]["value"] = np.array([[0.0, 0], [0, 0], [-40, -40]])
    fp["CHANNEL"]["value"] = np.array([np.arange(1, 7), np.arange(7, 13)]).T
    fp["CAL_MATRIX"]["value"] = np.zeros((6, 6, 2))
    c.add_parameter("SUBJECT", "MASS", [MASS])
    c.write(str(path))
    return t, X, ta, total, share


@pytest.mark.parametrize("up", ["z", "y"])
def test_two_platforms_summed_carry_the_body_weight(tmp_path, up):
    path = tmp_path / f"{up}_up.c3d"
    t, X, ta, total, share = _two_plate_c3d(path, up=up)
    trial = read_trial(path)                      # auto: both plates, vertical from gravity
    n = trial.t.size
    assert trial.source.details["vertical"].startswith(f"{up}, from the force on the platforms")
    assert trial.source.details["force"] == f"force platforms 1+2, {up} component"
    np.testing.assert_allclose(trial.FG, total[:n], rtol=1e-6)        # 32-bit floats
    np.testing.assert_allclose(trial.X[::10], X, rtol=1e-6)
    # over whole bends the mean force is the body weight
    whole = trial.t < 2.5 - 1e-9                  # three periods of 1.2 Hz
    assert trial.FG[whole].mean() == pytest.approx(MASS * G, rel=1e-4)
    one = read_trial(path, force=1)
    np.testing.assert_allclose(one.FG, share[:n] * total[:n], rtol=1e-5)
    assert one.source.details["force"] == f"force platform 1, {up} component"
    np.testing.assert_allclose(read_trial(path, force="1,2").FG, trial.FG)
    np.testing.assert_allclose(read_trial(path, force=[1, 2]).FG, trial.FG)
    np.testing.assert_allclose(read_trial(path, force="sum").FG, trial.FG)


def test_a_file_read_along_the_wrong_vertical_axis_is_refused(tmp_path):
    path = tmp_path / "y_up.c3d"
    _two_plate_c3d(path, up="y")
    with pytest.raises(TrialError, match=r"y_up\.c3d: read with vertical='z', but gravity points "
                       r"along y: the mean force on the platforms is \(x 0 N, y 6\d\d N, z 0 N\); "
                       r"read the file with vertical='y' \(--vertical y\)"):
        read_trial(path, vertical="z")
    assert read_trial(path, vertical="y").source.details["vertical"].startswith("y (given")


def test_start_and_end_cut_the_recording_and_the_plates_with_it(tmp_path):
    path = tmp_path / "two.c3d"
    t, X, ta, total, share = _two_plate_c3d(path)
    part = read_trial(path, start=1.0, end=3.0)
    assert part.t[0] == pytest.approx(1.0) and part.t[-1] == pytest.approx(3.0)
    i0 = 1000                                     # analog sample of t = 1 s
    np.testing.assert_allclose(part.FG, total[i0:i0 + part.t.size], rtol=1e-6)
    np.testing.assert_allclose(part.X[::10], X[100:301], rtol=1e-6)
    with pytest.raises(TrialError, match=r"start=5 s, end=6 s keep 0 frame\(s\); the recording "
                       r"spans 0-3.99 s"):
        read_trial(path, start=5.0, end=6.0)


def test_short_gaps_are_filled_and_reported_long_ones_named(tmp_path):
    path = tmp_path / "gap.c3d"
    t, X, *_ = _two_plate_c3d(path, gap=slice(100, 104))
    with pytest.warns(TrialWarning, match=r"gap\.c3d: marker gaps filled by cubic spline: "
                      r"RHIP: 4 frame\(s\) at frames 101-104"):
        trial = read_trial(path)
    np.testing.assert_allclose(trial.X[::10], X, atol=2e-4)          # the spline follows X
    assert "RHIP: 4 frame(s)" in trial.source.details["gaps_filled"]
    long = tmp_path / "long.c3d"
    _two_plate_c3d(long, gap=slice(100, 130))
    with pytest.raises(TrialError, match=r"long\.c3d, frame 101, label 'RHIP': marker data missing "
                       r"\(NaN\) for 30 frames .* with end=0.99 \(before it\) or start=1.3 "
                       r"\(after it\)"):
        read_trial(long)
    with warnings.catch_warnings():
        warnings.simplefilter("error")            # the part after the gap needs no repair
        assert read_trial(long, start=1.3).t[0] == pytest.approx(1.3)


# --- the real files -------------------------------------------------------------------------

#: each file, read with the options it needs: the trial read, or the one-line error it gives
REAL = [
    ("BTS.c3d", {}, r"no hip marker found by the default labels .* choose one with hip="),
    ("BTS.c3d", dict(hip="r asis", ankle="r heel", mass=MASS),
     r"label 'r asis': marker data missing \(NaN\) for 278 frames \(frames 1-278, 0-2.77 s; .*"
     r"longer than the 10 frames filled by spline; .* with start=2.78 \(after it\)"),
    ("BTS.c3d", dict(hip="r asis", ankle="r heel", mass=MASS, start=2.78, vertical="z"),
     r"read with vertical='z', but gravity points along y: the mean hip-ankle vector"),
    ("BTS.c3d", dict(hip="r asis", ankle="r heel", mass=MASS, start=2.78),
     r"label 'r asis': marker data missing \(NaN\) for 27 frames .* with end=6.47"),
    ("BTS.c3d", dict(hip="r asis", ankle="r heel", mass=MASS, start=2.78, end=6.47),
     r"label 'r heel': marker data missing \(NaN\) for 153 frames .* with end=4.94"),
    ("FP_Type1.c3d", dict(hip="r asis", ankle="r mall", mass=MASS, vertical="z"),
     r"read with vertical='z', but gravity points along y: the mean hip-ankle vector is "
     r"\(x 0.153 m, y 0.885 m, z 0.0687 m\)"),
    ("FP_Type1.c3d", dict(hip="r asis", ankle="r mall", mass=MASS),
     r"the mean vertical force \(force platforms 1\+2\+3\+4, y component\) is 0.44\d* N, 0.1% of "
     r"the body weight .* is the subject on the force platform\(s\)"),
    ("Qualisys.c3d", dict(hip="R_FTC", ankle="R_FAL"),
     r"missing metadata 'mass' \(kg\): the file has no SUBJECT:MASS; give mass=<kg> \(--mass\)"),
    ("Qualisys.c3d", dict(hip="R_FTC", ankle="R_FAL", mass=MASS, vertical="y"),
     r"read with vertical='y', but gravity points along z: the mean force on the platforms"),
    ("Qualisys.c3d", dict(hip="R_FTC", ankle="R_FAL", mass=MASS), None),
    ("Vicon.c3d", dict(hip="ASISr", ankle="STYLu", mass=MASS),
     r"has no force platform and no analog channel labelled Fz, .*; give the vertical force as "
     r"force=<analog label>"),
    ("Vicon.c3d", dict(hip="ASISr", ankle="STYLu", mass=MASS, force="Voltage.1"),
     r"label 'Voltage.1': force unit 'V' is not supported"),
    ("Optotrak.c3d", dict(hip="Marker_1", ankle="Marker_2", mass=MASS),
     r"has 29 of 1149 frames \(.*\); the file is truncated"),
]


@needs_lab_files
@pytest.mark.parametrize("name,options,error", REAL, ids=[f"{n}-{i}" for i, (n, *_) in
                                                          enumerate(REAL)])
def test_real_files_read_or_fail_in_one_line(name, options, error):
    path = LAB_FILES / name
    if error is None:
        trial = read_trial(path, **options)
        assert trial.t.size > 1000 and np.all(np.isfinite(trial.FG))
        return
    with pytest.raises(TrialError, match=error) as info:
        read_trial(path, **options)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text


@needs_lab_files
def test_qualisys_emg_without_muscle_names_is_read_by_number():
    trial = read_trial(LAB_FILES / "Qualisys.c3d", hip="R_FTC", ankle="R_FAL", mass=MASS)
    assert list(trial.emg) == [str(k) for k in range(1, 17)]          # "EMG 1" ... "EMG 16"
    assert trial.source.details["vertical"].startswith("z, from the force on the platforms")
    chosen = read_trial(LAB_FILES / "Qualisys.c3d", hip="R_FTC", ankle="R_FAL", mass=MASS,
                        emg={"vastus_lateralis": "EMG 3"})
    assert list(chosen.emg) == ["vastus_lateralis"]


@needs_lab_files
def test_bts_emg_named_by_muscle_is_picked_up(tmp_path):
    from kneestab.data.c3d_file import load_c3d
    from kneestab.data.c3d_read import _emg_channels
    data = load_c3d(LAB_FILES / "BTS.c3d")
    labels = [str(s) for s in data.params["ANALOG"]["LABELS"]["value"]]
    channels = _emg_channels(data.path, labels, "auto", "EMG")
    assert {"Right_Rectus_femoris", "Left_Semimembranosus"} <= set(channels)
    assert not any(m.startswith(("Fx", "Fz", "Mx")) for m in channels)
