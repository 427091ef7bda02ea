"""What the explore tests share: tiny studies, a NaN-aware equality of stored tables, and
tasks the Dask workers import by name (this module, not a test module: a worker process
imports ``tests.studies.explore.support`` from the tree it was started in)."""
from __future__ import annotations

import math
import os
import textwrap
from pathlib import Path

import numpy as np
import pyarrow as pa

from kneestab.studies.explore.screen import screen

#: a small study of the four variants over the whole tier-A box, every metric on but the
#: Floquet radius: every status the screen gives for the box shows up in its 24 sets, and a
#: whole-cycle success (test_rows checks that); a ragged last chunk
TINY = """\
name = "tiny"
method = "sobol"
sets = 24
seed = 3
samples = 32
chunk = 5

[metrics]
zero_margin = true
"""


def study_text(base: str = TINY, **keys) -> str:
    """``base`` with top-level ``keys`` replaced (TOML values as Python literals)."""
    lines = base.splitlines()
    tables = next((i for i, line in enumerate(lines) if line.startswith("[")), len(lines))
    top = [line for line in lines[:tables] if line.strip()
           and line.split("=")[0].strip() not in keys]
    top += [f"{k} = {_toml(v)}" for k, v in keys.items()]
    return "\n".join(top + [""] + lines[tables:]) + "\n"


def _toml(value) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def write_study(folder: Path, text: str, name: str = "study.toml") -> Path:
    path = Path(folder) / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def assert_tables_equal(a: pa.Table, b: pa.Table) -> None:
    """Same schema, same rows in the same order, every column (NaN equal to NaN, as the
    store's "no metric" is NaN; ``pa.Table.equals`` says NaN != NaN)."""
    assert a.schema.equals(b.schema), (a.schema, b.schema)
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        x, y = a.column(name), b.column(name)
        if pa.types.is_floating(x.type):
            np.testing.assert_array_equal(x.to_numpy(), y.to_numpy(), err_msg=name)
        else:
            assert x.to_pylist() == y.to_pylist(), name


class DieOnce:
    """``explore``'s ``_task``: ``screen``, except that the first call for the chunk that
    starts at set ``first`` kills its own worker process (``os._exit``: no cleanup, no
    exception for Dask to see: a lost worker). ``folder`` remembers it: ``died`` holds the
    dead worker's pid, and every call leaves a file ``call-<first>-<pid>-<n>``."""

    def __init__(self, folder: Path, first: int):
        self.folder, self.first = Path(folder), first

    @property
    def died(self) -> Path:
        return self.folder / "died"

    def calls(self, first: int) -> list[Path]:
        return sorted(self.folder.glob(f"call-{first}-*"))

    def __call__(self, study, first, unit, plausibility):
        n = len(self.calls(first))
        (self.folder / f"call-{first}-{os.getpid()}-{n}").touch()
        if first == self.first:
            try:
                fd = os.open(self.died, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pass
            else:
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                os._exit(1)
        return screen(study, first, unit, plausibility)


def feet_leave_ground(point: dict) -> bool:
    """amplitude (2 pi f)^2 > g, from the point's own columns (computed here, not by
    ``parameter_space.leaves_ground``)."""
    amplitude = point["peak_to_peak"] / 2
    return amplitude * (2 * math.pi * point["frequency"]) ** 2 > 9.81


# --- optimise: every row differential evolution saw ---------------------------------------
from kneestab.studies.explore.optimise import _evaluate as _screen_points  # noqa: E402

#: the rows ``recording_evaluate`` computed, in this process (an in-process cluster's)
EVALUATED: list[dict] = []


def recording_evaluate(study, plausibility, unit):
    """``optimise._evaluate``, keeping its rows in ``EVALUATED``."""
    rows = _screen_points(study, plausibility, unit)
    EVALUATED.extend(rows)
    return rows
