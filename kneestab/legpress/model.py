"""The generated leg-press kernels and the subject's parameters.

The kernels (derived in ``derivations/legpress.py``, metadata in ``generated/legpress.json``)
as CasADi Functions, the parameters' names, defaults and domains, the checked subject values
and the kernels' parameter vector, the model's constraints and the hinge knee's range, and the
checks of a trial's arguments shared by the simulator and the fit.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from kneestab._validate import finite, in_domain, known_name
from kneestab.data import KINDS
from kneestab.errors import InputError, ParameterError, RangeError
from kneestab.kernels import artefacts, load_function

#: fewest samples a trial must have
MIN_SAMPLES = 5
#: the optimiser moves the start positions in these units (m): 1 mm, the scale of its steps
START_UNIT = 1e-3


# --- generated kernels ------------------------------------------------------------------------

def metadata() -> dict:
    """The leg-press entry of the generated kernels' metadata (legpress.json)."""
    try:
        return artefacts().kernels["legpress"]
    except KeyError:
        from kneestab.errors import ArtefactError
        raise ArtefactError("generated/ has no leg-press kernel (legpress.json); run "
                            "`make derive`") from None


def function(key: str):
    """The CasADi Function of the kernel ``key`` ("sample", "dynamics", "force", "checks")."""
    return load_function(metadata()[key]["function"])


def parameter_info() -> dict[str, dict]:
    """name -> {default, unit, description, source, domain} of every leg-press parameter,
    in the kernels' order."""
    return {p["name"]: dict(p) for p in metadata()["parameters"]}


def parameter_names() -> list[str]:
    """Every leg-press parameter's name, in the kernels' order."""
    return [p["name"] for p in metadata()["parameters"]]


def fitted_names() -> list[str]:
    """The estimated parameters, in order: fiso_e (N), vmax_e (m/s), pmax_e (W),
    activation_rate (1/s)."""
    return list(metadata()["fitted"])


#: parameters that belong to a trial, not to the subject: never passed in ``params``
TRIAL_PARAMETERS = ("load_mass", "inclination", "initial_activation")


def subject_values(params: Mapping | None, what: str = "params") -> dict[str, float]:
    """Defaults updated by ``params`` (subject parameters only), checked."""
    info = parameter_info()
    values = {n: float(p["default"]) for n, p in info.items()}
    for name, value in dict(params or {}).items():
        if name in TRIAL_PARAMETERS:
            raise ParameterError(f"{name} is a property of the trial, not of the subject: "
                                 f"not accepted in {what}")
        known_name(name, [n for n in info if n not in TRIAL_PARAMETERS], "leg-press parameter")
        values[name] = finite(f"parameter {name}", value, ParameterError)
    for name, x in values.items():
        in_domain(name, x, info[name]["domain"], info[name]["unit"])
    if values["force_length"] not in (0.0, 1.0):
        raise ParameterError(f"force_length is a switch: 0 or 1, got {values['force_length']}")
    return values


def parameter_vector(values: Mapping[str, float], **trial: float) -> np.ndarray:
    """The kernels' parameter vector of subject ``values`` and the ``trial`` parameters."""
    merged = {**values, **trial}
    return np.array([merged[n] for n in parameter_names()], dtype=float)


def check_constraints(vector: np.ndarray) -> None:
    """Raise ``ParameterError`` if the parameter vector violates a constraint of the model."""
    meta = metadata()["checks"]
    checks = np.asarray(function("checks")(vector)).ravel()
    names = parameter_names()
    for value, check in zip(checks, meta["constraints"]):
        if not (value > 0 if check["strict"] else value >= 0):
            shown = ", ".join(f"{n}={vector[names.index(n)]:g}" for n in check["parameters"])
            raise ParameterError(f"impossible parameters: {check['message']} is violated "
                                 f"({shown})")


