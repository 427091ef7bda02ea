"""Measured trials: knee bends (markers or leg extension, force plate, EMG) and leg-press pushes.

The in-memory form every reader returns and every analysis takes. All arrays are SI, on one
strictly increasing time base.

This module holds the trial classes and what the readers and writers share: the labels and
unit tables, the plausibility check of X, :func:`check_range` and the metadata and array
checks of the writers. The file formats live with the code that implements them:

* :mod:`kneestab.data.reading`: ``read_trial``, dispatching on extension and content;
* :mod:`kneestab.data.csv_files`: CSV reading and writing (the CSV format);
* :mod:`kneestab.data.c3d_read` (trials from C3D) on :mod:`kneestab.data.c3d_file` (what a C3D
  file holds, via ezc3d), and :mod:`kneestab.data.c3d_write`.

Every file is written atomically. Every problem - missing file, column or metadata, a
non-number, an empty cell or NaN (a gap), time not strictly increasing, a leg extension that is
not a plausible length in metres - raises :class:`TrialError` naming the file, the column and
the 1-based line of the file (CSV) or the frame (C3D). ``check_range(trial, model)`` (or
``model=`` to a reader) also checks X against ``model.valid_range`` and suggests a unit mistake
(mm or cm instead of m).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kneestab.data.processing import min_filter_samples
from kneestab.errors import InputError, TrialError, TrialRangeError

KINDS = ("concentric", "isometric")

#: A leg extension (hip-ankle distance) outside this interval (m) is not a human leg in metres;
#: the readers reject it and suggest a unit mistake.
PLAUSIBLE_X = (0.0, 3.0)

#: Markers tried, case-insensitively and in this order, when ``hip``/``ankle`` are not given.
HIP_LABELS = ("HIP", "LHIP", "RHIP", "L_HIP", "R_HIP", "LGT", "RGT", "LGTR", "RGTR",
              "LTRO", "RTRO", "TROCHANTER")
ANKLE_LABELS = ("ANKLE", "ANK", "LANK", "RANK", "L_ANK", "R_ANK", "LANKLE", "RANKLE", "LLM",
                "RLM", "LMAL", "RMAL", "MALLEOLUS")

#: Analog channels tried for the vertical force when the file has no force platform.
FORCE_LABELS = ("Fz", "force_z", "FG", "Fz1", "Force.Fz", "Force.Fz1")

#: Analog channels tried for the leg-press force when the file has no force platform.
LEG_PRESS_FORCE_LABELS = ("force", "F", "Fz", "Fz1", "Force.Fz1", "Force.Fz")

#: C3D parameter group of the leg-press metadata (its presence makes a leg-press C3D).
LEG_PRESS_GROUP = "LEGPRESS"

#: Length, force and voltage units of C3D channels (lower case) -> factor to SI.
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
FORCE_UNITS = {"n": 1.0, "kn": 1000.0}
VOLT_UNITS = {"v": 1.0, "mv": 1e-3, "uv": 1e-6, "µv": 1e-6, "μv": 1e-6}

#: A ``key: value`` metadata entry: a CSV ``#`` comment line (without the ``#``) or a
#: C3D ``KNEESTAB:METADATA`` entry.
META_ENTRY = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_.\-]*)\s*:\s*(.*?)\s*$")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
_INT = re.compile(r"^[+-]?\d+$")


@dataclass(frozen=True)
class TrialSource:
    """Where a trial was read from, to name the file position of a sample in later errors.

    ``format`` is "csv" or "c3d". CSV: ``lines[i]`` is the 1-based line of sample ``i``.
    C3D: sample ``i`` at time ``t`` lies in frame ``first_frame + round(t * point_rate) + 1``
    (1-based). ``x_from`` says what X was computed from (column or marker labels);
    ``details`` holds reader choices (labels, rates, force sign) as text.
    """
    path: str
    format: str
    x_from: str
    lines: np.ndarray | None = None
    point_rate: float | None = None
    ignored_columns: tuple[str, ...] = ()
    details: dict = field(default_factory=dict)

    def location(self, i: int, t: float | None = None) -> dict:
        """Keyword arguments of :class:`TrialError` (file, line or frame) for sample ``i``."""
        if self.format == "csv" and self.lines is not None and 0 <= i < len(self.lines):
            return {"file": self.path, "line": int(self.lines[i])}
        if self.format == "c3d" and self.point_rate and t is not None:
            return {"file": self.path, "frame": int(round(t * self.point_rate)) + 1}
        return {"file": self.path}


class _Sampled:
    """Trials on one time base ``t``."""

    @property
    def rate(self) -> float:
        """Mean sampling rate (Hz) = (n - 1) / duration."""
        return _mean_rate(self.t)


@dataclass
class KneeBendTrial(_Sampled):
    """One knee-bend recording: leg extension X(t) (hip-ankle distance), vertical ground
    reaction force FG(t), raw EMG channels by muscle name, body mass."""
    name: str
    t: np.ndarray               # s
    X: np.ndarray               # m
    FG: np.ndarray              # N
    mass: float                 # kg
    emg: dict[str, np.ndarray] = field(default_factory=dict)   # V, raw
    metadata: dict = field(default_factory=dict)
    source: TrialSource | None = field(default=None, repr=False, compare=False)


@dataclass
class LegPressTrial(_Sampled):
    """One leg-press trial: leg extension X(t) and the force at the feet F(t) against a load
    ``load_mass`` on a sledge inclined by ``inclination`` (rad); ``kind`` is "concentric"
    (a maximal push from rest) or "isometric" (X held fixed)."""
    name: str
    t: np.ndarray               # s
    X: np.ndarray               # m
    F: np.ndarray               # N
    load_mass: float            # kg
    inclination: float          # rad
    kind: str                   # "concentric" or "isometric"
    metadata: dict = field(default_factory=dict)
    source: TrialSource | None = field(default=None, repr=False, compare=False)


@dataclass
class EmgRecording(_Sampled):
    """EMG without kinematics, e.g. a maximum-voluntary-contraction (MVC) trial: raw EMG (V)
    by muscle name on the time base ``t`` (s)."""
    name: str
    t: np.ndarray
    emg: dict[str, np.ndarray]
    metadata: dict = field(default_factory=dict)
    source: TrialSource | None = field(default=None, repr=False, compare=False)


def _mean_rate(t) -> float:
    t = np.asarray(t, dtype=float)
    return float((t.size - 1) / (t[-1] - t[0])) if t.size > 1 and t[-1] > t[0] else float("nan")


# --- reading: shared by the CSV and C3D readers -----------------------------------------------
def parse_value(text: str):
    """Metadata text -> int, float, bool (``true``/``false``) or the text itself."""
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    if _INT.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def _where(source: TrialSource) -> dict:
    return {"column": source.x_from} if source.format == "csv" else {"label": source.x_from}


def check_plausible(X, source: TrialSource, t) -> None:
    """Raise :class:`TrialRangeError` if some X lies outside :data:`PLAUSIBLE_X` (m)."""
    lo, hi = PLAUSIBLE_X
    bad = ~((X > lo) & (X < hi))
    if bad.any():
        i = int(np.argmax(bad))
        hint = _unit_hint(X[i], lo, hi) if X[i] > 0 else "the hip marker lies on the ankle marker"
        what = "markers" if source.format == "c3d" else "column(s)"
        raise TrialRangeError(f"leg extension X = {X[i]:g} m (from {what} {source.x_from}) is "
                              f"not a plausible hip-ankle distance ({lo:g} < X < {hi:g} m); "
                              f"{hint}", **source.location(i, t[i]), **_where(source))


def _unit_hint(value: float, lo: float, hi: float) -> str:
    """Suggest the length unit that brings ``value`` nearest the middle of (lo, hi)."""
    if value > PLAUSIBLE_X[1]:
        fits = [(abs(value * f - (lo + hi) / 2), unit) for unit, f in (("mm", 1e-3),
                                                                        ("cm", 1e-2))
                if lo < value * f < hi]
        if fits:
            return f"are the values in {min(fits)[1]} instead of m?"
        return "check the units (SI: m)"
    if value >= hi:
        return ("the leg is more extended than the knee geometry allows: check the model's "
                "segment lengths (lo, lu) against the subject and the marker placement")
    return ("the leg is more flexed than the knee geometry allows: check the model's segment "
            "lengths and the marker placement")


def signed_force(F_raw: np.ndarray, force_sign) -> tuple[np.ndarray, float]:
    """The force with ``force_sign`` applied, and the sign: "auto" makes the median positive
    (a plate's channel usually gives the force *on* the plate); +1 or -1 forces a sign."""
    if force_sign == "auto":
        sign = 1.0 if np.median(F_raw) >= 0 else -1.0
    elif not isinstance(force_sign, bool) and force_sign in (1, -1):
        sign = float(force_sign)
    else:
        raise InputError(f"force_sign must be 'auto', 1 or -1, got {force_sign!r}")
    return sign * F_raw, sign


def resolve_mass(option, in_file, where_in_file: str, fallback, path) -> tuple[float, str]:
    """The body mass (kg) and where it came from, in this order of precedence: ``option``
    (``mass=``, ``--mass``), the file's ``in_file`` (``where_in_file``), ``fallback`` (the
    parameter file's ``m``)."""
    for value, src in ((option, "mass="), (in_file, where_in_file),
                       (fallback, "the parameter file's m")):
        if value is None:
            continue
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise InputError(f"body mass ({src}) must be a number (kg), got {value!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise TrialError(f"body mass ({src}) must be > 0 kg, got {value:g}", file=path)
        return value, src
    raise TrialError(f"missing metadata 'mass' (kg): the file has no {where_in_file}; give "
                     "mass=<kg> (--mass), or a parameter file with m", file=path)


#: g (m/s^2) for the weight check of the readers (the model's own g is a parameter)
GRAVITY = 9.81
#: the mean vertical force of a knee-bend trial lies in this band of the body weight m g:
#: over whole bends it equals m g (the centre of mass returns), and the part of a recording
#: between cycles moves it by a few per cent; outside the band the mass, the force's unit or
#: the platforms chosen are wrong, or the subject is not on them all the time
WEIGHT_BAND = (0.5, 2.0)


def check_weight(FG, mass: float, mass_from: str, force_from: str, path) -> None:
    """Refuse a knee-bend trial whose mean vertical force lies outside :data:`WEIGHT_BAND`
    of the body weight, with the likely causes."""
    weight = mass * GRAVITY
    ratio = float(np.mean(FG)) / weight
    if WEIGHT_BAND[0] <= ratio <= WEIGHT_BAND[1]:
        return
    if ratio < 0:
        hint = ("the force points down: is it the force on the plate? give force_sign=-1 or "
                "'auto' (--force-sign)")
    elif ratio < WEIGHT_BAND[0]:
        hint = ("is the subject on the force platform(s) for the whole recording (cut the "
                "recording with start/end, or choose the plates with force=)? is the force in "
                "kN, or the mass too large?")
    else:
        hint = "is the mass (kg) too small, or the force in another unit than N?"
    raise TrialError(f"the mean vertical force ({force_from}) is {np.mean(FG):.4g} N, "
                     f"{ratio:.1%} of the body weight {weight:.4g} N ({mass:g} kg from "
                     f"{mass_from}); a knee bend's mean force is close to its weight: {hint}",
                     file=path)


def check_filterable(n: int, path) -> None:
    """Refuse a recording with fewer samples than the zero-lag low-pass filter of the
    analysis needs (:func:`~kneestab.data.processing.min_filter_samples`)."""
    need = min_filter_samples()
    if n < need:
        raise TrialError(f"has {n} samples; filtering a trial (zero-lag Butterworth, order 4) "
                         f"needs at least {need}: the recording is too short", file=path)


def name_from(path, metadata: dict) -> str:
    """The trial's name: metadata ``name`` if given and not blank, else the file's stem."""
    name = metadata.get("name")
    if name is not None and str(name).strip():
        return str(name)
    return Path(path).stem


# --- range check ------------------------------------------------------------------------------
def check_range(trial, model) -> None:
    """Raise :class:`TrialRangeError` if some X lies outside ``model.valid_range``.

    The message names the file and line/frame of the first bad sample (when the trial was
    read from a file), its value, the range, and suggests a unit mistake (e.g. mm for m).
    """
    lo, hi = model.valid_range
    X = np.asarray(trial.X, dtype=float)
    bad = ~((X > lo) & (X < hi))
    if not bad.any():
        return
    i = int(np.argmax(bad))
    hint = _unit_hint(X[i], lo, hi)
    src = getattr(trial, "source", None)
    where = src.location(i, float(trial.t[i])) if src else {}
    who = _where(src) if src else {}
    text = "" if src else f"trial {trial.name!r}, sample {i}: "
    raise TrialRangeError(f"{text}X = {X[i]:g} m (t = {float(trial.t[i]):g} s) is outside the "
                          f"{model.knee} knee's valid range ({lo:.6g}, {hi:.6g}) m; {hint}",
                          **where, **who)


# --- writing: checks shared by the CSV and C3D writers ----------------------------------------
_FIELD = {"time": "t", "leg_extension": "X", "force_z": "FG", "force": "F"}


def _field_name(key: str) -> str:
    if key in _FIELD:
        return _FIELD[key]
    if key.startswith(("emg_", "emg ")):
        return f"emg[{key[4:]!r}]"
    return key


def checked_arrays(name: str, arrays: dict) -> dict:
    """The ``arrays`` as 1-D finite float arrays of one length, ``time`` strictly increasing."""
    out, n = {}, None
    for key, value in arrays.items():
        label = _field_name(key)
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"trial {name!r}: {label} must be an array of numbers") from None
        if a.ndim != 1:
            raise InputError(f"trial {name!r}: {label} must be 1-D, got shape {a.shape}")
        if n is None:
            n = a.size
        elif a.size != n:
            raise InputError(f"trial {name!r}: {label} has length {a.size}, but t has length "
                             f"{n}")
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"trial {name!r}: {label}[{i}] = {a[i]} is not finite")
        out[key] = a
    t = out["time"]
    if t.size < 2 or not np.all(np.diff(t) > 0):
        raise InputError(f"trial {name!r}: needs at least two samples and strictly increasing t")
    return out


