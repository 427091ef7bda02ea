"""``method = "optimise"`` on a tiny budget: the optimum re-evaluates to its reported
fraction and is the best set differential evolution evaluated (issue 14, §5)."""
from __future__ import annotations

import logging
import math
import tomllib

import numpy as np

from kneestab.core import Model
from kneestab.core import parameter_space as space
from kneestab.studies.explore import optimise as optimise_module
from kneestab.studies.explore import study_from_dict
from kneestab.studies.explore.optimise import optimise
from kneestab.studies.explore.screen import TIER_CODES
from tests.studies.explore import support

STUDY = """\
name = "tiny optimum"
variants = ["mcr_bi"]
method = "optimise"
seed = 2
samples = 32

[parameters]
box = false
fiso_e = [12000, 30000]
rho_e = [0.06, 0.20]
lopt_e = [0.07, 0.12]

[trajectory]
frequency = [1.2, 1.5]

[optimise]
variant = "mcr_bi"
tier = "A"
maxiter = 3
popsize = 4
"""


def test_the_optimum_is_the_best_evaluated_set_and_re_evaluates(monkeypatch):
    from dask.distributed import Client, LocalCluster
    study = study_from_dict(tomllib.loads(STUDY))
    monkeypatch.setattr(optimise_module, "_evaluate", support.recording_evaluate)
    monkeypatch.setattr(support, "EVALUATED", [])
    # in-process workers (threads), so that the rows they compute are seen here
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None, silence_logs=logging.ERROR,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, \
            Client(cluster) as client:
        best = optimise(study, client=client)
    seen = support.EVALUATED
    d = len(study.varied)
    assert d == 4 and len(seen) >= 4 * d * (1 + 3) and best.generations <= 3
    assert best.evaluations == len({tuple(r[n] for n in best.point) for r in seen})
    # the best of what was evaluated: the largest fraction among the rows inside tier A
    need = TIER_CODES["A"]
    inside = [r for r in seen if r["status"] == "ok" and r["tier"] >= need]
    assert inside and best.meets_tier
    assert best.fraction == max(r["fraction_stable_and_feasible"] for r in inside)
    assert best.history[-1] == -best.fraction
    assert best.point == {n: best.row[n] for n in best.point}
    # re-evaluated here, by hand: its fraction and its row's metrics
    model = Model("mcr", "bi").with_params(**space.parameters_for(best.point, "mcr", "bi"))
    t, X, V, FG = space.knee_bend_of(best.point, study.samples)
    res = model.evaluate(X, V, FG, t=t)
    ok = (res.verdict_code == 2) & res.feasible
    assert float(np.mean(ok)) == best.fraction
    assert best.row["whole_cycle"] == float(ok.all())
    assert best.row["fraction_stable"] == float(np.mean(res.verdict_code == 2))
    assert TIER_CODES[model.plausibility(X=X, point={"frequency": best.point["frequency"]})
                      .tier] == best.row["tier"]
    assert not math.isnan(best.fraction)
