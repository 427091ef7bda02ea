"""Measured trials: knee bends (markers or leg extension, force plate, EMG) and leg-press pushes.

The in-memory form every reader returns and every analysis takes. All arrays are SI, on one
strictly increasing time base.

Readers (README: Measured trials)
---------------------------------
``read_trial(path, **options)`` dispatches on the extension (``.csv`` / ``.c3d``) and on the
content: in CSV a ``force_z`` column makes a knee-bend trial, a ``force`` column a leg-press
trial; a C3D with a ``LEGPRESS`` parameter group (or read with ``load_mass=``,
``inclination_deg=`` or ``kind=``) is a leg-press trial, any other C3D a knee bend.
``read_knee_bend_csv``, ``read_leg_press_csv``, ``read_emg_csv`` (an MVC recording),
``read_knee_bend_c3d`` and ``read_leg_press_c3d`` can be called directly. Writers:
``write_csv`` (both trial kinds), ``write_emg_csv``, ``write_knee_bend_c3d`` and
``write_leg_press_c3d``. Every file is written atomically.

CSV: comma-separated, one header row of column names; ``# key: value`` comment lines before it
are metadata (numbers parsed as int or float, ``true``/``false`` as bool, everything else kept
as text; other ``#`` lines are free comments). Blank lines are skipped.

* knee bend: ``time`` (s); ``leg_extension`` (m) *or* the markers ``hip_x, hip_z, ankle_x,
  ankle_z`` (m, z vertical; X = hip-ankle distance in the x-z plane; ``leg_extension`` wins if
  both are present); ``force_z`` (N, vertical ground reaction force); any number of
  ``emg_<muscle>`` (V). Metadata ``mass`` (kg) is required.
* leg press: ``time``, ``leg_extension`` (m), ``force`` (N, at the feet); metadata
  ``load_mass`` (kg), ``inclination_deg`` (degrees; stored in the trial in rad) and ``kind``
  (``concentric`` or ``isometric``).
* MVC recording: ``time`` and ``emg_<muscle>`` columns.

Other columns are ignored (listed in ``trial.source.ignored_columns``).

Every problem - missing file, column or metadata, a non-number, an empty cell or NaN (a gap),
time not strictly increasing, a leg extension that is not a plausible length in metres - raises
:class:`TrialError` naming the file, the column and the 1-based line of the file (CSV) or the
frame (C3D). ``check_range(trial, model)`` (or ``model=`` to a reader) also checks X against
``model.valid_range`` and suggests a unit mistake (mm or cm instead of m).
"""
from __future__ import annotations

from kneestab.errors import TrialError, TrialRangeError

import csv
import inspect
import math
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kneestab.errors import InputError
from kneestab._files import atomic_write_bytes, atomic_write_text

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

_MARKERS = ("hip_x", "hip_z", "ankle_x", "ankle_z")
_LEG_PRESS_ONLY = ("load_mass", "inclination_deg", "kind")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")
_META = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_.\-]*)\s*:\s*(.*?)\s*$")
_INT = re.compile(r"^[+-]?\d+$")
_LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
_FORCE_UNITS = {"n": 1.0, "kn": 1000.0}
_VOLT_UNITS = {"v": 1.0, "mv": 1e-3, "uv": 1e-6, "µv": 1e-6, "μv": 1e-6}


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


