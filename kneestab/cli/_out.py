"""The output folder (or file) of a subcommand, checked before any work is done.

Every report module declares the files it may write (``FILES``, glob patterns). A folder that
already holds such files from an earlier run is refused - new results beside stale ones would
read as one run - unless ``--overwrite``, which removes exactly those files and nothing else.
"""
from __future__ import annotations

import os
from pathlib import Path

from kneestab.errors import InputError


def prepare_out(out, patterns, overwrite: bool) -> Path:
    """Check ``out`` (a folder, or a path where one can be created, writable), refuse or
    (``overwrite``) remove the files matching ``patterns`` left by an earlier run."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder; give a folder")
    _writable(out, out)
    if not out.is_dir():
        return out
    stale = sorted({p for pattern in patterns for p in out.glob(pattern) if p.is_file()})
    if stale and not overwrite:
        names = ", ".join(p.name for p in stale[:6]) + (" ..." if len(stale) > 6 else "")
        raise InputError(f"--out {out}: holds {len(stale)} file(s) of an earlier run ({names}); "
                         "give --overwrite to replace them, or another --out")
    for p in stale:
        p.unlink()
    return out


def prepare_out_file(path, overwrite: bool) -> Path:
    """Check an output file's place before any work: a folder that can be written, and no
    file of that name unless ``overwrite``."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"--out {path}: is a folder; give a file name")
    if path.exists() and not overwrite:
        raise InputError(f"--out {path}: exists; give --overwrite to replace it, or another "
                         "--out")
    _writable(path.parent, path)
    return path


def _writable(folder: Path, out: Path) -> None:
    existing = folder
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"--out {out}: cannot write into {existing}; give another place")


def add_out_arguments(parser, default: str) -> None:
    """``--out``, ``--overwrite`` and ``--format`` (the figures' formats: ``args.format`` a
    list such as ``["png", "svg"]``, None for the default PNG)."""
    parser.add_argument("--out", default=default, help="output folder")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the files of an earlier run in --out (only the files "
                        "kneestab writes there are removed)")
    parser.add_argument("--format", action="extend", type=figure_formats, metavar="FORMAT",
                        help="figure format: png (300 dpi), svg or pdf; several as "
                        "--format png --format svg or png,svg (default png)")


def command_line() -> str:
    """The command line that is running, as a shell would take it back (``kneestab analyze
    bend.csv --out r``), for the reports to say what made them."""
    import shlex
    import sys
    prog = sys.argv[0] if sys.argv else "kneestab"
    name = Path(prog).name
    prog = "kneestab" if name in ("kneestab", "__main__.py", "kneestab.exe") else prog
    return shlex.join([prog, *sys.argv[1:]])


def figure_formats(text: str) -> list[str]:
    """``--format``'s value: one format or several separated by commas."""
    import argparse

    from kneestab.report.bundle import figure_formats as check
    try:
        return list(check(text))
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
