"""Corrupt C3D files (issue 12 §1): a truncated file is refused, naming the file and the frames
it holds; the counts on which ezc3d loops, allocates without end or crashes are refused before
ezc3d sees the file; every real file and every file kneestab writes still loads.

The corruptions below are those a fuzz of header and parameter bytes found (ezc3d 1.7.2): the
comments say what ezc3d does with each. None of these tests waits for ezc3d to loop.
"""
from __future__ import annotations

import math
import re
import signal
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

import kneestab
from kneestab.data import (
    KneeBendTrial,
    LegPressTrial,
    c3d_file,
    write_knee_bend_c3d,
    write_leg_press_c3d,
)
from kneestab.data.c3d_file import load_c3d
from kneestab.data.c3d_header import _Bytes, _parameters, check_c3d_layout
from kneestab.errors import TrialError
from tests.lab_files import LAB_FILES, needs_lab_files

ezc3d = pytest.importorskip("ezc3d")

#: the real files (GPL-3 test data, read in place, never copied into the project)
REAL_FILES = ("BTS.c3d", "FP_Type1.c3d", "Optotrak.c3d", "Qualisys.c3d", "Vicon.c3d")

TRUNCATED = r"the file is truncated \(an interrupted copy or export\?\)"

RATIO = 5          # analog samples per frame: 1 kHz analog, 200 Hz points
N = 401            # analog samples: (401 - 1) // 5 + 1 = 81 frames
FRAMES = 81
#: bytes of one frame of the knee bend below: 2 markers x 4 floats, then 6 platform and 2 EMG
#: channels x RATIO samples, floats
FRAME = 2 * 4 * 4 + (6 + 2) * RATIO * 4


@pytest.fixture(scope="module")
def own(tmp_path_factory) -> bytes:
    """A knee bend as kneestab writes it (force platform, two EMG channels)."""
    t = np.arange(N) / 1000.0
    _, X, _, FG = kneestab.knee_bend(N, cycles=0.6)
    emg = {"vastus_lateralis": np.sin(np.arange(N)) * 1e-4, "biceps_femoris": np.zeros(N)}
    path = write_knee_bend_c3d(KneeBendTrial("bend", t, X, FG, 70.0, emg),
                               tmp_path_factory.mktemp("own") / "bend.c3d")
    return path.read_bytes()


def _data_start(raw: bytes) -> int:
    """Byte offset of the first frame: the header's word 9 (a 1-based block)."""
    return (struct.unpack_from("<H", raw, 16)[0] - 1) * 512


def _write(tmp_path, raw: bytes, name: str = "cut.c3d") -> Path:
    path = tmp_path / name
    path.write_bytes(raw)
    return path


def _refused(path: Path, match: str) -> TrialError:
    with pytest.raises(TrialError, match=match) as info:
        load_c3d(path)
    assert info.value.file == str(path) and str(path) in str(info.value)
    return info.value


# --- truncated copies -------------------------------------------------------------------------
def test_own_file_loads_whole(own, tmp_path):
    data = load_c3d(_write(tmp_path, own, "bend.c3d"))
    assert data.pts.shape[2] == FRAMES and data.analogs.shape[2] == FRAMES * RATIO
    assert len(own) >= _data_start(own) + FRAMES * FRAME  # (the writer pads to a whole block)


@pytest.mark.parametrize("cut,match", [
    (1, r"is not a readable C3D file: its second byte is not the C3D key 0x50"),
    (100, rf"is not a readable C3D file: it ends at byte 100, inside its 512-byte header; "
          rf"{TRUNCATED}"),
    (511, rf"it ends at byte 511, inside its 512-byte header; {TRUNCATED}"),
    (512, rf"it ends at byte 512, before its parameter section \(block 2\); {TRUNCATED}"),
    (600, rf"is not a readable C3D file: it ends at byte 600, inside its parameter section "
          rf"\(blocks 2-\d+\); {TRUNCATED}"),
    (1500, rf"it ends at byte 1500, inside its parameter section .*; {TRUNCATED}"),
])
def test_own_file_cut_in_header_or_parameters(own, tmp_path, cut, match):
    assert cut < _data_start(own)
    _refused(_write(tmp_path, own[:cut]), match)


@pytest.mark.parametrize("where", ["data start", "one byte of data", "inside frame 11",
                                   "half the file", "after frame 40", "last byte missing"])
def test_own_file_cut_in_data(own, tmp_path, where):
    start = _data_start(own)
    end = start + FRAMES * FRAME
    cut = {"data start": start, "one byte of data": start + 1,
           "inside frame 11": start + 10 * FRAME + 7, "half the file": len(own) // 2,
           # a cut between two frames at a multiple of 64 bytes (as here) is a copy's
           "after frame 40": start + 40 * FRAME, "last byte missing": end - 1}[where]
    assert start <= cut < end
    err = _refused(_write(tmp_path, own[:cut]),
                   rf"has {(cut - start) // FRAME} of {FRAMES} frames \(the header says frames "
                   rf"1\.\.{FRAMES}[;)].*; {TRUNCATED}")
    assert ("past the end of the file" in str(err)) == (cut == start)


