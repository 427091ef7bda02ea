"""Checks of arrays and arguments, in one place: every bad value raises a kneestab error that
names the argument, the value and what would be accepted."""
from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping

import numpy as np

from kneestab.errors import InputError, ParameterError

#: "did you mean" offers names at least this similar (difflib's ratio) to an unknown one
SIMILARITY = 0.6


def suggestion(name, known: Iterable[str]) -> str:
    """`` (did you mean 'fiso_e'?)`` for the known name closest to ``name``, or "".

    A different case counts as the same name (``fiso_E``); otherwise difflib's closest match
    (``lmin_ee`` -> ``lmin_e``)."""
    known = list(known)
    text = str(name)
    same_case = [k for k in known if k.lower() == text.lower()]
    close = same_case or difflib.get_close_matches(text, known, n=1, cutoff=SIMILARITY)
    return f" (did you mean {close[0]!r}?)" if close else ""


def known_name(name, known: Iterable[str], what: str, context: str = "",
               error: type = ParameterError, listing: bool = True) -> str:
    """``name`` if it is in ``known``, else ``error``: "unknown {what} {name!r}{context}",
    the closest match and (with ``listing``) the known names."""
    known = list(known)
    if name in known:
        return name
    listed = f"; known: {', '.join(known)}" if listing else ""
    raise error(f"unknown {what} {name!r}{context}{suggestion(name, known)}{listed}")


def _number(name: str, value, error: type) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise error(f"{name} must be a number, got {value!r}") from None


def finite(name: str, value, error: type = InputError) -> float:
    """``value`` as a finite float, or ``error`` naming ``name``."""
    x = _number(name, value, error)
    if not math.isfinite(x):
        raise error(f"{name} must be finite, got {x}")
    return x


def positive(name: str, value, error: type = InputError) -> float:
    """``value`` as a finite float > 0, or ``error`` naming ``name``."""
    x = _number(name, value, error)
    if not (math.isfinite(x) and x > 0):
        raise error(f"{name} must be finite and > 0, got {x}")
    return x


def in_domain(name: str, value: float, domain: str, unit: str) -> float:
    """A parameter value checked against its domain ("positive", "nonnegative", "real")."""
    if domain == "positive" and value <= 0:
        raise ParameterError(f"parameter {name} must be > 0 ({unit}), got {value}")
    if domain == "nonnegative" and value < 0:
        raise ParameterError(f"parameter {name} must be >= 0 ({unit}), got {value}")
    return value


def vector(name: str, x, *, min_size: int = 1) -> np.ndarray:
    """``x`` as a finite, real 1-D float64 array of at least ``min_size`` samples;
    ``InputError`` naming ``name``, the index and the value otherwise."""
    if np.iscomplexobj(x):
        raise InputError(f"{name} must be real, got complex values")
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a 1-D array of numbers, got {type(x).__name__}"
                         ) from None
    if a.ndim != 1:
        raise InputError(f"{name} must be 1-D, got shape {a.shape}")
    if a.size == 0:
        raise InputError(f"{name} is empty")
    if a.size < min_size:
        raise InputError(f"{name} has {a.size} samples; at least {min_size} are needed")
    ok = np.isfinite(a)
    if not ok.all():
        i = int(np.argmax(~ok))
        raise InputError(f"{name}[{i}] = {a[i]} is not finite")
    return a


def arrays_1d(arrays: Mapping[str, object]) -> dict[str, np.ndarray]:
    """Equal-length ``vector``s; ``InputError`` naming the array that differs in length from
    the first."""
    out, first = {}, None
    for name, value in arrays.items():
        a = vector(name, value)
        if first is None:
            first = name
        elif a.size != out[first].size:
            raise InputError(f"{name} has length {a.size}, but {first} has length "
                             f"{out[first].size}")
        out[name] = a
    return out


def state(x0) -> np.ndarray:
    """A state (X, V): two finite real numbers."""
    if np.iscomplexobj(x0):
        raise InputError(f"x0 must be two finite real numbers (X, V), got {x0!r}")
    try:
        x0 = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"x0 must be two finite numbers (X, V), got {x0!r}") from None
    if x0.shape != (2,) or not np.isfinite(x0).all():
        raise InputError(f"x0 must be two finite numbers (X, V), got {x0!r}")
    return x0


def unit_interval(name: str, values, n: int) -> np.ndarray:
    """A number or ``n`` numbers in [0, 1] (e.g. activations) as an array of length ``n``."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number or {n} numbers, got {values!r}") from None
    a = np.full(n, float(a)) if a.ndim == 0 else a
    if a.shape != (n,) or not np.isfinite(a).all():
        raise InputError(f"{name} must be a finite number or {n} finite numbers, got shape "
                         f"{a.shape}")
    if a.min() < 0 or a.max() > 1:
        raise InputError(f"{name} must lie in [0, 1], got {a.min():g} .. {a.max():g}")
    return a
