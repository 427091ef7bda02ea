"""kneestab's settings from the environment, read in this one place.

==================  =========================================================================
``KNEESTAB_CACHE``  folder of the compiled kernels (default ``$XDG_CACHE_HOME/kneestab``, else
                    ``~/.cache/kneestab``; without a home, a per-user temporary folder)
``KNEESTAB_BACKEND`` ``compiled``, ``interpreter`` or ``auto`` (default: compiled, CasADi's
                    interpreter with a warning when compiling is impossible)
``KNEESTAB_THREADS`` a positive integer: at most this many threads per kernel call (default:
                    every core)
``CC``              the C compiler command (default ``cc``, then ``gcc``, on ``PATH``)
``XDG_CACHE_HOME``  where the default cache folder goes (``$XDG_CACHE_HOME/kneestab``)
==================  =========================================================================

Each function reads the variable when called, so a change (a test, a notebook) takes effect on
the next call; a bad value raises :class:`kneestab.errors.ConfigError` naming the variable and
what it accepts, which the command line reports in one line.
"""
from __future__ import annotations

import os
import shlex
import shutil
from pathlib import Path

from kneestab.errors import ConfigError

#: the package's version: its one home (pyproject.toml reads it, kneestab.__version__ is it)
VERSION = "0.2.0"

BACKENDS = ("auto", "compiled", "interpreter")


def _get(name: str) -> str:
    return os.environ.get(name, "").strip()


def backend_choice() -> str:
    """``KNEESTAB_BACKEND``: "auto" (unset or empty), "compiled" or "interpreter"."""
    choice = _get("KNEESTAB_BACKEND").lower() or "auto"
    if choice not in BACKENDS:
        raise ConfigError(f"KNEESTAB_BACKEND={choice!r}: use 'compiled' or 'interpreter' (or "
                          "leave it unset for 'auto')")
    return choice


#: the cores this process may run on (its CPU affinity where there is one), asked once
#: (a system call; thread_limit runs per kernel call, some 10^6 times in a parameter-space
#: study)
CORES = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
         else os.cpu_count() or 1)


def thread_limit() -> int:
    """``KNEESTAB_THREADS``: the cap on threads per kernel call (default: the core count)."""
    text = _get("KNEESTAB_THREADS")
    if not text:
        return CORES
    try:
        limit = int(text)
    except ValueError:
        limit = 0
    if limit < 1:
        raise ConfigError(f"KNEESTAB_THREADS={text!r} must be a positive integer (or unset "
                          "for all cores)")
    return limit


def cache_setting() -> Path | None:
    """``KNEESTAB_CACHE`` as a path, None when unset."""
    text = _get("KNEESTAB_CACHE")
    return Path(text).expanduser() if text else None


def xdg_cache_home() -> str | None:
    """``XDG_CACHE_HOME`` (the user's cache folder by the XDG convention), None when unset."""
    return _get("XDG_CACHE_HOME") or None


def compiler() -> list[str] | None:
    """``CC`` split into words (``CC="ccache gcc"``), else ``cc`` or ``gcc`` on ``PATH``;
    None if there is none."""
    text = _get("CC")
    if text:
        try:
            return shlex.split(text)
        except ValueError as exc:
            raise ConfigError(f"CC={text!r} is not a command line: {exc}") from None
    found = shutil.which("cc") or shutil.which("gcc")
    return [found] if found else None
