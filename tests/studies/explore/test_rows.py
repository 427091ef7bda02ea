"""The store's rows: each one what the model says at its point, the same whatever runs them
(one worker or two, any chunk size, a worker lost mid-study) (issue 14, §5)."""
from __future__ import annotations

import dataclasses
import math
import os
import time

import numpy as np
import pytest

from kneestab.core import Model, biarticular_condition
from kneestab.core import parameter_space as space
from kneestab.errors import ParameterError
from kneestab.studies.explore import explore, read_rows
from kneestab.studies.explore.screen import METRICS, TIER_CODES
from kneestab.studies.explore.store import ROWS
from tests.studies.explore.support import DieOnce, assert_tables_equal, feet_leave_ground


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def test_every_row_re_evaluates_to_its_metrics(tiny, reference):
    table = read_rows(reference)
    rows = table.to_pylist()
    assert len(rows) == tiny.sets * len(tiny.variants)
    assert [(r["set"], r["variant"]) for r in rows] == \
        [(s, v) for s in range(tiny.sets) for v in tiny.variants]
    coordinates = [r.name for r in tiny.ranges]
    assert all(name in space.BOX for name in coordinates)   # parameters_for takes them all
    seen = {}
    for row in rows:
        point = {name: row[name] for name in coordinates}
        knee, flexor = row["variant"].split("_", 1)
        status = row["status"]
        seen[status] = seen.get(status, 0) + 1
        changes = space.parameters_for(point, knee, flexor)
        if status == "impossible_geometry":
            with pytest.raises(ParameterError):
                Model(knee, flexor).with_params(**changes)
            assert all(math.isnan(row[m]) for m in METRICS) and row["tier"] == 0
            continue
        model = Model(knee, flexor).with_params(**changes)
        if status == "feet_leave_ground":   # no bend: no metrics, no plausibility
            assert feet_leave_ground(point)
            assert all(math.isnan(row[m]) for m in METRICS) and row["tier"] == 0
            assert all(math.isnan(v) for n, v in row.items() if n.startswith("plaus_"))
            continue
        assert status == "ok", row
        assert not feet_leave_ground(point)
        t, X, V, FG = space.knee_bend_of(point, tiny.samples)
        trajectory = {n: point[n] for n in ("top_flexion", "peak_to_peak", "frequency")}
        plaus = model.plausibility(X=X, point=trajectory)
        assert row["tier"] == TIER_CODES[plaus.tier]
        for name, value in plaus.values().items():
            assert _same(row[f"plaus_{name}"], value), name
        res = model.evaluate(X, V, FG, t=t)
        stable = res.verdict_code == 2
        ok = stable & res.feasible
        expected = {"fraction_stable_and_feasible": np.mean(ok),
                    "fraction_stable": np.mean(stable),
                    "fraction_marginal": np.mean(res.verdict_code == 1),
                    "fraction_feasible": np.mean(res.feasible),
                    "whole_cycle": 1.0 if ok.all() else 0.0,
                    "max_real_eigenvalue": np.nanmax(res.max_real_eig),
                    "max_Ee": np.nanmax(res.Ee), "max_Ef": np.nanmax(res.Ef),
                    "fraction_bi_condition": np.mean(biarticular_condition(res))
                    if flexor == "bi" else math.nan,
                    "floquet_radius": math.nan}   # [metrics] floquet is off
        # [metrics] zero_margin: the paper's k = 0, marginal instants counted as stable
        paper = model.with_params(stiffness_margin=0.0).evaluate(X, V, FG, t=t)
        ok0 = (paper.verdict_code >= 1) & paper.feasible
        expected.update(fraction_stable_and_feasible_k0=np.mean(ok0),
                        whole_cycle_k0=1.0 if ok0.all() else 0.0)
        assert set(expected) == set(METRICS)     # a new metric needs its check here
        for name, value in expected.items():
            assert _same(row[name], float(value)), (name, row[name], value)
    # not vacuous: the tiny study has rows of each kind, and a whole-cycle success
    assert {"ok", "impossible_geometry", "feet_leave_ground"} <= set(seen), seen
    assert (table.column("whole_cycle").to_numpy() == 1.0).any()


def test_two_workers_and_any_chunk_size_give_the_same_rows(tiny, reference, client2,
                                                           tmp_path):
    expected = read_rows(reference)
    assert len(client2.scheduler_info()["workers"]) == 2
    for chunk in (5, 3, 24, 1):
        study = dataclasses.replace(tiny, chunk=chunk)
        info = explore(study, tmp_path / f"chunk{chunk}", client=client2)
        assert info.computed == -(-tiny.sets // chunk) and info.workers == 2
        assert_tables_equal(read_rows(tmp_path / f"chunk{chunk}"), expected)


def _gone(pid: int, timeout: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("cluster", ["one worker (explore's own)", "two workers"])
def test_a_lost_worker_costs_only_its_chunk(cluster, tiny, reference, client2, tmp_path):
    marks = tmp_path / "marks"
    marks.mkdir()
    task = DieOnce(marks, first=10)                       # chunk 2: sets 10-14
    out = tmp_path / "out"
    if cluster == "two workers":
        info = explore(tiny, out, client=client2, _task=task)
        client2.wait_for_workers(2, timeout=120)         # the nanny restarts the lost one
    else:
        # inside another client's `with`, as in a notebook: explore's own client must
        # still wait on its own loop (a result lost with the worker is awaited again)
        with client2.as_current():
            info = explore(tiny, out, workers=1, dashboard=False, _task=task)
    dead = int(task.died.read_text())
    assert _gone(dead)                                   # the worker really died
    pids = [c.name.split("-")[2] for c in task.calls(10)]
    assert str(dead) in pids and len(set(pids)) >= 2     # it ran again, in another process
    assert info.computed == 5
    files = sorted(p.name for p in (out / ROWS).iterdir())
    assert files == [f"chunk-{i:06d}.parquet" for i in range(5)]    # each chunk once
    table = read_rows(out)
    keys = list(zip(table.column("set").to_pylist(), table.column("variant").to_pylist()))
    assert len(set(keys)) == len(keys) == tiny.sets * len(tiny.variants)
    assert_tables_equal(table, read_rows(reference))
