"""Writing knee-bend and leg-press trials as C3D files (with ezc3d), atomically.

``write_knee_bend_c3d`` and ``write_leg_press_c3d`` (their docstrings give the marker
geometry, the force platform or analog force channel, the parameters written); they share the
frame layout check, the padding of the last frame's analog samples and the force-platform
parameters. C3D stores 32-bit floats (about 7 significant digits).
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np

from kneestab._files import atomic_write_bytes
from kneestab.data.trials import (
    KINDS,
    LEG_PRESS_GROUP,
    KneeBendTrial,
    LegPressTrial,
    check_emg_names,
    checked_arrays,
    import_ezc3d,
    metadata_lines,
)
from kneestab.errors import InputError


def _uniform_rate(name: str, t: np.ndarray) -> float:
    dt = np.diff(t)
    step = (t[-1] - t[0]) / (t.size - 1)
    if np.max(np.abs(dt - step)) > 1e-6 * step + 1e-12:
        raise InputError(f"trial {name!r}: writing a C3D needs uniform sampling; resample first "
                         "(kneestab.data.processing.resample)")
    return 1.0 / step


def _c3d_frames(name: str, t: np.ndarray, point_rate: float | None):
    """(point_rate, ratio, first_frame, n_frames) for writing uniformly sampled ``t`` as C3D:
    ``ratio`` analog samples per point frame (a whole number; point_rate None: 1) and
    t[0] a whole frame; frames floor((n - 1) / ratio) + 1."""
    analog_rate = _uniform_rate(name, t)
    point_rate = analog_rate if point_rate is None else float(point_rate)
    ratio_f = analog_rate / point_rate
    ratio = int(round(ratio_f))
    if ratio < 1 or abs(ratio_f - ratio) > 1e-6 * ratio_f:
        raise InputError(f"trial {name!r}: its rate {analog_rate:g} Hz must be a whole multiple "
                         f"of point_rate={point_rate:g} Hz")
    first = t[0] * point_rate
    first_frame = int(round(first))
    if abs(first - first_frame) > 1e-6 or first_frame < 0:
        raise InputError(f"trial {name!r}: t[0] = {t[0]:g} s is not a whole frame at "
                         f"{point_rate:g} Hz (>= 0); shift the time base")
    return point_rate, ratio, first_frame, (t.size - 1) // ratio + 1


def _padded(a: np.ndarray, n_analog: int) -> np.ndarray:
    """``a`` cut or extended to n_analog samples: the last frame's missing analog subframes
    repeat the last sample."""
    out = np.empty(n_analog)
    m = min(a.size, n_analog)
    out[:m] = a[:m]
    out[m:] = a[m - 1]
    return out


def _force_platform(P, corners: np.ndarray) -> None:
    """One type-2 platform on analog channels 1-6, with ``corners`` (3 x 4, mm)."""
    fp = P["FORCE_PLATFORM"]
    fp["USED"]["value"] = np.array([1])
    fp["TYPE"]["value"] = np.array([2])
    fp["CORNERS"]["value"] = corners.reshape(3, 4, 1)
    fp["ORIGIN"]["value"] = np.array([[0.0], [0.0], [-40.0]])
    fp["CHANNEL"]["value"] = np.arange(1, 7).reshape(6, 1)
    fp["CAL_MATRIX"]["value"] = np.zeros((6, 6, 1))


def write_knee_bend_c3d(trial: KneeBendTrial, path, *, point_rate: float = 200.0,
                        hip: str = "HIP", ankle: str = "ANKLE", force: str = "platform",
                        emg_prefix: str = "EMG_",
                        ankle_position=(0.10, 0.15, 0.08)) -> Path:
    """Write a knee-bend trial as C3D (atomically): markers in mm at ``point_rate``, force and
    EMG as analog channels at the trial's own (uniform) rate, a whole multiple of it.

    The ankle marker stays at ``ankle_position`` (m, lab x/y/z) and the hip marker is written
    X straight above it (the model's hip-over-ankle posture). ``force="platform"`` writes a
    type-2 force platform (channels Fx1..Mz1; Fz1 = -FG, the force on the plate; moments 0);
    ``force=<label>`` writes FG as one analog channel of that label instead. EMG channels are
    ``emg_prefix + muscle`` (V). Mass goes to ``SUBJECT:MASS``; name and metadata to
    ``KNEESTAB:METADATA`` (``key: value`` entries). Frames: floor((n - 1) / ratio) + 1; the
    last frame's missing analog subframes repeat the last sample. Reading back with
    ``rate="analog"`` returns the first (frames - 1) * ratio + 1 samples; C3D stores 32-bit
    floats (about 7 significant digits).
    """
    ezc3d = import_ezc3d()
    name = trial.name
    check_emg_names(name, trial.emg)
    arrays = checked_arrays(name, {"time": trial.t, "X": trial.X, "FG": trial.FG,
                                   **{f"emg {m}": v for m, v in trial.emg.items()}})
    t = arrays["time"]
    if not (math.isfinite(trial.mass) and trial.mass > 0):
        raise InputError(f"trial {name!r}: mass must be > 0 kg, got {trial.mass}")
    point_rate, ratio, first_frame, n_frames = _c3d_frames(name, t, point_rate)
    X = arrays["X"][np.arange(n_frames) * ratio]
    c = ezc3d.c3d()
    P = c["parameters"]
    P["POINT"]["RATE"]["value"] = np.array([point_rate])
    P["POINT"]["LABELS"]["value"] = [hip, ankle]
    P["POINT"]["UNITS"]["value"] = ["mm"]
    ank = np.asarray(ankle_position, dtype=float) * 1000.0
    pts = np.zeros((4, 2, n_frames))
    pts[3] = 1.0
    pts[:3, 1, :] = ank[:, None]
    pts[:3, 0, :] = ank[:, None]
    pts[2, 0, :] = ank[2] + X * 1000.0
    c["data"]["points"] = pts
    n_analog = n_frames * ratio
    a_labels, a_units, rows = [], [], []
    if force == "platform":
        for comp, unit in (("Fx1", "N"), ("Fy1", "N"), ("Fz1", "N"), ("Mx1", "Nmm"),
                           ("My1", "Nmm"), ("Mz1", "Nmm")):
            a_labels.append(comp)
            a_units.append(unit)
            rows.append(-_padded(arrays["FG"], n_analog) if comp == "Fz1"
                        else np.zeros(n_analog))
    else:
        a_labels.append(str(force))
        a_units.append("N")
        rows.append(_padded(arrays["FG"], n_analog))
    for muscle in trial.emg:
        a_labels.append(f"{emg_prefix}{muscle}")
        a_units.append("V")
        rows.append(_padded(arrays[f"emg {muscle}"], n_analog))
    if len(set(a_labels)) != len(a_labels):
        raise InputError(f"trial {name!r}: analog labels must differ: {a_labels}")
    P["ANALOG"]["RATE"]["value"] = np.array([point_rate * ratio])
    P["ANALOG"]["LABELS"]["value"] = a_labels
    P["ANALOG"]["UNITS"]["value"] = a_units
    c["data"]["analogs"] = np.asarray(rows, dtype=float)[None, :, :]
    if force == "platform":  # corners so that ezc3d's plate frame is the lab frame (z up)
        _force_platform(P, np.array([[600.0, 400, 0], [0, 400, 0], [0, 0, 0], [600, 0, 0]]).T)
    c["header"]["points"]["first_frame"] = first_frame
    c.add_parameter("SUBJECT", "MASS", [float(trial.mass)])
    meta = {"name": name, **{k: v for k, v in trial.metadata.items() if k not in ("name", "mass")}}
    c.add_parameter("KNEESTAB", "METADATA", _c3d_entries(name, meta))
    return _write_c3d(c, name, path)


def _write_c3d(c, name: str, path) -> Path:
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix=".kneestab-c3d-") as tmp:
        tmp_file = os.path.join(tmp, "trial.c3d")
        try:
            c.write(tmp_file)
        except Exception as exc:
            raise InputError(f"trial {name!r}: ezc3d could not write the C3D "
                             f"({type(exc).__name__}: {exc})") from None
        data = Path(tmp_file).read_bytes()
    return atomic_write_bytes(path, data)


def _c3d_entries(name: str, meta: dict, skip_arrays: bool = False) -> list[str]:
    entries = [line[2:] for line in metadata_lines(meta, skip_arrays)]
    if any(len(e) > 255 for e in entries) or len(entries) > 255:
        raise InputError(f"trial {name!r}: C3D metadata entries are limited to 255 entries of "
                         "255 characters")
    return entries


def write_leg_press_c3d(trial: LegPressTrial, path, *, point_rate: float | None = None,
                        hip: str = "HIP", ankle: str = "ANKLE", force: str = "platform",
                        hip_position=(0.0, 0.0, 0.5), skip_arrays: bool = False) -> Path:
    """Write a leg-press trial as C3D (atomically): markers in mm at ``point_rate`` (default:
    the trial's own uniform rate, one frame per sample), the force as analog data at the
    trial's rate, a whole multiple of ``point_rate``.

    Geometry (lab frame x forward, y left, z up): the hip marker stays at ``hip_position``
    (m, the seat) and the ankle marker (the feet on the sledge) lies at distance X along the
    rail direction u = (cos inclination, 0, sin inclination), so that X = |ankle - hip|.
    ``force="platform"`` writes a type-2 force platform on the footplate: its z axis along u
    (pointing away from the hip), centred on the ankle's first position; channel Fz1 = F (the
    push of the feet on the plate), Fx1, Fy1 and the moments 0, so ezc3d's lab-frame plate
    force is F u. ``force=<label>`` writes F as one analog channel of that label (N).
    Metadata: ``LEGPRESS:LOAD_MASS`` (kg), ``LEGPRESS:INCLINATION`` (degrees) and
    ``LEGPRESS:KIND`` (text); name and ``trial.metadata`` in ``KNEESTAB:METADATA``
    (``key: value`` entries; nested dicts as dotted keys; arrays are an error, or left out with
    ``skip_arrays=True``). C3D stores 32-bit floats (about 7 significant digits); the reader
    returns load mass and inclination as the shortest decimal of the stored float (85.3 stays
    85.3). Frames: floor((n - 1) / ratio) + 1, as :func:`write_knee_bend_c3d`.
    """
    ezc3d = import_ezc3d()
    name = trial.name
    if trial.kind not in KINDS:
        raise InputError(f"trial {name!r}: kind must be {' or '.join(KINDS)}, got "
                         f"{trial.kind!r}")
    arrays = checked_arrays(name, {"time": trial.t, "leg_extension": trial.X,
                                   "force": trial.F})
    t = arrays["time"]
    load_mass, incl = float(trial.load_mass), float(trial.inclination)
    if not (math.isfinite(load_mass) and load_mass >= 0):
        raise InputError(f"trial {name!r}: load_mass must be >= 0 kg, got {trial.load_mass}")
    if not (math.isfinite(incl) and abs(incl) <= math.pi / 2 + 1e-12):
        raise InputError(f"trial {name!r}: inclination must lie in [-pi/2, pi/2] rad, got "
                         f"{trial.inclination}")
    point_rate, ratio, first_frame, n_frames = _c3d_frames(name, t, point_rate)
    if str(hip) == str(ankle):
        raise InputError(f"trial {name!r}: hip and ankle labels must differ")
    X = arrays["leg_extension"][np.arange(n_frames) * ratio]
    u = np.array([math.cos(incl), 0.0, math.sin(incl)])
    hip_mm = np.asarray(hip_position, dtype=float).reshape(3) * 1000.0
    c = ezc3d.c3d()
    P = c["parameters"]
    P["POINT"]["RATE"]["value"] = np.array([point_rate])
    P["POINT"]["LABELS"]["value"] = [str(hip), str(ankle)]
    P["POINT"]["UNITS"]["value"] = ["mm"]
    pts = np.zeros((4, 2, n_frames))
    pts[3] = 1.0
    pts[:3, 0, :] = hip_mm[:, None]
    pts[:3, 1, :] = hip_mm[:, None] + u[:, None] * (X * 1000.0)
    c["data"]["points"] = pts
    n_analog = n_frames * ratio
    F = _padded(arrays["force"], n_analog)
    if force == "platform":
        a_labels = ["Fx1", "Fy1", "Fz1", "Mx1", "My1", "Mz1"]
        a_units = ["N", "N", "N", "Nmm", "Nmm", "Nmm"]
        rows = np.zeros((6, n_analog))
        rows[2] = F
    else:
        a_labels, a_units, rows = [str(force)], ["N"], F[None, :]
    P["ANALOG"]["RATE"]["value"] = np.array([point_rate * ratio])
    P["ANALOG"]["LABELS"]["value"] = a_labels
    P["ANALOG"]["UNITS"]["value"] = a_units
    c["data"]["analogs"] = np.asarray(rows, dtype=float)[None, :, :]
    if force == "platform":
        # plate axes: x = y_lab x u, y = y_lab, z = u (into the footplate, away from the hip)
        ax, ay = np.array([u[2], 0.0, -u[0]]), np.array([0.0, 1.0, 0.0])
        centre = pts[:3, 1, 0]
        w, h = 150.0, 200.0                                   # half sizes, mm
        corners = np.array([centre + w * ax + h * ay, centre - w * ax + h * ay,
                            centre - w * ax - h * ay, centre + w * ax - h * ay]).T
        _force_platform(P, corners)
    c["header"]["points"]["first_frame"] = first_frame
    c.add_parameter(LEG_PRESS_GROUP, "LOAD_MASS", [load_mass])
    # 12 significant digits: 30 degrees is written 30.0, not 29.999999999999996
    c.add_parameter(LEG_PRESS_GROUP, "INCLINATION", [float(f"{math.degrees(incl):.12g}")])
    c.add_parameter(LEG_PRESS_GROUP, "KIND", trial.kind)
    meta = {"name": name, **{k: v for k, v in trial.metadata.items()
                             if k not in ("name", "load_mass", "inclination_deg", "kind")}}
    c.add_parameter("KNEESTAB", "METADATA", _c3d_entries(name, meta, skip_arrays))
    return _write_c3d(c, name, path)
