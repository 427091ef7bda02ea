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

import numpy as np

from kneestab.data.c3d_file import (
    C3DData,
    auto_force,
    c3d_analog_force,
    c3d_analogs,
    c3d_platform,
    c3d_points,
    load_c3d,
    param_value,
    pick_label,
    time_base,
    unit_factor,
)
from kneestab.data.trials import (
    FORCE_LABELS,
    KINDS,
    LEG_PRESS_FORCE_LABELS,
    LEG_PRESS_GROUP,
    META_ENTRY,
    VOLT_UNITS,
    KneeBendTrial,
    LegPressTrial,
    TrialSource,
    check_plausible,
    check_range,
    name_from,
    parse_value,
)
from kneestab.errors import InputError, TrialError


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


def read_knee_bend_c3d(path, *, hip: str | None = None, ankle: str | None = None,
                       force: str = "auto", platform: int = 1,
                       emg="auto", emg_prefix: str = "EMG", mass: float | None = None,
                       vertical: str = "z", horizontal: str = "x", force_sign="auto",
                       rate: str = "analog", name: str | None = None,
                       model=None) -> KneeBendTrial:
    """Read a knee-bend trial from a C3D file (with ezc3d).

    * Markers ``hip`` and ``ankle`` by label (exact, then case-insensitive, then the part after
      a ``Subject:`` prefix). Without them the defaults :data:`HIP_LABELS` /
      :data:`ANKLE_LABELS` are tried; none or several matching is an error listing the labels.
      Units from ``POINT:UNITS`` (mm, cm or m; mm if absent) are converted to m. X is the
      hip-ankle distance in the sagittal plane spanned by ``horizontal`` and ``vertical``
      (default x and z).
    * Vertical force: ``force="platform"`` uses force platform ``platform`` (1-based,
      ``FORCE_PLATFORM`` group, force in N by ezc3d in the lab frame, ``vertical``
      component), ``force=<analog label>`` a named analog channel (unit N or kN; N if
      absent); ``force="auto"`` (default) the platform if the file has one, else the analog
      channel labelled one of :data:`FORCE_LABELS`. ``force_sign="auto"``
      makes the median force positive (a plate's channel usually gives the force *on* the
      plate); +1 or -1 forces a sign.
    * EMG: ``emg="auto"`` takes every analog channel whose label starts with ``emg_prefix``
      (case-insensitive; the muscle name is the rest, separators stripped); a dict
      ``{muscle: label}`` chooses channels; ``None`` reads none. Units V, mV or uV (V if absent).
    * Mass: ``mass=`` or the file's ``SUBJECT:MASS`` (kg); one is required.
    * Time base: ``rate="analog"`` (default) keeps the analog samples up to the last marker
      frame and interpolates the markers onto them (cubic spline); ``rate="points"`` keeps the
      marker frames and takes the analog sample at each frame instant (no anti-aliasing: not
      for raw EMG). t = frame / point rate, counting from the file's first frame.

    Missing markers (NaN or negative residual) or analog NaN, unknown labels or units, and
    X outside :data:`PLAUSIBLE_X` raise :class:`TrialError` naming file, label and frame.
    """
    data = load_c3d(path)
    return knee_bend_from_c3d(data, hip=hip, ankle=ankle, force=force, platform=platform,
                              emg=emg, emg_prefix=emg_prefix, mass=mass, vertical=vertical,
                              horizontal=horizontal, force_sign=force_sign, rate=rate,
                              name=name, model=model)


def _signed(F_raw: np.ndarray, force_sign) -> tuple[np.ndarray, float]:
    if force_sign == "auto":
        sign = 1.0 if np.median(F_raw) >= 0 else -1.0
    elif force_sign in (1, -1):
        sign = float(force_sign)
    else:
        raise InputError(f"force_sign must be 'auto', 1 or -1, got {force_sign!r}")
    return sign * F_raw, sign


def _c3d_metadata(params) -> dict:
    metadata = {}
    entries = param_value(params, "KNEESTAB", "METADATA", []) if "KNEESTAB" in params else []
    for entry in entries or []:
        m = META_ENTRY.match(str(entry))
        if m:
            metadata[m.group(1)] = parse_value(m.group(2))
    return metadata