def _flat(metadata: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in metadata.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def metadata_lines(metadata: dict, skip_arrays: bool = False) -> list[str]:
    """``# key: value`` lines; nested dicts become dotted keys (``truth.fiso_e: 3000``)."""
    lines = []
    for key, value in _flat(metadata).items():
        if value is None or (skip_arrays and isinstance(value, (np.ndarray, list, tuple))):
            continue  # None: absent
        if not _KEY.match(str(key)):
            raise InputError(f"metadata key {key!r} cannot be written: use letters, digits, "
                             "'_', '.', '-' and start with a letter or '_'")
        if isinstance(value, (bool, np.bool_)):
            text = str(bool(value)).lower()
        elif isinstance(value, (int, np.integer)):
            text = str(int(value))
        elif isinstance(value, (float, np.floating)):
            text = repr(float(value))
        elif isinstance(value, str):
            text = value.strip()
            if "\n" in text or "\r" in text:
                raise InputError(f"metadata {key!r} cannot be written: it contains a line break")
        else:
            raise InputError(f"metadata {key!r} cannot be written as '# key: value': "
                             f"{type(value).__name__} is not a number, text or a dict of them; "
                             "pass skip_arrays=True to leave arrays out")
        lines.append(f"# {key}: {text}")
    return lines


def check_emg_names(name, emg: dict):
    """Raise :class:`InputError` if an EMG muscle name cannot be a column name."""
    for muscle in emg:
        if not muscle or not re.match(r"^[A-Za-z0-9_.\-]+$", str(muscle)):
            raise InputError(f"trial {name!r}: EMG muscle name {muscle!r} cannot be a column "
                             "name (letters, digits, '_', '.', '-')")


def import_ezc3d():
    """The ezc3d module (C3D reading and writing), or InputError saying how to install it."""
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - ezc3d is a dependency
        raise InputError("reading and writing C3D files needs ezc3d: pip install ezc3d") from None
    return ezc3d
