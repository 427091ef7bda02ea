"""Per-sample results as CSV: every column of a ``Result`` with its unit, one row per sample.

The format (comma-separated, UTF-8)::

    t,X,V,FG,knee_coordinate,...,eig2_im
    # units: s,m,m/s,N,rad,...,1/s
    # kinds: real,real,real,real,real,...,real
    0.0,0.7353...,...
    ...
    # end: 600 samples

Line 1 names the columns, so that ``np.genfromtxt(path, delimiter=",", names=True)`` (which
takes the first line for the names, even a comment) and ``pandas.read_csv(path, comment="#")``
read the table as it is; the ``#`` lines are comments to both (so ``kneestab compare
--trajectory`` takes t, X, V, FG from the file of a result evaluated with ``t``). The units line follows the header column for
column (``"1"`` dimensionless, empty for the case number and the flags); the kinds line says
which columns are ``real``, ``integer`` or ``boolean`` (written 0/1), so that the reader gives
back the same dtypes. Reals are written as ``repr`` writes them, the shortest text that reads
back to the identical float (NaN as ``nan``). The end line holds the number of rows: a file cut
anywhere, even at a line's end, lacks it or disagrees with it, and is refused.

Why not a second header row of units: NumPy and pandas would read it as data (or need a
two-level header); why not the ``# key: value`` lines before the header of the trial CSV
files: ``genfromtxt`` would take the first of them for the column names.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from kneestab._files import atomic_write_text, read_text_file
from kneestab.errors import InputError, TrialError

UNITS, KINDS, END = "# units:", "# kinds:", "# end:"
_END = re.compile(re.escape(END) + r" (\d+) samples")
#: dtype kind -> column kind (the generated metadata's words)
_KIND = {"b": "boolean", "i": "integer", "u": "integer", "f": "real"}
_DTYPE = {"real": np.float64, "integer": np.int64, "boolean": bool}
_EXPECTED = {"real": "a number", "integer": "an integer", "boolean": "0 or 1"}


class Samples(NamedTuple):
    """What ``read_samples_csv`` returns: column name -> array, column name -> unit."""

    columns: dict[str, np.ndarray]
    units: dict[str, str]


def _table(result, extra) -> tuple[dict, dict]:
    """The result's columns and units, with the ``extra`` (name -> (values, unit)) appended."""
    columns, units = result.as_dict(), result.units
    for name, (values, unit) in (extra or {}).items():
        if not (isinstance(name, str) and name.isidentifier()):
            raise InputError(f"extra column name {name!r} must be an identifier (letters, "
                             "digits, _)")
        if name in columns:
            raise InputError(f"extra column {name!r} is already a column of the result")
        a = np.asarray(values)
        if a.shape != (len(result),) or a.dtype.kind not in _KIND:
            raise InputError(f"extra column {name!r} must hold {len(result)} numbers or "
                             f"booleans (one per sample), got shape {a.shape} of {a.dtype}")
        columns[name], units[name] = a, str(unit)
    bad = [n for n, u in units.items() if "," in u or "\n" in u]
    if bad:
        raise InputError(f"the unit of {bad[0]!r} ({units[bad[0]]!r}) holds a comma or a "
                         "line break")
    return columns, units