def sample(X, V, t, vector: np.ndarray) -> dict[str, np.ndarray]:
    """All outputs of the sample kernel at states (X, V) and times t (arrays of one length)."""
    X, V, t = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in (X, V, t)))
    fn = function("sample")
    n = X.size
    out = np.asarray(fn.map(n)(np.vstack([X, V]), t[None, :], np.repeat(vector[:, None], n, 1)))
    return dict(zip(metadata()["sample"]["outputs"], out))


def valid_range(params: Mapping | None = None) -> tuple[float, float]:
    """Open interval (X_min, X_max) of leg extension in which the hinge geometry is defined."""
    return range_of(subject_values(params))


def range_of(values: dict[str, float]) -> tuple[float, float]:
    """``valid_range`` of checked subject values (``subject_values``)."""
    out = sample(0.5, 0.0, 0.0, parameter_vector(values, load_mass=1.0, inclination=0.0,
                                                 initial_activation=0.0))
    return float(out["X_min"][0]), float(out["X_max"][0])


def check_range(name: str, X: np.ndarray, lo: float, hi: float) -> None:
    """Raise ``RangeError`` unless every X lies in the open interval (lo, hi)."""
    bad = ~((X > lo) & (X < hi))
    if bad.any():
        i = int(np.argmax(bad))
        raise RangeError(f"{name}[{i}] = {X[i]:.6g} m is outside the hinge knee's range "
                         f"({lo:.6g}, {hi:.6g}) m (X must be below the straight leg lo + lu)")


def geometric_function(X, params: Mapping | None = None) -> np.ndarray:
    """G(X) = Ge of Eq. 3 (the extensor's geometric function, by virtual work) at leg
    extensions X (m) for the hinge geometry in ``params`` (defaults otherwise)."""
    values = subject_values(params)
    X = np.atleast_1d(np.asarray(X, dtype=float))
    if not np.isfinite(X).all():
        raise InputError("X must be finite")
    vector = parameter_vector(values, load_mass=1.0, inclination=0.0, initial_activation=0.0)
    check_range("X", X, *range_of(values))
    return sample(X, 0.0, 0.0, vector)["G"]


def holding_activation(X0: float, load_mass: float, inclination: float,
                       params: Mapping | None = None) -> float:
    """A0 = m_load g sin(incl) / (G(X0) fl fiso_e): the activation that holds the load at
    rest at X0 (> 1: too heavy to lift)."""
    values = subject_values(params)
    vector = parameter_vector(values, load_mass=load_mass, inclination=inclination,
                              initial_activation=0.0)
    return float(sample(X0, 0.0, 0.0, vector)["holding_activation"][0])


# --- a trial's arguments (the simulator's and the fit's) ----------------------------------------

def trial_arguments(load_mass, inclination, kind):
    """(load_mass, inclination) of a trial, checked with its ``kind``."""
    if kind not in KINDS:
        raise InputError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    load_mass = finite("load_mass", load_mass, InputError)
    if load_mass <= 0:
        raise InputError(f"load_mass must be > 0 kg, got {load_mass}")
    inclination = finite("inclination", inclination, InputError)
    if not 0 <= inclination <= math.pi / 2:
        raise InputError(f"inclination must be in [0, pi/2] rad (0 horizontal, pi/2 vertical), "
                         f"got {inclination:g} rad; give radians, not degrees")
    return load_mass, inclination


def newton_hint(load_mass: float, g: float) -> str:
    """The hint for a load given in N where kg are asked for."""
    return f"is load_mass in N? give kg ({load_mass:g} N = {load_mass / g:.3g} kg)"


def noise_pair(noise) -> tuple[float, float] | None:
    """``noise`` as a checked pair (sd_F N, sd_X m), or None."""
    if noise is None:
        return None
    try:
        sd = tuple(float(x) for x in noise)
    except TypeError:
        raise InputError("noise must be None or a pair (sd_F in N, sd_X in m)") from None
    if len(sd) != 2 or not all(math.isfinite(x) and x >= 0 for x in sd):
        raise InputError(f"noise must be a pair of finite standard deviations >= 0 "
                         f"(sd_F in N, sd_X in m), got {noise!r}")
    return sd

