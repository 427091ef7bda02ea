"""Predicted activation vs EMG: correlation, RMS difference, electromechanical delay (issue 5, §3)."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab import InputError
from kneestab.data.emg import (
    agreement,
    best_interval,
    compare_emg,
    emg_envelope,
    group_of,
    lagged_correlation,
    mvc_amplitude,
    normalise_emg,
)
from kneestab.report import emg_figure


def test_known_delay_and_scale_are_recovered():
    """EMG that leads the prediction by 60 ms with noise: the lag is found, r near 1 there,
    and the RMS difference is the noise's."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 4, 0.002)
    pred = 0.3 + 0.2 * np.sin(2 * np.pi * 1.5 * t) + 0.05 * np.sin(2 * np.pi * 4.5 * t)
    delay = 0.06
    emg = 100 * (0.3 + 0.2 * np.sin(2 * np.pi * 1.5 * (t + delay))
                 + 0.05 * np.sin(2 * np.pi * 4.5 * (t + delay)))
    noisy = emg + rng.normal(0, 1.0, t.size)
    a = agreement(t, pred, noisy, "vastus_lateralis", "extensor")
    assert a.best_lag == pytest.approx(delay, abs=0.004)
    assert a.r_at_best_lag > 0.99 > a.pearson_r
    same = agreement(t, pred, 100 * pred + rng.normal(0, 1.0, t.size), "vl", "extensor")
    assert same.rms_difference == pytest.approx(0.01, rel=0.1)
    assert abs(same.best_lag) <= 0.002


def test_lagged_correlation_ignores_undefined_samples():
    t = np.arange(0, 2, 0.01)
    x = np.sin(2 * np.pi * t)
    y = x.copy()
    y[50:80] = np.nan
    lag, r = lagged_correlation(t, x, y)
    assert lag == 0 and r == pytest.approx(1.0)


@pytest.mark.parametrize("name,group", [("vastus_lateralis", "extensor"), ("VL", "extensor"),
                                        ("rectus_femoris", "extensor"),
                                        ("biceps_femoris", "flexor"), ("semitendinosus", "flexor"),
                                        ("emg_bf", "flexor"), ("tibialis", None)])
def test_muscle_groups_from_names(name, group):
    assert group_of(name) == group


def test_compare_emg_with_a_model_result(tmp_path):
    m = kneestab.Model("mcr", "bi")
    t, X, V, FG = kneestab.knee_bend(300, cycles=2)
    res = m.evaluate(X, V, FG, t=t)
    emg = {"vastus_lateralis": 100 * np.where(res.feasible, res.Ee, 0.2),
           "biceps_femoris": np.full(t.size, 5.0) + np.sin(t)}
    out = compare_emg(res, emg)
    assert [a.group for a in out] == ["extensor", "flexor"]
    assert out[0].pearson_r == pytest.approx(1.0) and out[0].rms_difference < 1e-12
    assert out[0].fraction_defined == pytest.approx(res.feasible.mean())
    fig = emg_figure(res, emg, out)
    fig.savefig(tmp_path / "emg.png")
    with pytest.raises(InputError, match="cannot tell whether it is an extensor"):
        compare_emg(res, {"tibialis_anterior": emg["biceps_femoris"]})
    assert compare_emg(res, {"tibialis_anterior": emg["biceps_femoris"]},
                       groups={"tibialis_anterior": "flexor"})[0].group == "flexor"


def test_bad_input():
    t = np.arange(20.0)
    with pytest.raises(InputError, match="one length"):
        agreement(t, t[:-1], t, "vl", "extensor")
    with pytest.raises(InputError, match="only 0 samples"):
        agreement(t, np.full(20, np.nan), t, "vl", "extensor")


@pytest.mark.parametrize("call, match", [   # found by fuzzing (issue 12)
    (lambda: emg_envelope(np.r_[np.zeros(39), 1.7976931348623157e308], 100.0),
     r"emg\[39\] = 1.79769e\+308 is beyond \|emg\| <= 1e\+50"),   # overflow in the mean
    (lambda: mvc_amplitude(np.sin(np.arange(40.0)), 100.0, np.array([1 + 1j])),
     r"interval must be \(start, stop\)"),                            # NumPy's ComplexWarning
    (lambda: best_interval(np.ones(10), 1e300, 1e10), r"duration 1e\+10 s is longer"),  # int(inf)
    (lambda: normalise_emg([1e300], 1.0), r"envelope\[0\] = 1e\+300 is beyond"),
])
def test_values_beyond_any_recording(call, match):
    with pytest.raises(InputError, match=match):
        call()
