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

The store holds data, never code: Parquet columns of numbers and text, and JSON. Nothing here
unpickles (pyarrow's pickle-based ``arrow.py_extension_type`` is unregistered if an old pyarrow
has it; a column of an extension type, or of a type the study's columns do not have, is
refused), and a store someone else could have written to is refused before anything in it is
read: the folder, its rows folder and each file must belong to this user (or root) and be
writable by nobody else (``kneestab.kernels.cache.untrusted``, the compile cache's rule). The
store's folders are made 0755 and its files 0644 whatever the umask.
"""
from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from kneestab._files import atomic_write_bytes, jsonable
from kneestab.config import VERSION
from kneestab.kernels.cache import untrusted
from kneestab.studies.explore.study import Study, StudyError, study_from_dict

STUDY_FILE = "study.json"
ROWS = "rows"
_CHUNK = re.compile(r"chunk-(\d{6,})\.parquet")

try:  # pyarrow < 14.0.1 registered an extension type that unpickles (CVE-2023-47248)
    pa.unregister_extension_type("arrow.py_extension_type")
except (KeyError, ValueError, pa.ArrowException):
    pass


def check_trusted(folder: Path, *paths: Path) -> None:
    """``StudyError`` if the store ``folder``, its rows folder or one of ``paths`` could
    have been written by another user (:func:`~kneestab.kernels.cache.untrusted`)."""
    folder = Path(folder)
    _check_file(folder, folder)
    for path in (folder / ROWS, *paths):
        if os.path.lexists(path):
            _check_file(folder, path)


def _check_file(folder: Path, path: Path) -> None:
    """``check_trusted`` of one ``path`` of the store ``folder``, whose folders are checked."""
    why = untrusted(path)
    if why:
        raise StudyError(f"kneestab will not use the study folder {folder}: {why}, so "
                         "another user could have written rows into it; make it yours "
                         f"and private (chmod -R go-w {folder}) if you trust what is in "
                         "it, else run the study again into a new --out")


def _write(path: Path, data: bytes) -> Path:
    """``data`` into ``path`` atomically, 0644 in a 0755 folder whatever the umask."""
    path.parent.mkdir(mode=0o755, parents=True, exist_ok=True)
    return atomic_write_bytes(path, data, mode=0o644)


def _read_chunk(folder: Path, path: Path, columns: list[str]) -> pa.Table:
    """One chunk file of the store ``folder`` (whose folders are checked) as a table of plain
    columns (numbers, text, dictionary-encoded text), checked against the study's
    ``columns``; ``StudyError`` otherwise."""
    _check_file(folder, path)
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise StudyError(f"{path} is not a readable Parquet file ({exc}); remove it (kneestab "
                         "computes that chunk again)") from None
    for f in table.schema:
        t = f.type.value_type if pa.types.is_dictionary(f.type) else f.type
        plain = (pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_boolean(t)
                 or pa.types.is_string(t) or pa.types.is_large_string(t))
        if isinstance(f.type, pa.ExtensionType) or not plain or f.metadata:
            raise StudyError(f"{path}: column {f.name!r} is of type {f.type} (a store holds "
                             "numbers and text only); remove the file (kneestab computes "
                             "that chunk again)")
    if table.column_names != list(columns):
        raise StudyError(f"{path}: its columns are not the study's; remove the file "
                         "(kneestab computes that chunk again)")
    return table.replace_schema_metadata(None)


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
        check_trusted(self.folder)
        for path in (self.folder / ROWS).glob("chunk-*.parquet"):
            match = _CHUNK.fullmatch(path.name)
            if not match or int(match.group(1)) >= self.chunks:
                continue
            index = int(match.group(1))
            expected = len(self.chunk_sets(index)) * len(self.study.variants)
            _check_file(self.folder, path)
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
        return _write(self.folder / ROWS / _chunk_name(index), buffer.getvalue())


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
    if os.path.lexists(folder):
        check_trusted(folder, meta_path)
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
    folder.mkdir(mode=0o755, parents=True, exist_ok=True)
    (folder / ROWS).mkdir(mode=0o755, exist_ok=True)
    check_trusted(folder)
    _write(meta_path, (json.dumps(jsonable(meta), indent=2, allow_nan=False) + "\n").encode())
    return Store(folder, study, columns, total_sets)


def read_rows(out) -> pa.Table:
    """Every stored row of the study at ``out``, sorted by set and the study's variant order
    (``StudyError`` if there is no study there)."""
    folder = Path(out)
    study, columns = _read_meta(folder)
    files = sorted((folder / ROWS).glob("chunk-*.parquet"))
    if not files:
        raise StudyError(f"{folder} holds no rows yet")
    table = pa.concat_tables([_read_chunk(folder, f, columns) for f in files],
                             promote_options="permissive")
    order = {v: i for i, v in enumerate(study.variants)}
    variant_rank = np.array([order[v] for v in table.column("variant").to_pylist()])
    keys = np.lexsort((variant_rank, table.column("set").to_numpy()))
    return table.take(pa.array(keys))


def read_store_study(out) -> Study:
    """The study a store at ``out`` holds."""
    return _read_meta(Path(out))[0]


def _read_meta(folder: Path) -> tuple[Study, list[str]]:
    """The study and the columns of the store's study.json (its folders and the file checked
    first)."""
    path = folder / STUDY_FILE
    if os.path.lexists(folder):
        check_trusted(folder, path)
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
        return study_from_dict(meta["study"]), list(meta["columns"])
    except FileNotFoundError:
        raise StudyError(f"no study at {folder}: {path.name} is missing (run kneestab explore "
                         "STUDY --out there first)") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise StudyError(f"{path} is unreadable ({exc}); run the study again with "
                         "--overwrite") from None
