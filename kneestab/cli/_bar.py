"""The command line's display of progress: the library's ``progress(done, total, message)``
(``kneestab._progress``) drawn on stderr.

On a terminal: one tqdm bar, rewritten in place, with the step under way, the percentage and
the time spent and left (``compare: MCR bi (4/4): Floquet optimum (IPOPT) 62%|####  |
[05:10<03:05]``); the estimate is the time spent scaled by ``total / done``, the steps being
weighted by their measured cost. Elsewhere (a pipe, a log file, CI): one plain line per step
that took a second or more, written when the step is done, with its time, the share of the
work done and the time left (``compare: MCR bi (4/4): Floquet optimum (IPOPT)  (2.1 min;
62%, ~3 min left)``), and one line at the end with the whole time; no details (an IPOPT
iteration is a detail: the same ``done`` and a message that extends its step's); a failed
step's error is the last line. ``--quiet`` shows nothing. Only the command line imports
tqdm.
"""
from __future__ import annotations

import shutil
import sys
import time

#: set by ``--quiet`` (kneestab.cli.main): no progress, no notes
QUIET = False
#: off a terminal, a step is written if it took this long (s); the end always is
LINE_AFTER = 1.0
#: the bar on the terminal now, if any (warnings are written above it)
_active = None


def isatty(stream) -> bool:
    """Whether ``stream`` is a terminal (False for anything without ``isatty``)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):   # no isatty, or closed
        return False


def took(seconds: float) -> str:
    """``0.4 s``, ``12 s``, ``3.5 min``."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def left(seconds: float) -> str:
    """``~40 s`` below two minutes, else ``~7 min``."""
    if seconds < 120:
        return f"~{max(1, round(seconds))} s"
    return f"~{round(seconds / 60)} min"


class Progress:
    """``progress(done, total, message)`` for a long library call, shown on ``stream``
    (default stderr) under ``label``. Use as a context manager, so that the bar is closed
    when the call ends or fails."""

    def __init__(self, label: str, *, stream=None, quiet: bool | None = None,
                 interval: float = 0.2):
        self.label = label
        self.interval = interval  # s between redraws of the bar
        self.stream = stream
        self.quiet = QUIET if quiet is None else quiet
        self.bar = None
        self.last = None          # off a terminal: (message, text, start) of the step
        self.start = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __call__(self, done: int, total: int, message: str) -> None:
        if self.quiet:
            return
        stream = sys.stderr if self.stream is None else self.stream
        if self.start is None:
            self.start = time.monotonic()
        text = f"{self.label}: {message}" if self.label else message
        if isatty(stream):
            self._draw(stream, done, total, text)
        else:
            self._line(stream, done, total, message, text)

    def _draw(self, stream, done: int, total: int, text: str) -> None:
        global _active
        from tqdm import tqdm
        # the bar's fixed part " 100%|############| [00:00<00:00]" is 33 characters; one
        # more keeps the line off the last column, where a terminal would wrap it
        width = shutil.get_terminal_size((100, 24)).columns - 34
        first = text.splitlines()[0] if text else ""
        desc = first if len(first) <= width else first[:max(10, width - 1)] + "…"
        if self.bar is None:
            self.bar = tqdm(total=total or None, file=stream, smoothing=0, leave=False,
                            dynamic_ncols=True, mininterval=self.interval, miniters=0,
                            desc=desc, bar_format="{desc} {percentage:3.0f}%|{bar:12}| "
                                                  "[{elapsed}<{remaining}]")
            _active = self.bar
        if total and self.bar.total != total:
            self.bar.total = total
        self.bar.set_description_str(desc, refresh=False)
        if done > self.bar.n:
            self.bar.update(done - self.bar.n)   # redraws (the description too)
        elif time.time() - self.bar.last_print_t >= self.interval:
            self.bar.refresh()                   # a detail: the same count, a new text
        if total and done >= total:
            self.close()

    def _line(self, stream, done: int, total: int, message: str, text: str) -> None:
        finished = bool(total) and done >= total
        now = time.monotonic()
        if not finished and self.last is not None and (
                message == self.last[0] or message.startswith(self.last[0] + ": ")):
            return                                        # a detail of the step under way
        if self.last is not None and now - self.last[2] >= LINE_AFTER:
            step, text_then, began = self.last        # written when done, with its time
            count = f"{100 * done / total:.0f}%" if total else ""
            if total and 0 < done < total:
                count += f", {left((now - self.start) * (total - done) / done)} left"
            print(f"{text_then}  ({took(now - began)}{'; ' + count if count else ''})",
                  file=stream, flush=True)
        self.last = None if finished else (message, text, now)
        if finished:
            print(f"{text} ({took(now - self.start)})", file=stream, flush=True)

    def close(self) -> None:
        """End the bar (if drawn), leaving the terminal line empty."""
        global _active
        if self.bar is not None:
            self.bar.close()
            if _active is self.bar:
                _active = None
            self.bar = None


def note(text: str) -> None:
    """A note of the command line on stderr (silenced by ``--quiet``)."""
    if not QUIET:
        write(text)


def write(text: str) -> None:
    """``text`` as a line of stderr, above the bar if one is drawn."""
    if _active is not None:
        _active.write(text, file=sys.stderr)
    else:
        print(text, file=sys.stderr, flush=True)


def echo(text: str) -> None:
    """``text`` as a line of stdout, above the bar if one is drawn."""
    if _active is not None:
        _active.write(text, file=sys.stdout)
    else:
        print(text, flush=True)
