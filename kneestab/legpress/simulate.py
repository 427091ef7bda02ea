"""Synthetic leg-press trials of the identification model (``simulate_legpress``).

A concentric push is integrated by CVODES in chunks of about 20 ms from the load held at rest,
until the sledge's end stop, the force at the feet vanishing or the trial's duration; an
isometric trial is the force at a held X in closed form. Noise is added afterwards.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Mapping

import numpy as np

from kneestab._validate import finite
from kneestab.data import LegPressTrial
from kneestab.dynamics import cvodes
from kneestab.errors import InputError, IntegrationError, ParameterError, RangeError
from kneestab.legpress.model import (
    MIN_SAMPLES,
    TRIAL_PARAMETERS,
    check_constraints,
    check_range,
    fitted_names,
    function,
    newton_hint,
    noise_pair,
    parameter_names,
    parameter_vector,
    range_of,
    sample,
    subject_values,
    trial_arguments,
)

#: most samples a simulated trial may have (1000 s at 1 kHz): beyond, duration * rate is a
#: mistake, and the simulation would not end in reasonable time or memory
MAX_SAMPLES = 1_000_000
#: default end of a concentric push: this fraction of the straight leg lo + lu [A]
DEFAULT_END_FRACTION = 0.97


@functools.lru_cache(maxsize=16)
def _chunk_integrator(dt: float, steps: int):
    """CVODES over ``steps`` samples dt apart from any start time: p = (t_start, X_cap,
    params), the kernels evaluated at min(X, X_cap).

    Why the cap: CVODES steps on past the end stop X_end within a chunk, towards the straight
    leg where G grows without bound, and fails there (CV_TOO_MUCH_WORK) before the chunk ends;
    with X_cap between X_end and the straight leg the samples before the end stop are exact
    and those past it (dropped) stay finite. Not CasADi's event support (root function
    X_end - X with a transition): in CasADi 3.8.2 its event location interpolates before
    CVODES's last step and fails (CV_ILL_INPUT) for some pushes of plausible subjects."""
    import casadi as ca
    n = len(parameter_names())
    x, s, par = ca.MX.sym("x", 2), ca.MX.sym("s"), ca.MX.sym("p", 2 + n)
    ode = function("dynamics")(ca.vertcat(ca.fmin(x[0], par[1]), x[1]), par[0] + s, par[2:])
    grid = dt * np.arange(1, steps + 1)
    return cvodes.integrator("kneestab_legpress_chunk", {"x": x, "t": s, "p": par, "ode": ode},
                             0.0, grid, max_num_steps=100000, expand=True)


