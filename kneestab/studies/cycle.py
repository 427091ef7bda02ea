"""Is the cycle really stable? One variant's answer beyond the frozen-time eigenvalues.

For a periodic trajectory and one model: the activation region per instant, an activation
time course that reproduces the trajectory, the Floquet multipliers of the simulated cycle
beside the frozen-time verdict, and the recovery from a set of perturbations. ``compare``
runs this for every variant and reports it.

The course is the paper's minimal solution (Eq. 15-16), clipped into the interval of flexor
activations that reproduce FG with both activations in [0, 1] (Eq. 1); where the minimal
solution does not exist (Table 1 case 3: no flexor activation stabilises), the least-effort
reproducing one. So it is the minimal solution wherever that is a valid activation, and
otherwise the nearest valid activation to it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneestab._progress import ProgressFn, Steps
from kneestab._protocol import Reported
from kneestab.core import activation_region, extensor_for_flexor
from kneestab.dynamics import (
    CycleFloquet,
    Perturbation,
    Response,
    cycle_floquet,
    perturbation_response,
)
from kneestab.errors import InputError, KneestabError

#: small perturbations (the linear regime of the default knee bend; see README: a few mm
#: already leave the basin of attraction of the Floquet-stable cycles)
DEFAULT_PERTURBATIONS = (Perturbation("X", 0.0005, phase=0.25),
                         Perturbation("V", 0.005, phase=0.5),
                         Perturbation("impulse", 0.5, phase=0.0, width=0.01))

#: measured cost in seconds of the steps of :func:`study` per knee (``kneestab compare``,
#: default knee bend, 600 samples, 2-core machine; the optimum's: ``optimal.effort_steps``),
#: the progress weights
COST = {"hinge": {"region": 0.1, "floquet": 0.3, "perturbations": 8.5,
                  "optimum perturbations": 0.8},
        "mcr": {"region": 0.1, "floquet": 0.9, "perturbations": 15.0,
                "optimum perturbations": 5.6}}


def steps(optimum: bool = True, variant: str = "mcr_bi") -> list[tuple[str, float]]:
    """The steps of :func:`study` of ``variant`` (``"hinge_mono"``) and their measured cost
    (s), in the order run."""
    from kneestab.studies.optimal import effort_steps
    cost = COST.get(variant.split("_")[0], COST["mcr"])
    out = [(n, cost[n]) for n in ("region", "floquet", "perturbations")]
    if optimum:
        out += [("optimum", sum(c for _, c in effort_steps(variant))),
                ("optimum perturbations", cost["optimum perturbations"])]
    return out


@dataclass(frozen=True)
class Course:
    """An activation time course and where it is the minimal solution itself."""
    Ee: np.ndarray
    Ef: np.ndarray
    minimal: np.ndarray     # samples where the course is the minimal solution itself


def reproducing_course(res) -> Course:
    """The minimal solution made a valid activation course (module docstring); raises
    ``InputError`` where no activations in [0, 1] reproduce FG."""
    eq1 = extensor_for_flexor(res)
    low, high = eq1.interval()
    bad = ~(eq1.forces & (low <= high))
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"no activations in [0, 1] reproduce FG = {res.FG[i]:.4g} N at sample "
                         f"{i} (X = {res.X[i]:.4g} m) in {bad.mean():.0%} of the cycle")
    wanted = np.where(np.isfinite(res.Ef), res.Ef, low)
    Ef = np.clip(wanted, low, high)
    Ee = np.clip(eq1.extensor(Ef), 0.0, 1.0)  # clip: rounding at the interval's ends
    return Course(Ee, Ef, res.feasible & (Ef == res.Ef))


@dataclass(repr=False)
class CycleStudy(Reported):
    """The dynamic verdicts of one variant on one periodic trajectory."""
    region_fraction: float                    # instants with a stabilising activation
    frozen_stable_fraction: float             # of the course used, by Eq. 13
    course: Course | None = None
    floquet: CycleFloquet | None = None
    responses: list[Response] = field(default_factory=list)
    efforts: object = None                       # optimal.EffortComparison
    optimal_responses: list[Response] = field(default_factory=list)  # Floquet optimum's
    errors: dict = field(default_factory=dict)   # step -> why it has no answer

    @property
    def floquet_optimum(self):
        """The Floquet-optimal activations if that optimisation converged, else None."""
        if self.efforts is None or not self.efforts.rows["floquet"]["valid"]:
            return None
        return self.efforts.solutions["floquet"]

    @property
    def verdicts_disagree(self) -> bool | None:
        """Frozen time says stable over the whole cycle XOR Floquet says stable."""
        if self.floquet is None:
            return None
        return (self.frozen_stable_fraction == 1.0) != self.floquet.stable

    def summary(self) -> dict:
        out = {"region_fraction": self.region_fraction,
               "course_minimal_fraction": (None if self.course is None
                                           else float(self.course.minimal.mean())),
               "frozen_time_stable_fraction": self.frozen_stable_fraction,
               "errors": self.errors}
        if self.floquet is not None:
            mu = self.floquet.multipliers
            out["floquet"] = {"multipliers": [[float(z.real), float(z.imag)] for z in mu],
                              "spectral_radius": self.floquet.spectral_radius,
                              "stable": self.floquet.stable,
                              "closure_m_mps": self.floquet.closure.tolist()}
            out["verdicts_disagree"] = self.verdicts_disagree
        out["perturbations"] = [r.summary() for r in self.responses]
        if self.efforts is not None:
            out["effort_comparison"] = self.efforts.to_dict()
            out["optimal_perturbations"] = [r.summary() for r in self.optimal_responses]
        return out


def study(model, res, perturbations=DEFAULT_PERTURBATIONS, *, cycles: int = 6,
          optimum: bool = True, progress: ProgressFn | None = None) -> CycleStudy:
    """Region, course, Floquet multipliers and perturbation responses of ``res`` (a
    ``Result`` of ``model.evaluate`` on one periodic cycle with ``t``); with ``optimum`` also
    the effort comparison of the minimal solution, the frozen-time and the Floquet optimum
    (``kneestab.studies.optimal``) and the perturbation responses of the Floquet optimum.
    ``progress(done, total, message)`` hears of each step (:func:`steps`, weighted by its
    measured cost; ``total`` their sum in tenths of a second)."""
    if res.t is None:
        raise InputError("the cycle study needs the trajectory's time t")
    plan = Steps(progress, steps(optimum, f"{model.knee}_{model.flexor}"))
    plan.start("region", "activation region")
    region = activation_region(res)
    out = CycleStudy(float(region.exists.mean()), float("nan"))
    try:
        course = reproducing_course(res)
    except InputError as exc:
        out.errors["course"] = str(exc)
        plan.finish("cycle study done (no valid activation course)")
        return out
    out.course = course
    frozen = model.evaluate(res.X, res.V, res.FG, Ee=course.Ee, Ef=course.Ef, t=res.t)
    out.frozen_stable_fraction = float(frozen.stable.mean())
    x0 = (res.X[0], res.V[0])
    plan.start("floquet", "Floquet multipliers of the minimal course")
    try:
        out.floquet = cycle_floquet(model, res.t, course.Ee, course.Ef, x0)
    except KneestabError as exc:
        out.errors["floquet"] = str(exc)
    # perturb the periodic orbit itself where there is one (it starts a hair off x0)
    start = out.floquet.start if out.floquet is not None else x0
    plan.start("perturbations", f"{len(perturbations)} perturbations of the minimal course")
    out.responses = _responses(model, res.t, course.Ee, course.Ef, start, perturbations,
                               cycles, out.errors, "")
    if optimum:
        from kneestab.studies.optimal import effort_comparison
        try:
            out.efforts = effort_comparison(model, res.t, res.X, res.V, res.FG,
                                            progress=plan.within("optimum"))
        except KneestabError as exc:
            out.errors["optimum"] = str(exc)
        best = out.floquet_optimum
        if best is not None:
            plan.start("optimum perturbations",
                       f"{len(perturbations)} perturbations of the Floquet optimum")
            out.optimal_responses = _responses(model, res.t, best.Ee, best.Ef,
                                               best.floquet.start, perturbations, cycles,
                                               out.errors, "optimum ")
    plan.finish("cycle study done")
    return out


def _responses(model, t, Ee, Ef, x0, perturbations, cycles, errors, label) -> list[Response]:
    out = []
    for p in perturbations:
        try:
            out.append(perturbation_response(model, t, Ee, Ef, x0, p, cycles=cycles))
        except KneestabError as exc:
            errors[f"{label}perturbation {p}"] = str(exc)
    return out
