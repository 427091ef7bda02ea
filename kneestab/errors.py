"""Every exception and warning kneestab raises, in one place.

Errors about what a user passed are ``ValueError`` subclasses (``InputError`` for data,
``ParameterError`` for model parameters, ``ConfigError`` for environment settings); failures
of a computation that had valid input are ``RuntimeError`` subclasses. All share
``KneestabError``, which the command line reports in one line.
"""


class KneestabError(Exception):
    """Base class of kneestab's own errors."""


# --- what a user passed ------------------------------------------------------------------------
class InputError(KneestabError, ValueError):
    """A trajectory array or argument is malformed: wrong shape or type, unequal lengths, NaN
    or inf, out of its range."""


class ParameterError(KneestabError, ValueError):
    """A parameter name is unknown, or its value is non-finite or physically impossible."""


class ConfigError(KneestabError, ValueError):
    """An environment setting (``KNEESTAB_BACKEND``, ``KNEESTAB_THREADS``, ...) has a value
    kneestab cannot use; the message names the variable and what it accepts."""


class RangeError(InputError):
    """X lies outside the range in which the knee geometry is defined."""


class NoCycleError(InputError):
    """The activations give no periodic orbit near the trajectory: no Floquet verdict."""


class TrialError(InputError):
    """A trial file is missing, corrupt or inconsistent.

    The message names the file and, where they apply, the line (CSV, 1-based line number in
    the file), the frame (C3D, 1-based frame number as written in the file), the column (CSV)
    and the label (C3D marker or analog channel). The same items are attributes.
    """

    def __init__(self, message: str, *, file=None, line: int | None = None,
                 frame: int | None = None, column: str | None = None, label: str | None = None):
        self.file = None if file is None else str(file)
        self.line, self.frame, self.column, self.label = line, frame, column, label
        self.reason = message
        where = []
        if line is not None:
            where.append(f"line {line}")
        if frame is not None:
            where.append(f"frame {frame}")
        if column is not None:
            where.append(f"column {column!r}")
        if label is not None:
            where.append(f"label {label!r}")
        head = ", ".join(([self.file] if self.file else []) + where)
        super().__init__(f"{head}: {message}" if head else message)


class TrialRangeError(TrialError, RangeError):
    """X lies outside the plausible or the model's range: often a unit mistake (mm for m)."""


class InfeasibleError(KneestabError, ValueError):
    """No activation satisfies the constraints at some instants (the frozen-time region of
    Eq. 1 and Eq. 14 is empty there, or Eq. 1 needs Ee > 1 whatever Ef is)."""


# --- computations that could not give an answer ------------------------------------------------
class KernelError(KneestabError, RuntimeError):
    """A kernel returned an error code or a result that violates its own guarantees."""


class ArtefactError(KneestabError, RuntimeError):
    """The generated files are missing, corrupt or do not match their manifest."""


class IntegrationError(KneestabError, RuntimeError):
    """The ODE solver did not reach the end of the period: no verdict."""


class OptimisationError(KneestabError, RuntimeError):
    """The optimiser stopped without converging: its last iterate is no answer."""


# --- warnings ----------------------------------------------------------------------------------
class BackendWarning(UserWarning):
    """The compiled kernels are unavailable; CasADi's interpreter is used instead."""


class LegPressFitWarning(UserWarning):
    """A leg-press fit did not converge or a parameter is not identifiable from the trials."""


class TrialWarning(UserWarning):
    """A trial was read or analysed with a repair the user should know of: marker gaps filled
    by spline, EMG channels that name no knee muscle left out."""


class ParameterFileWarning(UserWarning):
    """A parameter file's values are not all estimates: the fit that wrote it did not
    converge, or held some parameters at their start values."""
