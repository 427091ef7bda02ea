"""Progress of long computations: one callback type and one logger.

Every long computation in kneestab takes ``progress``: ``None`` (silent), or a callable
``progress(done, total, message)`` called as work completes (``done`` of ``total`` steps,
``message`` saying what was done; ``total`` may be 0 when unknown in advance). Compile,
fallback and progress messages also go to ``logging.getLogger("kneestab")`` (at INFO for
steps, DEBUG for per-iteration detail), so an application can route them as it likes; the
command line prints them.
"""
from __future__ import annotations

import logging
import sys
from collections.abc import Callable

from kneestab.errors import InputError

#: ``progress(done, total, message)``
ProgressFn = Callable[[int, int, str], None]

logger = logging.getLogger("kneestab")


def checked(progress) -> ProgressFn | None:
    """``progress`` if it is None or callable, else ``InputError``; True gives the text
    printer."""
    if progress is None or progress is False:
        return None
    if progress is True:
        return print_progress
    if not callable(progress):
        raise InputError(f"progress must be None, True or callable(done, total, message), "
                         f"got {progress!r}")
    return progress


def report(progress: ProgressFn | None, done: int, total: int, message: str,
           level: int = logging.INFO) -> None:
    """Tell ``progress`` (if any) and the logger that ``done`` of ``total`` steps are done."""
    logger.log(level, "%s (%d/%d)", message, done, total)
    if progress is not None:
        progress(done, total, message)


def print_progress(done: int, total: int, message: str = "", file=None) -> None:
    """A text progress line on stderr, rewritten in place: ``message 4/10 (40%)``; the line
    ends when ``done == total``."""
    file = sys.stderr if file is None else file
    count = f"{done}/{total} ({100.0 * done / total:.0f}%)" if total else f"{done}"
    end = "\n" if total and done >= total else ""
    clear = "\x1b[K" if getattr(file, "isatty", lambda: False)() else ""
    text = f"{message} {count}" if message else count
    print(f"\r{text}{clear}", end=end, file=file, flush=True)
