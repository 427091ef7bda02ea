"""kneestab's exceptions: every bad input raises a ``ValueError`` subclass naming the problem."""


class KneestabError(Exception):
    """Base class of kneestab's own errors."""


class InputError(KneestabError, ValueError):
    """A trajectory array is malformed: wrong shape, unequal lengths, NaN or inf."""


class ParameterError(KneestabError, ValueError):
    """A parameter name is unknown, or its value is non-finite or physically impossible."""


class RangeError(InputError):
    """X lies outside the range in which the knee geometry is defined."""


class KernelError(KneestabError, RuntimeError):
    """A kernel returned an error code or a result that violates its own guarantees."""


class ArtefactError(KneestabError, RuntimeError):
    """The generated files are missing, corrupt or do not match their manifest."""


class BackendWarning(UserWarning):
    """The compiled kernels are unavailable; CasADi's interpreter is used instead."""


def _number(name: str, value, error: type) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise error(f"{name} must be a number, got {value!r}") from None


def finite(name: str, value, error: type = InputError) -> float:
    """``value`` as a finite float, or ``error`` naming ``name``."""
    import math
    x = _number(name, value, error)
    if not math.isfinite(x):
        raise error(f"{name} must be finite, got {x}")
    return x


def positive(name: str, value, error: type = InputError) -> float:
    """``value`` as a finite float > 0, or ``error`` naming ``name``."""
    import math
    x = _number(name, value, error)
    if not (math.isfinite(x) and x > 0):
        raise error(f"{name} must be finite and > 0, got {x}")
    return x
