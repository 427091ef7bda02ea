"""A study killed mid-way (``kneestab explore`` and its local cluster, SIGKILL to the whole
process group) and run again gives the store an uninterrupted run gives (issue 14, §5)."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import kneestab
from kneestab.studies.explore import explore, read_rows, read_study
from kneestab.studies.explore.sampling import unit_points
from kneestab.studies.explore.screen import columns, plausibility_columns
from kneestab.studies.explore.store import ROWS, open_store
from tests.studies.explore.support import TINY, assert_tables_equal, study_text, write_study

#: the tree under test, also in the subprocess (an installed kneestab may point elsewhere)
TREE = Path(kneestab.__file__).resolve().parents[1]


def _env(tmp: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("KNEESTAB_")
           or k == "KNEESTAB_CACHE"}
    env["PYTHONPATH"] = os.pathsep.join([str(TREE), *filter(None, [env.get("PYTHONPATH")])])
    env["TMPDIR"] = str(tmp)          # Dask's scratch space, left behind by SIGKILL
    return env


def _chunk_files(out: Path) -> list[Path]:
    return sorted((out / ROWS).glob("chunk-*.parquet")) if (out / ROWS).exists() else []


def _kill_mid_way(study_path: Path, out: Path, chunks: int, tmp: Path) -> bool:
    """Run the CLI until a chunk is stored, then SIGKILL its process group; whether it was
    stopped with some but not all chunks stored."""
    proc = subprocess.Popen([sys.executable, "-m", "kneestab", "--quiet", "explore",
                             str(study_path), "--out", str(out), "--no-dashboard",
                             "--workers", "1"], cwd=tmp, env=_env(tmp),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not _chunk_files(out):
            if proc.poll() is not None:
                pytest.fail(f"explore ended ({proc.returncode}) before storing a chunk: "
                            f"{proc.stderr.read().decode()}")
            if time.monotonic() > deadline:
                pytest.fail("no chunk stored in 240 s")
            time.sleep(0.01)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)    # the CLI, its nanny and worker, all
        except ProcessLookupError:
            pass
        proc.wait(timeout=60)
        proc.stderr.close()
    return 0 < len(_chunk_files(out)) < chunks


@pytest.mark.slow
def test_a_study_killed_mid_way_resumes_to_the_uninterrupted_store(tmp_path, client2):
    for sets in (48, 192, 768):   # larger if it ran to the end before the kill
        text = study_text(TINY, sets=sets, chunk=1)
        path = write_study(tmp_path, text, f"study{sets}.toml")
        study = read_study(path)
        out = tmp_path / f"killed{sets}"
        if _kill_mid_way(path, out, sets, tmp_path):
            break
    else:
        pytest.fail("the study always finished before it could be killed")
    store = open_store(out, study, columns(study, plausibility_columns(study.variants)),
                       len(unit_points(study)))
    done = store.done()
    names = {p.name for p in _chunk_files(out)}
    assert done == {int(n[6:12]) for n in names}          # every chunk file is a whole one
    for index in done:
        rows = pq.read_table(out / ROWS / f"chunk-{index:06d}.parquet")
        assert rows.column("set").to_pylist() == \
            [s for s in store.chunk_sets(index) for _ in study.variants]
    # what a kill mid-write leaves, and a truncated file: neither counts, both are redone
    first = min(done)
    missing = sorted(set(range(store.chunks)) - done)[:2]
    data = (out / ROWS / f"chunk-{first:06d}.parquet").read_bytes()
    (out / ROWS / f"chunk-{missing[0]:06d}.parquet").write_bytes(data[:len(data) // 2])
    (out / ROWS / f".chunk-{missing[-1]:06d}.parquet.x1y2z3.tmp").write_bytes(data)
    assert store.done() == done
    info = explore(study, out, client=client2)            # resume (same study, same --out)
    assert (info.resumed, info.computed) == (len(done), store.chunks - len(done))
    reference = tmp_path / "uninterrupted"
    explore(study, reference, client=client2)
    assert_tables_equal(read_rows(out), read_rows(reference))
    assert store.done() == set(range(store.chunks))
    shutil.rmtree(tmp_path / "uninterrupted")
