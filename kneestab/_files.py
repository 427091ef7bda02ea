"""Atomic file output: a file is either complete or absent, never half-written; and reading a
text file with every failure as one ``TrialError`` naming the file."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data: bytes, mode: int | None = None) -> Path:
    """Write through a temporary file in the same folder, then ``os.replace``. ``mode``: the
    file's permissions (default: the usual ones, 0666 less the umask)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        # mkstemp makes 0600; give the usual mode, or the one asked for
        os.chmod(tmp, 0o666 & ~_umask() if mode is None else mode)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """``atomic_write_bytes`` of the UTF-8 text."""
    return atomic_write_bytes(path, text.encode())


def read_text_file(path, what: str = "text file") -> str:
    """The UTF-8 text of ``path`` (a byte-order mark dropped), or ``TrialError`` naming the
    file: missing, a folder, not UTF-8 (where), unreadable."""
    from kneestab.errors import TrialError
    path = Path(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            return fh.read()
    except FileNotFoundError:
        raise TrialError("no such file", file=path) from None
    except IsADirectoryError:
        raise TrialError(f"is a directory, not a {what}", file=path) from None
    except UnicodeDecodeError as exc:
        raise TrialError(f"is not a UTF-8 text file ({exc.reason} at byte {exc.start})",
                         file=path) from None
    except OSError as exc:
        raise TrialError(f"cannot be read ({exc.strerror})", file=path) from None


def jsonable(obj):
    """NaN/inf -> None, tuples and arrays -> lists, complex -> [re, im], NumPy scalars ->
    Python: strict JSON."""
    import math

    import numpy as np
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray) and obj.dtype.kind in "biuf":
        # NaN/inf -> None in one pass; tolist() gives Python numbers
        return (np.where(np.isfinite(obj), obj, None) if obj.dtype.kind == "f" else obj).tolist()
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (complex, np.complexfloating)):
        return [jsonable(obj.real), jsonable(obj.imag)]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def atomic_write_json(path, obj) -> Path:
    """Strict JSON (NaN and inf written as null)."""
    return atomic_write_text(path, json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")
