"""Results of the optimal co-activation problems: ``OptimalActivations`` (one course with its
checks) and ``EffortComparison`` ((a) the paper's minimal solution, (b) the frozen-time and
(c) the Floquet optimum side by side), and the effort J = integral of Ee^2 + Ef^2 over a
cycle."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kneestab._protocol import Reported
from kneestab.core import cycle_duration
from kneestab.errors import OptimisationError

#: default bound on the moduli of the Floquet multipliers
DEFAULT_BOUND = 0.9
#: default number of knots of the flexor activation in the Floquet problem
DEFAULT_KNOTS = 20
#: the independent check (``cycle_floquet``) may exceed the bound by this relative amount:
#: the integrator's error in Phi, about 1e-4 at the tolerances used
VERIFY_TOLERANCE = 1e-3


def effort(t, Ee, Ef) -> float:
    """J = integral of (Ee^2 + Ef^2) dt over one cycle sampled at equally spaced ``t``
    without its end point: dt * sum(Ee^2 + Ef^2) (s)."""
    t = np.asarray(t, dtype=float)
    Ee, Ef = np.asarray(Ee, dtype=float), np.asarray(Ef, dtype=float)
    return float(cycle_duration(t) / t.size * np.sum(Ee * Ee + Ef * Ef))


@dataclass(frozen=True, eq=False, repr=False)
class OptimalActivations(Reported):
    """Activation time courses from one of the problems, with their checks.

    Attributes
    ----------
    method : str
        ``"frozen_time"`` (IPOPT), ``"frozen_time_closed_form"`` or ``"floquet"``.
    t, Ee, Ef : ndarray
        Sample times and the activations at them (Ee from Eq. 1).
    converged : bool
        The solver reported success (always True for the closed form).
    status : str
        IPOPT's return status (``"closed_form"`` for the closed form).
    objective : float
        The objective of the last iterate (also when not converged).
    bound : float or None
        Floquet problem: the bound on |mu|.
    knot_times, knot_values : ndarray or None
        Floquet problem: Ef at the knots.
    nlp_multipliers : ndarray or None
        Floquet problem: the multipliers of the Phi inside the NLP at the solution.
    floquet : CycleFloquet or None
        The multipliers of the solution by ``cycle_floquet`` (None if not computed).
    verification_error : str or None
        Why ``floquet`` / ``max_deviation`` could not be computed.
    max_deviation : float or None
        max |X_simulated - X| (m) over one simulated cycle with these activations.
    frozen : Result
        ``model.evaluate`` with these activations prescribed (frozen-time a1, a2, stable).
    timings : dict
        Wall-clock seconds of ``build``, ``solve`` and ``verify``.
    restarts : int
        Floquet problem: how often IPOPT was restarted from its last iterate after declaring
        the problem locally infeasible (see ``floquet_optimum``).
    history : tuple of (int, float, float)
        (iteration, objective, infeasibility) of every IPOPT iteration, recorded when the
        solve was given ``progress``.
    """
    method: str
    model: Any
    t: np.ndarray
    Ee: np.ndarray
    Ef: np.ndarray
    converged: bool
    status: str
    iterations: int
    objective: float
    frozen: Any
    bound: float | None = None
    knot_times: np.ndarray | None = None
    knot_values: np.ndarray | None = None
    nlp_multipliers: np.ndarray | None = None
    floquet: Any = None
    verification_error: str | None = None
    max_deviation: float | None = None
    timings: dict = field(default_factory=dict)
    restarts: int = 0
    history: tuple = ()

    @property
    def effort(self) -> float:
        """J = dt sum(Ee^2 + Ef^2) (s) of a converged solution; NaN if not converged."""
        return effort(self.t, self.Ee, self.Ef) if self.converged else float("nan")

    @property
    def frozen_stable_fraction(self) -> float:
        """Fraction of the samples with a1 < 0 and a2 < 0 (Eq. 13) for these activations."""
        return float(self.frozen.stable.mean())

    @property
    def a1_negative(self) -> bool:
        return bool((self.frozen.a1 < 0).all())

    @property
    def margin_met_fraction(self) -> float:
        """Fraction of the samples with -m a2 >= k (Eq. 14 with the stiffness margin), up to
        1e-6 (|S| + |B| + k): the scale of the constraint row in the NLP."""
        m, k = self.model.params["m"], self.model.params["stiffness_margin"]
        res = self.frozen
        slack = 1e-6 * (np.abs(res.S) + np.abs(res.B) + k)
        return float((-m * res.a2 >= k - slack).mean())

    @property
    def spectral_radius(self) -> float | None:
        """max |mu| by ``cycle_floquet`` (None if not verified)."""
        return None if self.floquet is None else self.floquet.spectral_radius

    @property
    def verdict(self) -> str:
        """One sentence: what this solution shows, or why it shows nothing."""
        if not self.converged:
            return (f"NOT CONVERGED ({self.status} after {self.iterations} iterations): the "
                    "last iterate is no solution and no verdict")
        J = f"J = {self.effort:.4g} s"
        if self.method.startswith("frozen_time"):
            stable, margin = self.frozen_stable_fraction, self.margin_met_fraction
            if stable == 1.0 and margin == 1.0:
                text = f"frozen-time optimum, {J}: Eq. 14 with the margin and a1 < 0 hold at " \
                    "every sample"
            else:
                text = (f"frozen-time optimum, {J}, but CHECK FAILED: a1 < 0 and a2 < 0 at "
                        f"{stable:.1%} of the samples, the Eq. 14 margin met at {margin:.1%}")
        elif self.method == "paper_minimum":
            text = (f"paper's minimal solution (Eq. 15-16), {J}, frozen-time stable at "
                    f"{self.frozen_stable_fraction:.1%} of the samples")
        else:
            text = f"Floquet optimum for |mu| <= {self.bound:g}, {J}"
        if self.floquet is None:
            return text + f"; Floquet check not available ({self.verification_error})"
        rho = self.floquet.spectral_radius
        text += f"; cycle_floquet: max |mu| = {rho:.4g}"
        if self.bound is not None and rho > self.bound * (1 + VERIFY_TOLERANCE):
            text += f" EXCEEDS the bound {self.bound:g}: not verified"
        elif rho < 1:
            text += " (cycle stable)"
        else:
            text += " (cycle UNSTABLE)"
        return text

    def require_converged(self) -> OptimalActivations:
        """Return self if converged, else raise ``OptimisationError``."""
        if not self.converged:
            raise OptimisationError(f"{self.method}: IPOPT stopped with {self.status} after "
                                    f"{self.iterations} iterations; no solution")
        return self

    raise_if_failed = require_converged

    def summary(self) -> dict:
        """Plain dict (JSON-friendly) of the figures of merit."""
        mu = None if self.floquet is None else [abs(complex(x)) for x in
                                                self.floquet.multipliers]
        return {
            "method": self.method,
            "converged": self.converged,
            "status": self.status,
            "iterations": self.iterations,
            "restarts": self.restarts,
            "effort": None if not self.converged else self.effort,
            "bound": self.bound,
            "frozen_stable_fraction": self.frozen_stable_fraction,
            "margin_met_fraction": self.margin_met_fraction,
            "a1_negative": self.a1_negative,
            "multiplier_moduli": mu,
            "spectral_radius": self.spectral_radius,
            "nlp_multiplier_moduli": (None if self.nlp_multipliers is None
                                      else [float(x) for x in np.abs(self.nlp_multipliers)]),
            "max_deviation_X": self.max_deviation,
            "Ee_range": (float(self.Ee.min()), float(self.Ee.max())),
            "Ef_range": (float(self.Ef.min()), float(self.Ef.max())),
            "timings": dict(self.timings),
            "verdict": self.verdict,
        }

    def __repr__(self):
        return f"<OptimalActivations {self.method} of {self.model!r}: {self.verdict}>"


@dataclass(frozen=True, eq=False, repr=False)
class EffortComparison(Reported):
    """Effort and stability of (a) the paper's minimal solution, (b) the frozen-time optimum,
    (c) the Floquet optimum on one cycle.

    ``rows[name]`` is a dict with ``valid`` (a solution exists and, for optima, converged),
    ``reason`` (why not), ``effort`` (J in s of a converged solution, else None; it counts
    only where ``valid``), ``frozen_stable_fraction``,
    ``multiplier_moduli`` and ``spectral_radius`` (``cycle_floquet``), ``converged``,
    ``status``. ``solutions[name]`` holds the ``OptimalActivations`` (None if none).
    """
    rows: dict
    solutions: dict

    NAMES = ("paper_minimum", "frozen_time", "floquet")
    LABELS = {"paper_minimum": "(a) paper's minimal solution (Eq. 15-16)",
              "frozen_time": "(b) frozen-time optimum (Eq. 1, Eq. 14)",
              "floquet": "(c) Floquet optimum"}

    def summary(self) -> dict:
        """Per solution (paper_minimum, frozen_time, floquet): valid, effort J, why not."""
        return {name: {"valid": row["valid"], "effort": row["effort"], "reason": row["reason"]}
                for name, row in self.rows.items()}

    def to_dict(self) -> dict:
        """Every row (``rows``), JSON-ready."""
        return {name: dict(row) for name, row in self.rows.items()}

    def to_markdown(self) -> str:
        head = ("| solution | valid | J (s) | frozen-time stable | max abs(mu) | converged | "
                "note |\n|---|---|---|---|---|---|---|")
        lines = [head]
        for name in self.NAMES:
            row = self.rows[name]
            J = "-" if row["effort"] is None else f"{row['effort']:.4g}"
            fs = ("-" if row["frozen_stable_fraction"] is None
                  else f"{row['frozen_stable_fraction']:.1%}")
            rho = "-" if row["spectral_radius"] is None else f"{row['spectral_radius']:.3g}"
            note = (row["reason"] or "").replace("|", "/")
            lines.append(f"| {self.LABELS[name]} | {'yes' if row['valid'] else 'no'} | {J} | "
                         f"{fs} | {rho} | {row['converged']} | {note} |")
        return "\n".join(lines)

    def __repr__(self):
        return "<EffortComparison\n" + self.to_markdown() + "\n>"


def comparison_row(sol: OptimalActivations | None, reason: str | None = None) -> dict:
    """One row of an ``EffortComparison``: a solution's figures, or why it has none."""
    if sol is None:
        return {"valid": False, "reason": reason, "effort": None, "frozen_stable_fraction": None,
                "multiplier_moduli": None, "spectral_radius": None, "converged": None,
                "status": None}
    s = sol.summary()
    exceeds = (sol.floquet is not None and sol.bound is not None
               and sol.floquet.spectral_radius > sol.bound * (1 + VERIFY_TOLERANCE))
    valid = sol.converged and sol.floquet is not None and not exceeds
    if not sol.converged:
        reason = sol.verdict
    elif sol.floquet is None:
        reason = f"no Floquet check: {sol.verification_error}"
    elif exceeds:
        reason = (f"the independent check (cycle_floquet) gives max |mu| = "
                  f"{sol.floquet.spectral_radius:.4g} > the bound {sol.bound:g}: not verified")
    return {"valid": valid, "reason": reason, "effort": s["effort"],
            "frozen_stable_fraction": s["frozen_stable_fraction"],
            "multiplier_moduli": s["multiplier_moduli"], "spectral_radius": s["spectral_radius"],
            "converged": sol.converged, "status": sol.status}
