"""The results of a leg-press fit: ``LegPressFit`` (estimates, intervals, identifiability,
notes) and ``TrialFit`` (one trial's measured and simulated courses, fit quality)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from kneestab._protocol import Reported
from kneestab.legpress.identifiability import CONFIDENCE
from kneestab.legpress.model import parameter_info


@dataclass(frozen=True, repr=False)
class TrialFit(Reported):
    """One trial's measured and simulated courses at the estimates, and the fit quality."""
    name: str
    kind: str
    t: np.ndarray
    F: np.ndarray
    X: np.ndarray
    F_sim: np.ndarray
    X_sim: np.ndarray
    load_mass: float
    inclination: float
    initial_activation: float       # A0 of the model at the estimates (0: isometric)
    X0: float                       # start (concentric: estimated with the fit) or held X (m)
    rms_F: float                    # N
    rms_X: float                    # m (0 for isometric trials: X is not fitted)
    r2_F: float
    r2_X: float                     # NaN for isometric trials
    nrmse_F: float                  # rms / range of the measured force
    nrmse_X: float                  # rms / range of the measured X (NaN: isometric)

    def summary(self) -> dict:
        """Trial name and kind, the RMS and R^2 of force and position."""
        return {"name": self.name, "kind": self.kind, "rms_F": self.rms_F, "r2_F": self.r2_F,
                "rms_X": self.rms_X, "r2_X": self.r2_X}

    @property
    def F_residual(self) -> np.ndarray:
        """Simulated minus measured force (N)."""
        return self.F_sim - self.F

    @property
    def X_residual(self) -> np.ndarray:
        """Simulated minus measured leg extension (m); zero for isometric trials."""
        return self.X_sim - self.X if self.kind == "concentric" else np.zeros_like(self.X)


