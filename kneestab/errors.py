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
