"""Reading a trial file of either kind and format: ``read_trial`` (README: Measured trials).

``read_trial(path, **options)`` dispatches on the extension (``.csv`` / ``.c3d``) and on the
content: in CSV a ``force_z`` column makes a knee-bend trial, a ``force`` column a leg-press
trial; a C3D with a ``LEGPRESS`` parameter group (or read with ``load_mass=``,
``inclination_deg=`` or ``kind=``) is a leg-press trial, any other C3D a knee bend.
``read_knee_bend_csv``, ``read_leg_press_csv``, ``read_emg_csv`` (an MVC recording)
(:mod:`kneestab.data.csv_files`), ``read_knee_bend_c3d`` and ``read_leg_press_c3d``
(:mod:`kneestab.data.c3d_read`) can be called directly. ``check_range`` lives in
:mod:`kneestab.data.trials`: every reader's ``model=`` calls it, so it sits below the readers.
"""
from __future__ import annotations

import inspect
from pathlib import Path

from kneestab.data.c3d_file import load_c3d
from kneestab.data.c3d_read import (
    knee_bend_from_c3d,
    leg_press_from_c3d,
    read_knee_bend_c3d,
    read_leg_press_c3d,
)
from kneestab.data.csv_files import (
    knee_bend_from_table,
    leg_press_from_table,
    read_knee_bend_csv,
    read_leg_press_csv,
    read_table,
)
from kneestab.data.trials import LEG_PRESS_GROUP
from kneestab.errors import InputError, TrialError

_LEG_PRESS_ONLY = ("load_mass", "inclination_deg", "kind")

#: read_trial(expect=...): the kinds of trial, and what makes a file one
KIND_MARKS = {"knee_bend": "a knee-bend trial (CSV: a 'force_z' column; C3D: no LEGPRESS group)",
              "leg_press": "a leg-press trial (CSV: a 'force' column; C3D: a LEGPRESS group)"}


def read_trial(path, *, expect: str | None = None, **options):
    """Read a trial, choosing the reader by extension and content.

    ``expect="knee_bend"`` or ``"leg_press"`` refuses a file of the other kind before its
    options are applied, naming the file and what makes it that kind.

    ``.csv``: ``force_z`` column -> :func:`read_knee_bend_csv`, ``force`` column ->
    :func:`read_leg_press_csv`. ``.c3d``: :func:`read_leg_press_c3d` if the file has a
    ``LEGPRESS`` parameter group or ``load_mass=``, ``inclination_deg=`` or ``kind=`` is given,
    else :func:`read_knee_bend_c3d` (``options`` are passed on, e.g. ``hip=``, ``ankle=``,
    ``force=``, ``emg=``, ``mass=``, ``start=``, ``vertical=``; the file is read once). An
    option the chosen reader lacks is an InputError listing those it takes. ``model=``
    checks X against ``model.valid_range`` (:func:`check_range`).
    """
    path = Path(path)
    if expect is not None and expect not in KIND_MARKS:
        raise InputError(f"expect must be one of {', '.join(KIND_MARKS)} or None, got "
                         f"{expect!r}")
    ext = path.suffix.lower()
    if ext == ".c3d":
        data = load_c3d(path)
        leg_press = (LEG_PRESS_GROUP in data.params
                     or any(options.get(k) is not None for k in _LEG_PRESS_ONLY))
        _expected(path, "leg_press" if leg_press else "knee_bend", expect)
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
            return leg_press_from_c3d(data, **options)
        return knee_bend_from_c3d(data, **options)
    if ext != ".csv":
        raise TrialError(f"unknown trial format {path.suffix or '(no extension)'!r}; "
                         "expected .csv or .c3d", file=path)
    table = read_table(path)
    cols = set(table.columns)
    if "force_z" in cols and "force" in cols:
        raise TrialError("has both 'force_z' (knee bend) and 'force' (leg press) columns; "
                         "keep one", file=path, line=table.header_line)
    if cols & {"force_z", "force"}:
        _expected(path, "knee_bend" if "force_z" in cols else "leg_press", expect)
    if "force_z" in cols:
        return _with_options(knee_bend_from_table, read_knee_bend_csv, table, options,
                             "a knee-bend CSV (a 'force_z' column)")
    if "force" in cols:
        return _with_options(leg_press_from_table, read_leg_press_csv, table, options,
                             "a leg-press CSV (a 'force' column)")
    raise TrialError("neither a 'force_z' column (knee-bend trial) nor a 'force' column "
                     f"(leg-press trial); columns are: {', '.join(table.columns)}",
                     file=path, line=table.header_line)


def _with_options(parse, reader, table, options: dict, what: str):
    """``parse(table, **options)``, or InputError naming the options ``reader`` lacks."""
    allowed = set(inspect.signature(reader).parameters) - {"path"}
    unknown = set(options) - allowed
    if unknown:
        raise InputError(f"{table.path}: option(s) {', '.join(sorted(unknown))} do not apply "
                         f"to {what}; options: {', '.join(sorted(allowed))}")
    return parse(table, **options)


def _expected(path, kind: str, expect: str | None) -> None:
    if expect is not None and kind != expect:
        raise TrialError(f"is {KIND_MARKS[kind]}; {KIND_MARKS[expect].split(' (')[0]} is "
                         "needed here", file=path)
