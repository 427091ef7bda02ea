"""Progress of long computations: one callback type and one logger.

Every long computation in kneestab takes ``progress``: ``None`` (silent), or a callable
``progress(done, total, message)``. ``message`` names the step under way (``"MCR bi (4/4):
Floquet optimum (IPOPT)"``), ``done`` is the work finished before it, of ``total`` (known up
front, so that the time left can be estimated; 0 when unknown); a last call has ``done ==
total``. ``done`` never decreases. A call with the same ``done`` as the one before reports a
detail of the step under way (an IPOPT iteration, a count of parameter sets), which a display
may show in place and a log may leave out.

Long jobs made of steps of different cost weight them by their measured cost
(:class:`Steps`), so that ``done / total`` is the fraction of the time spent, and hand a part
of their range to the studies they call (:func:`part`). Compile, fallback and progress
messages also go to ``logging.getLogger("kneestab")`` (at INFO for steps, DEBUG for details),
so an application can route them as it likes. Drawing a bar is the command line's business
(``kneestab.cli``); the library only reports.
"""
from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Iterable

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
    """Tell ``progress`` (if any) and the logger that ``done`` of ``total`` are done and
    ``message`` is under way."""
    logger.log(level, "%s (%d/%d)", message, done, total)
    if progress is not None:
        progress(done, total, message)


def part(progress: ProgressFn | None, start: int, span: int, total: int, prefix: str = "",
         *, advance: bool = True, own_end: bool = False) -> ProgressFn | None:
    """A callback for one part of a larger job: the part's ``(d, n, message)`` reaches
    ``progress`` as ``(start + span * d / n, total, prefix + message)``. ``advance=False``
    keeps ``done`` at ``start``: for details whose count says nothing about the time left
    (a solver's iterations, bounded only by its maximum). ``own_end``: the part's last call
    (``d == n``) is left out, the larger job reporting its next step there."""
    if progress is None:
        return None

    def inner(d: int, n: int, message: str) -> None:
        if own_end and n > 0 and d >= n:
            return
        moved = span * min(d, n) // n if advance and n > 0 else 0
        progress(start + moved, total, prefix + message)
    return inner


class Steps:
    """The steps of one job with their weights (measured cost in seconds, counted in tenths),
    the total known up front.

    ``start(name, message)`` reports the step ``name`` as under way, ``done`` the weight of
    the steps before it in the plan (so skipping steps keeps the count right), and returns a
    callback for the step's own progress (:func:`part`; ``advance`` as there) or None;
    ``finish(message)`` reports ``done == total``.
    """

    def __init__(self, progress: ProgressFn | None, steps: Iterable[tuple[str, int]]):
        self.progress = progress
        self.offset: dict[str, int] = {}
        self.weight: dict[str, int] = {}
        total = 0
        for name, weight in steps:
            if name in self.offset:
                raise ValueError(f"step {name!r} planned twice")
            self.offset[name], self.weight[name] = total, max(1, round(10 * weight))
            total += self.weight[name]
        self.total = total
        self.done = 0

    def start(self, name: str, message: str | None = None, *,
              advance: bool = True) -> ProgressFn | None:
        """Report step ``name`` as under way; its callback (None without ``progress``)."""
        self.done = max(self.done, self.offset[name])
        text = name if message is None else message
        report(self.progress, self.done, self.total, text)
        return part(self.progress, self.done, self.weight[name], self.total, text + ": ",
                    advance=advance)

    def within(self, name: str, prefix: str = "") -> ProgressFn | None:
        """The callback of step ``name`` for a study that reports its own steps (scaled
        into the step's weight), without reporting the step itself; the study's last call
        is left out (the next step follows at that point)."""
        self.done = max(self.done, self.offset[name])
        return part(self.progress, self.done, self.weight[name], self.total, prefix,
                    own_end=True)

    def finish(self, message: str = "done") -> None:
        """Report the job complete."""
        self.done = self.total
        report(self.progress, self.total, self.total, message)


def print_progress(done: int, total: int, message: str = "", file=None) -> None:
    """A text progress line on stderr, rewritten in place: ``message 4/10 (40%)``; the line
    ends when ``done == total``."""
    file = sys.stderr if file is None else file
    count = f"{done}/{total} ({100.0 * done / total:.0f}%)" if total else f"{done}"
    end = "\n" if total and done >= total else ""
    clear = "\x1b[K" if getattr(file, "isatty", lambda: False)() else ""
    text = f"{message} {count}" if message else count
    print(f"\r{text}{clear}", end=end, file=file, flush=True)
