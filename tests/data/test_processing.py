"""Processing of trials (issue 5 §2): zero-lag filters, derivatives, FG consistency, cycles,
EMG envelope and MVC normalisation."""
from __future__ import annotations

import re

import numpy as np
import pytest

import kneestab
from kneestab import InputError
from kneestab.data import KneeBendTrial
from kneestab.data.emg import best_interval, emg_envelope, mvc_amplitude, normalise_emg, percent_mvc
from kneestab.data.processing import (
    cycle_features,
    derivatives,
    detect_cycles,
    force_consistency,
    knee_bend_kinematics,
    lowpass,
    mean_sd,
    resample,
    sampling_rate,
)

RATE = 1000.0


def _sine_fit(t, y, f):
    """Amplitude and phase (rad) of the f-Hz component of y (least squares)."""
    M = np.c_[np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)]
    a, b, _ = np.linalg.lstsq(M, y, rcond=None)[0]
    return np.hypot(a, b), np.arctan2(b, a)


# --- filtering --------------------------------------------------------------------------------
def test_lowpass_keeps_amplitude_and_phase_of_a_sine_and_removes_noise(rng):
    t = np.arange(0, 4, 1 / RATE)
    clean = 0.09 * np.sin(2 * np.pi * 1.5 * t + 0.3)
    noise = rng.normal(0, 0.01, t.size)
    y = lowpass(clean + noise, RATE, 6.0)
    amp, phase = _sine_fit(t, y, 1.5)
    assert amp == pytest.approx(0.09, rel=0.01)
    assert phase == pytest.approx(0.3, abs=0.01)         # zero lag: 0.01 rad = 1 ms at 1.5 Hz
    core = slice(500, -500)
    assert np.std((y - clean)[core]) < 0.15 * np.std(noise)
    lags = np.arange(-20, 21)
    xc = [np.dot(y[core], np.roll(clean, k)[core]) for k in lags]
    assert lags[int(np.argmax(xc))] == 0
    # a one-pass (causal) filter would lag: make sure the test could fail
    from scipy.signal import butter, sosfilt
    causal = sosfilt(butter(4, 6.0, fs=RATE, output="sos"), clean + noise)
    assert abs(_sine_fit(t[500:], causal[500:], 1.5)[1] - 0.3) > 0.1


@pytest.mark.parametrize("args,match", [
    (dict(cutoff=500.0), r"cutoff 500 Hz must be below the Nyquist frequency 500 Hz"),
    (dict(cutoff=-1.0), r"cutoff must be finite and > 0"),
    (dict(x=np.ones(15)), r"x has 15 samples; zero-lag filtering of this order needs more than 15"),
    (dict(x=np.r_[np.ones(50), np.nan]), r"x\[50\] = nan is not finite"),
    (dict(order=0), r"order must be an integer from 1 to 12"),
    (dict(rate=0.0), r"rate must be finite and > 0"),
    # found by fuzzing (issue 12): overflow in multiply, SciPy's LinAlgError (singular matrix)
    # and int(inf) for the padding
    (dict(x=np.r_[np.zeros(99), 1.7976931348623157e308]),
     r"x\[99\] = 1.79769e\+308 is beyond \|x\| <= 1e\+50: no recording"),
    (dict(cutoff=1e-300), r"cutoff 1e-300 Hz is below 1e-06 x the Nyquist frequency 500 Hz"),
    (dict(rate=1e308, cutoff=1.0), r"cutoff 1 Hz is below 1e-06 x the Nyquist frequency"),
])
def test_lowpass_errors(args, match):
    kw = {"x": np.ones(100), "rate": RATE, "cutoff": 6.0, **args}
    with pytest.raises(InputError, match=match):
        lowpass(**kw)


def test_derivatives_of_a_known_sine():
    w = 2 * np.pi * 1.5
    uniform = np.arange(0, 2, 1 / 500)
    jittered = uniform + np.random.default_rng(2).uniform(-0.2, 0.2, uniform.size) / 500
    for t, tol_v, tol_a in ((uniform, 1e-4, 1e-4), (jittered, 1e-4, 5e-3)):
        X = 0.76 + 0.09 * np.sin(w * t)
        V, A = derivatives(t, X)
        np.testing.assert_allclose(V[1:-1], 0.09 * w * np.cos(w * t)[1:-1], atol=tol_v * 0.09 * w)
        np.testing.assert_allclose(V[[0, -1]], 0.09 * w * np.cos(w * t)[[0, -1]],
                                   atol=1e-3 * 0.09 * w)
        np.testing.assert_allclose(A[1:-1], -0.09 * w ** 2 * np.sin(w * t)[1:-1],
                                   atol=tol_a * 0.09 * w ** 2)
        np.testing.assert_allclose(A[[0, -1]], -0.09 * w ** 2 * np.sin(w * t)[[0, -1]],
                                   atol=0.02 * 0.09 * w ** 2)   # one-sided at the ends
    with pytest.raises(InputError, match="t must increase strictly"):
        derivatives([0, 1, 1], [0, 1, 2])


