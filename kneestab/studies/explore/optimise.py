"""The best parameter set of one variant inside a plausibility tier (``method = "optimise"``).

``scipy.optimize.differential_evolution`` (seeded with the study's seed, Sobol' initial
population) searches the study's box, in the unit cube of its varied coordinates, for the
largest fraction of the cycle that is stable with feasible activations. The tier is a
constraint: a set that misses it scores 1 + (entries missed)/10 above any set that meets it,
one that cannot be screened 2 (DE needs a number everywhere; a penalty that grows with the
distance from the tier leads it back). Each generation's population is evaluated on the Dask
cluster as ``explore`` runs (the population split into one task per worker).
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from kneestab._files import jsonable
from kneestab._progress import ProgressFn, checked, report
from kneestab._protocol import Reported
from kneestab.studies.explore.run import connect
from kneestab.studies.explore.screen import TIER_CODES, plausibility_columns, screen
from kneestab.studies.explore.study import Study


@dataclass(repr=False)
class Optimum(Reported):
    """The best set found: its point (coordinate -> SI), score, metrics, plausibility."""
    study: Study
    variant: str
    tier: str
    point: dict
    fraction: float
    meets_tier: bool
    row: dict
    evaluations: int
    generations: int
    message: str
    seconds: float
    history: list = field(default_factory=list)

    def summary(self) -> dict:
        """The optimum, its row and the convergence history (JSON-ready)."""
        return jsonable({"variant": self.variant, "tier": self.tier, "point": self.point,
                         "fraction_stable_and_feasible": self.fraction,
                         "meets_tier": self.meets_tier, "row": self.row,
                         "evaluations": self.evaluations, "generations": self.generations,
                         "message": self.message, "seconds": self.seconds,
                         "best_score_per_generation": self.history})

    def to_dict(self) -> dict:
        return {"summary": self.summary()}

    def statement(self) -> str:
        """One sentence: the best fraction inside the tier, or that none was found."""
        if not self.meets_tier:
            return (f"No {self.variant} set inside tier {self.tier} was found in "
                    f"{self.evaluations} evaluations ({self.message}).")
        whole = "over the whole cycle" if self.row.get("whole_cycle") == 1.0 else \
            f"over {self.fraction:.0%} of the cycle"
        return (f"The best {self.variant} set inside tier {self.tier} is stable and feasible "
                f"{whole} ({self.evaluations} evaluations, {self.generations} generations of "
                f"differential evolution; {self.message}).")

    def to_markdown(self) -> str:
        lines = ["| coordinate | value |", "|---|---:|"]
        lines += [f"| {n} | {v:.6g} |" for n, v in self.point.items()]
        return "\n".join(lines)

    def __repr__(self):
        return (f"<Optimum {self.variant} in tier {self.tier}: "
                f"{self.fraction:.0%} of the cycle>")


def score(row: dict, need: int) -> float:
    """What DE minimises for one screened row (module docstring)."""
    if row["status"] != "ok":
        return 2.0
    if row["tier"] < need:
        return 1.0 + 0.1 * (need - row["tier"])
    return -row["fraction_stable_and_feasible"]


def _evaluate(study: Study, plausibility: list[str], unit: np.ndarray) -> list[dict]:
    """Rows of the points ``unit`` (one variant)."""
    rows = screen(study, 0, np.atleast_2d(unit), plausibility)
    return [{n: (v[i].item() if hasattr(v[i], "item") else v[i]) for n, v in rows.items()}
            for i in range(len(rows["set"]))]


def optimise(study: Study, *, client=None, scheduler=None, workers=None,
             dashboard: bool = True, progress: ProgressFn | None = None) -> Optimum:
    """Run the study's ``[optimise]`` search on Dask (``explore``'s ``client``,
    ``scheduler``, ``workers``, ``dashboard``); ``kneestab.report.explore
    .write_optimum_report`` writes its report."""
    from scipy.optimize import differential_evolution
    progress = checked(progress)
    opt = study.optimise
    one = dataclasses.replace(study, variants=(opt.variant,))
    plausibility = plausibility_columns(one.variants)
    need = TIER_CODES[opt.tier]
    d = len(study.varied)
    seen: dict[bytes, dict] = {}
    history: list[float] = []
    start = time.perf_counter()
    # DE's Sobol' initial population: popsize * d rounded up to a power of 2
    population = 2 ** math.ceil(math.log2(opt.popsize * d))
    total = population * (opt.maxiter + 1)
    with connect(client, scheduler, workers, dashboard) as dask_client:
        n_workers = max(1, len(dask_client.scheduler_info().get("workers", {})))

        def evaluate_population(func, points):
            points = np.asarray(list(points))
            parts = np.array_split(points, min(n_workers * 2, len(points)))
            futures = [dask_client.submit(_evaluate, one, plausibility, part, pure=False)
                       for part in parts if len(part)]
            rows = [r for f in futures for r in f.result()]
            for u, row in zip(points, rows):
                seen[u.tobytes()] = row
            report(progress, min(len(seen), total), total,
                   f"optimise {opt.variant}: {len(seen)} sets evaluated")
            return [score(r, need) for r in rows]

        def callback(intermediate_result):
            history.append(float(intermediate_result.fun))

        result = differential_evolution(
            _Lookup(), [(0.0, 1.0)] * d, seed=study.seed, maxiter=opt.maxiter,
            popsize=opt.popsize, init="sobol", polish=False, updating="deferred",
            workers=evaluate_population, callback=callback, tol=0.0, atol=0.0)
    # the best set once more, with its Floquet spectral radius (DE's rows have none)
    best_row = _evaluate(dataclasses.replace(one, floquet=True), plausibility, result.x)[0]
    point = one.points(np.atleast_2d(result.x))[0]
    varied = {r.name: point[r.name] for r in study.varied}
    optimum = Optimum(study, opt.variant, opt.tier, varied,
                      float(best_row.get("fraction_stable_and_feasible", math.nan)),
                      best_row["status"] == "ok" and best_row["tier"] >= need,
                      best_row, len(seen), int(result.nit), str(result.message),
                      time.perf_counter() - start, history)
    return optimum


class _Lookup:
    """DE's objective, never called: with ``workers`` every evaluation goes through the map
    (``evaluate_population``), which computes the rows itself."""

    def __call__(self, u):   # pragma: no cover - DE maps, it does not call
        raise RuntimeError("differential_evolution evaluated outside its workers map")
