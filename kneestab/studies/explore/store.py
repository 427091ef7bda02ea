"""The study's results on disk: a folder of Parquet files, one per chunk, written as computed.

::

    OUT/study.json                the checked study, its digest, the columns, the chunking
    OUT/rows/chunk-000000.parquet  the rows of sets 0 ... chunk - 1 (one per set and variant)
    OUT/rows/chunk-000001.parquet  ...

Each chunk file is written whole through a temporary name and ``os.replace`` (``_files``), by
the process that collects the results, once: so a chunk is either in the store, complete, or
not at all, and a chunk computed twice (a lost worker's task re-run by Dask) is still stored
once. ``resume`` is "the chunks not in the store yet"; an interrupted study run again with the
same study file continues where it stopped, and a different study refuses to mix into it.
The folder is a Parquet dataset: ``pyarrow.parquet.read_table(OUT / "rows")`` or
``pandas.read_parquet`` read it as it is; ``read_rows`` returns it sorted by set and variant.
"""
from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from kneestab._files import atomic_write_bytes, atomic_write_json
from kneestab.config import VERSION
from kneestab.studies.explore.study import Study, StudyError, study_from_dict

STUDY_FILE = "study.json"
ROWS = "rows"
_CHUNK = re.compile(r"chunk-(\d{6,})\.parquet")


def _chunk_name(index: int) -> str:
    return f"chunk-{index:06d}.parquet"


class Store:
    """A study's folder (``open_store``)."""

    def __init__(self, folder: Path, study: Study, columns: list[str], total_sets: int):
        self.folder, self.study, self.columns = folder, study, columns
        self.total_sets = total_sets

    @property
    def chunks(self) -> int:
        return -(-self.total_sets // self.study.chunk)

    def chunk_sets(self, index: int) -> range:
        """The set numbers of chunk ``index``."""
        start = index * self.study.chunk
        return range(start, min(start + self.study.chunk, self.total_sets))

    def done(self) -> set[int]:
        """Chunks in the store, each with the rows it should have (a file that is not,
        which only an outside hand can make, is left out: it is computed again)."""
        out = set()
        for path in (self.folder / ROWS).glob("chunk-*.parquet"):
            match = _CHUNK.fullmatch(path.name)
            if not match or int(match.group(1)) >= self.chunks:
                continue
            index = int(match.group(1))
            expected = len(self.chunk_sets(index)) * len(self.study.variants)
            try:
                rows = pq.read_metadata(path).num_rows
            except (OSError, pa.ArrowException):
                continue
            if rows == expected:
                out.add(index)
        return out

    def write(self, index: int, rows: dict) -> Path:
        """Store chunk ``index`` (column -> array) atomically."""
        table = pa.table({n: _arrow(rows[n]) for n in self.columns})
        buffer = io.BytesIO()
        pq.write_table(table, buffer, compression="zstd")
        return atomic_write_bytes(self.folder / ROWS / _chunk_name(index), buffer.getvalue())


def _arrow(values: np.ndarray) -> pa.Array:
    if values.dtype == object:
        return pa.array(values.tolist(), type=pa.string()).dictionary_encode()
    return pa.array(values)


def open_store(out, study: Study, columns: list[str], total_sets: int, *,
               overwrite: bool = False) -> Store:
    """The store at ``out``: created for ``study``, or reopened to resume it. ``StudyError``
    if it holds another study (unless ``overwrite``: then its rows are removed)."""
    folder = Path(out)
    meta_path = folder / STUDY_FILE
    meta = {"kneestab": VERSION, "digest": study.digest, "study": study.to_dict(),
            "columns": columns, "total_sets": total_sets}
    if meta_path.exists():
        try:
            old = json.loads(meta_path.read_text(encoding="utf-8"))
            same = (old["digest"] == study.digest and old["columns"] == columns
                    and old["total_sets"] == total_sets)
        except (OSError, ValueError, KeyError, TypeError):
            same = False
        if not same and not overwrite:
            raise StudyError(f"{folder} holds the results of another study (or of another "
                             "kneestab version's columns); give another --out, or "
                             "--overwrite to replace them")
        if not same:
            for path in (folder / ROWS).glob("chunk-*.parquet"):
                path.unlink()
    elif folder.exists() and any(folder.iterdir()) and not overwrite:
        if not (folder / ROWS).exists():
            raise StudyError(f"{folder} exists and is not a study's folder; give another "
                             "--out, or --overwrite")
    (folder / ROWS).mkdir(parents=True, exist_ok=True)
    atomic_write_json(meta_path, meta)
    return Store(folder, study, columns, total_sets)


def read_rows(out) -> pa.Table:
    """Every stored row of the study at ``out``, sorted by set and the study's variant order
    (``StudyError`` if there is no study there)."""
    folder = Path(out)
    study = read_store_study(folder)
    files = sorted((folder / ROWS).glob("chunk-*.parquet"))
    if not files:
        raise StudyError(f"{folder} holds no rows yet")
    table = pa.concat_tables([pq.read_table(f) for f in files], promote_options="permissive")
    order = {v: i for i, v in enumerate(study.variants)}
    variant_rank = np.array([order[v] for v in table.column("variant").to_pylist()])
    keys = np.lexsort((variant_rank, table.column("set").to_numpy()))
    return table.take(pa.array(keys))


def read_store_study(out) -> Study:
    """The study a store at ``out`` holds."""
    path = Path(out) / STUDY_FILE
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
        return study_from_dict(meta["study"])
    except FileNotFoundError:
        raise StudyError(f"no study at {out}: {path.name} is missing (run kneestab explore "
                         "STUDY --out there first)") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise StudyError(f"{path} is unreadable ({exc}); run the study again with "
                         "--overwrite") from None
