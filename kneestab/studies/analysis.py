"""The paper's method on one measured knee-bend trial: kinematics, stability, EMG agreement.

Read trial -> low-pass and differentiate (``kneestab.data.processing``) -> check FG against
m(Ẍ + g) -> minimal stabilising activations and eigenvalues along the whole trial (Eq. 1,
10-16) -> per-cycle results with mean ± SD -> predicted activations beside %MVC EMG
(``kneestab.data.emg``) -> a Markdown + JSON report with figures. Everything that looks wrong
(inconsistent force, a mass that differs from the parameter file, EMG without an MVC
recording) is a warning in the report, not silence.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from kneestab._protocol import Reported
from kneestab.core import Result
from kneestab.core.plausibility import Plausibility
from kneestab.data.emg import Agreement, compare_emg, emg_envelope, group_of, normalise_emg
from kneestab.data.processing import (
    CUTOFF_EMG,
    CUTOFF_FORCE,
    CUTOFF_MARKERS,
    Kinematics,
    detect_cycles,
    knee_bend_kinematics,
    mean_sd,
    sampling_rate,
)
from kneestab.errors import InputError

#: fewer feasible samples than this fraction make the EMG comparison a warning
LOW_FEASIBLE = 0.5


@dataclass(repr=False)
class Analysis(Reported):
    """The analysis of one measured knee-bend trial (``analyze``)."""
    trial: object
    model: object
    kinematics: Kinematics
    result: Result
    cycles: list[tuple[int, int]]
    per_cycle: dict[str, list[float]]
    emg_percent: dict[str, np.ndarray]      # %MVC on the trial's time base
    emg_normalisation: dict[str, str]       # muscle -> how it was normalised
    agreements: list[Agreement]
    warnings: list[str] = field(default_factory=list)
    #: the knee's plausibility over the trial (``Model.plausibility`` on its X): what the
    #: stability verdict holds for ("with this knee: tier C met")
    plausibility: Plausibility | None = None

    def summary(self) -> dict:
        """Trial, samples, cycles, the stability fractions and the knee's plausibility
        beside them, warnings."""
        s = self.result.summary()
        return {"trial": self.trial.name, "samples": s["samples"], "cycles": len(self.cycles),
                "fraction_stable_and_feasible": s["fraction_stable_and_feasible"],
                "with_this_knee": None if self.plausibility is None
                else self.plausibility.short(),
                "max_real_eigenvalue": s["max_real_eigenvalue"],
                "emg_channels": len(self.emg_percent), "warnings": len(self.warnings)}

    def to_dict(self) -> dict:
        """Everything the report holds (analysis.json), JSON-ready."""
        s = self.result.summary()
        cons = self.kinematics.consistency
        stats = mean_sd(self.per_cycle, skip_nan=True) if self.cycles else {}
        return {
            "inputs": {"trial": self.trial.name, "samples": int(self.result.X.size),
                       "duration_s": float(self.kinematics.t[-1] - self.kinematics.t[0]),
                       "rate_hz": self.kinematics.rate, "mass_kg": self.kinematics.mass,
                       "cutoff_markers_hz": self.kinematics.cutoff_markers,
                       "cutoff_force_hz": self.kinematics.cutoff_force,
                       "emg_channels": list(self.emg_percent),
                       "source": getattr(getattr(self.trial, "source", None), "path", None),
                       "read_as": dict(getattr(getattr(self.trial, "source", None), "details",
                                               None) or {})},
            "model": {"knee": self.model.knee, "flexor": self.model.flexor,
                      "parameters": dict(self.model.params)},
            "force_consistency": {k: getattr(cons, k) for k in
                                  ("rms", "relative", "correlation", "weight_ratio", "lag",
                                   "flagged", "message")},
            "stability": s,
            "plausibility": None if self.plausibility is None else self.plausibility.to_dict(),
            "cycles": {"count": len(self.cycles),
                       "spans_s": [(float(self.result.t[a]), float(self.result.t[b]))
                                   for a, b in self.cycles],
                       "per_cycle": self.per_cycle,
                       "mean_sd": {k: v._asdict() for k, v in stats.items()}},
            "emg": {"normalisation": self.emg_normalisation,
                    "agreement": [a.summary() for a in self.agreements]},
            "warnings": self.warnings,
        }


def _per_cycle(res: Result, cycles) -> dict[str, list[float]]:
    out = {"duration_s": [], "fraction_stable": [], "fraction_feasible": [],
           "fraction_stable_and_feasible": [], "max_real_eigenvalue_per_s": []}
    for a, b in cycles:
        sl = slice(a, b)
        re = res.max_real_eig[sl]
        out["duration_s"].append(float(res.t[b] - res.t[a]))
        out["fraction_stable"].append(float(res.stable[sl].mean()))
        out["fraction_feasible"].append(float(res.feasible[sl].mean()))
        out["fraction_stable_and_feasible"].append(float((res.stable & res.feasible)[sl].mean()))
        out["max_real_eigenvalue_per_s"].append(float(np.nanmax(re)) if np.isfinite(re).any()
                                                else float("nan"))
    return out


def analyze(trial, model, *, mvc: dict | None = None, groups: dict | None = None,
            cutoff_markers: float = CUTOFF_MARKERS, cutoff_force: float = CUTOFF_FORCE,
            cutoff_emg: float = CUTOFF_EMG) -> Analysis:
    """Analyse a ``KneeBendTrial`` with ``model``.

    ``mvc``: {muscle: MVC amplitude (V)} (``kneestab.data.emg.mvc_amplitude``, same envelope
    cut-off); channels without one are normalised to their own peak over the trial, with a
    warning (that is not %MVC). ``groups``: {muscle: "extensor" | "flexor"} for channels whose
    name does not say it (:func:`~kneestab.data.emg.group_of`); a channel of no group is left
    out, with a warning. The body mass is the trial's (the readers take it from ``mass=``,
    then the file, then the parameter file: README, Measured trials); a model whose ``m``
    differs from it is a warning.
    """
    warnings = []
    m_param = model.params["m"]
    if abs(m_param - trial.mass) > 1e-9 * trial.mass:
        if m_param != model.parameter_info["m"].default:
            source = getattr(trial, "source", None)
            where = source.details.get("mass") if source is not None else None
            warnings.append(f"the parameters' body mass {m_param:g} kg differs from the "
                            f"trial's {trial.mass:g} kg"
                            + (f" ({where})" if where else "") + "; the trial's is used")
        model = model.with_params(m=trial.mass)
    # FG is checked against the mass the model uses (Eq. 10)
    kin = knee_bend_kinematics(replace(trial, mass=model.params["m"]), cutoff_markers,
                               cutoff_force, g=model.params["g"])
    if kin.consistency.flagged:
        warnings.append(f"force consistency: {kin.consistency.message}")
    res = model.evaluate(kin.X, kin.V, kin.FG, t=kin.t)
    try:
        cycles = detect_cycles(kin.t, kin.X)
    except InputError as exc:
        cycles = []
        warnings.append(f"no knee-bend cycles found ({exc}); results cover the whole trial")
    if not cycles and not any("cycles" in w for w in warnings):
        warnings.append("no complete knee-bend cycle found; results cover the whole trial")
    emg_percent, how = {}, {}
    mvc = dict(mvc or {})
    groups = dict(groups or {})
    for what, given in (("MVC", mvc), ("a muscle group", groups)):
        unknown = [m for m in given if m not in trial.emg]
        if unknown:
            raise InputError(f"{what} given for muscle(s) {', '.join(unknown)} that the trial "
                             f"has no EMG of; the trial has {', '.join(trial.emg) or 'no EMG'}")
    bad = {m: g for m, g in groups.items() if g not in ("extensor", "flexor")}
    if bad:
        raise InputError(f"muscle groups must be 'extensor' or 'flexor', got {bad}")
    for muscle in trial.emg:
        groups.setdefault(muscle, group_of(muscle))
    emg = {m: raw for m, raw in trial.emg.items() if groups[m] is not None}
    nameless = [m for m in trial.emg if groups[m] is None]
    if nameless:  # one warning for all: a lab's 16 numbered channels are one fact
        first, say = nameless[0], "names say" if len(nameless) > 1 else "name says"
        warnings.append(f"EMG {', '.join(nameless)}: the {say} neither extensor nor flexor; "
                        f"left out (give the group: groups={{{first!r}: 'extensor'}}, "
                        f"--emg-group {first}=extensor)")
    if emg:
        rate = sampling_rate(trial.t)
        for muscle, raw in emg.items():
            env = emg_envelope(raw, rate, cutoff_emg)
            if muscle in mvc:
                emg_percent[muscle] = normalise_emg(env, mvc[muscle])
                how[muscle] = f"%MVC (MVC amplitude {mvc[muscle]:.4g} V)"
            else:
                emg_percent[muscle] = normalise_emg(env, float(env.max()))
                how[muscle] = "percent of its own peak in the trial (no MVC recording)"
                warnings.append(f"EMG {muscle}: no MVC recording given; normalised to its own "
                                "peak, so the RMS difference is not meaningful")
    agreements = compare_emg(res, emg_percent, groups) if emg_percent else []
    if agreements and res.feasible.mean() < LOW_FEASIBLE:
        warnings.append(f"the minimal activations are feasible over only "
                        f"{res.feasible.mean():.0%} of the trial; the EMG comparison uses "
                        "those samples only")
    return Analysis(trial, model, kin, res, cycles, _per_cycle(res, cycles), emg_percent, how,
                    agreements, warnings, model.plausibility(X=kin.X))