@dataclass(frozen=True, repr=False)
class LegPressFit(Reported):
    """Estimates of ``fiso_e, vmax_e, pmax_e, activation_rate`` from leg-press trials.

    ``params`` the estimates, ``stderr`` their standard errors and ``ci`` the approximate
    ``confidence`` intervals (linearised: covariance s^2 (J^T J)^-1 of the weighted
    residuals, s^2 their variance, Student t quantile); ``correlation`` of the estimates;
    ``condition_number``, ``variance_inflation`` and ``weakest_direction`` of the Jacobian
    with respect to relative parameter changes (columns scaled to unit length; large =
    nearly collinear; independent of the noise). ``identifiable[name]`` is False when that
    parameter's variance inflation exceeds ``COLLINEAR_VIF`` (the trials cannot separate it
    from the others), its interval is wider than ``WIDE_INTERVAL`` of the estimate, or the
    trials carry no information on it; ``notes`` says why. ``held``: the parameters the
    trials carry no information on at all (vmax_e, pmax_e without a concentric trial), kept
    at their ``start`` values, not estimated. ``converged`` False (with ``message``) means
    the numbers are not a solution.
    """
    params: Mapping[str, float]
    stderr: Mapping[str, float]
    ci: Mapping[str, tuple[float, float]]
    covariance: np.ndarray
    correlation: np.ndarray
    condition_number: float
    identifiable: Mapping[str, bool]
    collinear_pairs: tuple          # (name, name, correlation) beyond COLLINEAR_CORRELATION
    weakest_direction: Mapping[str, float]  # relative changes that alter the fit least
    variance_inflation: Mapping[str, float]  # VIF per parameter (1: independent of the others)
    notes: tuple
    converged: bool
    message: str
    status: int
    evaluations: int
    jacobian_evaluations: int
    cost: float                     # 1/2 sum of squared weighted residuals
    residual_sd: float              # s: sd of the weighted residuals (about 1 if noise right)
    noise: tuple[float, float]      # (sd_F N, sd_X m) used as weights
    noise_estimated: bool
    start: Mapping[str, float]
    fixed: Mapping[str, float]
    trials: tuple[TrialFit, ...]
    n_residuals: int
    seconds: float
    confidence: float = CONFIDENCE
    held: tuple = ()

    @property
    def names(self) -> list[str]:
        return list(self.params)

    @property
    def not_identifiable(self) -> list[str]:
        return [n for n, ok in self.identifiable.items() if not ok]

    def relative_ci_halfwidth(self) -> dict[str, float]:
        return {n: (hi - lo) / 2 / abs(self.params[n]) for n, (lo, hi) in self.ci.items()}

    def summary(self) -> dict:
        """Converged, the estimates with their standard errors, the parameters that are not
        identifiable and those held at their start values."""
        return {"converged": self.converged, "trials": len(self.trials),
                "estimates": dict(self.params), "stderr": dict(self.stderr),
                "not_identifiable": self.not_identifiable, "held": list(self.held)}

    def table(self) -> str:
        """The fit as a fixed-width text table (estimates, intervals, VIF, trial quality)."""
        units = {n: parameter_info()[n]["unit"] for n in self.params}
        head = "converged" if self.converged else "NOT CONVERGED"
        lines = [f"leg-press fit of {len(self.trials)} trial(s), {self.n_residuals} residuals: "
                 f"{head} ({self.message}); {self.evaluations} evaluations, "
                 f"{self.seconds:.1f} s",
                 f"  weights: sd_F = {self.noise[0]:.3g} N, sd_X = "
                 f"{'n/a' if math.isnan(self.noise[1]) else f'{self.noise[1]:.3g} m'} "
                 f"({'estimated from the data' if self.noise_estimated else 'given'}); "
                 f"weighted residual sd {self.residual_sd:.3g}",
                 f"  {'parameter':16s} {'estimate':>12s} {'std err':>10s} {'VIF':>8s}  "
                 f"{int(round(self.confidence * 100))} % interval"]
        for n, v in self.params.items():
            lo, hi = self.ci[n]
            flag = ("   HELD at its start value, not estimated" if n in self.held else
                    "" if self.identifiable[n] else "   NOT IDENTIFIABLE")
            lines.append(f"  {n:16s} {v:12.5g} {self.stderr[n]:10.3g} "
                         f"{self.variance_inflation[n]:8.3g}  [{lo:.5g}, {hi:.5g}] "
                         f"{units[n]}{flag}")
        lines.append(f"  condition number (relative sensitivities) {self.condition_number:.3g}; "
                     "weakest combination of relative changes: " + ", ".join(
                         f"{w:+.2f} {n}" for n, w in self.weakest_direction.items()))
        for tr in self.trials:
            xq = "" if tr.kind == "isometric" else \
                f", X rms {tr.rms_X * 1000:.3g} mm (R2 {tr.r2_X:.4f})"
            lines.append(f"  {tr.name:24s} {tr.kind:10s} F rms {tr.rms_F:.3g} N "
                         f"(R2 {tr.r2_F:.4f}){xq}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def to_markdown(self) -> str:
        """``table()`` as a Markdown code block."""
        return "```\n" + self.table() + "\n```"

    def to_dict(self) -> dict:
        """JSON-ready: everything but the arrays of the courses."""
        return {
            "params": dict(self.params), "stderr": dict(self.stderr),
            "ci": {n: list(v) for n, v in self.ci.items()}, "confidence": self.confidence,
            "correlation": self.correlation.tolist(), "covariance": self.covariance.tolist(),
            "condition_number": self.condition_number, "identifiable": dict(self.identifiable),
            "collinear_pairs": [list(p) for p in self.collinear_pairs],
            "weakest_direction": dict(self.weakest_direction),
            "variance_inflation": dict(self.variance_inflation), "notes": list(self.notes),
            "held": list(self.held),
            "converged": self.converged, "message": self.message, "status": self.status,
            "evaluations": self.evaluations, "cost": self.cost,
            "residual_sd": self.residual_sd, "noise": list(self.noise),
            "noise_estimated": self.noise_estimated, "start": dict(self.start),
            "fixed": dict(self.fixed), "seconds": self.seconds,
            "trials": [{"name": t.name, "kind": t.kind, "load_mass": t.load_mass,
                        "inclination": t.inclination, "initial_activation": t.initial_activation,
                        "rms_F": t.rms_F, "rms_X": t.rms_X, "r2_F": t.r2_F, "r2_X": t.r2_X,
                        "nrmse_F": t.nrmse_F, "nrmse_X": t.nrmse_X, "X0": t.X0,
                        "samples": int(t.t.size)}
                       for t in self.trials],
        }
