"""kneestab derive: regenerate generated/ from derivations/ (a source checkout only)."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def add_arguments(parser) -> None:
    """The options of ``kneestab derive``."""
    parser.add_argument("out", nargs="*", help="output folder (default: generated/)")


def source_root() -> Path:
    """The checkout this kneestab runs from: the folder holding kneestab/ and, in a source
    checkout, derivations/ (this file is kneestab/cli/derive.py)."""
    return Path(__file__).resolve().parents[2]


def run(args) -> int:
    """Run ``kneestab derive``; returns the exit status."""
    import subprocess

    from kneestab.errors import KneestabError
    root = source_root()
    if not (root / "derivations" / "__main__.py").exists():
        raise KneestabError("kneestab derive needs a source checkout: derivations/ is not "
                            "installed with the package")
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    return subprocess.run([sys.executable, "-m", "derivations", *args.out], cwd=root,
                          env=env).returncode
