"""Trial CSV files: reading knee-bend, leg-press and EMG (MVC) recordings, and writing them.

CSV: comma-separated, one header row of column names; ``# key: value`` comment lines before it
are metadata (numbers parsed as int or float, ``true``/``false`` as bool, a JSON string
``"..."`` as its text, everything else kept as text; other ``#`` lines are free comments).
Blank lines are skipped.

Metadata text that another program could misread is written as a JSON string
(:func:`metadata_text`): text with a line break, a control character, a comma, a semicolon, a
tab or a double quote, text that starts with ``=``, ``+``, ``-`` or ``@`` (a spreadsheet
formula), text with spaces at its ends, and text that would read back as a number or a bool.
In that string the comma and the semicolon are ``\u002c`` and ``\u003b``, so the line stays
one line and, in a spreadsheet splitting at commas, semicolons or tabs, one cell, and that cell
starts with ``#``: a trial's metadata (its name, a lab's notes) can neither add rows or cells
to the file nor become a formula. ``read_table`` reads the text back as it was written.

* knee bend: ``time`` (s); ``leg_extension`` (m) *or* the markers ``hip_x, hip_z, ankle_x,
  ankle_z`` (m, z vertical; X = hip-ankle distance in the x-z plane; ``leg_extension`` wins if
  both are present); ``force_z`` (N, vertical ground reaction force); any number of
  ``emg_<muscle>`` (V). Metadata ``mass`` (kg) is required.
* leg press: ``time``, ``leg_extension`` (m), ``force`` (N, at the feet); metadata
  ``load_mass`` (kg), ``inclination_deg`` (degrees; stored in the trial in rad) and ``kind``
  (``concentric`` or ``isometric``).
* MVC recording: ``time`` and ``emg_<muscle>`` columns.

Other columns are ignored (listed in ``trial.source.ignored_columns``).

Readers: ``read_knee_bend_csv``, ``read_leg_press_csv``, ``read_emg_csv`` (``read_trial`` in
:mod:`kneestab.data.reading` chooses by the columns). Writers: ``write_csv`` (both trial
kinds), ``write_emg_csv``; every file is written atomically. Problems raise
:class:`TrialError` naming the file, the column and the 1-based line.
"""
from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from kneestab._files import atomic_write_text, read_text_file
from kneestab._validate import finite
from kneestab.data.trials import (
    KINDS,
    META_ENTRY,
    EmgRecording,
    KneeBendTrial,
    LegPressTrial,
    TrialSource,
    check_emg_names,
    check_filterable,
    check_plausible,
    check_range,
    check_weight,
    checked_arrays,
    metadata_lines,
    name_from,
    parse_value,
    resolve_mass,
    signed_force,
)
from kneestab.errors import InputError, TrialError

_MARKERS = ("hip_x", "hip_z", "ankle_x", "ankle_z")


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


def read_table(path) -> _Table:
    """Parse a trial CSV: metadata, header and the data rows (text, with their line numbers)."""
    path = Path(path)
    text = read_text_file(path, "trial file")
    metadata, meta_lines = {}, {}
    columns, header_line, rows = None, None, []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if columns is None:
            if stripped.startswith("#"):
                m = META_ENTRY.match(stripped[1:])
                if m:
                    key, value = m.group(1), m.group(2)
                    if key in metadata:
                        raise TrialError(f"metadata {key!r} given twice (first on line "
                                         f"{meta_lines[key]})", file=path, line=number)
                    metadata[key] = metadata_value(value)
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
    if t.size >= 2:
        _check_seconds(table, t)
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


#: sampling rates (Hz) of real recordings: motion capture 10 Hz and more, analog 10 kHz and less
_PLAUSIBLE_RATES = (10.0, 1e4)


def _check_seconds(table: _Table, t: np.ndarray) -> None:
    """Refuse a time column whose steps are too long for seconds but would be a usual rate
    in ms: "is time in ms?"."""
    step = float(np.median(np.diff(t)))
    lo, hi = _PLAUSIBLE_RATES
    if step > 0 and 1.0 / step < lo and lo <= 1000.0 / step <= hi:
        raise TrialError(f"time steps of {step:g} (a rate of {1 / step:.3g} Hz if in s) are "
                         f"too long for a recording; is time in ms? (give 'time' in s: "
                         f"{1000 / step:g} Hz)", file=table.path, line=table.rows[1][0],
                         column="time")


