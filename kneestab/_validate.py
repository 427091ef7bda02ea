"""Checks of arrays and arguments, in one place: every bad value raises a kneestab error that
names the argument, the value and what would be accepted."""
from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Iterable, Mapping

import numpy as np

from kneestab.errors import InputError, ParameterError

#: "did you mean" offers names at least this similar (difflib's ratio) to an unknown one
SIMILARITY = 0.6
#: longest repr of a bad value quoted in a message (a 400-digit integer is not shown whole)
SHOWN_CHARS = 40
#: largest |value| of a measured signal or time base (SI: m, N, V, s). No recording comes near
#: it, and the square of a product of three such values stays finite (a sample of 1e300
#: overflowed an EMG's mean and a cubic spline's slopes)
SIGNAL_LIMIT = 1e50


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


def shown(value) -> str:
    """``repr(value)`` for a message, shortened: an integer too long to print names its
    digits, any other repr is cut to SHOWN_CHARS."""
    if isinstance(value, int) and value.bit_length() > 3 * SHOWN_CHARS:
        # repr of a huge int is slow and, beyond 4300 digits, refused by Python
        return f"an integer of {int(value.bit_length() * math.log10(2)) + 1} digits"
    try:
        text = repr(value)
    except ValueError:  # a container of such an integer
        return f"a {type(value).__name__} too large to print"
    return text if len(text) <= SHOWN_CHARS else f"{text[:SHOWN_CHARS - 5]}...{text[-2:]}"


def _number(name: str, value, error: type) -> float:
    try:
        return float(value)
    except OverflowError:  # a huge int or Fraction: float() cannot hold it
        raise error(f"{name} = {shown(value)} is beyond the float range "
                    f"(|x| <= {sys.float_info.max:.4g})") from None
    except (TypeError, ValueError):
        raise error(f"{name} must be a number, got {shown(value)}") from None


def finite(name: str, value, error: type = InputError) -> float:
    """``value`` as a finite float, or ``error`` naming ``name``."""
    x = _number(name, value, error)
    if not math.isfinite(x):
        raise error(f"{name} must be finite, got {x}")
    return x


def positive(name: str, value, error: type = InputError, *, at_most: float = math.inf
             ) -> float:
    """``value`` as a finite float > 0 (and <= ``at_most``), or ``error`` naming ``name``."""
    x = _number(name, value, error)
    if not (math.isfinite(x) and x > 0):
        raise error(f"{name} must be finite and > 0, got {x}")
    if x > at_most:
        raise error(f"{name} = {x:g} is beyond {at_most:g}; check the units")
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
    a = _array(name, x)
    if np.iscomplexobj(a):  # checked before the cast, which would drop the imaginary part
        raise InputError(f"{name} must be real, got complex values")
    try:
        a = a.astype(np.float64, copy=False)
    except (TypeError, ValueError, OverflowError):  # text, a 400-digit int, a Fraction
        raise InputError(_not_numbers(name, x)) from None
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


def _array(name: str, x) -> np.ndarray:
    """``np.asarray(x)``, or ``InputError`` if NumPy cannot make an array of it (ragged)."""
    try:
        return np.asarray(x)
    except (TypeError, ValueError, OverflowError):
        raise InputError(_not_numbers(name, x)) from None


def _not_numbers(name: str, x) -> str:
    """Why NumPy could not make ``x`` a float array: the first item of a list (or object
    array) that is no number, or else the type of ``x``."""
    if isinstance(x, (list, tuple)) or (isinstance(x, np.ndarray) and x.dtype == object):
        for i, item in enumerate(x):
            if isinstance(item, (list, tuple)) or np.ndim(item) > 0:
                return (f"{name}[{i}] = {shown(item)} is a sequence: {name} must be a flat "
                        "1-D array of numbers (a ragged or nested list?)")
            try:
                float(item)
            except OverflowError:
                return (f"{name}[{i}] = {shown(item)} is beyond the float range "
                        f"(|x| <= {sys.float_info.max:.4g})")
            except (TypeError, ValueError):
                return f"{name}[{i}] = {shown(item)} is not a number"
    return f"{name} must be a 1-D array of numbers, got {type(x).__name__}"


def bounded(name: str, a: np.ndarray, limit: float, unit: str, meaning: str) -> np.ndarray:
    """``a`` if every |a[i]| <= ``limit``; else ``InputError`` naming the first sample beyond
    it, the bound and its ``meaning`` (why no real input comes near it, the likely fix)."""
    bad = ~(np.abs(a) <= limit)
    if bad.any():
        i = int(np.argmax(bad))
        unit = f" {unit}" if unit else ""
        raise InputError(f"{name}[{i}] = {a[i]:g}{unit} is beyond |{name}| <= {limit:g}{unit}: "
                         f"{meaning}")
    return a


def measured(name: str, x, *, min_size: int = 1) -> np.ndarray:
    """A ``vector`` of measured samples, each within SIGNAL_LIMIT."""
    return bounded(name, vector(name, x, min_size=min_size), SIGNAL_LIMIT, "",
                   "no recording in SI units comes near it; check the units")


def increasing(name: str, t: np.ndarray, *, min_step: float = 0.0) -> np.ndarray:
    """``t`` if it increases strictly, by steps of at least ``min_step`` (s); else
    ``InputError`` naming the first step that does not."""
    bad = ~(t[1:] > t[:-1])  # compared, not subtracted: t = -1e308, 1e308 overflows the step
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name} must increase strictly; {name}[{i}]={t[i]:g} is followed by "
                         f"{name}[{i + 1}]={t[i + 1]:g}")
    if min_step > 0:
        steps = np.diff(t)
        if steps.min() < min_step:
            i = int(np.argmin(steps))
            raise InputError(f"{name}[{i + 1}] - {name}[{i}] = {steps[i]:g} s is below "
                             f"{min_step:g} s (a sampling rate above {1 / min_step:g} Hz): no "
                             f"recording samples so fast; is {name} in seconds?")
    return t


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
    a = _array("x0", x0)
    if np.iscomplexobj(a):
        raise InputError(f"x0 must be two finite real numbers (X, V), got {shown(x0)}")
    try:
        a = a.astype(float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"x0 must be two finite numbers (X, V), got {shown(x0)}") from None
    if a.shape != (2,) or not np.isfinite(a).all():
        raise InputError(f"x0 must be two finite numbers (X, V), got {shown(x0)}")
    return a


def unit_interval(name: str, values, n: int) -> np.ndarray:
    """A number or ``n`` numbers in [0, 1] (e.g. activations) as an array of length ``n``."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be a number or {n} numbers, got {shown(values)}"
                         ) from None
    a = np.full(n, float(a)) if a.ndim == 0 else a
    if a.shape != (n,) or not np.isfinite(a).all():
        raise InputError(f"{name} must be a finite number or {n} finite numbers, got shape "
                         f"{a.shape}")
    if a.min() < 0 or a.max() > 1:
        raise InputError(f"{name} must lie in [0, 1], got {a.min():g} .. {a.max():g}")
    return a
