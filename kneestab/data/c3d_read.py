"""Knee-bend and leg-press trials from C3D files (with ezc3d).

``read_knee_bend_c3d`` and ``read_leg_press_c3d`` (their docstrings describe the options:
marker and force labels, force platforms, EMG channels, units, metadata, the time base);
``read_trial`` in :mod:`kneestab.data.reading` chooses between them (a ``LEGPRESS`` parameter
group, or ``load_mass=``, ``inclination_deg=`` or ``kind=``, makes a leg-press trial). What the
file holds (markers, analogs, force platforms) is read by :mod:`kneestab.data.c3d_file`.
Problems raise :class:`TrialError` naming the file, the label and the 1-based frame.
"""
from __future__ import annotations

import math
import re
import warnings

import numpy as np

from kneestab.data.c3d_file import (
    C3DData,
    auto_force,
    c3d_analog_force,
    c3d_analogs,
    c3d_plates_sum,
    c3d_platform,
    c3d_points,
    crop,
    load_c3d,
    param_value,
    pick_label,
    plates_used,
    time_base,
    unit_factor,
)
from kneestab.data.emg import group_of
from kneestab.data.processing import MAX_GAP_FRAMES, fill_gaps, gaps
from kneestab.data.trials import (
    FORCE_LABELS,
    GRAVITY,
    KINDS,
    LEG_PRESS_FORCE_LABELS,
    LEG_PRESS_GROUP,
    META_ENTRY,
    VOLT_UNITS,
    WEIGHT_BAND,
    KneeBendTrial,
    LegPressTrial,
    TrialSource,
    check_filterable,
    check_plausible,
    check_range,
    check_weight,
    name_from,
    parse_value,
    resolve_mass,
    signed_force,
)
from kneestab.errors import InputError, TrialError, TrialWarning


def _axis(name: str, option: str) -> int:
    axes = {"x": 0, "y": 1, "z": 2}
    if str(name).lower() not in axes:
        raise InputError(f"{option} must be 'x', 'y' or 'z', got {name!r}")
    return axes[str(name).lower()]