def _cropped(table: _Table, start, end) -> _Table:
    """The rows whose time lies in [start, end] (s; None: the first or last row)."""
    if start is None and end is None:
        return table
    t = _column(table, "time")
    lo = t[0] if start is None else finite("start (s)", start)
    hi = t[-1] if end is None else finite("end (s)", end)
    if not lo < hi:
        raise InputError(f"start ({lo:g} s) must come before end ({hi:g} s)")
    rows = [row for row, ti in zip(table.rows, t) if lo - 1e-9 <= ti <= hi + 1e-9]
    if len(rows) < 2:
        raise TrialError(f"start={lo:g} s, end={hi:g} s keep {len(rows)} row(s); the "
                         f"recording spans {t[0]:g}-{t[-1]:g} s", file=table.path)
    return replace(table, rows=rows)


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


def _ignored(table: _Table, used) -> tuple[str, ...]:
    return tuple(c for c in table.columns if c not in used and not c.lower().startswith("emg_"))


def read_knee_bend_csv(path, *, mass: float | None = None, fallback_mass: float | None = None,
                       force_sign="auto", start: float | None = None, end: float | None = None,
                       model=None) -> KneeBendTrial:
    """Read a knee-bend CSV (module docstring).

    ``mass`` (kg) overrides the file's ``mass``; ``fallback_mass`` (e.g. the parameter
    file's ``m``) is used if the file has none. ``force_sign="auto"`` makes the median force
    positive, +1 or -1 forces a sign. ``start``, ``end`` (s) keep the rows between them.
    ``model`` additionally checks the range. A mean force far from the body weight
    (:func:`~kneestab.data.trials.check_weight`), fewer samples than the filters need, and a
    time column in ms are refused.
    """
    return knee_bend_from_table(read_table(path), mass=mass, fallback_mass=fallback_mass,
                                force_sign=force_sign, start=start, end=end, model=model)


def knee_bend_from_table(table: _Table, *, mass=None, fallback_mass=None, force_sign="auto",
                         start=None, end=None, model=None) -> KneeBendTrial:
    """Knee-bend trial from a parsed CSV table (:func:`read_knee_bend_csv`)."""
    table = _cropped(table, start, end)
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
    FG, sign = signed_force(_column(table, "force_z"), force_sign)
    emg = _emg_columns(table)
    in_file = _meta_number(table, "mass", "kg", positive=True) if "mass" in table.metadata \
        else None
    mass, mass_from = resolve_mass(mass, in_file, "metadata 'mass'", fallback_mass, table.path)
    source = TrialSource(table.path, "csv", x_from, lines=lines,
                         ignored_columns=_ignored(table, used),
                         details={"mass": mass_from, "force_sign": sign,
                                  **({"part": f"start={start}, end={end} (s)"}
                                     if start is not None or end is not None else {})})
    check_plausible(X, source, t)
    check_filterable(t.size, table.path)
    check_weight(FG, mass, mass_from, "column force_z", table.path)
    metadata = {k: v for k, v in table.metadata.items() if k not in ("name", "mass")}
    trial = KneeBendTrial(name_from(table.path, table.metadata), t, X, FG, mass, emg, metadata,
                          source)
    if model is not None:
        check_range(trial, model)
    return trial


def read_leg_press_csv(path, *, model=None) -> LegPressTrial:
    """Read a leg-press CSV (module docstring); ``model`` additionally checks the range."""
    return leg_press_from_table(read_table(path), model=model)


def leg_press_from_table(table: _Table, *, model=None) -> LegPressTrial:
    """Leg-press trial from a parsed CSV table (:func:`read_leg_press_csv`)."""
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
    check_plausible(X, source, t)
    metadata = {k: v for k, v in table.metadata.items()
                if k not in ("name", "load_mass", "inclination_deg", "kind")}
    trial = LegPressTrial(name_from(table.path, table.metadata), t, X, F, load_mass,
                          math.radians(inclination_deg), kind, metadata, source)
    if model is not None:
        check_range(trial, model)
    return trial


def read_emg_csv(path) -> EmgRecording:
    """Read EMG only (e.g. an MVC trial): columns ``time`` and ``emg_<muscle>`` (V)."""
    table = read_table(path)
    t = _time(table)
    emg = _emg_columns(table)
    if not emg:
        raise TrialError(f"no 'emg_<muscle>' column; columns are: {', '.join(table.columns)}",
                         file=table.path, line=table.header_line)
    source = TrialSource(table.path, "csv", "", lines=_lines(table),
                         ignored_columns=_ignored(table, ["time"]))
    metadata = {k: v for k, v in table.metadata.items() if k != "name"}
    return EmgRecording(name_from(table.path, table.metadata), t, emg, metadata, source)