def knee_bend_from_c3d(data: C3DData, *, hip=None, ankle=None, force="auto", platform=1,
                       emg="auto", emg_prefix="EMG", mass=None, vertical="z", horizontal="x",
                       force_sign="auto", rate="analog", name=None,
                       model=None) -> KneeBendTrial:
    """Knee-bend trial from a loaded C3D (options: :func:`read_knee_bend_c3d`)."""
    path, params, analogs, first_frame = data.path, data.params, data.analogs, data.first_frame
    spath = str(path)
    h_axis, v_axis = _axis(horizontal, "horizontal"), _axis(vertical, "vertical")
    if h_axis == v_axis:
        raise InputError("horizontal and vertical must be different axes")

    # markers
    pt = c3d_points(data, hip, ankle)
    labels = pt.labels
    for m, i in ((pt.hip, pt.i_hip), (pt.ankle, pt.i_ank)):
        for axis in (h_axis, v_axis):
            _gap_error(path, m[axis], labels[i], first_frame)
    X_frames = np.hypot(pt.hip[h_axis] - pt.ankle[h_axis], pt.hip[v_axis] - pt.ankle[v_axis])
    t_frames = (first_frame + np.arange(pt.n_frames)) / pt.rate

    # analogs
    an = c3d_analogs(data, pt.n_frames)
    a_labels, a_units, ratio = an.labels, an.units, an.ratio
    details = {"hip": labels[pt.i_hip], "ankle": labels[pt.i_ank], "point_rate": pt.rate,
               "analog_rate": an.rate, "plane": f"{horizontal}{vertical}"}

    if force == "auto":
        force = auto_force(path, params, an, FORCE_LABELS, "the vertical force")
    if force == "platform":
        F_raw = c3d_platform(data, an, platform, "vertical force")[v_axis]
        force_label = f"platform {platform}"
        details["force"] = f"force platform {platform}, {vertical} component"
    else:
        F_raw, force_label = c3d_analog_force(data, an, force)
        details["force"] = f"analog {force_label!r}"
    _gap_error(path, F_raw, force_label, first_frame, ratio, "force")
    F_raw, details["force_sign"] = _signed(F_raw, force_sign)

    channels = {}
    if emg == "auto":
        prefix = str(emg_prefix).lower()
        for j, lab in enumerate(a_labels):
            if prefix and lab.lower().startswith(prefix):
                muscle = lab[len(prefix):].strip(" _-:.")
                if not muscle:
                    raise TrialError(f"EMG label has no muscle name after the prefix "
                                     f"{emg_prefix!r}; give emg={{muscle: label}}", file=path,
                                     label=lab)
                if muscle in channels:
                    raise TrialError(f"two EMG channels give the muscle name {muscle!r}; "
                                     "give emg={muscle: label}", file=path, label=lab)
                channels[muscle] = j
    elif isinstance(emg, dict):
        for muscle, lab in emg.items():
            channels[str(muscle)] = pick_label(path, a_labels, str(lab), (), "EMG analog", "emg")
    elif emg not in (None, False):
        raise InputError(f"emg must be 'auto', a dict {{muscle: label}} or None, got {emg!r}")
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

    # metadata and mass
    metadata = _c3d_metadata(params)
    file_mass = None
    if "SUBJECT" in params and "MASS" in params["SUBJECT"]:
        values = np.ravel(param_value(params, "SUBJECT", "MASS", []))
        if values.size:
            try:
                file_mass = float(values[0])
            except (TypeError, ValueError):
                file_mass = None
    if mass is None:
        if file_mass is None:
            raise TrialError("missing metadata 'mass' (kg): the file has no SUBJECT:MASS; give "
                             "mass=<kg>", file=path)
        mass = file_mass
    try:
        mass = float(mass)
    except (TypeError, ValueError):
        raise InputError(f"mass must be a number (kg), got {mass!r}") from None
    if not (math.isfinite(mass) and mass > 0):
        raise TrialError(f"mass must be > 0 kg, got {mass:g}", file=path)
    trial_name = name or name_from(spath, metadata)
    metadata = {k: v for k, v in metadata.items() if k not in ("name", "mass")}
    source = TrialSource(spath, "c3d", f"{labels[pt.i_hip]}-{labels[pt.i_ank]}",
                         point_rate=pt.rate, details=details)
    check_plausible(X_frames, source, t_frames)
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
    F_raw, details["force_sign"] = _signed(F_raw, force_sign)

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