def _gap_error(path, values: np.ndarray, label: str, first_frame: int, ratio: int = 1,
               what="marker"):
    bad = ~np.isfinite(values)
    if not bad.any():
        return
    i = int(np.argmax(bad))
    j = i + int(np.argmax(~bad[i:])) if (~bad[i:]).any() else values.size
    frames = (first_frame + i // ratio + 1, first_frame + (j - 1) // ratio + 1)
    span = f"frames {frames[0]}-{frames[1]}" if frames[1] > frames[0] else f"frame {frames[0]}"
    unit = "samples" if ratio > 1 else "frames"
    raise TrialError(f"{what} data missing (NaN) for {j - i} {unit} ({span}); fill the gap "
                     "before reading", file=path, frame=frames[0], label=label)


def _filled_markers(path, pt, axes, first_frame: int, max_gap: int) -> list[str]:
    """Fill the hip and ankle markers' gaps of up to ``max_gap`` frames by cubic spline, in
    place (:func:`~kneestab.data.processing.fill_gaps`); a longer gap, or one at either end
    of the recording, is a TrialError that names its frames and times and suggests the part
    of the recording without it (start=/end=). Returns one text per gap filled."""
    filled = []
    for m, i in ((pt.hip, pt.i_hip), (pt.ankle, pt.i_ank)):
        missing = np.zeros(m.shape[1], dtype=bool)
        for axis in axes:
            missing |= ~np.isfinite(m[axis])
        if not missing.any():
            continue
        for axis in range(3):
            m[axis, missing] = np.nan      # one gap per frame, whichever axes it hit
        for axis in axes:
            m[axis], done = fill_gaps(m[axis], max_gap)
        left = gaps(m[axes[0]])
        if left:
            g = max(left, key=lambda g: g.size)
            raise TrialError(_gap_message(g, m.shape[1], first_frame, pt.rate, max_gap),
                             file=path, frame=first_frame + g.first + 1, label=pt.labels[i])
        filled += [f"{pt.labels[i]}: {g.size} frame(s) at frames "
                   f"{first_frame + g.first + 1}-{first_frame + g.last + 1}" for g in done]
    return filled


def _gap_message(g, n_frames: int, first_frame: int, rate: float, max_gap: int) -> str:
    frames = f"frames {first_frame + g.first + 1}-{first_frame + g.last + 1}"
    t0, t1 = (first_frame + g.first) / rate, (first_frame + g.last) / rate
    t_first, t_last = first_frame / rate, (first_frame + n_frames - 1) / rate
    options = []
    if g.first > 0:
        options.append(f"end={(first_frame + g.first - 1) / rate:g} (before it)")
    if g.last < n_frames - 1:
        options.append(f"start={(first_frame + g.last + 1) / rate:g} (after it)")
    why = (f"longer than the {max_gap} frames filled by spline" if g.size > max_gap else
           "at the " + ("start" if g.first == 0 else "end") + " of the recording, where there "
           "is nothing to interpolate from")
    return (f"marker data missing (NaN) for {g.size} frames ({frames}, {t0:g}-{t1:g} s; the "
            f"recording spans {t_first:g}-{t_last:g} s): {why}; analyse the part without the gap "
            f"with {' or '.join(options)} (--start/--end, s)")


def _force_plates(force, platform, used: int):
    """The force platforms (1-based) that ``force`` names, or None for an analog channel.

    "platform": plate ``platform``; "sum": every plate; a number, "1,2", "1+2" or a list of
    numbers: those plates (summed)."""
    if force == "platform":
        return [platform]
    if force == "sum":
        return list(range(1, used + 1))
    if isinstance(force, (int, np.integer)) and not isinstance(force, bool):
        return [int(force)]
    if isinstance(force, (list, tuple)):
        items = list(force)
    elif isinstance(force, str) and force.replace(",", "").replace("+", "").strip().isdigit():
        items = [p for p in force.replace("+", ",").split(",") if p.strip()]
    else:
        return None
    try:
        return [int(p) for p in items]
    except (TypeError, ValueError):
        raise InputError(f"force platforms must be numbers (1-based), got {force!r}") from None


#: a component of the plates' force, or of the hip-ankle vector, this many times the one
#: along the chosen vertical axis says the file's vertical is another axis
AXIS_RATIO = 2.0
_AXES = "xyz"


def _vertical_axis(path, vertical, pt, plate_force, weight: float) -> tuple[int, str]:
    """The vertical axis (index, how it was found): from gravity, as the component of the
    force platforms' mean force that carries the body's ``weight`` (N) - when they carry at
    least the smallest share of it that :func:`check_weight` accepts -, else as the axis along
    which the hip stands above the ankle. ``vertical`` ("auto" or an axis) is checked against
    that evidence; a file read along another axis is refused with the fix."""
    evidence = [("hip-ankle vector", np.abs(np.nanmean(pt.hip - pt.ankle, axis=1)), "m")]
    if plate_force is not None:
        mean_f = np.abs(np.nanmean(plate_force, axis=1))
        if np.linalg.norm(mean_f) >= WEIGHT_BAND[0] * weight:
            evidence.insert(0, ("force on the platforms", mean_f, "N"))
    what, values, unit = evidence[0]
    found = int(np.argmax(values))
    if vertical == "auto":
        return found, f"{_AXES[found]}, from the {what} (mean {values[found]:.3g} {unit})"
    axis = _axis(vertical, "vertical")
    for what, values, unit in evidence:
        best = int(np.argmax(values))
        if best != axis and values[best] > AXIS_RATIO * values[axis]:
            listing = ", ".join(f"{_AXES[k]} {values[k]:.3g} {unit}" for k in range(3))
            raise TrialError(f"read with vertical={_AXES[axis]!r}, but gravity points along "
                             f"{_AXES[best]}: the mean {what} is ({listing}); read the file "
                             f"with vertical={_AXES[best]!r} (--vertical {_AXES[best]})",
                             file=path)
    return axis, f"{_AXES[axis]} (given; checked against the {evidence[0][0]})"


def _horizontal_axis(horizontal, v_axis: int, pt) -> tuple[int, str]:
    """The sagittal horizontal axis: given, or ("auto") of the two horizontal axes the one
    along which the hip moves most against the ankle (a knee bend swings the hip fore-aft)."""
    if horizontal != "auto":
        axis = _axis(horizontal, "horizontal")
        if axis == v_axis:
            raise InputError(f"horizontal and vertical must be different axes, both are "
                             f"{_AXES[axis]!r}")
        return axis, f"{_AXES[axis]} (given)"
    others = [k for k in range(3) if k != v_axis]
    d = pt.hip - pt.ankle
    spread = [float(np.nanmax(d[k]) - np.nanmin(d[k])) for k in others]
    axis = others[int(np.argmax(spread))] if spread[0] != spread[1] else others[0]
    return axis, f"{_AXES[axis]}, the horizontal axis of the larger hip sway"


def read_knee_bend_c3d(path, *, hip: str | None = None, ankle: str | None = None,
                       force="auto", platform: int = 1,
                       emg="auto", emg_prefix: str = "EMG", mass: float | None = None,
                       fallback_mass: float | None = None,
                       vertical: str = "auto", horizontal: str = "auto", force_sign="auto",
                       start: float | None = None, end: float | None = None,
                       max_gap: int = MAX_GAP_FRAMES,
                       rate: str = "analog", name: str | None = None,
                       model=None) -> KneeBendTrial:
    """Read a knee-bend trial from a C3D file (with ezc3d).

    * Part of the recording: ``start``, ``end`` (s, on the file's time base, t = frame /
      point rate counting from frame 0) keep the frames between them.
    * Markers ``hip`` and ``ankle`` by label (exact, then case-insensitive, then the part after
      a ``Subject:`` prefix). Without them the defaults :data:`HIP_LABELS` /
      :data:`ANKLE_LABELS` are tried; none or several matching is an error listing the labels.
      Units from ``POINT:UNITS`` (mm, cm or m; mm if absent) are converted to m. Gaps of up
      to ``max_gap`` frames are filled by cubic spline (a :class:`TrialWarning` and
      ``source.details["gaps_filled"]`` say where); longer gaps are an error naming the
      frames, with the ``start``/``end`` that avoid them.
    * Axes: ``vertical="auto"`` (default) finds the vertical from gravity - the component of
      the force platforms' mean force that carries the weight, else the axis along which the
      hip stands above the ankle; a given axis ("x", "y", "z") is checked against the same
      evidence and refused when gravity points along another. ``horizontal="auto"``: of the
      two other axes, the one of the larger hip sway. X is the hip-ankle distance in the
      sagittal plane they span.
    * Vertical force: ``force="auto"`` (default) sums every force platform in the file
      (``FORCE_PLATFORM`` group; force in N by ezc3d in the lab frame, vertical component),
      or without platforms takes the analog channel labelled one of :data:`FORCE_LABELS`;
      ``force="sum"`` sums every platform, a number or a list (``2``, ``"1,2"``, ``[1, 2]``)
      takes those platforms (summed: one foot per plate), ``force="platform"`` the plate
      ``platform``, and any other text is an analog channel label (unit N or kN; N if
      absent). ``force_sign="auto"`` makes the median force positive (a plate's channel
      usually gives the force *on* the plate); +1 or -1 forces a sign.
    * EMG: ``emg="auto"`` takes every analog channel whose label starts with ``emg_prefix``
      (case-insensitive; the muscle name is the rest, separators stripped) or names a knee
      muscle (:func:`~kneestab.data.emg.group_of`, e.g. "Right Rectus femoris" ->
      ``Right_Rectus_femoris``); channels without a usable muscle name are left out with a
      :class:`TrialWarning`. A dict ``{muscle: label}`` chooses channels; ``None`` reads none.
      Units V, mV or uV (V if absent).
    * Mass (kg): ``mass=``, else the file's ``SUBJECT:MASS``, else ``fallback_mass`` (e.g.
      the parameter file's ``m``); one is required. ``source.details["mass"]`` says which.
    * Time base: ``rate="analog"`` (default) keeps the analog samples up to the last marker
      frame and interpolates the markers onto them (cubic spline); ``rate="points"`` keeps the
      marker frames and takes the analog sample at each frame instant (no anti-aliasing: not
      for raw EMG). t = frame / point rate, counting from the file's first frame.

    Missing markers or analog NaN, unknown labels or units, a wrong vertical axis, fewer
    samples than a low-pass filter needs, and X outside :data:`PLAUSIBLE_X` raise
    :class:`TrialError` naming file, label and frame.
    """
    data = load_c3d(path)
    return knee_bend_from_c3d(data, hip=hip, ankle=ankle, force=force, platform=platform,
                              emg=emg, emg_prefix=emg_prefix, mass=mass,
                              fallback_mass=fallback_mass, vertical=vertical,
                              horizontal=horizontal, force_sign=force_sign, start=start,
                              end=end, max_gap=max_gap, rate=rate, name=name, model=model)


def _c3d_metadata(params) -> dict:
    metadata = {}
    entries = param_value(params, "KNEESTAB", "METADATA", []) if "KNEESTAB" in params else []
    for entry in entries or []:
        m = META_ENTRY.match(str(entry))
        if m:
            metadata[m.group(1)] = parse_value(m.group(2))
    return metadata


def _muscle_name(label: str, prefix: str) -> str:
    """The muscle name of an EMG channel label: after ``prefix`` if it starts with it, words
    joined by "_" (a column name)."""
    if prefix and label.lower().startswith(prefix):
        label = label[len(prefix):]
    return "_".join(re.findall(r"[A-Za-z0-9]+", label))


def _emg_channels(path, a_labels, emg, emg_prefix) -> dict[str, int]:
    """{muscle: analog index} of ``emg`` ("auto", a dict {muscle: label} or None)."""
    channels = {}
    if emg == "auto":
        prefix = str(emg_prefix).lower()
        for j, lab in enumerate(a_labels):
            prefixed = bool(prefix) and lab.lower().startswith(prefix)
            if not (prefixed or group_of(_muscle_name(lab, ""))):
                continue
            muscle = _muscle_name(lab, prefix if prefixed else "")
            if not muscle:
                warnings.warn(f"{path}: EMG channel {lab!r} names no muscle after the prefix "
                              f"{emg_prefix!r}; left out (choose channels with emg={{muscle: "
                              "label}}, --emg MUSCLE=LABEL)", TrialWarning, stacklevel=4)
            elif muscle in channels:
                warnings.warn(f"{path}: EMG channels {a_labels[channels[muscle]]!r} and {lab!r} "
                              f"both give the muscle name {muscle!r}; the second is left out "
                              "(choose with emg={muscle: label}, --emg MUSCLE=LABEL)",
                              TrialWarning, stacklevel=4)
            else:
                channels[muscle] = j
    elif isinstance(emg, dict):
        for muscle, lab in emg.items():
            channels[str(muscle)] = pick_label(path, a_labels, str(lab), (), "EMG analog", "emg")
    elif emg not in (None, False):
        raise InputError(f"emg must be 'auto', a dict {{muscle: label}} or None, got {emg!r}")
    return channels


def knee_bend_from_c3d(data: C3DData, *, hip=None, ankle=None, force="auto", platform=1,
                       emg="auto", emg_prefix="EMG", mass=None, fallback_mass=None,
                       vertical="auto", horizontal="auto", force_sign="auto", start=None,
                       end=None, max_gap=MAX_GAP_FRAMES, rate="analog", name=None,
                       model=None) -> KneeBendTrial:
    """Knee-bend trial from a loaded C3D (options: :func:`read_knee_bend_c3d`)."""
    data = crop(data, start, end)
    path, params, analogs, first_frame = data.path, data.params, data.analogs, data.first_frame
    spath = str(path)

    # markers
    pt = c3d_points(data, hip, ankle)
    labels = pt.labels
    an = c3d_analogs(data, pt.n_frames)
    a_labels, a_units, ratio = an.labels, an.units, an.ratio
    details = {"hip": labels[pt.i_hip], "ankle": labels[pt.i_ank], "point_rate": pt.rate,
               "analog_rate": an.rate}
    if start is not None or end is not None:
        details["part"] = f"start={start}, end={end} (s)"

    # force: platforms (their 3-D force also finds the vertical) or one analog channel
    if force == "auto":
        force = "sum" if plates_used(params) > 0 else auto_force(path, params, an, FORCE_LABELS,
                                                                 "the vertical force")
    plates = _force_plates(force, platform, plates_used(params))
    plate_force = None
    if plates is not None:
        if not plates:
            raise TrialError("force='sum', but the file has no force platform; give the "
                             f"vertical force as force=<analog label>; analog labels: "
                             f"{an.listing}", file=path)
        plate_force = c3d_plates_sum(data, an, plates, "vertical force")
        force_label = "platform" + ("s " if len(plates) > 1 else " ") + "+".join(map(str,
                                                                                    plates))
    else:
        F_raw, force_label = c3d_analog_force(data, an, force)
        details["force"] = f"analog {force_label!r}"

    file_mass = None
    if "SUBJECT" in params and "MASS" in params["SUBJECT"]:
        values = np.ravel(param_value(params, "SUBJECT", "MASS", []))
        if values.size:
            try:
                file_mass = float(values[0])
            except (TypeError, ValueError):
                file_mass = None
    mass, details["mass"] = resolve_mass(mass, file_mass, "SUBJECT:MASS", fallback_mass, path)

    v_axis, details["vertical"] = _vertical_axis(path, vertical, pt, plate_force,
                                                 mass * GRAVITY)
    h_axis, details["horizontal"] = _horizontal_axis(horizontal, v_axis, pt)
    details["plane"] = f"{_AXES[h_axis]}{_AXES[v_axis]}"
    filled = _filled_markers(path, pt, (h_axis, v_axis), first_frame, int(max_gap))
    if filled:
        details["gaps_filled"] = "; ".join(filled)
        warnings.warn(f"{path}: marker gaps filled by cubic spline: {details['gaps_filled']}",
                      TrialWarning, stacklevel=3)
    X_frames = np.hypot(pt.hip[h_axis] - pt.ankle[h_axis], pt.hip[v_axis] - pt.ankle[v_axis])
    t_frames = (first_frame + np.arange(pt.n_frames)) / pt.rate
    if plate_force is not None:
        F_raw = plate_force[v_axis]
        details["force"] = f"force {force_label}, {_AXES[v_axis]} component"
    _gap_error(path, F_raw, force_label, first_frame, ratio, "force")
    F_raw, details["force_sign"] = signed_force(F_raw, force_sign)

    channels = _emg_channels(path, a_labels, emg, emg_prefix)
    emg_raw = {}
    for muscle, j in channels.items():
        factor = unit_factor(path, a_units[j], VOLT_UNITS, "EMG", a_labels[j], "v")
        values = analogs[0, j] * factor
        _gap_error(path, values, a_labels[j], first_frame, ratio, "EMG")
        emg_raw[muscle] = values
    details["emg"] = ", ".join(f"{m}={a_labels[j]}" for m, j in channels.items())

    # one time base
    t, X, out = time_base(rate, data, pt, an, X_frames,
                          {"": F_raw, **{f"emg {m}": v for m, v in emg_raw.items()}})
    FG = out.pop("")
    emg_out = {k[4:]: v for k, v in out.items()}
    details["rate"] = rate

    metadata = _c3d_metadata(params)
    trial_name = name or name_from(spath, metadata)
    metadata = {k: v for k, v in metadata.items() if k not in ("name", "mass")}
    source = TrialSource(spath, "c3d", f"{labels[pt.i_hip]}-{labels[pt.i_ank]}",
                         point_rate=pt.rate, details=details)
    check_plausible(X_frames, source, t_frames)
    check_filterable(t.size, path)
    check_weight(FG, mass, details["mass"], details["force"], path)
    trial = KneeBendTrial(trial_name, t, X, FG, mass, emg_out, metadata, source)
    if model is not None:
        check_range(trial, model)
    return trial


_FORCE_COMPONENTS = ("leg", "resultant")


def _file_number(text: str) -> float:
    """A 32-bit C3D float parameter -> the shortest decimal giving the same float32
    (85.3 written reads 85.3, not 85.30000305)."""
    return float(str(np.float32(text)))


def _leg_press_metadata(data: C3DData, load_mass, inclination_deg, kind):
    """load_mass (kg), inclination (deg), kind: keywords, else the LEGPRESS parameters."""
    path, params = data.path, data.params
    group = params[LEG_PRESS_GROUP] if LEG_PRESS_GROUP in params else {}
    out = {}
    for key, param, unit, given in (("load_mass", "LOAD_MASS", "kg", load_mass),
                                    ("inclination_deg", "INCLINATION", "degrees",
                                     inclination_deg)):
        where = f"{LEG_PRESS_GROUP}:{param}"
        if given is None:
            if param not in group:
                raise TrialError(f"missing metadata {key!r} ({unit}): the file has no {where}; "
                                 f"give {key}=<{unit}>", file=path)
            values = np.ravel(np.asarray(param_value(params, LEG_PRESS_GROUP, param, []),
                                         dtype=object))
            try:
                value = _file_number(values[0])
            except (IndexError, TypeError, ValueError):
                raise TrialError(f"{where} must be a number ({unit}), got "
                                 f"{list(values)!r}", file=path) from None
            src = where
        else:
            try:
                value = float(given)
            except (TypeError, ValueError):
                raise InputError(f"{key} must be a number ({unit}), got {given!r}") from None
            src = f"{key}="
        if not math.isfinite(value):
            raise TrialError(f"{key} ({src}) must be finite, got {value}", file=path)
        if key == "load_mass" and value < 0:
            raise TrialError(f"load_mass ({src}) must be >= 0 kg, got {value:g}", file=path)
        if key == "inclination_deg" and not -90.0 <= value <= 90.0:
            raise TrialError(f"inclination_deg ({src}) must lie in [-90, 90] degrees, got "
                             f"{value:g}", file=path)
        out[key] = value
    if kind is None:
        if "KIND" not in group:
            raise TrialError(f"missing metadata 'kind' ({' or '.join(KINDS)}): the file has no "
                             f"{LEG_PRESS_GROUP}:KIND; give kind='concentric' or "
                             "kind='isometric'", file=path)
        raw = param_value(params, LEG_PRESS_GROUP, "KIND", [])
        raw = raw[0] if isinstance(raw, (list, tuple, np.ndarray)) and len(raw) else raw
        src = f"{LEG_PRESS_GROUP}:KIND"
    else:
        raw, src = kind, "kind="
    out["kind"] = str(raw).strip().lower()
    if out["kind"] not in KINDS:
        raise TrialError(f"kind ({src}) must be {' or '.join(KINDS)}, got {raw!r}", file=path)
    return out


def read_leg_press_c3d(path, *, hip: str | None = None, ankle: str | None = None,
                       force: str = "auto", platform: int = 1, force_component: str = "leg",
                       force_sign="auto", load_mass: float | None = None,
                       inclination_deg: float | None = None, kind: str | None = None,
                       rate: str = "analog", name: str | None = None,
                       model=None) -> LegPressTrial:
    """Read a leg-press trial from a C3D file (with ezc3d).

    * Markers ``hip`` and ``ankle`` by label, as :func:`read_knee_bend_c3d` (exact, then
      case-insensitive, then after a ``Subject:`` prefix; defaults :data:`HIP_LABELS` /
      :data:`ANKLE_LABELS`); units from ``POINT:UNITS`` (mm if absent). X is the full 3-D
      hip-ankle distance (on a sledge the leg need not lie in a lab plane).
    * Force at the feet: ``force="platform"`` uses force platform ``platform`` (1-based; force
      in the lab frame by ezc3d); ``force_component="leg"`` (default) takes its component along
      the hip-to-ankle line (the unit vector from hip to ankle, per frame, interpolated onto
      the analog samples): the force along the sledge and the force conjugate to X in the
      model; ``"resultant"`` takes the magnitude of the force vector (never negative).
      ``force=<analog label>`` reads a named analog channel (N or kN; N if absent);
      ``force="auto"`` (default) the platform if the file has one, else the analog channel
      labelled one of :data:`LEG_PRESS_FORCE_LABELS`. ``force_sign="auto"`` makes the
      median force positive; +1 or -1 forces a sign.
    * Metadata: ``load_mass=`` (kg), ``inclination_deg=`` (degrees) and ``kind=``
      (``concentric`` / ``isometric``), else the file's ``LEGPRESS:LOAD_MASS``,
      ``LEGPRESS:INCLINATION`` (degrees) and ``LEGPRESS:KIND``; one of each is required. Name
      and further metadata from ``KNEESTAB:METADATA`` (``key: value`` entries).
    * Time base: ``rate="analog"`` (default) or ``"points"``, as :func:`read_knee_bend_c3d`.

    Missing markers (NaN or negative residual) or analog NaN, unknown labels or units, missing
    metadata and X outside :data:`PLAUSIBLE_X` raise :class:`TrialError` naming file, label
    and frame.
    """
    data = load_c3d(path)
    return leg_press_from_c3d(data, hip=hip, ankle=ankle, force=force, platform=platform,
                              force_component=force_component, force_sign=force_sign,
                              load_mass=load_mass, inclination_deg=inclination_deg,
                              kind=kind, rate=rate, name=name, model=model)


def leg_press_from_c3d(data: C3DData, *, hip=None, ankle=None, force="auto", platform=1,
                       force_component="leg", force_sign="auto", load_mass=None,
                       inclination_deg=None, kind=None, rate="analog", name=None,
                       model=None) -> LegPressTrial:
    """Leg-press trial from a loaded C3D (options: :func:`read_leg_press_c3d`)."""
    path, params, first_frame = data.path, data.params, data.first_frame
    if force_component not in _FORCE_COMPONENTS:
        raise InputError(f"force_component must be {' or '.join(map(repr, _FORCE_COMPONENTS))}"
                         f", got {force_component!r}")
    if rate not in ("analog", "points"):
        raise InputError(f"rate must be 'analog' or 'points', got {rate!r}")
    meta = _leg_press_metadata(data, load_mass, inclination_deg, kind)

    pt = c3d_points(data, hip, ankle)
    labels = pt.labels
    for m, i in ((pt.hip, pt.i_hip), (pt.ankle, pt.i_ank)):
        for axis in range(3):
            _gap_error(path, m[axis], labels[i], first_frame)
    leg = pt.ankle - pt.hip                      # 3 x frames, m
    X_frames = np.sqrt(np.sum(leg ** 2, axis=0))
    t_frames = (first_frame + np.arange(pt.n_frames)) / pt.rate
    x_from = f"{labels[pt.i_hip]}-{labels[pt.i_ank]}"
    source = TrialSource(str(path), "c3d", x_from, point_rate=pt.rate)
    check_plausible(X_frames, source, t_frames)

    an = c3d_analogs(data, pt.n_frames)
    details = {"hip": labels[pt.i_hip], "ankle": labels[pt.i_ank], "point_rate": pt.rate,
               "analog_rate": an.rate, "x": "3-D hip-ankle distance"}
    if force == "auto":
        force = auto_force(path, params, an, LEG_PRESS_FORCE_LABELS, "the force")
    if force == "platform":
        F_lab = c3d_platform(data, an, platform, "force at the feet")
        force_label = f"platform {platform}"
        if force_component == "resultant":
            F_raw = np.sqrt(np.sum(F_lab ** 2, axis=0))
            details["force"] = f"force platform {platform}, resultant"
        else:
            frame = np.arange(F_lab.shape[1]) / an.ratio      # fractional frame index
            e = np.array([np.interp(frame, np.arange(pt.n_frames), leg[k] / X_frames)
                          for k in range(3)])
            e /= np.sqrt(np.sum(e ** 2, axis=0))
            F_raw = np.sum(F_lab * e, axis=0)
            details["force"] = f"force platform {platform}, component along hip-ankle"
    else:
        F_raw, force_label = c3d_analog_force(data, an, force)
        details["force"] = f"analog {force_label!r}"
    _gap_error(path, F_raw, force_label, first_frame, an.ratio, "force")
    F_raw, details["force_sign"] = signed_force(F_raw, force_sign)

    t, X, out = time_base(rate, data, pt, an, X_frames, {"F": F_raw})
    details["rate"] = rate
    metadata = _c3d_metadata(params)
    trial_name = name or name_from(str(path), metadata)
    metadata = {k: v for k, v in metadata.items()
                if k not in ("name", "load_mass", "inclination_deg", "kind")}
    source = TrialSource(str(path), "c3d", x_from, point_rate=pt.rate, details=details)
    trial = LegPressTrial(trial_name, t, X, out["F"], meta["load_mass"],
                          math.radians(meta["inclination_deg"]), meta["kind"], metadata, source)
    if model is not None:
        check_range(trial, model)
    return trial