# --- metadata text ----------------------------------------------------------------------------
#: text that must be written as a JSON string: a line break or control character (one line
#: becomes several), a cell separator (comma, semicolon, tab), a quote, a formula's first
#: character; see the module docstring
_QUOTED = re.compile(r'[\x00-\x1f\x7f\x85\u2028\u2029,;"]|^[=+\-@\s]|\s$')


def metadata_text(value: str) -> str:
    """The text of a metadata value as written after ``# key: ``: ``value`` itself where it
    reads back as the same text and no program can take it for more cells, lines or a
    formula; else a JSON string of it whose commas and semicolons are ``\\u`` escapes.

    Parameters
    ----------
    value : str
        The metadata text (e.g. a trial's name).

    Returns
    -------
    str
        One line without a comma or semicolon; :func:`metadata_value` of it is ``value``.
    """
    value = str(value)
    if value and not _QUOTED.search(value) and parse_value(value) == value \
            and isinstance(parse_value(value), str):
        return value
    text = json.dumps(value, ensure_ascii=False)
    for char in ",;\x85\u2028\u2029":
        text = text.replace(char, f"\\u{ord(char):04x}")
    return text


def metadata_value(text: str):
    """A metadata value from the text after ``# key: ``: a JSON string (as
    :func:`metadata_text` writes it) as its text, else ``parse_value`` (int, float, bool or
    the text)."""
    if len(text) >= 2 and text.startswith('"') and text.endswith('"'):
        try:
            value = json.loads(text)
        except ValueError:
            value = None
        if isinstance(value, str):
            return value
    return parse_value(text)


def _quoted_texts(metadata: dict) -> dict:
    """``metadata`` with every text value (in nested dicts too) as :func:`metadata_text`."""
    return {key: _quoted_texts(value) if isinstance(value, dict)
            else metadata_text(value) if isinstance(value, str) else value
            for key, value in metadata.items()}


# --- CSV writing ------------------------------------------------------------------------------
def _fmt(precision):
    if precision is None:
        return repr
    precision = int(precision)
    if precision < 1:
        raise InputError(f"precision must be >= 1 significant digit, got {precision}")
    return lambda v: f"{v:.{precision}g}"


def _write_table(path, comment, metadata, columns: dict, precision, skip_arrays) -> Path:
    fmt = _fmt(precision)
    lines = [f"# {comment}", *metadata_lines(_quoted_texts(metadata), skip_arrays),
             ",".join(columns)]
    data = [a.tolist() for a in columns.values()]
    lines.extend(",".join(fmt(v) for v in row) for row in zip(*data))
    return atomic_write_text(path, "\n".join(lines) + "\n")


def write_csv(trial, path, *, precision: int | None = None,
              skip_arrays: bool = False) -> Path:
    """Write a :class:`KneeBendTrial` or :class:`LegPressTrial` as CSV (atomically).

    ``precision=None`` writes the shortest text that reads back to the identical float;
    an integer writes that many significant digits. Metadata are written as ``# key: value``
    (numbers and text; nested dicts as dotted keys, read back flat; None left out; text that
    could add lines or cells or start a formula as a JSON string, :func:`metadata_text`,
    read back as written). Array or
    list values are an error, or left out with ``skip_arrays=True``. Knee bends are written
    with ``leg_extension`` (not markers)."""
    if isinstance(trial, KneeBendTrial):
        check_emg_names(trial.name, trial.emg)
        columns = {"time": trial.t, "leg_extension": trial.X, "force_z": trial.FG,
                   **{f"emg_{m}": v for m, v in trial.emg.items()}}
        columns = checked_arrays(trial.name, columns)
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
        columns = checked_arrays(trial.name, {"time": trial.t, "leg_extension": trial.X,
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
    check_emg_names(recording.name, recording.emg)
    if not recording.emg:
        raise InputError(f"recording {recording.name!r} has no EMG channel")
    columns = checked_arrays(recording.name, {"time": recording.t,
                                              **{f"emg_{m}": v for m, v in
                                                 recording.emg.items()}})
    meta = {"name": recording.name,
            **{k: v for k, v in recording.metadata.items() if k != "name"}}
    return _write_table(path, "kneestab EMG recording", meta, columns, precision, skip_arrays)
