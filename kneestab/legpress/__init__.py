"""Leg-press identification of the extensor's parameters (Sust et al. 1997; paper Sect. 2.1, 3).

The model (derived in ``derivations/legpress.py``; re-implemented after
github.com/haripen/KneeExt), for a sledge of mass ``m_load`` on a rail inclined by ``incl``
pushed by a massless leg with the project's hinge knee (geometry ``lo, lu, ko, ku, r`` known):

    dX/dt = V,   dV/dt = -g sin(incl) + F/m_load,   F = G(X) A(t) fl fH(G(X) V)

``G`` is the extensor's geometric function Ge (Eq. 3, by virtual work), ``fH(v) = c/(v+b) - a``
the concentric Hill curve with (a, b, c) from ``fiso_e, vmax_e, pmax_e``, ``fl`` the
force-length factor (only with ``force_length=1``; off by default), and
``A(t) = 1 - exp(-S_act (t - tau)) = 1 - (1 - A0) exp(-S_act t)``: a concentric trial starts
from the load held at rest (V(0) = 0, A0 = m_load g sin(incl) / (G(X0) fl fiso_e)), an
isometric trial from rest (A0 = 0) at a fixed X, where F(t) = G(X) fl fiso_e (1 - exp(-S_act t)).

``fit_legpress(trials)`` estimates ``fiso_e, vmax_e, pmax_e, activation_rate`` from 1-8 trials
at once by weighted least squares on force and position (``scipy.optimize.least_squares``,
trust-region reflective, with the exact Jacobian from CVODES forward sensitivities through
CasADi), with approximate confidence intervals, identifiability diagnostics and per-trial fit
quality (its figure and report: ``kneestab.report.legpress``). ``simulate_legpress`` makes
synthetic trials of the same model.

A concentric trial's ``load_mass`` is checked against the load its force and leg extension
imply (``implied_load``: the sledge's motion from rest integrated twice, no derivative of X);
beyond a factor ``LOAD_TOLERANCE`` the fit refuses it, with the hint for a load given in N.
Without concentric trials vmax_e and pmax_e are held at their start values
(``LegPressFit.held``), and the report's parameters.toml says so.

Why SciPy's least_squares and not an NLP: the problem is a small (4 unknowns) nonlinear
least-squares problem by single shooting; least_squares is a Gauss-Newton trust-region
method that needs only residuals and their Jacobian (which CVODES gives exactly by forward
sensitivities), returns the Jacobian at the solution for the covariance, reports convergence
by status, and shrinks its trust region when a trial step cannot be simulated (non-finite
residuals), where IPOPT would need second-order sensitivities or a quasi-Newton Hessian.

Weighting: each residual is divided by the noise level of its channel, ``noise=(sd_F, sd_X)``
in N and m if given, else estimated from the data themselves (robust: the median absolute
second difference of each trial, pooled per channel; a smooth signal's second differences are
far below its noise at the usual sampling rates), floored at 1e-4 of the channel's scale
(peak |F|; the X range) so noise-free data still weigh both channels. That is the maximum-
likelihood weighting for independent Gaussian noise, and makes the weighted residual variance
about 1 when the model fits. Isometric trials contribute force only (X is held, not modelled).

Parametrisation: the optimiser works on unconstrained u with
fiso = fiso_min + exp(u0) (fiso_min: the least fiso that lifts every concentric load from its
X(0), so A0 < 1 always), vmax = exp(u1), pmax = fiso vmax / 4 / (1 + exp(-u2)) (the Hill curve
exists: pmax < fiso vmax / 4), S_act = exp(u3). Estimates, covariance and intervals are
reported in the physical parameters (Jacobian with respect to them at the solution).

Modules: ``model`` (the generated kernels, the parameters and their checks), ``simulate``,
``fit`` (the problem, its parametrisation and the optimiser), ``identifiability`` (noise,
covariance, intervals, flags) and ``result`` (``LegPressFit``, ``TrialFit``).
"""

from kneestab.legpress.fit import (
    ISOMETRIC_X_TOLERANCE,
    LOAD_TOLERANCE,
    MAX_TRIALS,
    fit_legpress,
    implied_load,
)
from kneestab.legpress.identifiability import (
    COLLINEAR_CORRELATION,
    COLLINEAR_VIF,
    CONFIDENCE,
    WIDE_INTERVAL,
)
from kneestab.legpress.model import (
    MIN_SAMPLES,
    TRIAL_PARAMETERS,
    fitted_names,
    geometric_function,
    holding_activation,
    parameter_info,
    valid_range,
)
from kneestab.legpress.result import LegPressFit, TrialFit
from kneestab.legpress.simulate import DEFAULT_END_FRACTION, MAX_SAMPLES, simulate_legpress

__all__ = ["simulate_legpress", "fit_legpress", "implied_load", "LegPressFit", "TrialFit",
           "parameter_info", "fitted_names", "valid_range", "geometric_function",
           "holding_activation", "TRIAL_PARAMETERS", "MAX_TRIALS", "MIN_SAMPLES", "MAX_SAMPLES",
           "ISOMETRIC_X_TOLERANCE", "LOAD_TOLERANCE", "DEFAULT_END_FRACTION", "CONFIDENCE",
           "COLLINEAR_VIF", "WIDE_INTERVAL", "COLLINEAR_CORRELATION"]
