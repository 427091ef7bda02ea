"""The effort comparison on one cycle: (a) the paper's minimal solution, (b) the frozen-time
optimum, (c) the Floquet optimum, each counted only if valid, converged and verified."""
from __future__ import annotations

import time

import numpy as np

from kneestab._progress import Steps, checked
from kneestab.errors import InfeasibleError
from kneestab.studies.optimal.floquet import floquet_optimum
from kneestab.studies.optimal.frozen import frozen_time_optimum
from kneestab.studies.optimal.problem import (
    CycleProblem,
    cycle_problem,
    frozen_result,
    spans,
    verify_solution,
)
from kneestab.studies.optimal.results import (
    DEFAULT_BOUND,
    DEFAULT_KNOTS,
    EffortComparison,
    OptimalActivations,
    comparison_row,
    effort,
)

#: measured cost in seconds of the steps of :func:`effort_comparison` (``kneestab compare``,
#: default knee bend, 600 samples, 2-core machine, one process, 2026-12-17), the progress
#: weights and the order in which ``compare``'s workers take the variants; the Floquet
#: optimum per variant (the others: their mean), 89 % of the comparison's work
COST = {"paper minimum": 0.1, "frozen-time optimum": 0.1, "Floquet optimum": 13.0}
FLOQUET_COST = {"hinge_mono": 8.6, "hinge_bi": 8.2, "mcr_mono": 18.3, "mcr_bi": 18.2}


def steps(variant: str | None = None) -> list[tuple[str, float]]:
    """The steps of :func:`effort_comparison` for ``variant`` (``"mcr_bi"``) and their
    measured cost (s)."""
    floquet = FLOQUET_COST.get(variant, COST["Floquet optimum"])
    return [*((n, c) for n, c in COST.items() if n != "Floquet optimum"),
            ("Floquet optimum", floquet)]


def _paper_minimum(cyc: CycleProblem) -> tuple[OptimalActivations | None, str | None]:
    r = cyc.res
    ok = r.feasible & r.stable
    if not ok.all():
        bad = ~ok
        return None, (f"not a valid time course: the minimal activations of Eq. 15-16 are "
                      f"infeasible or unstable at {int(bad.sum())} of {bad.size} samples "
                      f"({bad.mean():.1%}; t = {spans(cyc.t, bad)}), where Table 1 needs "
                      "Ee or Ef outside [0, 1] or no Ef meets Eq. 14")
    start = time.perf_counter()
    Ee, Ef = np.asarray(r.Ee, dtype=float), np.asarray(r.Ef, dtype=float)
    flo, err, dev = verify_solution(cyc, Ee, Ef)
    sol = OptimalActivations("paper_minimum", cyc.model, cyc.t, Ee, Ef, True, "closed_form", 0,
                             effort(cyc.t, Ee, Ef), frozen_result(cyc, Ee, Ef), floquet=flo,
                             verification_error=err, max_deviation=dev,
                             timings={"verify": time.perf_counter() - start})
    return sol, None


def effort_comparison(model, t, X, V, FG, *, bound: float = DEFAULT_BOUND,
                      knots: int = DEFAULT_KNOTS, progress=None, options=None
                      ) -> EffortComparison:
    """Effort J and stability of (a) the paper's minimal solution (``model.evaluate``'s
    Ee, Ef: a valid time course only if feasible and stable at every sample), (b) the
    frozen-time optimum (``frozen_time_optimum``; invalid where its region is empty) and
    (c) the Floquet optimum (``floquet_optimum`` with ``bound`` and ``knots``). ``options``
    are passed to both solvers. ``progress(done, total, message)`` hears of each of the three
    steps (weighted by their measured cost, :func:`steps`) and, as details, of the solvers'
    iterations. Nothing is reported as an effort unless it belongs to a valid, converged
    solution."""
    plan = Steps(checked(progress), steps(f"{model.knee}_{model.flexor}"))
    cyc = cycle_problem(model, t, X, V, FG)
    rows, sols = {}, {}
    plan.start("paper minimum", "effort of the minimal solution")
    paper, reason = _paper_minimum(cyc)
    rows["paper_minimum"], sols["paper_minimum"] = comparison_row(paper, reason), paper
    try:
        frozen = frozen_time_optimum(model, t, X, V, FG, options=options,
                                     progress=plan.start("frozen-time optimum",
                                                         "frozen-time optimum (IPOPT)",
                                                         advance=False))
        rows["frozen_time"], sols["frozen_time"] = comparison_row(frozen), frozen
    except InfeasibleError as exc:
        rows["frozen_time"], sols["frozen_time"] = comparison_row(None, str(exc)), None
    try:  # its default start compares the frozen-time optimum (if any) with constants
        flo = floquet_optimum(model, t, X, V, FG, bound=bound, knots=knots, options=options,
                              progress=plan.start("Floquet optimum", "Floquet optimum (IPOPT)",
                                                  advance=False))
        rows["floquet"], sols["floquet"] = comparison_row(flo), flo
    except InfeasibleError as exc:
        rows["floquet"], sols["floquet"] = comparison_row(None, str(exc)), None
    plan.finish("effort comparison done")
    return EffortComparison(rows, sols)