def simulate_legpress(params: Mapping | None, load_mass: float, inclination: float,
                      X0: float, duration: float, rate: float, *, kind: str = "concentric",
                      X_end: float | None = None, noise=None, seed=None,
                      name: str | None = None) -> LegPressTrial:
    """A synthetic leg-press trial of the identification model.

    ``params``: subject parameters (``fiso_e``, ``vmax_e``, ``pmax_e``, ``activation_rate``,
    hinge geometry ``lo, lu, ko, ku, r``, ``g``, ``force_length`` and the extensor's
    force-length parameters); missing ones take their defaults (``parameter_info()``).
    ``load_mass`` (kg) on a rail inclined by ``inclination`` (rad), start at ``X0`` (m), sampled
    at ``rate`` Hz for at most ``duration`` s.

    ``kind="concentric"``: a maximal push from the load held at rest at X0; the trial ends at
    the last sample before X reaches ``X_end`` (default 0.97 (lo + lu), the sledge's end stop)
    or the force at the feet vanishes (the muscle at vmax_e: the sledge leaves the feet;
    ``metadata["ended_by"]``), at the latest at ``duration``. ``kind="isometric"``: X held at
    X0, force from rest (A0 = 0).

    ``noise=(sd_F, sd_X)`` adds independent Gaussian noise (N, m) with ``numpy`` generator
    ``seed``; the exact curves and the truth are kept in ``metadata``.
    Raises ``ParameterError`` for impossible parameters or a load too heavy to lift
    (A0 >= 1), ``RangeError`` for X0 or X_end outside the knee's range, ``InputError`` for
    other bad arguments, ``IntegrationError`` if CVODES fails.
    """
    load_mass, inclination = trial_arguments(load_mass, inclination, kind)
    values = subject_values(params)
    duration = finite("duration", duration, InputError)
    rate = finite("rate", rate, InputError)
    X0 = finite("X0", X0, InputError)
    if duration <= 0 or rate <= 0:
        raise InputError(f"duration and rate must be > 0, got {duration}, {rate}")
    if not duration * rate < MAX_SAMPLES:
        raise InputError(f"duration * rate = {duration:g} s * {rate:g} Hz gives more than "
                         f"{MAX_SAMPLES} samples (MAX_SAMPLES)")
    n = int(math.floor(duration * rate + 1e-9)) + 1
    if n < MIN_SAMPLES:
        raise InputError(f"duration * rate gives {n} samples; need at least {MIN_SAMPLES}")
    sd = noise_pair(noise)
    lo, hi = range_of(values)
    check_range("X0", np.array([X0]), lo, hi)
    if X_end is None:
        X_end = DEFAULT_END_FRACTION * hi
    X_end = finite("X_end", X_end, InputError)
    if kind == "concentric":
        check_range("X_end", np.array([X_end]), lo, hi)
        if X_end <= X0:
            raise InputError(f"X_end = {X_end:g} m must exceed X0 = {X0:g} m (the push extends)")
    base = parameter_vector(values, load_mass=load_mass, inclination=inclination,
                            initial_activation=0.0)
    check_constraints(base)
    t = np.arange(n) / rate
    if kind == "isometric":
        A0 = 0.0
        X = np.full(n, X0)
        F = sample(X, 0.0, t, base)["F"]
        reached, ended = False, None
    else:
        A0 = float(sample(X0, 0.0, 0.0, base)["holding_activation"][0])
        if not A0 < 1:
            # A0 is proportional to the load: a load in N is liftable if A0 / g < 1
            hint = f"; {newton_hint(load_mass, values['g'])}" if A0 < values["g"] else ""
            raise ParameterError(f"the load is too heavy to lift: holding {load_mass:g} kg at "
                                 f"X0 = {X0:g} m needs activation A0 = {A0:.3g} >= 1 "
                                 f"(fiso_e = {values['fiso_e']:g} N){hint}")
        vec = parameter_vector(values, load_mass=load_mass, inclination=inclination,
                               initial_activation=A0)
        steps = max(1, min(n - 1, int(round(0.02 * rate))))  # chunks of ~20 ms
        integ = _chunk_integrator(1.0 / rate, steps)
        X_cap = X_end + 0.5 * (hi - X_end)
        states = [np.array([X0, 0.0])]
        k, reached, ended = 0, False, None
        while k < n - 1:
            try:
                xf = np.asarray(integ(x0=states[-1], p=np.r_[t[k], X_cap, vec])["xf"])
            except RuntimeError as exc:
                raise IntegrationError(f"CVODES failed after t = {t[k]:.4g} s: "
                                       f"{str(exc).splitlines()[-1]}") from None
            take = xf[:, : n - 1 - k]
            if not np.isfinite(take).all():
                raise IntegrationError(f"the simulation became non-finite after t = {t[k]:.4g} s")
            force = sample(take[0], take[1], t[k + 1:k + 1 + take.shape[1]], vec)["F"]
            # the push ends at the sledge's end stop, or when the muscle would shorten faster
            # than vmax_e (F <= 0: the sledge leaves the feet; KneeExt stops there too)
            stop = np.flatnonzero(~(take[0] < X_end) | ~(force > 0))
            if stop.size:
                states += list(take[:, : stop[0]].T)
                reached = True
                ended = "X_end" if not take[0, stop[0]] < X_end else "force zero"
                break
            states += list(take.T)
            k += take.shape[1]
        x = np.array(states).T
        n = x.shape[1]
        if n < MIN_SAMPLES:
            raise InputError(f"the push ends ({ended}) after only {n} samples: raise the rate "
                             "or lower X0")
        t, X = t[:n], x[0]
        F = sample(X, x[1], t, vec)["F"]
    if not np.isfinite(F).all():   # the folded leg (X -> 0, below ~1e-9 m): no silent NaN
        i = int(np.argmax(~np.isfinite(F)))
        raise RangeError(f"X[{i}] = {X[i]:.6g} m is too close to the end of the hinge knee's "
                         f"range ({lo:.6g}, {hi:.6g}) m: the model's force is undefined there")
    meta = {"truth": {n_: values[n_] for n_ in fitted_names()},
            "params": {k_: v for k_, v in values.items() if k_ not in TRIAL_PARAMETERS},
            "initial_activation": A0, "X_exact": X.copy(), "F_exact": F.copy(),
            "noise": sd, "seed": seed, "synthetic": True,
            "X_end": X_end if kind == "concentric" else None, "reached_end": reached,
            "ended_by": ended if kind == "concentric" else None}
    if kind == "concentric":
        meta["V_exact"] = x[1].copy()
    if sd is not None:
        rng = np.random.default_rng(seed)
        F = F + rng.normal(0.0, sd[0], F.size)
        X = X + rng.normal(0.0, sd[1], X.size)
    label = name or (f"concentric {load_mass:g} kg" if kind == "concentric"
                     else f"isometric X={X0:.3g} m")
    return LegPressTrial(name=label, t=t, X=np.asarray(X, float), F=np.asarray(F, float),
                         load_mass=load_mass, inclination=inclination, kind=kind, metadata=meta)
