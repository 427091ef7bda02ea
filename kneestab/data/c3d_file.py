"""What a C3D file holds, read with ezc3d: parameters, labels and units, the hip and ankle
markers, analog channels and force platforms, and one time base for them.

The file is loaded once (:func:`load_c3d`) after a child process has parsed it (ezc3d crashes
the interpreter on some corrupt files). These are the pieces the two C3D trial readers in
:mod:`kneestab.data.c3d_read` share; they are a module of their own because C3D reading as a
whole is over 600 lines.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kneestab._validate import finite
from kneestab.data.trials import ANKLE_LABELS, FORCE_UNITS, HIP_LABELS, LENGTH_UNITS, import_ezc3d
from kneestab.errors import InputError, TrialError


def param_value(params, group, name, default=None):
    """Value of the C3D parameter ``group:name``, or ``default`` if absent."""
    try:
        return params[group][name]["value"]
    except KeyError:
        return default


def _labels(params, group) -> list[str]:
    out = list(param_value(params, group, "LABELS", []) or [])
    group_params = params[group] if group in params else {}
    i = 2
    while f"LABELS{i}" in group_params:
        out.extend(param_value(params, group, f"LABELS{i}", []) or [])
        i += 1
    return [str(s).strip() for s in out]


def plates_used(params) -> int:
    """Force platforms in the file (FORCE_PLATFORM:USED; 0 if absent)."""
    if "FORCE_PLATFORM" not in params:
        return 0
    used = np.ravel(np.asarray(param_value(params, "FORCE_PLATFORM", "USED", []), dtype=float))
    return int(used[0]) if used.size else 0


def _match_label(labels: list[str], wanted: str) -> list[int]:
    exact = [i for i, s in enumerate(labels) if s == wanted]
    if exact:
        return exact
    w = wanted.lower()
    loose = [i for i, s in enumerate(labels) if s.lower() == w]
    if loose:
        return loose
    return [i for i, s in enumerate(labels) if s.split(":")[-1].strip().lower() == w]


def pick_label(path, labels, wanted, candidates, what: str, option: str) -> int:
    """Index of the ``what`` label ``wanted`` (option ``option``), else of the one default found."""
    listing = ", ".join(repr(s) for s in labels) or "(none)"
    if wanted is not None:
        hits = _match_label(labels, str(wanted))
        if not hits:
            raise TrialError(f"unknown {what} label (option {option}); labels in the file: "
                             f"{listing}", file=path, label=str(wanted))
        if len(hits) > 1:
            raise TrialError(f"{what} label matches {len(hits)} channels "
                             f"({', '.join(labels[i] for i in hits)}); give the exact label",
                             file=path, label=str(wanted))
        return hits[0]
    found = []
    for cand in candidates:
        for i in _match_label(labels, cand):
            if i not in found:
                found.append(i)
    if not found:
        raise TrialError(f"no {what} marker found by the default labels "
                         f"({', '.join(candidates)}); choose one with {option}=<label>; "
                         f"labels in the file: {listing}", file=path)
    if len(found) > 1:
        raise TrialError(f"several {what} markers match the default labels "
                         f"({', '.join(labels[i] for i in found)}); choose one with "
                         f"{option}=<label>", file=path)
    return found[0]


def unit_factor(path, unit: str, table: dict, what: str, label: str, default: str) -> float:
    """Factor to SI of ``unit`` (a key of ``table``; ``default`` if blank)."""
    u = (unit or "").strip()
    if not u:
        return table[default]
    key = u.lower()
    if key not in table:
        raise TrialError(f"{what} unit {u!r} is not supported (expected one of "
                         f"{', '.join(table)})", file=path, label=label)
    return table[key]


@dataclass
class C3DData:
    """One C3D file as loaded by ezc3d (read once, then handed to the trial readers)."""
    path: Path
    c3d: object
    params: object
    pts: np.ndarray
    residuals: np.ndarray
    analogs: np.ndarray
    first_frame: int
    #: frames (i0, i1) of the file kept by :func:`crop`; None: all
    cut: tuple[int, int] | None = None


def load_c3d(path) -> C3DData:
    """Load a C3D file once: its layout checked in pure Python first (a truncated file, or
    counts on which ezc3d loops or allocates without end, are refused in milliseconds: see
    :mod:`kneestab.data.c3d_header`), then the child-process probe (:func:`_probe_c3d`)."""
    from kneestab.data.c3d_header import check_c3d_layout
    ezc3d = import_ezc3d()
    path = Path(path)
    if not path.is_file():
        raise TrialError("no such file" if not path.exists() else "is not a file", file=path)
    check_c3d_layout(path)
    _probe_c3d(path)
    try:
        c3d = ezc3d.c3d(str(path))
        params = c3d["parameters"]
        pts = np.asarray(c3d["data"]["points"], dtype=float)
        residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=float)
        analogs = np.asarray(c3d["data"]["analogs"], dtype=float)
        first_frame = int(c3d["header"]["points"]["first_frame"])
    except Exception as exc:  # ezc3d raises OSError/ValueError/RuntimeError on bad files
        raise TrialError(f"is not a readable C3D file ({type(exc).__name__}: {exc})",
                         file=path) from None
    return C3DData(path, c3d, params, pts, residuals, analogs, first_frame)


#: seconds a child process may take to parse a C3D file (see ``_probe_c3d``): this, plus
#: C3D_PROBE_SECONDS_PER_MB per MB of the file. Measured (ezc3d 1.7.2, two shared cores): the
#: child needs 0.55-0.65 s for the 2.25 MB Vicon.c3d, 0.4 s of it starting Python and importing
#: ezc3d; ezc3d parses Vicon.c3d in 0.12-0.17 s (0.07 s/MB) and BTS.c3d, with its six force
#: platforms, in 0.22-0.35 s (0.25 s/MB). The limit (9.5 s for Vicon.c3d) leaves a margin of
#: over 10 for a loaded machine; the files that made ezc3d loop are refused before it runs.
C3D_PROBE_TIMEOUT = 5.0
C3D_PROBE_SECONDS_PER_MB = 2.0
_PROBE = ("import sys, ezc3d\n"
          "c = ezc3d.c3d(sys.argv[1])\n"
          "try:\n"
          "    ezc3d.ezc3d.ForcePlatforms(c.c3d_swig).forcePlatforms()\n"
          "except Exception:\n"
          "    pass\n")


def _probe_c3d(path: Path) -> None:
    """Parse the file once in a child process: ezc3d (1.7) crashes the interpreter with a
    segmentation fault on some corrupt parameter sections, instead of raising. A child killed
    by a signal (or taking too long) becomes a TrialError; a Python exception in the child is
    left to the reader in this process, which reports it. The time limit grows with the
    file's size; the corruptions known to make ezc3d loop never reach it (``load_c3d``
    refuses them first)."""
    import subprocess
    import sys
    if not sys.executable:  # embedded interpreter: no child to ask
        return
    timeout = C3D_PROBE_TIMEOUT + C3D_PROBE_SECONDS_PER_MB * path.stat().st_size / 1e6
    try:
        child = subprocess.run([sys.executable, "-c", _PROBE, str(path)],
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise TrialError(f"is not a readable C3D file (ezc3d did not finish parsing it in "
                         f"{timeout:.3g} s); the file is corrupt", file=path) from None
    if child.returncode < 0:
        raise TrialError(f"is not a readable C3D file (ezc3d crashed parsing it: signal "
                         f"{-child.returncode}); the file is corrupt", file=path)


@dataclass
class _Points:
    rate: float
    labels: list
    n_frames: int
    i_hip: int
    i_ank: int
    hip: np.ndarray      # 3 x frames, m (NaN where the residual marks the marker invalid)
    ankle: np.ndarray


def c3d_points(data: C3DData, hip, ankle) -> _Points:
    """The point rate and labels and the hip and ankle markers (m) of a loaded C3D."""
    path, params, pts, residuals = data.path, data.params, data.pts, data.residuals
    point_rate = float(np.ravel(param_value(params, "POINT", "RATE", [0.0]))[0])
    labels = _labels(params, "POINT")
    n_frames = pts.shape[2] if pts.ndim == 3 else 0
    if not labels or n_frames == 0:
        raise TrialError("has no marker data (POINT group empty)", file=path)
    if not point_rate > 0:
        raise TrialError(f"POINT:RATE must be > 0 Hz, got {point_rate:g}", file=path)
    if n_frames < 2:
        raise TrialError("has only one frame; a trial needs at least two", file=path)
    if pts.ndim != 3 or pts.shape[0] < 3 or pts.shape[1] < len(labels):
        raise TrialError(f"POINT:LABELS names {len(labels)} markers, but the file's data "
                         f"hold {pts.shape[1] if pts.ndim == 3 else 0}; the file is corrupt",
                         file=path)
    units = list(param_value(params, "POINT", "UNITS", []) or [])
    scale = unit_factor(path, units[0] if units else "", LENGTH_UNITS, "POINT", "POINT:UNITS",
                        "mm")
    i_hip = pick_label(path, labels, hip, HIP_LABELS, "hip", "hip")
    i_ank = pick_label(path, labels, ankle, ANKLE_LABELS, "ankle", "ankle")
    if i_hip == i_ank:
        raise TrialError("hip and ankle are the same marker", file=path, label=labels[i_hip])
    xyz = {}
    for key, i in (("hip", i_hip), ("ankle", i_ank)):
        m = pts[:3, i, :] * scale
        if residuals.shape[:2] == (1, pts.shape[1]):
            m = np.where(residuals[0, i] < 0, np.nan, m)
        xyz[key] = m
    return _Points(point_rate, labels, n_frames, i_hip, i_ank, xyz["hip"], xyz["ankle"])


@dataclass
class _Analogs:
    labels: list
    units: list
    n: int              # analog samples
    rate: float
    ratio: int          # analog samples per frame (0: no analog data)
    listing: str


def c3d_analogs(data: C3DData, n_frames: int) -> _Analogs:
    """Analog labels, units, sample count, rate and samples per frame of a loaded C3D."""
    params, analogs = data.params, data.analogs
    a_labels = _labels(params, "ANALOG")
    a_units = [str(u).strip() for u in (param_value(params, "ANALOG", "UNITS", []) or [])]
    a_units += [""] * (len(a_labels) - len(a_units))
    n_analog = analogs.shape[2] if analogs.ndim == 3 and analogs.shape[1] else 0
    analog_rate = (float(np.ravel(param_value(params, "ANALOG", "RATE", [0.0]))[0])
                   if n_analog else 0.0)
    listing = ", ".join(repr(s) for s in a_labels) or "(none)"
    if n_analog:
        ratio = n_analog // n_frames
        if ratio < 1 or ratio * n_frames != n_analog:
            raise TrialError(f"has {n_analog} analog samples for {n_frames} frames; expected a "
                             "whole number per frame", file=data.path)
    else:
        ratio = 0
    return _Analogs(a_labels, a_units, n_analog, analog_rate, ratio, listing)


def auto_force(path, params, an: _Analogs, candidates, what: str) -> str:
    """force="auto": "platform" if the file has one, else the first analog channel with one
    of the ``candidates`` labels."""
    if plates_used(params) > 0:
        return "platform"
    hits = [lab for lab in candidates if _match_label(an.labels, lab)]
    if not hits:
        raise TrialError(f"has no force platform and no analog channel labelled "
                         f"{', '.join(candidates)}; give {what} as force=<analog label>; "
                         f"analog labels: {an.listing}", file=path)
    return hits[0]


def c3d_platform(data: C3DData, an: _Analogs, platform, what: str) -> np.ndarray:
    """Force (N, lab frame, 3 x analog samples) of force platform ``platform`` (1-based)."""
    return c3d_plates_sum(data, an, [platform], what)


def c3d_plates_sum(data: C3DData, an: _Analogs, plates, what: str) -> np.ndarray:
    """Force (N, lab frame, 3 x analog samples) summed over the force platforms ``plates``
    (1-based): the whole ground reaction force when each foot stands on its own plate.
    ezc3d computes every platform in one call, made once here."""
    path = data.path
    if not an.n:
        raise TrialError(f"has no analog data, so no force platform; the {what} is required",
                         file=path)
    used = plates_used(data.params)
    if used < 1:
        raise TrialError(f"has no force platform (FORCE_PLATFORM:USED = 0); give the {what} "
                         f"as force=<analog label>; analog labels: {an.listing}", file=path)
    for platform in plates:
        if not 1 <= int(platform) <= used:
            raise TrialError(f"platform {platform} requested, but the file has {used} force "
                             "platform(s) (numbered from 1)", file=path)
    ezc3d = import_ezc3d()
    try:
        every = ezc3d.ezc3d.ForcePlatforms(data.c3d.c3d_swig).forcePlatforms()
        chosen = {p: ezc3d.c3d.PlatForm(every[int(p) - 1]) for p in plates}
    except Exception as exc:
        raise TrialError(f"force platform(s) {', '.join(map(str, plates))} cannot be read "
                         f"({type(exc).__name__}: {exc})", file=path) from None
    total = 0.0
    for p, plate in chosen.items():
        f_scale = unit_factor(path, plate["unit_force"], FORCE_UNITS, "force platform",
                              f"platform {p}", "n")
        total = total + np.asarray(plate["force"], dtype=float) * f_scale
    if data.cut:  # ezc3d computes the plates over the whole file
        total = total[:, data.cut[0] * an.ratio:data.cut[1] * an.ratio]
    return total


def c3d_analog_force(data: C3DData, an: _Analogs, force) -> tuple[np.ndarray, str]:
    """The force (N) on the analog channel labelled ``force``, and its label."""
    if not an.n:
        raise TrialError("has no analog channels; force must name one", file=data.path,
                         label=str(force))
    j = pick_label(data.path, an.labels, str(force), (), "force analog", "force")
    f_scale = unit_factor(data.path, an.units[j], FORCE_UNITS, "force", an.labels[j], "n")
    return data.analogs[0, j] * f_scale, an.labels[j]


def time_base(rate, data: C3DData, pt: _Points, an: _Analogs, X_frames, channels: dict):
    """One time base: t, X and the analog ``channels`` (``rate=`` of
    :func:`~kneestab.data.c3d_read.read_knee_bend_c3d`)."""
    first_frame, ratio = data.first_frame, an.ratio
    t_frames = (first_frame + np.arange(pt.n_frames)) / pt.rate
    if rate == "analog" and an.n:
        n = (pt.n_frames - 1) * ratio + 1
        t = (first_frame + np.arange(n) / ratio) / pt.rate
        from kneestab.data.processing import resample
        X = resample(t_frames, X_frames, t, method="cubic")
        X[::ratio] = X_frames          # exact at the frames
        out = {k: v[:n].copy() for k, v in channels.items()}
    elif rate in ("points", "analog"):
        t, X = t_frames, X_frames
        out = {k: (v[::ratio].copy() if ratio else v) for k, v in channels.items()}
    else:
        raise InputError(f"rate must be 'analog' or 'points', got {rate!r}")
    return t, X, out


def crop(data: C3DData, start: float | None, end: float | None) -> C3DData:
    """The frames of ``data`` whose time (first_frame + i) / POINT:RATE lies in [start, end]
    (s; None: the recording's first or last frame), the analog samples of those frames with
    them; the first frame number moves with the cut."""
    if start is None and end is None:
        return data
    n_frames = data.pts.shape[2] if data.pts.ndim == 3 else 0
    rate = float(np.ravel(param_value(data.params, "POINT", "RATE", [0.0]))[0])
    if n_frames < 2 or not rate > 0:
        return data  # the readers report the missing markers or rate
    t = (data.first_frame + np.arange(n_frames)) / rate
    lo = t[0] if start is None else finite("start (s)", start)
    hi = t[-1] if end is None else finite("end (s)", end)
    if not lo < hi:
        raise InputError(f"start ({lo:g} s) must come before end ({hi:g} s)")
    keep = np.flatnonzero((t >= lo - 1e-9) & (t <= hi + 1e-9))
    if keep.size < 2:
        raise TrialError(f"start={lo:g} s, end={hi:g} s keep {keep.size} frame(s); the "
                         f"recording spans {t[0]:g}-{t[-1]:g} s", file=data.path)
    i0, i1 = int(keep[0]), int(keep[-1]) + 1
    analogs = data.analogs
    if analogs.ndim == 3 and analogs.shape[2]:
        ratio = analogs.shape[2] // n_frames
        analogs = analogs[:, :, i0 * ratio:i1 * ratio]
    residuals = data.residuals[:, :, i0:i1] if data.residuals.ndim == 3 else data.residuals
    base = data.cut[0] if data.cut else 0
    return C3DData(data.path, data.c3d, data.params, data.pts[:, :, i0:i1], residuals, analogs,
                   data.first_frame + i0, (base + i0, base + i1))