def test_resample_and_sampling_rate():
    t = np.arange(0, 1.001, 0.005)
    y = np.sin(3 * t)
    fine = np.arange(0, 1, 0.001)
    assert np.max(np.abs(resample(t, y, fine, method="cubic") - np.sin(3 * fine))) < 1e-8
    assert np.max(np.abs(resample(t, y, fine) - np.sin(3 * fine))) < 5e-5
    with pytest.raises(InputError, match="does not extrapolate"):
        resample(t, y, [1.5])
    assert sampling_rate(t) == pytest.approx(200.0)
    with pytest.raises(InputError, match="not uniformly sampled.*resample first"):
        sampling_rate(np.r_[t[:50], t[51:]])


def test_lowest_cutoff_still_filters():
    """MIN_CUTOFF_RATIO keeps a margin: at 1e-6 x Nyquist the filter still passes 0 Hz."""
    x = 0.8 + 0.01 * np.sin(np.arange(2000))
    y = lowpass(x, 1000.0, 1000.0 / 2 * 1e-6, 4)
    assert np.all(np.abs(y - 0.8) < 0.02)


@pytest.mark.parametrize("call, match", [   # found by fuzzing (issue 12)
    (lambda: sampling_rate([0.0, 5e-324]), r"t\[1\] - t\[0\] = 4.94066e-324 s is below 1e-09 s"),
    (lambda: resample([-1.7976931348623157e308, 0.0], [0.5, 0.6], [0.1]),
     r"t\[0\] = -1.79769e\+308 is beyond \|t\| <= 1e\+50"),
    (lambda: resample(np.arange(40) / 100, np.r_[np.zeros(39), 1e300], [0.1], method="cubic"),
     r"y\[39\] = 1e\+300 is beyond"),
    (lambda: derivatives([0.0, 5e-324, 1e-323], [0.0, 1.0, 0.0]), r"is below 1e-09 s"),
    (lambda: detect_cycles(np.arange(40) / 100, np.sin(np.arange(40)),
                           min_period=1.7976931348623157e308),
     r"found \d+ minima"),
    (lambda: force_consistency(np.arange(40) / 100, np.ones(40), np.ones(40), 1e300, trim=0),
     r"mass = 1e\+300 is beyond 1e\+50"),
])
def test_values_beyond_any_recording(call, match):
    """Were NumPy RuntimeWarnings (overflow in divide, subtract, multiply) or int(inf)."""
    with pytest.raises(InputError, match=match):
        call()


# --- force consistency ------------------------------------------------------------------------
def _bend(n=5000, cycles=5, **kw):
    t, X, V, FG = kneestab.knee_bend(n, cycles=cycles, **kw)
    return t, X, V, FG


def test_kinematics_of_a_synthetic_bend_are_consistent(rng):
    t, X, V, FG = _bend()
    noisy = KneeBendTrial("syn", t, X + rng.normal(0, 3e-4, t.size),
                          FG + rng.normal(0, 5.0, t.size), 75.0)
    kin = knee_bend_kinematics(noisy)
    core = (t > 0.4) & (t < t[-1] - 0.4)
    assert np.max(np.abs(kin.V - V)[core]) < 0.01                  # m/s; peak V is 0.85
    assert np.max(np.abs(kin.FG - FG)[core]) < 15.0                 # N
    c = kin.consistency
    assert not c.flagged and c.message == "consistent"
    assert c.relative < 0.01 and c.correlation > 0.999
    assert c.weight_ratio == pytest.approx(1.0, abs=0.005)
    assert abs(c.lag) < 0.002
    assert "consistent" in str(c) and kin.rate == pytest.approx(1500.0)