# --- dispatch -------------------------------------------------------------------------------
def read_trial(path, **options):
    """Read a trial, choosing the reader by extension and content.

    ``.csv``: ``force_z`` column -> :func:`read_knee_bend_csv`, ``force`` column ->
    :func:`read_leg_press_csv`. ``.c3d``: :func:`read_leg_press_c3d` if the file has a
    ``LEGPRESS`` parameter group or ``load_mass=``, ``inclination_deg=`` or ``kind=`` is given,
    else :func:`read_knee_bend_c3d` (``options`` are passed on, e.g. ``hip=``, ``ankle=``,
    ``force=``, ``emg=``, ``mass=``; the file is read once). ``model=`` checks X against
    ``model.valid_range`` (:func:`check_range`).
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".c3d":
        data = _load_c3d(path)
        leg_press = (LEG_PRESS_GROUP in data.params
                     or any(options.get(k) is not None for k in _LEG_PRESS_ONLY))
        reader = read_leg_press_c3d if leg_press else read_knee_bend_c3d
        allowed = set(inspect.signature(reader).parameters) - {"path"}
        unknown = set(options) - allowed
        if unknown:
            what = ("a leg-press trial (LEGPRESS parameter group or load_mass=/"
                    "inclination_deg=/kind= given)" if leg_press else
                    "a knee-bend trial (no LEGPRESS parameter group)")
            raise InputError(f"{path}: option(s) {', '.join(sorted(unknown))} do not apply: "
                             f"the file is read as {what}; options: {', '.join(sorted(allowed))}")
        if leg_press:
            return _leg_press_from_c3d(data, **options)
        return _knee_bend_from_c3d(data, **options)
    if ext != ".csv":
        raise TrialError(f"unknown trial format {path.suffix or '(no extension)'!r}; "
                         "expected .csv or .c3d", file=path)
    unknown = set(options) - {"model"}
    if unknown:
        raise InputError(f"option(s) {', '.join(sorted(unknown))} apply to C3D files only; "
                         f"a CSV trial takes model=")
    table = _read_table(path)
    cols = set(table.columns)
    if "force_z" in cols and "force" in cols:
        raise TrialError("has both 'force_z' (knee bend) and 'force' (leg press) columns; "
                         "keep one", file=path, line=table.header_line)
    if "force_z" in cols:
        return _knee_bend_from_table(table, **options)
    if "force" in cols:
        return _leg_press_from_table(table, **options)
    raise TrialError("neither a 'force_z' column (knee-bend trial) nor a 'force' column "
                     f"(leg-press trial); columns are: {', '.join(table.columns)}",
                     file=path, line=table.header_line)


# --- CSV reading ------------------------------------------------------------------------------
@dataclass
class _Table:
    path: str
    metadata: dict
    meta_lines: dict
    columns: list
    header_line: int
    rows: list          # list of (line number, list of str fields)

    def has(self, name):
        return name in self.columns


def _parse_value(text: str):
    """Metadata text -> int, float, bool (``true``/``false``) or the text itself."""
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    if _INT.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def _read_table(path) -> _Table:
    path = Path(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise TrialError("no such file", file=path) from None
    except IsADirectoryError:
        raise TrialError("is a directory, not a trial file", file=path) from None
    except UnicodeDecodeError as exc:
        raise TrialError(f"is not a UTF-8 text file ({exc.reason} at byte {exc.start})",
                         file=path) from None
    except OSError as exc:
        raise TrialError(f"cannot be read ({exc.strerror})", file=path) from None
    metadata, meta_lines = {}, {}
    columns, header_line, rows = None, None, []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if columns is None:
            if stripped.startswith("#"):
                m = _META.match(stripped[1:])
                if m:
                    key, value = m.group(1), m.group(2)
                    if key in metadata:
                        raise TrialError(f"metadata {key!r} given twice (first on line "
                                         f"{meta_lines[key]})", file=path, line=number)
                    metadata[key] = _parse_value(value)
                    meta_lines[key] = number
                continue
            try:
                columns = [c.strip() for c in next(csv.reader([line]))]
            except csv.Error as exc:
                raise TrialError(f"header row cannot be parsed ({exc})", file=path,
                                 line=number) from None
            header_line = number
            if len(columns) == 1 and (";" in line or "\t" in line):
                sep = "semicolons" if ";" in line else "tabs"
                raise TrialError(f"the header is separated by {sep}; trial CSV files are "
                                 "comma-separated", file=path, line=number)
            for j, name in enumerate(columns):
                if not name:
                    raise TrialError(f"header column {j + 1} has no name", file=path,
                                     line=number)
                if columns.index(name) != j:
                    raise TrialError("column name appears twice in the header", file=path,
                                     line=number, column=name)
            continue
        if stripped.startswith("#"):
            raise TrialError("comment line inside the data; '# key: value' metadata must "
                             "come before the header row", file=path, line=number)
        fields = line.split(",")
        if len(fields) != len(columns):
            raise TrialError(f"has {len(fields)} fields, but the header (line {header_line}) "
                             f"has {len(columns)} columns", file=path, line=number)
        rows.append((number, fields))
    if columns is None:
        raise TrialError("no header row (the first line that is not a '#' comment must name "
                         "the columns)", file=path)
    if not rows:
        raise TrialError("has a header but no data rows", file=path, line=header_line)
    return _Table(str(path), metadata, meta_lines, columns, header_line, rows)


def _column(table: _Table, name: str) -> np.ndarray:
    if name not in table.columns:
        raise TrialError(f"missing column {name!r}; columns are: {', '.join(table.columns)}",
                         file=table.path, line=table.header_line, column=name)
    j = table.columns.index(name)
    out = np.empty(len(table.rows))
    for i, (number, fields) in enumerate(table.rows):
        text = fields[j].strip()
        if not text:
            raise TrialError("empty value (a gap in the data)", file=table.path, line=number,
                             column=name)
        try:
            value = float(text)
        except ValueError:
            raise TrialError(f"{text!r} is not a number", file=table.path, line=number,
                             column=name) from None
        if math.isnan(value):
            raise TrialError(f"{text!r}: NaN (a gap in the data); fill or cut the gap before "
                             "reading", file=table.path, line=number, column=name)
        if math.isinf(value):
            raise TrialError(f"{text!r} is not finite", file=table.path, line=number,
                             column=name)
        out[i] = value
    return out


def _lines(table: _Table) -> np.ndarray:
    return np.array([number for number, _ in table.rows], dtype=np.int64)


def _time(table: _Table) -> np.ndarray:
    t = _column(table, "time")
    if t.size < 2:
        raise TrialError("has only one data row; a trial needs at least two samples",
                         file=table.path, line=table.rows[0][0])
    bad = ~(np.diff(t) > 0)
    if bad.any():
        i = int(np.argmax(bad)) + 1
        lines = _lines(table)
        raise TrialError(f"time {t[i]:g} s does not increase after {t[i - 1]:g} s on line "
                         f"{lines[i - 1]}; time must increase strictly", file=table.path,
                         line=int(lines[i]), column="time")
    return t


def _meta_number(table: _Table, key: str, unit: str, *, positive=False, nonnegative=False,
                 bounds=None) -> float:
    if key not in table.metadata:
        raise TrialError(f"missing metadata {key!r} ({unit}); add a line '# {key}: <value>' "
                         "before the header", file=table.path, column=None)
    value, line = table.metadata[key], table.meta_lines[key]
    if isinstance(value, str) or not math.isfinite(value):
        raise TrialError(f"metadata {key!r} must be a finite number ({unit}), got {value!r}",
                         file=table.path, line=line)
    value = float(value)
    if positive and value <= 0:
        raise TrialError(f"metadata {key!r} must be > 0 {unit}, got {value:g}",
                         file=table.path, line=line)
    if nonnegative and value < 0:
        raise TrialError(f"metadata {key!r} must be >= 0 {unit}, got {value:g}",
                         file=table.path, line=line)
    if bounds and not bounds[0] <= value <= bounds[1]:
        raise TrialError(f"metadata {key!r} must lie in [{bounds[0]:g}, {bounds[1]:g}] {unit}, "
                         f"got {value:g}", file=table.path, line=line)
    return value


def _emg_columns(table: _Table) -> dict[str, np.ndarray]:
    emg = {}
    for name in table.columns:
        if name.lower().startswith("emg_"):
            muscle = name[4:]
            if not muscle:
                raise TrialError("EMG column needs a muscle name: 'emg_<muscle>'",
                                 file=table.path, line=table.header_line, column=name)
            emg[muscle] = _column(table, name)
    return emg


def _where(source: TrialSource) -> dict:
    return {"column": source.x_from} if source.format == "csv" else {"label": source.x_from}


def _plausible(X, source: TrialSource, t) -> None:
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


def _name(table_or_path, metadata: dict) -> str:
    name = metadata.get("name")
    if name is not None and str(name).strip():
        return str(name)
    path = table_or_path.path if isinstance(table_or_path, _Table) else table_or_path
    return Path(path).stem


def _ignored(table: _Table, used) -> tuple[str, ...]:
    return tuple(c for c in table.columns if c not in used and not c.lower().startswith("emg_"))


def read_knee_bend_csv(path, *, model=None) -> KneeBendTrial:
    """Read a knee-bend CSV (module docstring); ``model`` additionally checks the range."""
    return _knee_bend_from_table(_read_table(path), model=model)


def _knee_bend_from_table(table: _Table, *, model=None) -> KneeBendTrial:
    t = _time(table)
    lines = _lines(table)
    if table.has("leg_extension"):
        X = _column(table, "leg_extension")
        used, x_from = ["time", "leg_extension", "force_z"], "leg_extension"
    else:
        present = [c for c in _MARKERS if table.has(c)]
        if not present:
            raise TrialError("missing column 'leg_extension' (or the markers "
                             f"{', '.join(_MARKERS)}); columns are: {', '.join(table.columns)}",
                             file=table.path, line=table.header_line, column="leg_extension")
        missing = [c for c in _MARKERS if not table.has(c)]
        if missing:
            raise TrialError(f"missing marker column {missing[0]!r}: X from markers needs "
                             f"{', '.join(_MARKERS)} (or give 'leg_extension'); columns are: "
                             f"{', '.join(table.columns)}", file=table.path,
                             line=table.header_line, column=missing[0])
        hx, hz, ax, az = (_column(table, c) for c in _MARKERS)
        X = np.hypot(hx - ax, hz - az)
        used, x_from = ["time", *_MARKERS, "force_z"], ", ".join(_MARKERS)
    FG = _column(table, "force_z")
    emg = _emg_columns(table)
    mass = _meta_number(table, "mass", "kg", positive=True)
    source = TrialSource(table.path, "csv", x_from, lines=lines,
                         ignored_columns=_ignored(table, used))
    _plausible(X, source, t)
    metadata = {k: v for k, v in table.metadata.items() if k not in ("name", "mass")}
    trial = KneeBendTrial(_name(table, table.metadata), t, X, FG, mass, emg, metadata, source)
    if model is not None:
        check_range(trial, model)
    return trial


def read_leg_press_csv(path, *, model=None) -> LegPressTrial:
    """Read a leg-press CSV (module docstring); ``model`` additionally checks the range."""
    return _leg_press_from_table(_read_table(path), model=model)


def _leg_press_from_table(table: _Table, *, model=None) -> LegPressTrial:
    t = _time(table)
    X = _column(table, "leg_extension")
    F = _column(table, "force")
    load_mass = _meta_number(table, "load_mass", "kg", nonnegative=True)
    inclination_deg = _meta_number(table, "inclination_deg", "degrees", bounds=(-90.0, 90.0))
    if "kind" not in table.metadata:
        raise TrialError(f"missing metadata 'kind' ({' or '.join(KINDS)}); add a line "
                         "'# kind: concentric' before the header", file=table.path)
    kind = str(table.metadata["kind"]).strip().lower()
    if kind not in KINDS:
        raise TrialError(f"metadata 'kind' must be {' or '.join(KINDS)}, got "
                         f"{table.metadata['kind']!r}", file=table.path,
                         line=table.meta_lines["kind"])
    source = TrialSource(table.path, "csv", "leg_extension", lines=_lines(table),
                         ignored_columns=_ignored(table, ["time", "leg_extension", "force"]))
    _plausible(X, source, t)
    metadata = {k: v for k, v in table.metadata.items()
                if k not in ("name", "load_mass", "inclination_deg", "kind")}
    trial = LegPressTrial(_name(table, table.metadata), t, X, F, load_mass,
                          math.radians(inclination_deg), kind, metadata, source)
    if model is not None:
        check_range(trial, model)
    return trial


def read_emg_csv(path) -> EmgRecording:
    """Read EMG only (e.g. an MVC trial): columns ``time`` and ``emg_<muscle>`` (V)."""
    table = _read_table(path)
    t = _time(table)
    emg = _emg_columns(table)
    if not emg:
        raise TrialError(f"no 'emg_<muscle>' column; columns are: {', '.join(table.columns)}",
                         file=table.path, line=table.header_line)
    source = TrialSource(table.path, "csv", "", lines=_lines(table),
                         ignored_columns=_ignored(table, ["time"]))
    metadata = {k: v for k, v in table.metadata.items() if k != "name"}
    return EmgRecording(_name(table, table.metadata), t, emg, metadata, source)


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


# --- CSV writing ------------------------------------------------------------------------------
def _fmt(precision):
    if precision is None:
        return repr
    precision = int(precision)
    if precision < 1:
        raise InputError(f"precision must be >= 1 significant digit, got {precision}")
    return lambda v: f"{v:.{precision}g}"


_FIELD = {"time": "t", "leg_extension": "X", "force_z": "FG", "force": "F"}


def _field_name(key: str) -> str:
    if key in _FIELD:
        return _FIELD[key]
    if key.startswith(("emg_", "emg ")):
        return f"emg[{key[4:]!r}]"
    return key


def _checked_arrays(name: str, arrays: dict) -> dict:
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


def _meta_lines(metadata: dict, skip_arrays: bool = False) -> list[str]:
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


def _write_table(path, comment, metadata, columns: dict, precision, skip_arrays) -> Path:
    fmt = _fmt(precision)
    lines = [f"# {comment}", *_meta_lines(metadata, skip_arrays), ",".join(columns)]
    data = [a.tolist() for a in columns.values()]
    lines.extend(",".join(fmt(v) for v in row) for row in zip(*data))
    return atomic_write_text(path, "\n".join(lines) + "\n")


def _check_emg_names(name, emg: dict):
    for muscle in emg:
        if not muscle or not re.match(r"^[A-Za-z0-9_.\-]+$", str(muscle)):
            raise InputError(f"trial {name!r}: EMG muscle name {muscle!r} cannot be a column "
                             "name (letters, digits, '_', '.', '-')")


def write_csv(trial, path, *, precision: int | None = None,
              skip_arrays: bool = False) -> Path:
    """Write a :class:`KneeBendTrial` or :class:`LegPressTrial` as CSV (atomically).

    ``precision=None`` writes the shortest text that reads back to the identical float;
    an integer writes that many significant digits. Metadata are written as ``# key: value``
    (numbers and text; nested dicts as dotted keys, read back flat; None left out). Array or
    list values are an error, or left out with ``skip_arrays=True``. Knee bends are written
    with ``leg_extension`` (not markers)."""
    if isinstance(trial, KneeBendTrial):
        _check_emg_names(trial.name, trial.emg)
        columns = {"time": trial.t, "leg_extension": trial.X, "force_z": trial.FG,
                   **{f"emg_{m}": v for m, v in trial.emg.items()}}
        columns = _checked_arrays(trial.name, columns)
        if not (math.isfinite(trial.mass) and trial.mass > 0):
            raise InputError(f"trial {trial.name!r}: mass must be > 0 kg, got {trial.mass}")
        meta = {"name": trial.name, "mass": float(trial.mass),
                **{k: v for k, v in trial.metadata.items() if k not in ("name", "mass")}}
        return _write_table(path, "kneestab knee-bend trial", meta, columns, precision,
                            skip_arrays)
    if isinstance(trial, LegPressTrial):
        if trial.kind not in KINDS:
            raise InputError(f"trial {trial.name!r}: kind must be {' or '.join(KINDS)}, "
                             f"got {trial.kind!r}")
        columns = _checked_arrays(trial.name, {"time": trial.t, "leg_extension": trial.X,
                                               "force": trial.F})
        meta = {"name": trial.name, "load_mass": float(trial.load_mass),
                # 12 significant digits: 30 degrees reads 30.0, not 29.999999999999996
                "inclination_deg": float(f"{math.degrees(trial.inclination):.12g}"),
                "kind": trial.kind,
                **{k: v for k, v in trial.metadata.items()
                   if k not in ("name", "load_mass", "inclination_deg", "kind")}}
        return _write_table(path, "kneestab leg-press trial", meta, columns, precision,
                            skip_arrays)
    if isinstance(trial, EmgRecording):
        return write_emg_csv(trial, path, precision=precision, skip_arrays=skip_arrays)
    raise InputError(f"write_csv takes a KneeBendTrial or LegPressTrial, got "
                     f"{type(trial).__name__}")


def write_emg_csv(recording: EmgRecording, path, *, precision: int | None = None,
                  skip_arrays: bool = False) -> Path:
    """Write an :class:`EmgRecording` (e.g. an MVC trial) as CSV: ``time``, ``emg_<muscle>``."""
    _check_emg_names(recording.name, recording.emg)
    if not recording.emg:
        raise InputError(f"recording {recording.name!r} has no EMG channel")
    columns = _checked_arrays(recording.name, {"time": recording.t,
                                               **{f"emg_{m}": v for m, v in
                                                  recording.emg.items()}})
    meta = {"name": recording.name,
            **{k: v for k, v in recording.metadata.items() if k != "name"}}
    return _write_table(path, "kneestab EMG recording", meta, columns, precision, skip_arrays)


# --- C3D --------------------------------------------------------------------------------------
def _ezc3d():
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - ezc3d is a dependency
        raise InputError("reading and writing C3D files needs ezc3d: pip install ezc3d") from None
    return ezc3d


def _param(params, group, name, default=None):
    try:
        return params[group][name]["value"]
    except KeyError:
        return default


def _labels(params, group) -> list[str]:
    out = list(_param(params, group, "LABELS", []) or [])
    group_params = params[group] if group in params else {}
    i = 2
    while f"LABELS{i}" in group_params:
        out.extend(_param(params, group, f"LABELS{i}", []) or [])
        i += 1
    return [str(s).strip() for s in out]


def _plates_used(params) -> int:
    if "FORCE_PLATFORM" not in params:
        return 0
    used = np.ravel(np.asarray(_param(params, "FORCE_PLATFORM", "USED", []), dtype=float))
    return int(used[0]) if used.size else 0


def _match_label(labels: list[str], wanted: str) -> list[int]:
    exact = [i for i, s in enumerate(labels) if s == wanted]
    if exact:
        return exact
    w = wanted.lower()
    loose = [i for i, s in enumerate(labels) if s.lower() == w]
    if loose:
        return loose
    return [i for i, s in enumerate(labels) if s.split(":")[-1].strip().lower() == w]


def _pick(path, labels, wanted, candidates, what: str, option: str) -> int:
    listing = ", ".join(repr(s) for s in labels) or "(none)"
    if wanted is not None:
        hits = _match_label(labels, str(wanted))
        if not hits:
            raise TrialError(f"unknown {what} label (option {option}); labels in the file: "
                             f"{listing}", file=path, label=str(wanted))
        if len(hits) > 1:
            raise TrialError(f"{what} label matches {len(hits)} channels "
                             f"({', '.join(labels[i] for i in hits)}); give the exact label",
                             file=path, label=str(wanted))
        return hits[0]
    found = []
    for cand in candidates:
        for i in _match_label(labels, cand):
            if i not in found:
                found.append(i)
    if not found:
        raise TrialError(f"no {what} marker found by the default labels "
                         f"({', '.join(candidates)}); choose one with {option}=<label>; "
                         f"labels in the file: {listing}", file=path)
    if len(found) > 1:
        raise TrialError(f"several {what} markers match the default labels "
                         f"({', '.join(labels[i] for i in found)}); choose one with "
                         f"{option}=<label>", file=path)
    return found[0]


def _unit_factor(path, unit: str, table: dict, what: str, label: str, default: str) -> float:
    u = (unit or "").strip()
    if not u:
        return table[default]
    key = u.lower()
    if key not in table:
        raise TrialError(f"{what} unit {u!r} is not supported (expected one of "
                         f"{', '.join(table)})", file=path, label=label)
    return table[key]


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
    data = _load_c3d(path)
    return _knee_bend_from_c3d(data, hip=hip, ankle=ankle, force=force, platform=platform,
                               emg=emg, emg_prefix=emg_prefix, mass=mass, vertical=vertical,
                               horizontal=horizontal, force_sign=force_sign, rate=rate,
                               name=name, model=model)


# --- C3D reading: shared pieces ----------------------------------------------------------------
@dataclass
class _C3DData:
    """One C3D file as loaded by ezc3d (read once, then handed to the trial readers)."""
    path: Path
    c3d: object
    params: object
    pts: np.ndarray
    residuals: np.ndarray
    analogs: np.ndarray
    first_frame: int


def _load_c3d(path) -> _C3DData:
    ezc3d = _ezc3d()
    path = Path(path)
    if not path.is_file():
        raise TrialError("no such file" if not path.exists() else "is not a file", file=path)
    _probe_c3d(path)
    try:
        c3d = ezc3d.c3d(str(path))
        params = c3d["parameters"]
        pts = np.asarray(c3d["data"]["points"], dtype=float)
        residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=float)
        analogs = np.asarray(c3d["data"]["analogs"], dtype=float)
        first_frame = int(c3d["header"]["points"]["first_frame"])
    except Exception as exc:  # ezc3d raises OSError/ValueError/RuntimeError on bad files
        raise TrialError(f"is not a readable C3D file ({type(exc).__name__}: {exc})",
                         file=path) from None
    return _C3DData(path, c3d, params, pts, residuals, analogs, first_frame)


#: seconds a child process may take to parse a C3D file (see ``_probe_c3d``)
C3D_PROBE_TIMEOUT = 120.0
_PROBE = ("import sys, ezc3d\n"
          "c = ezc3d.c3d(sys.argv[1])\n"
          "try:\n"
          "    ezc3d.ezc3d.ForcePlatforms(c.c3d_swig).forcePlatforms()\n"
          "except Exception:\n"
          "    pass\n")


def _probe_c3d(path: Path) -> None:
    """Parse the file once in a child process: ezc3d (1.7) crashes the interpreter with a
    segmentation fault on some corrupt parameter sections, instead of raising. A child killed
    by a signal (or taking too long) becomes a TrialError; a Python exception in the child is
    left to the reader in this process, which reports it."""
    import subprocess
    import sys
    if not sys.executable:  # embedded interpreter: no child to ask
        return
    try:
        child = subprocess.run([sys.executable, "-c", _PROBE, str(path)],
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, timeout=C3D_PROBE_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise TrialError(f"is not a readable C3D file (ezc3d did not finish parsing it in "
                         f"{C3D_PROBE_TIMEOUT:g} s)", file=path) from None
    if child.returncode < 0:
        raise TrialError(f"is not a readable C3D file (ezc3d crashed parsing it: signal "
                         f"{-child.returncode}); the file is corrupt", file=path)


@dataclass
class _Points:
    rate: float
    labels: list
    n_frames: int
    i_hip: int
    i_ank: int
    hip: np.ndarray      # 3 x frames, m (NaN where the residual marks the marker invalid)
    ankle: np.ndarray


def _c3d_points(data: _C3DData, hip, ankle) -> _Points:
    path, params, pts, residuals = data.path, data.params, data.pts, data.residuals
    point_rate = float(np.ravel(_param(params, "POINT", "RATE", [0.0]))[0])
    labels = _labels(params, "POINT")
    n_frames = pts.shape[2] if pts.ndim == 3 else 0
    if not labels or n_frames == 0:
        raise TrialError("has no marker data (POINT group empty)", file=path)
    if not point_rate > 0:
        raise TrialError(f"POINT:RATE must be > 0 Hz, got {point_rate:g}", file=path)
    if n_frames < 2:
        raise TrialError("has only one frame; a trial needs at least two", file=path)
    if pts.ndim != 3 or pts.shape[0] < 3 or pts.shape[1] < len(labels):
        raise TrialError(f"POINT:LABELS names {len(labels)} markers, but the file's data "
                         f"hold {pts.shape[1] if pts.ndim == 3 else 0}; the file is corrupt",
                         file=path)
    units = list(_param(params, "POINT", "UNITS", []) or [])
    scale = _unit_factor(path, units[0] if units else "", _LENGTH_UNITS, "POINT", "POINT:UNITS",
                         "mm")
    i_hip = _pick(path, labels, hip, HIP_LABELS, "hip", "hip")
    i_ank = _pick(path, labels, ankle, ANKLE_LABELS, "ankle", "ankle")
    if i_hip == i_ank:
        raise TrialError("hip and ankle are the same marker", file=path, label=labels[i_hip])
    xyz = {}
    for key, i in (("hip", i_hip), ("ankle", i_ank)):
        m = pts[:3, i, :] * scale
        if residuals.shape[:2] == (1, pts.shape[1]):
            m = np.where(residuals[0, i] < 0, np.nan, m)
        xyz[key] = m
    return _Points(point_rate, labels, n_frames, i_hip, i_ank, xyz["hip"], xyz["ankle"])


@dataclass
class _Analogs:
    labels: list
    units: list
    n: int              # analog samples
    rate: float
    ratio: int          # analog samples per frame (0: no analog data)
    listing: str


def _c3d_analogs(data: _C3DData, n_frames: int) -> _Analogs:
    params, analogs = data.params, data.analogs
    a_labels = _labels(params, "ANALOG")
    a_units = [str(u).strip() for u in (_param(params, "ANALOG", "UNITS", []) or [])]
    a_units += [""] * (len(a_labels) - len(a_units))
    n_analog = analogs.shape[2] if analogs.ndim == 3 and analogs.shape[1] else 0
    analog_rate = float(np.ravel(_param(params, "ANALOG", "RATE", [0.0]))[0]) if n_analog else 0.0
    listing = ", ".join(repr(s) for s in a_labels) or "(none)"
    if n_analog:
        ratio = n_analog // n_frames
        if ratio < 1 or ratio * n_frames != n_analog:
            raise TrialError(f"has {n_analog} analog samples for {n_frames} frames; expected a "
                             "whole number per frame", file=data.path)
    else:
        ratio = 0
    return _Analogs(a_labels, a_units, n_analog, analog_rate, ratio, listing)


def _auto_force(path, params, an: _Analogs, candidates, what: str) -> str:
    """force="auto": "platform" if the file has one, else the first analog channel with one
    of the ``candidates`` labels."""
    if _plates_used(params) > 0:
        return "platform"
    hits = [lab for lab in candidates if _match_label(an.labels, lab)]
    if not hits:
        raise TrialError(f"has no force platform and no analog channel labelled "
                         f"{', '.join(candidates)}; give {what} as force=<analog label>; "
                         f"analog labels: {an.listing}", file=path)
    return hits[0]


def _c3d_platform(data: _C3DData, an: _Analogs, platform, what: str) -> np.ndarray:
    """Force (N, lab frame, 3 x analog samples) of force platform ``platform`` (1-based)."""
    path = data.path
    if not an.n:
        raise TrialError(f"has no analog data, so no force platform; the {what} is required",
                         file=path)
    used = _plates_used(data.params)
    if used < 1:
        raise TrialError(f"has no force platform (FORCE_PLATFORM:USED = 0); give the {what} "
                         f"as force=<analog label>; analog labels: {an.listing}", file=path)
    if not 1 <= int(platform) <= used:
        raise TrialError(f"platform {platform} requested, but the file has {used} force "
                         "platform(s) (numbered from 1)", file=path)
    ezc3d = _ezc3d()
    try:
        plates = ezc3d.ezc3d.ForcePlatforms(data.c3d.c3d_swig).forcePlatforms()
        plate = ezc3d.c3d.PlatForm(plates[int(platform) - 1])
    except Exception as exc:
        raise TrialError(f"force platform {platform} cannot be read "
                         f"({type(exc).__name__}: {exc})", file=path) from None
    f_scale = _unit_factor(path, plate["unit_force"], _FORCE_UNITS, "force platform",
                           f"platform {platform}", "n")
    return np.asarray(plate["force"], dtype=float) * f_scale


def _c3d_analog_force(data: _C3DData, an: _Analogs, force) -> tuple[np.ndarray, str]:
    if not an.n:
        raise TrialError("has no analog channels; force must name one", file=data.path,
                         label=str(force))
    j = _pick(data.path, an.labels, str(force), (), "force analog", "force")
    f_scale = _unit_factor(data.path, an.units[j], _FORCE_UNITS, "force", an.labels[j], "n")
    return data.analogs[0, j] * f_scale, an.labels[j]


def _signed(F_raw: np.ndarray, force_sign) -> tuple[np.ndarray, float]:
    if force_sign == "auto":
        sign = 1.0 if np.median(F_raw) >= 0 else -1.0
    elif force_sign in (1, -1):
        sign = float(force_sign)
    else:
        raise InputError(f"force_sign must be 'auto', 1 or -1, got {force_sign!r}")
    return sign * F_raw, sign


def _time_base(rate, data: _C3DData, pt: _Points, an: _Analogs, X_frames, channels: dict):
    """One time base: t, X and the analog ``channels`` (module docstring, ``rate=``)."""
    first_frame, ratio = data.first_frame, an.ratio
    t_frames = (first_frame + np.arange(pt.n_frames)) / pt.rate
    if rate == "analog" and an.n:
        n = (pt.n_frames - 1) * ratio + 1
        t = (first_frame + np.arange(n) / ratio) / pt.rate
        from kneestab.data.processing import resample
        X = resample(t_frames, X_frames, t, method="cubic")
        X[::ratio] = X_frames          # exact at the frames
        out = {k: v[:n].copy() for k, v in channels.items()}
    elif rate in ("points", "analog"):
        t, X = t_frames, X_frames
        out = {k: (v[::ratio].copy() if ratio else v) for k, v in channels.items()}
    else:
        raise InputError(f"rate must be 'analog' or 'points', got {rate!r}")
    return t, X, out


def _c3d_metadata(params) -> dict:
    metadata = {}
    entries = _param(params, "KNEESTAB", "METADATA", []) if "KNEESTAB" in params else []
    for entry in entries or []:
        m = _META.match(str(entry))
        if m:
            metadata[m.group(1)] = _parse_value(m.group(2))
    return metadata


def _knee_bend_from_c3d(data: _C3DData, *, hip=None, ankle=None, force="auto", platform=1,
                        emg="auto", emg_prefix="EMG", mass=None, vertical="z", horizontal="x",
                        force_sign="auto", rate="analog", name=None,
                        model=None) -> KneeBendTrial:
    path, params, analogs, first_frame = data.path, data.params, data.analogs, data.first_frame
    spath = str(path)
    h_axis, v_axis = _axis(horizontal, "horizontal"), _axis(vertical, "vertical")
    if h_axis == v_axis:
        raise InputError("horizontal and vertical must be different axes")

    # markers
    pt = _c3d_points(data, hip, ankle)
    labels = pt.labels
    for m, i in ((pt.hip, pt.i_hip), (pt.ankle, pt.i_ank)):
        for axis in (h_axis, v_axis):
            _gap_error(path, m[axis], labels[i], first_frame)
    X_frames = np.hypot(pt.hip[h_axis] - pt.ankle[h_axis], pt.hip[v_axis] - pt.ankle[v_axis])
    t_frames = (first_frame + np.arange(pt.n_frames)) / pt.rate

    # analogs
    an = _c3d_analogs(data, pt.n_frames)
    a_labels, a_units, ratio = an.labels, an.units, an.ratio
    details = {"hip": labels[pt.i_hip], "ankle": labels[pt.i_ank], "point_rate": pt.rate,
               "analog_rate": an.rate, "plane": f"{horizontal}{vertical}"}

    if force == "auto":
        force = _auto_force(path, params, an, FORCE_LABELS, "the vertical force")
    if force == "platform":
        F_raw = _c3d_platform(data, an, platform, "vertical force")[v_axis]
        force_label = f"platform {platform}"
        details["force"] = f"force platform {platform}, {vertical} component"
    else:
        F_raw, force_label = _c3d_analog_force(data, an, force)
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
            channels[str(muscle)] = _pick(path, a_labels, str(lab), (), "EMG analog", "emg")
    elif emg not in (None, False):
        raise InputError(f"emg must be 'auto', a dict {{muscle: label}} or None, got {emg!r}")
    emg_raw = {}
    for muscle, j in channels.items():
        factor = _unit_factor(path, a_units[j], _VOLT_UNITS, "EMG", a_labels[j], "v")
        values = analogs[0, j] * factor
        _gap_error(path, values, a_labels[j], first_frame, ratio, "EMG")
        emg_raw[muscle] = values
    details["emg"] = ", ".join(f"{m}={a_labels[j]}" for m, j in channels.items())

    # one time base
    t, X, out = _time_base(rate, data, pt, an, X_frames,
                           {"": F_raw, **{f"emg {m}": v for m, v in emg_raw.items()}})
    FG = out.pop("")
    emg_out = {k[4:]: v for k, v in out.items()}
    details["rate"] = rate

    # metadata and mass
    metadata = _c3d_metadata(params)
    file_mass = None
    if "SUBJECT" in params and "MASS" in params["SUBJECT"]:
        values = np.ravel(_param(params, "SUBJECT", "MASS", []))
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
    trial_name = name or _name(spath, metadata)
    metadata = {k: v for k, v in metadata.items() if k not in ("name", "mass")}
    source = TrialSource(spath, "c3d", f"{labels[pt.i_hip]}-{labels[pt.i_ank]}",
                         point_rate=pt.rate, details=details)
    _plausible(X_frames, source, t_frames)
    trial = KneeBendTrial(trial_name, t, X, FG, mass, emg_out, metadata, source)
    if model is not None:
        check_range(trial, model)
    return trial


#: Analog channels tried for the leg-press force when the file has no force platform.
LEG_PRESS_FORCE_LABELS = ("force", "F", "Fz", "Fz1", "Force.Fz1", "Force.Fz")

#: C3D parameter group of the leg-press metadata (its presence makes a leg-press C3D).
LEG_PRESS_GROUP = "LEGPRESS"

_FORCE_COMPONENTS = ("leg", "resultant")


def _file_number(text: str) -> float:
    """A 32-bit C3D float parameter -> the shortest decimal giving the same float32
    (85.3 written reads 85.3, not 85.30000305)."""
    return float(str(np.float32(text)))


def _leg_press_metadata(data: _C3DData, load_mass, inclination_deg, kind):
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
            values = np.ravel(np.asarray(_param(params, LEG_PRESS_GROUP, param, []),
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
        raw = _param(params, LEG_PRESS_GROUP, "KIND", [])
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
    data = _load_c3d(path)
    return _leg_press_from_c3d(data, hip=hip, ankle=ankle, force=force, platform=platform,
                               force_component=force_component, force_sign=force_sign,
                               load_mass=load_mass, inclination_deg=inclination_deg,
                               kind=kind, rate=rate, name=name, model=model)


def _leg_press_from_c3d(data: _C3DData, *, hip=None, ankle=None, force="auto", platform=1,
                        force_component="leg", force_sign="auto", load_mass=None,
                        inclination_deg=None, kind=None, rate="analog", name=None,
                        model=None) -> LegPressTrial:
    path, params, first_frame = data.path, data.params, data.first_frame
    if force_component not in _FORCE_COMPONENTS:
        raise InputError(f"force_component must be {' or '.join(map(repr, _FORCE_COMPONENTS))}"
                         f", got {force_component!r}")
    if rate not in ("analog", "points"):
        raise InputError(f"rate must be 'analog' or 'points', got {rate!r}")
    meta = _leg_press_metadata(data, load_mass, inclination_deg, kind)

    pt = _c3d_points(data, hip, ankle)
    labels = pt.labels
    for m, i in ((pt.hip, pt.i_hip), (pt.ankle, pt.i_ank)):
        for axis in range(3):
            _gap_error(path, m[axis], labels[i], first_frame)
    leg = pt.ankle - pt.hip                      # 3 x frames, m
    X_frames = np.sqrt(np.sum(leg ** 2, axis=0))
    t_frames = (first_frame + np.arange(pt.n_frames)) / pt.rate
    x_from = f"{labels[pt.i_hip]}-{labels[pt.i_ank]}"
    source = TrialSource(str(path), "c3d", x_from, point_rate=pt.rate)
    _plausible(X_frames, source, t_frames)

    an = _c3d_analogs(data, pt.n_frames)
    details = {"hip": labels[pt.i_hip], "ankle": labels[pt.i_ank], "point_rate": pt.rate,
               "analog_rate": an.rate, "x": "3-D hip-ankle distance"}
    if force == "auto":
        force = _auto_force(path, params, an, LEG_PRESS_FORCE_LABELS, "the force")
    if force == "platform":
        F_lab = _c3d_platform(data, an, platform, "force at the feet")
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
        F_raw, force_label = _c3d_analog_force(data, an, force)
        details["force"] = f"analog {force_label!r}"
    _gap_error(path, F_raw, force_label, first_frame, an.ratio, "force")
    F_raw, details["force_sign"] = _signed(F_raw, force_sign)

    t, X, out = _time_base(rate, data, pt, an, X_frames, {"F": F_raw})
    details["rate"] = rate
    metadata = _c3d_metadata(params)
    trial_name = name or _name(str(path), metadata)
    metadata = {k: v for k, v in metadata.items()
                if k not in ("name", "load_mass", "inclination_deg", "kind")}
    source = TrialSource(str(path), "c3d", x_from, point_rate=pt.rate, details=details)
    trial = LegPressTrial(trial_name, t, X, out["F"], meta["load_mass"],
                          math.radians(meta["inclination_deg"]), meta["kind"], metadata, source)
    if model is not None:
        check_range(trial, model)
    return trial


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
    ezc3d = _ezc3d()
    name = trial.name
    _check_emg_names(name, trial.emg)
    arrays = _checked_arrays(name, {"time": trial.t, "X": trial.X, "FG": trial.FG,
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
    entries = [line[2:] for line in _meta_lines(meta, skip_arrays)]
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
    ezc3d = _ezc3d()
    name = trial.name
    if trial.kind not in KINDS:
        raise InputError(f"trial {name!r}: kind must be {' or '.join(KINDS)}, got "
                         f"{trial.kind!r}")
    arrays = _checked_arrays(name, {"time": trial.t, "leg_extension": trial.X,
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
