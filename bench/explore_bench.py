"""`make bench`, the parameter-space study: sets per second per core of the frozen-time screen
(four variants at 200 samples, plausibility included) and the speed-up from 1 to 2 Dask
workers on one study, both measured in this run.

Run alone: ``python bench/explore_bench.py`` (prints the Markdown section)."""
from __future__ import annotations

import gc
import shutil
import sys
import tempfile
import time
from pathlib import Path

from kneestab.studies.explore import explore, read_rows, study_from_dict
from kneestab.studies.explore.sampling import unit_points
from kneestab.studies.explore.screen import plausibility_columns, screen

#: the benchmark's study: the whole tier-A box, four variants, 200 samples per cycle
STUDY = {"name": "bench", "sets": 8192, "chunk": 256, "samples": 200, "seed": 7}
#: sets screened in-process for the per-core rate (after a warm-up chunk)
IN_PROCESS_SETS = 512
#: the issue's goal: 10^5 sets x 4 variants in under 5 minutes on this 2-core machine, and a
#: speed-up >= 1.8x from 1 to 2 workers
GOAL_SETS, GOAL_SECONDS, GOAL_SPEEDUP = 10**5, 300.0, 1.8


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _warm(client) -> None:
    """Load the kernels in every worker (what a study's first task does), so that the timed
    run measures the screen, not the start-up."""
    def load():
        import kneestab
        for knee in ("hinge", "mcr"):
            for flexor in ("mono", "bi"):
                kneestab.Model(knee=knee, flexor=flexor).evaluate(*kneestab.knee_bend(8)[1:])
    client.run(load)


def _same(a, b) -> bool:
    """Tables equal, NaN equal to NaN (pyarrow's equals says NaN != NaN)."""
    return a.to_pandas().equals(b.to_pandas())


def run_explore() -> dict:
    """The per-core rate in this process; the same study on a warm 1-worker and 2-worker
    LocalCluster (start-up timed apart); the goal's 10^5 sets, start-up included."""
    import dask
    from dask.distributed import Client, LocalCluster
    study = study_from_dict(STUDY)
    unit = unit_points(study)
    columns = plausibility_columns(study.variants)
    screen(study, 0, unit[:32], columns)   # warm-up: kernels loaded
    gc.collect()
    t0 = time.perf_counter()
    screen(study, 0, unit[:IN_PROCESS_SETS], columns)
    per_core = IN_PROCESS_SETS / (time.perf_counter() - t0)
    log(f"explore: in-process screen {per_core:.0f} sets/s (4 variants, 200 samples)")
    out = {"per_core_sets_per_s": per_core, "sets": study.sets}
    tables = {}
    for workers in (1, 2):
        folder = Path(tempfile.mkdtemp(prefix="kneestab-bench-explore-"))
        t0 = time.perf_counter()
        with dask.config.set({"distributed.worker.profile.enabled": False}), \
                LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                             dashboard_address=None,
                             scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, \
                Client(cluster) as client:   # as explore's own cluster (run.connect)
            _warm(client)
            out[f"workers_{workers}_start_s"] = time.perf_counter() - t0
            try:
                info = explore(study, folder, client=client)
                out[f"workers_{workers}_s"] = info.seconds
                tables[workers] = read_rows(folder)
            finally:
                shutil.rmtree(folder, ignore_errors=True)
        log(f"explore: {study.sets} sets on {workers} warm worker(s) in {info.seconds:.1f} s "
            f"({study.sets / info.seconds:.0f} sets/s; start-up "
            f"{out[f'workers_{workers}_start_s']:.1f} s)")
    out["speedup"] = out["workers_1_s"] / out["workers_2_s"]
    out["same_rows"] = _same(tables[1], tables[2])
    goal = study_from_dict({**STUDY, "sets": GOAL_SETS, "chunk": 500})
    folder = Path(tempfile.mkdtemp(prefix="kneestab-bench-explore-"))
    t0 = time.perf_counter()
    try:
        explore(goal, folder, workers=2, dashboard=False)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    out["goal_s"] = time.perf_counter() - t0
    log(f"explore: {GOAL_SETS} sets x 4 variants on a new 2-worker cluster in "
        f"{out['goal_s']:.0f} s")
    return out


def section(r: dict) -> str:
    """The benchmark's Markdown section."""
    def met(ok):
        return "met" if ok else "**not met**"
    return "\n".join([
        "## Parameter-space study (`kneestab explore`)", "",
        f"The whole tier-A box, four variants, {STUDY['samples']} samples per cycle, "
        f"plausibility included, chunks of {STUDY['chunk']} sets. The 1- and 2-worker runs: "
        f"{r['sets']} sets on a LocalCluster started and warmed (kernels loaded) before the "
        "timing; the goal's run: a new cluster, start-up included, as `kneestab explore` "
        "runs.", "",
        "| measure | value | goal | |", "|---|---:|---:|---|",
        f"| sets/s in one process (per core) | {r['per_core_sets_per_s']:.0f} | | |",
        f"| cluster start and warm-up, 1 / 2 workers | {r['workers_1_start_s']:.1f} / "
        f"{r['workers_2_start_s']:.1f} s | | |",
        f"| study on 1 worker | {r['workers_1_s']:.1f} s ({r['sets'] / r['workers_1_s']:.0f} "
        "sets/s) | | |",
        f"| study on 2 workers | {r['workers_2_s']:.1f} s ({r['sets'] / r['workers_2_s']:.0f} "
        "sets/s) | | |",
        f"| speed-up 1 -> 2 workers | {r['speedup']:.2f}x | >= {GOAL_SPEEDUP}x | "
        f"{met(r['speedup'] >= GOAL_SPEEDUP)} |",
        f"| 10^5 sets x 4 variants, 2 workers, start-up included | {r['goal_s'] / 60:.1f} min "
        f"| < {GOAL_SECONDS / 60:.0f} min | {met(r['goal_s'] < GOAL_SECONDS)} |",
        f"| rows identical on 1 and 2 workers | {r['same_rows']} | True | "
        f"{met(r['same_rows'])} |", ""])


if __name__ == "__main__":
    print(section(run_explore()))