def test_a_cut_between_frames_is_refused_too(tmp_path):
    """A file that ends on a whole frame is as truncated as one cut inside a frame (ezc3d's
    test file Optotrak.c3d is one: 29 of 1149 frames)."""
    t = np.arange(500) / 1000.0
    press = LegPressTrial("press", t, 0.62 + 0.1 * t, 1500 + 0 * t, 85.0, math.radians(30.0),
                          "concentric", {})
    raw = write_leg_press_c3d(press, tmp_path / "press.c3d", point_rate=100.0,
                              force="force").read_bytes()
    frame = 2 * 4 * 4 + 1 * 10 * 4                  # 2 markers, 1 channel x 10 samples
    cut = _data_start(raw) + 21 * frame
    _refused(_write(tmp_path, raw[:cut]), rf"has 21 of 50 frames .*{TRUNCATED}")
    _refused(_write(tmp_path, raw[:cut - 1], "short.c3d"), rf"has 20 of 50 frames .*{TRUNCATED}")


def test_files_kneestab_ships_pass_the_check():
    demo = sorted((Path(kneestab.__file__).parent / "demo" / "data").glob("*.c3d"))
    assert demo
    for path in demo:
        layout = check_c3d_layout(path)
        assert path.stat().st_size >= layout.data_start + layout.n_frames * layout.frame_bytes


def test_processor_types_byte_order_and_floats():
    """1.0 as Intel (little-endian IEEE), MIPS (big-endian IEEE) and DEC (VAX F: the 16-bit
    halves swapped and 4 times the IEEE value) store it."""
    assert _Bytes(struct.pack("<f", 1.0), "<").float32(0) == 1.0
    assert _Bytes(struct.pack(">f", 1.0), ">").float32(0) == 1.0
    assert _Bytes(b"\x80\x40\x00\x00", "<", dec=True).float32(0) == 1.0
    assert _Bytes(b"\x80\xc0\x00\x00", "<", dec=True).float32(0) == -1.0


# --- the real files ---------------------------------------------------------------------------
@needs_lab_files
@pytest.mark.parametrize("name", REAL_FILES)
def test_every_real_file_loads(name):
    path = LAB_FILES / name
    if name == "Optotrak.c3d":  # itself short: 29 whole frames of the 1149 its header says
        _refused(path, rf"has 29 of 1149 frames .*{TRUNCATED}")
        return
    layout = check_c3d_layout(path)
    data = load_c3d(path)
    n = data.pts.shape[2]
    assert n > 1 and data.pts.shape[1] == layout.points and n == layout.n_frames