@pytest.mark.parametrize("perturb,expect", [
    ("mass", r"RMS difference .* of body weight > 10 %"),
    ("shift", r"correlation .* < 0.9"),
    ("sign", r"correlation -"),
])
def test_inconsistent_force_is_flagged(perturb, expect):
    t, X, V, FG = _bend()
    mass = 75.0
    if perturb == "mass":
        mass = 60.0                                       # wrong body mass in the file
    elif perturb == "shift":
        FG = np.interp(t - 0.1, t, FG, period=t[-1] + t[1] - t[0])  # force 100 ms late
    else:
        FG = -FG                                          # the plate's sign convention
    c = knee_bend_kinematics(KneeBendTrial("p", t, X, FG, mass)).consistency
    assert c.flagged and c.message.startswith("INCONSISTENT")
    assert re.search(expect, c.message)
    if perturb == "shift":
        assert c.lag == pytest.approx(0.1, abs=0.01)
    if perturb == "mass":
        assert c.weight_ratio == pytest.approx(75 / 60, rel=0.01)


def test_force_consistency_errors():
    t = np.linspace(0, 0.5, 100)
    with pytest.raises(InputError, match="too short for trim=0.3"):
        force_consistency(t, np.ones(100), np.zeros(100), 75.0)
    with pytest.raises(InputError, match="mass must be finite and > 0"):
        force_consistency(t, np.ones(100), np.zeros(100), 0.0, trim=0)


# --- cycles -----------------------------------------------------------------------------------
def test_cycles_of_five_repeated_bends(rng):
    t, X, V, FG = _bend(5000, 5)                     # kneestab.knee_bend(5000, cycles=5)
    period = 1 / 1.5
    Xf = lowpass(X + rng.normal(0, 2e-3, t.size), sampling_rate(t), 6.0)
    at_max = detect_cycles(t, Xf, at="max")          # X = mean - a cos: maxima at T/2 ... 9T/2
    assert len(at_max) == 4
    at_min = detect_cycles(t, Xf)                    # minima at T ... 4T (t = 0 is the edge)
    assert len(at_min) == 3
    for i0, _ in at_min:
        assert t[i0] / period == pytest.approx(round(t[i0] / period), abs=0.01)
    stats = mean_sd(cycle_features(t, Xf, at_max))
    assert stats["duration"].mean == pytest.approx(period, rel=0.005)
    assert stats["duration"].sd < 0.005 and stats["duration"].n == 4
    assert stats["amplitude"].mean == pytest.approx(0.18, rel=0.02)
    assert "±" in str(stats["amplitude"])


def test_cycles_of_bends_from_standing():
    """Five bends from and back to standing: four min-to-min cycles (the first and last
    half-bends are transients), with the per-cycle depth recovered."""
    rate, T = 500.0, 0.7
    t = np.arange(0, 0.5 + 5 * T + 0.5, 1 / rate)
    s = np.clip(t - 0.5, 0, 5 * T)
    depth = np.array([0.15, 0.18, 0.20, 0.17, 0.16])
    k = np.minimum((s / T).astype(int), 4)
    X = 0.84 - depth[k] * 0.5 * (1 - np.cos(2 * np.pi * s / T))
    cycles = detect_cycles(t, X)
    assert len(cycles) == 4
    feats = cycle_features(t, X, cycles)
    np.testing.assert_allclose(feats["duration"], T, atol=2 / rate)
    # each min-to-min cycle holds two deepest points; its minimum is the deeper one
    np.testing.assert_allclose(feats["X_min"], 0.84 - np.maximum(depth[:4], depth[1:]),
                               atol=1e-6)
    np.testing.assert_allclose(feats["X_max"], 0.84, atol=1e-6)
    assert len(detect_cycles(t, X, at="max")) == 3


def test_cycle_errors():
    t = np.linspace(0, 1, 200)
    with pytest.raises(InputError, match="X is constant"):
        detect_cycles(t, np.ones(200))
    with pytest.raises(InputError, match="found 1 minima of X"):
        detect_cycles(t, 0.8 - 0.1 * np.sin(np.pi * t))
    with pytest.raises(InputError, match="at must be 'min' or 'max'"):
        detect_cycles(t, np.sin(20 * t), at="mid")