def write_samples_csv(result, path, extra=None) -> Path:
    """Write every column of ``result`` (``Result.as_dict``) and its unit as CSV, atomically.

    Parameters
    ----------
    result : Result
        The analysis of a trajectory (``Model.evaluate``).
    path : str or Path
        The file; its folder is created.
    extra : dict of str -> (array_like, str), optional
        Further columns, one value per sample, with their units, e.g.
        ``{"cycle": (index, "")}``; appended after the result's columns.

    Returns
    -------
    Path
        ``path``. Read it with ``read_samples_csv(path)`` (columns and units),
        ``pandas.read_csv(path, comment="#")`` or
        ``np.genfromtxt(path, delimiter=",", names=True)``; the format is in the module
        docstring.
    """
    columns, units = _table(result, extra)
    kinds = [_KIND[a.dtype.kind] for a in columns.values()]
    # repr: exact floats; booleans as 0/1, so that every reader sees numbers
    cells = [list(map(repr, (a if kind == "real" else a.astype(np.int64)).tolist()))
             for a, kind in zip(columns.values(), kinds)]
    lines = [",".join(columns), f"{UNITS} " + ",".join(units[n] for n in columns),
             f"{KINDS} " + ",".join(kinds), *map(",".join, zip(*cells)),
             f"{END} {len(result)} samples"]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def _value(text: str, kind: str):
    """One cell as a float, an int, or (0/1) a bool's int; ValueError otherwise."""
    if kind == "real":
        return float(text)
    value = int(text)
    if kind == "boolean" and value not in (0, 1):
        raise ValueError(text)
    return value


def _listed(line: str, prefix: str, number: int, names: list, path) -> list[str]:
    """The comma-separated entries of the units or kinds line, one per column."""
    if not line.startswith(prefix):
        raise TrialError(f"expected the line {prefix} ... after the header; not a kneestab "
                         "samples file", file=path, line=number)
    entries = [e.strip() for e in line[len(prefix):].split(",")]
    if len(entries) != len(names):
        raise TrialError(f"{prefix} lists {len(entries)} entries for {len(names)} columns",
                         file=path, line=number)
    return entries


def read_samples_csv(path) -> Samples:
    """Read a file of ``write_samples_csv``: columns (float, int or bool arrays, as written)
    and units.

    A missing, truncated or corrupt file raises ``TrialError`` naming the file and the
    1-based line (and the column, for a bad value).
    """
    path = Path(path)
    text = read_text_file(path, "samples file")
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1) if line.strip()]
    if not lines:
        raise TrialError("is empty", file=path)
    if len(lines) < 3:
        raise TrialError("has no header, units and kinds lines; not a kneestab samples file "
                         "or cut short", file=path, line=lines[-1][0])
    (n_head, head), (n_units, units), (n_kinds, kinds) = lines[:3]
    names = head.split(",")
    if head.startswith("#") or len(set(names)) != len(names) or not all(names):
        raise TrialError("the header must name every column once", file=path, line=n_head)
    units = _listed(units, UNITS, n_units, names, path)
    kinds = _listed(kinds, KINDS, n_kinds, names, path)
    for name, kind in zip(names, kinds):
        if kind not in _DTYPE:
            raise TrialError(f"unknown kind {kind!r} (real, integer or boolean)", file=path,
                             line=n_kinds, column=name)
    rows, end = lines[3:], lines[-1]
    m = _END.fullmatch(end[1].strip()) if len(lines) > 3 else None
    if m is None:
        raise TrialError("truncated: the file does not end with the line "
                         "'# end: <n> samples'", file=path, line=end[0])
    rows = rows[:-1]
    if int(m.group(1)) != len(rows):
        raise TrialError(f"the end line counts {m.group(1)} samples, the file holds "
                         f"{len(rows)} rows (truncated or edited)", file=path, line=end[0])
    table = []
    for number, line in rows:
        fields = line.split(",")
        if len(fields) != len(names):
            raise TrialError(f"has {len(fields)} fields, but the header has {len(names)} "
                             "columns", file=path, line=number)
        table.append((number, fields))
    columns = {}
    for j, (name, kind) in enumerate(zip(names, kinds)):
        values = []
        for number, fields in table:
            try:
                values.append(_value(fields[j], kind))
            except ValueError:
                raise TrialError(f"{fields[j]!r} is not {_EXPECTED[kind]}", file=path,
                                 line=number, column=name) from None
        columns[name] = np.array(values, dtype=_DTYPE[kind])
    return Samples(columns, dict(zip(names, units)))