@needs_lab_files
@pytest.mark.parametrize("name", REAL_FILES)
@pytest.mark.parametrize("where", ["header", "parameters", "first frame", "half"])
def test_truncated_real_files_are_refused(name, where, tmp_path):
    raw = (LAB_FILES / name).read_bytes()
    start = _data_start(raw)
    cut = {"header": 300, "parameters": (raw[0] - 1) * 512 + 100, "first frame": start + 100,
           "half": len(raw) // 2}[where]
    err = _refused(_write(tmp_path, raw[:cut], name), TRUNCATED)
    if where in ("first frame", "half"):
        assert re.search(r"has \d+ of \d+ frames \(", str(err))


# --- counts on which ezc3d loops, allocates without end or crashes ----------------------------
def _patched(raw: bytes, edits) -> bytes:
    """``raw`` with the values of parameters ``(group, name)`` or header bytes (int) replaced."""
    params = _parameters("", _Bytes(raw), (raw[0] - 1) * 512 + 4)
    out = bytearray(raw)
    for where, value in edits:
        pos = where if isinstance(where, int) else params[where].pos
        out[pos:pos + len(value)] = value
    return bytes(out)


def _desc_length_byte(raw: bytes, key) -> int:
    p = _parameters("", _Bytes(raw), (raw[0] - 1) * 512 + 4)[key]
    return p.pos + p.count * abs(p.type)


I16, F32 = (lambda v: struct.pack("<h", v)), (lambda v: struct.pack("<f", v))


@pytest.mark.parametrize("edits,match", [
    # ezc3d: 7.5 s building 5 million analog samples per frame, then an error
    ([(("ANALOG", "RATE"), F32(1e9))], r"its header and parameters claim 2 points and 8 analog "
     r"channels x 5000000 samples per frame, 160000032 bytes per frame, more than the whole "
     r"file"),
    # ezc3d: 4 s building 50000 empty samples per frame, then 81 frames of nonsense
    ([(("ANALOG", "USED"), I16(0)), (("ANALOG", "RATE"), F32(1e7))],
     r"ANALOG:RATE / POINT:RATE gives 50000 analog samples per frame \(with no analog channel\)"),
    # ezc3d: 2^64 points or channels per frame (vector::_M_default_append)
    ([(("POINT", "USED"), I16(-1))], r"POINT:USED is -1; the file is corrupt"),
    ([(("ANALOG", "USED"), I16(-32768))], r"ANALOG:USED is -32768"),
    # ezc3d: a negative rate cast to size_t (vector::_M_default_append)
    ([(("POINT", "RATE"), F32(-100.0))], r"9223372036854775808 samples per frame"),
    # ezc3d: 81 frames without a word, from a seek to byte -512
    ([(16, struct.pack("<H", 0))], r"its header puts the data in block 0, not after the "
     r"parameter section \(block 2\)"),
    # ezc3d: an out-of-range error; POINT:FRAMES 30000: the 81 frames there are, silently
    ([(16, struct.pack("<H", 65535))], rf"has 0 of {FRAMES} frames .*its data would start at "
     r"byte 33553409, past the end of the file"),
    ([(("POINT", "FRAMES"), I16(30000))], rf"has \d+ of 30000 frames \(POINT:FRAMES says 30000 "
     rf"frames\); {TRUNCATED}"),
])
def test_absurd_counts_are_refused_before_ezc3d(own, tmp_path, edits, match):
    _refused(_write(tmp_path, _patched(own, edits)), match)


def test_absurd_parameter_sections_are_refused_before_ezc3d(own, tmp_path):
    labels = _parameters("", _Bytes(own), (own[0] - 1) * 512 + 4)[("POINT", "LABELS")]
    n_dims = labels.pos - len(labels.dims) - 1
    cases = [
        # ezc3d: loops over the label's 127 dimensions (killed after 12 s)
        ([(n_dims, b"\x7f")], r"parameter 'LABELS' .* has 127 dimensions"),
        # ezc3d: segmentation fault (indexes the first of no dimensions)
        ([(n_dims, b"\x00")], r"parameter 'LABELS' \(byte \d+\) has 0 dimensions"),
        ([(n_dims, b"\xff")], r"parameter 'LABELS' \(byte \d+\) has -1 dimensions"),
        # ezc3d: a description of length -1 is a 4 GB string: segmentation fault
        ([(_desc_length_byte(own, ("POINT", "USED")), b"\xff")],
         r"the entry 'USED' \(byte \d+\) has a description of length -1"),
        ([(own[0] * 512 - 512 + 3, b"\x00")], r"its processor type is 0"),
    ]
    for i, (edits, match) in enumerate(cases):
        _refused(_write(tmp_path, _patched(own, edits), f"bad{i}.c3d"),
                 rf"is not a readable C3D file: {match}")


def test_absurd_frame_count(own, tmp_path):
    """POINT:FRAMES -1 (more than 65535 frames) and a long count of 10^9 frames: 179 GB."""
    c = ezc3d.c3d(str(_write(tmp_path, own, "bend.c3d")))
    c.add_parameter("POINT", "LONG_FRAMES", [1e9])
    c.write(str(tmp_path / "long.c3d"))
    raw = _patched((tmp_path / "long.c3d").read_bytes(), [(("POINT", "FRAMES"), I16(-1))])
    _refused(_write(tmp_path, raw), r"is not a readable C3D file: POINT:LONG_FRAMES says "
             r"1000000000 frames, 179 GB of data \(more than a C3D file can hold; the file has "
             r"\d+ bytes\); the frame count is corrupt")


# --- the probe --------------------------------------------------------------------------------
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_probe_reports_a_crash(own, tmp_path, monkeypatch):
    monkeypatch.setattr(c3d_file, "_PROBE", f"import os\nos.kill(os.getpid(), {signal.SIGSEGV})\n")
    _refused(_write(tmp_path, own, "bend.c3d"), rf"is not a readable C3D file \(ezc3d crashed "
             rf"parsing it: signal {signal.SIGSEGV}\); the file is corrupt")


def test_probe_time_limit_grows_with_the_file(own, tmp_path, monkeypatch):
    monkeypatch.setattr(c3d_file, "_PROBE", "import time\ntime.sleep(60)\n")
    monkeypatch.setattr(c3d_file, "C3D_PROBE_TIMEOUT", 0.2)
    monkeypatch.setattr(c3d_file, "C3D_PROBE_SECONDS_PER_MB", 10.0)
    limit = 0.2 + 10.0 * len(own) / 1e6
    _refused(_write(tmp_path, own, "bend.c3d"), rf"ezc3d did not finish parsing it in "
             rf"{limit:.3g} s\); the file is corrupt")