def test_mean_sd():
    s = mean_sd({"a": [1.0, 2.0, 3.0, 4.0], "b": [5.0]})
    assert s["a"] == (2.5, pytest.approx(np.sqrt(5 / 3)), 4)
    assert np.isnan(s["b"].sd) and s["b"].n == 1
    with pytest.raises(InputError, match=r"a: value of cycle 1 is nan"):
        mean_sd({"a": [1.0, np.nan, 3.0]})
    assert mean_sd({"a": [1.0, np.nan, 3.0]}, skip_nan=True)["a"] == (2.0, pytest.approx(
        np.sqrt(2)), 2)
    big = mean_sd({"a": [1.7e308, 1.5e308, 1.6e308]})["a"]   # the plain sums overflow
    assert big == (pytest.approx(1.6e308), pytest.approx(1e307), 3)
    with pytest.raises(InputError, match="a: the standard deviation exceeds the float range"):
        mean_sd({"a": [1.7e308, -1.7e308]})


# --- EMG --------------------------------------------------------------------------------------
def test_envelope_of_amplitude_modulated_noise(rng):
    t = np.arange(0, 10, 1 / RATE)
    s = 1e-4 * (1 + 0.8 * np.sin(2 * np.pi * 1.5 * t))    # standard deviation of the carrier
    emg = s * rng.standard_normal(t.size) + 3e-5           # with a DC offset
    env = emg_envelope(emg, RATE)
    expected = s * np.sqrt(2 / np.pi)                       # mean of |N(0, s)|
    core = slice(1000, -1000)
    assert np.corrcoef(env[core], expected[core])[0, 1] > 0.95
    assert np.mean(env[core]) == pytest.approx(np.mean(expected[core]), rel=0.05)
    slope = np.polyfit(expected[core], env[core], 1)[0]
    assert slope == pytest.approx(1.0, abs=0.1)            # modulation depth within 10 %
    hp = emg_envelope(emg + 1e-3 * np.sin(2 * np.pi * 1.0 * t), RATE, highpass=20.0)
    assert np.corrcoef(hp[core], expected[core])[0, 1] > 0.95  # movement artefact removed


def test_mvc_amplitude_and_normalisation(rng):
    t = np.arange(0, 3, 1 / RATE)
    level = np.where((t >= 1.0) & (t < 2.0), 2e-4, 2e-5)   # a 1 s maximal plateau
    mvc = level * rng.standard_normal(t.size)
    expected = 2e-4 * np.sqrt(2 / np.pi)
    amp = mvc_amplitude(mvc, RATE, (1.2, 1.8))
    assert amp == pytest.approx(expected, rel=0.05)
    start, stop = best_interval(emg_envelope(mvc, RATE), RATE, 0.5)
    assert 0.95 <= start and stop <= 2.05
    assert mvc_amplitude(mvc, RATE, 0.5) == pytest.approx(expected, rel=0.05)
    assert mvc_amplitude(mvc, RATE, (11.2, 11.8), t0=10.0) == amp
    # a trial at half the MVC level reads 50 %MVC
    trial_emg = 1e-4 * rng.standard_normal(t.size)
    pct = normalise_emg(emg_envelope(trial_emg, RATE), amp)
    assert np.mean(pct[500:-500]) == pytest.approx(50.0, rel=0.05)
    tr = KneeBendTrial("b", t, np.full(t.size, 0.8), np.full(t.size, 735.0), 75.0,
                       {"vl": trial_emg})
    np.testing.assert_allclose(percent_mvc(tr, {"vl": amp})["vl"], pct)
    with pytest.raises(InputError, match="no MVC amplitude for muscle"):
        percent_mvc(tr, {"bf": amp})
    with pytest.raises(InputError, match="mvc_amplitude must be finite and > 0"):
        normalise_emg(pct, 0.0)
    with pytest.raises(InputError, match=r"interval \(2.5, 3.5\) s must .* lie within"):
        mvc_amplitude(mvc, RATE, (2.5, 3.5))
    with pytest.raises(InputError, match="longer than the recording"):
        mvc_amplitude(mvc, RATE, 5.0)


@pytest.mark.parametrize("order", [1, 2, 4, 5, 8])
def test_min_filter_samples_is_the_filters_own_limit(order):
    """The readers refuse a recording by min_filter_samples: exactly where lowpass stops."""
    from kneestab.data.processing import min_filter_samples
    n = min_filter_samples(order)
    assert np.all(np.isfinite(lowpass(np.ones(n), 100.0, 6.0, order)))
    with pytest.raises(InputError, match=f"has {n - 1} samples"):
        lowpass(np.ones(n - 1), 100.0, 6.0, order)
