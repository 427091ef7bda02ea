"""Where the tests find the real C3D files of other labs (GPL-3 test data, never copied into
the project): ``$KNEESTAB_LAB_FILES``, else ``../shared/data/c3d`` beside the checkout. Tests
that read them are marked ``needs_lab_files`` and skip, saying where they looked, without."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

LAB_FILES = Path(os.environ.get("KNEESTAB_LAB_FILES")
                 or Path(__file__).resolve().parents[2] / "shared" / "data" / "c3d")

needs_lab_files = pytest.mark.skipif(
    not LAB_FILES.is_dir(), reason=f"the real C3D files are not in {LAB_FILES} (set "
    "KNEESTAB_LAB_FILES to their folder)")
