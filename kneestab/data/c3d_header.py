"""The layout of a C3D file read in pure Python, before ezc3d parses it: the header, the
parameter section and the size of the data section, against the size of the file.

Why pure Python, before ezc3d: ezc3d (1.7) reads past the end of a file without a word (the
first half of a recording loads as a shorter recording) and trusts every count it reads. A
negative POINT:USED or ANALOG:USED becomes 2^64 values per frame, an ANALOG:RATE of 10^9
millions of samples per frame, a parameter of 127 dimensions 10^18 loops, a negative
description length a 4 GB string; it then loops, allocates until it fails, or crashes, and
in the child-process probe that is a timeout or a signal, not an answer. Reading a few kB
here, every count bounded by the size of the file, says in a millisecond what is wrong.

The format (C3D.org, "The C3D File Format User Guide"; ezc3d's Header.cpp, Parameters.cpp,
Group.cpp, Parameter.cpp, Data.cpp and ezc3d.cpp read it so):

* 512-byte blocks, numbered from 1. The header is block 1: byte 1 is the first block of the
  parameter section, byte 2 the key 0x50; then 16-bit words: 2 points, 3 analog values per
  frame, 4 and 5 the first and last frame (1-based, so at most 65535), 6 the interpolation
  gap, 7-8 the scale factor (a float; negative: the data are 32-bit floats, positive: 16-bit
  integers times the factor), 9 the first block of the data, 10 analog samples per frame,
  11-12 the frame rate.
* The parameter section: byte 3 is its number of blocks, byte 4 the processor type, which
  also sets the byte order of the header's words: 84 Intel (little-endian, IEEE floats),
  85 DEC (little-endian, VAX floats: the two 16-bit halves swapped, read as IEEE, are 4
  times the value), 86 MIPS (big-endian, IEEE). Entries follow from byte 5: name length
  (int8; negative: locked; 0: end), id (int8; negative: a group, positive: a parameter of
  that group), the name, the offset of the next entry (uint16, counted from its own first
  byte; 0: the last entry); a group then has a description (length byte, text); a parameter
  has a type (int8: -1 char, 1 byte, 2 int16, 4 float), a number of dimensions (int8), one
  byte per dimension, the values (the product of the dimensions times |type| bytes), a
  description. ezc3d reads the length bytes as signed and refuses an entry that does not end
  where the previous one's offset points.
* The data start at the header's word 9 (POINT:DATA_START repeats it; ezc3d reads the
  header's). Frame after frame: POINT:USED points of 4 values (x, y, z, residual) then
  ANALOG:USED channels times ANALOG:RATE / POINT:RATE samples; a value is a float32 if the
  scale factor is negative, else an int16 (ezc3d takes the points' storage from POINT:SCALE,
  the analogs' from the header's scale factor).
* The frame count: ezc3d takes POINT:FRAMES when it is not 0, else the header's first..last
  frame. POINT:FRAMES is an int16 (above 32767 stored unsigned; 65535, i.e. -1, for "more
  than 65535", as ezc3d writes it), two 16-bit words (low, high) or a float; long recordings
  also give TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD (two words each, Vicon) or
  POINT:LONG_FRAMES (a float, Qualisys).

A file shorter than its data section is truncated, wherever it ends: inside a frame or between
two (ezc3d's own test file Optotrak.c3d holds 29 of the 1149 frames its header and POINT:FRAMES
claim, and is refused with that count - which part of the capture is missing the file cannot
say, so reading what is there would be a guess).
"""
from __future__ import annotations

import math
import mmap
import struct
from dataclasses import dataclass
from pathlib import Path

from kneestab.errors import TrialError

BLOCK = 512
#: processor-type byte of the parameter section -> (name, struct byte order)
PROCESSORS = {84: ("Intel", "<"), 85: ("DEC", "<"), 86: ("MIPS", ">")}
#: C3D readers address a file with signed 32-bit byte offsets (ezc3d casts its positions to
#: int): a frame count that needs a larger file is corrupt, not a long recording
MAX_FILE_BYTES = 2**31 - 1
_TRUNCATED = "the file is truncated (an interrupted copy or export?)"
_CORRUPT = "the file is corrupt; export it again from the capture software"
#: a count above this, read from a size_t cast of a corrupt value, stands for "no limit"
_HUGE = 2**63


class _End(Exception):
    """A read past the end of the file (at ``pos``)."""

    def __init__(self, pos: int):
        self.pos = pos


class _Bytes:
    """The file's bytes read in the byte order and float format of its processor type."""

    def __init__(self, buf, order: str = "<", dec: bool = False):
        self.buf, self.size, self.order, self.dec = buf, len(buf), order, dec

    def take(self, pos: int, n: int) -> bytes:
        if pos < 0 or pos + n > self.size:
            raise _End(pos)
        return self.buf[pos:pos + n]

    def unpack(self, fmt: str, pos: int):
        return struct.unpack(self.order + fmt, self.take(pos, struct.calcsize(fmt)))[0]

    def float32(self, pos: int) -> float:
        raw = self.take(pos, 4)
        if not self.dec:
            return struct.unpack(self.order + "f", raw)[0]
        return struct.unpack("<f", raw[2:4] + raw[0:2])[0] / 4.0


@dataclass(frozen=True)
class _Param:
    type: int            # -1 char, 1 byte, 2 int16, 4 float
    dims: tuple
    pos: int             # byte offset of the first value

    @property
    def count(self) -> int:
        return math.prod(self.dims)  # no dimension: a scalar


@dataclass(frozen=True)
class C3DLayout:
    """What the header and the parameters of a C3D file say about its data section."""
    processor: str
    data_start: int            # byte offset of the first frame
    points: int                # per frame, as ezc3d reads them (POINT:USED)
    analog_channels: int       # ANALOG:USED
    analog_per_frame: int      # samples per channel and frame
    point_value_bytes: int     # 4 (float32) or 2 (int16)
    analog_value_bytes: int
    n_frames: int | None       # frames the file claims (None: it does not say)
    claim: str                 # where that count is written, for messages

    @property
    def frame_bytes(self) -> int:
        """Bytes of one frame: the points' 4 values, then every analog sample."""
        return (4 * self.points * self.point_value_bytes
                + self.analog_channels * self.analog_per_frame * self.analog_value_bytes)


def check_c3d_layout(path) -> C3DLayout:
    """The layout of the C3D file ``path``; TrialError (naming the file) if the file is
    truncated, or if a count in its header or parameters cannot be true for a file of its
    size (those are the files on which ezc3d loops, allocates without end or crashes)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            size = fh.seek(0, 2)
            if size == 0:
                raise TrialError("is not a readable C3D file: it is empty", file=path)
            with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
                return _layout(path, buf)
    except OSError as exc:
        raise TrialError(f"cannot be read ({exc.strerror or exc})", file=path) from None
    except TrialError as exc:  # raised while reading: the message is all there is to show
        raise exc from None


def _fail(path, what: str, why: str = _CORRUPT):
    return TrialError(f"is not a readable C3D file: {what}; {why}", file=path)


def _layout(path: Path, buf) -> C3DLayout:
    size = len(buf)
    if size < 2 or buf[1] != 0x50:
        raise _fail(path, "its second byte is not the C3D key 0x50",
                    "is it a C3D file? (a C3D file starts with a 512-byte header)")
    if size < BLOCK:
        raise _fail(path, f"it ends at byte {size}, inside its {BLOCK}-byte header", _TRUNCATED)
    param_block = buf[0]
    if param_block < 2:
        raise _fail(path, f"its header puts the parameter section in block {param_block} "
                          "(block 1 is the header)")
    p0 = (param_block - 1) * BLOCK
    if size < p0 + 4:
        raise _fail(path, f"it ends at byte {size}, before its parameter section (block "
                          f"{param_block})", _TRUNCATED)
    n_blocks, proc_byte = buf[p0 + 2], buf[p0 + 3]
    if proc_byte not in PROCESSORS:
        raise _fail(path, f"its processor type is {proc_byte} (byte {p0 + 4}; 84 Intel, "
                          "85 DEC or 86 MIPS)")
    processor, order = PROCESSORS[proc_byte]
    rd = _Bytes(buf, order, dec=processor == "DEC")
    last_block = param_block + max(n_blocks, 1) - 1
    try:
        params = _parameters(path, rd, p0 + 4)
    except _End as end:
        if size < last_block * BLOCK:
            raise _fail(path, f"it ends at byte {size}, inside its parameter section (blocks "
                              f"{param_block}-{last_block})", _TRUNCATED) from None
        raise _fail(path, f"a parameter entry at byte {end.pos + 1} runs past the end of the "
                          f"file ({size} bytes)") from None
    h = {name: rd.unpack("H", 2 * (word - 1))
         for name, word in (("first", 4), ("last", 5), ("data", 9), ("per_frame", 10))}
    scale = rd.float32(12)
    if h["data"] <= param_block:
        raise _fail(path, f"its header puts the data in block {h['data']}, not after the "
                          f"parameter section (block {param_block})")
    layout = _data_layout(path, rd, params, h, scale, processor)
    _check_size(path, layout, size)
    return layout


def _parameters(path: Path, rd: _Bytes, pos: int) -> dict:
    """{(group, name): _Param, group: None} of the parameter section whose first entry is
    at ``pos``, walked as ezc3d walks it, every length checked before anything is read."""
    groups, entries = {}, {}
    while True:
        n_name = rd.unpack("b", pos)
        if n_name == 0:
            break
        gid = rd.unpack("b", pos + 1)
        if gid == 0:
            raise _fail(path, f"the parameter entry at byte {pos + 1} has group id 0")
        q = pos + 2 + abs(n_name)
        name = rd.take(pos + 2, abs(n_name)).split(b"\0")[0].decode("latin-1")
        offset = rd.unpack("H", q)
        nxt = q + offset if offset else 0
        q += 2
        if gid < 0:
            groups[-gid] = name
        else:
            p_type, n_dims = rd.unpack("b", q), rd.unpack("b", q + 1)
            if p_type not in (-1, 1, 2, 4):
                raise _fail(path, f"parameter {name!r} (byte {pos + 1}) has type {p_type} "
                                  "(-1, 1, 2 or 4)")
            if n_dims < 0 or (n_dims == 0 and p_type == -1):
                # ezc3d indexes the first dimension of these without checking: undefined
                raise _fail(path, f"parameter {name!r} (byte {pos + 1}) has {n_dims} "
                                  "dimensions")
            dims = tuple(rd.take(q + 2, n_dims))
            # ezc3d loops over the dimensions before a 0 although they hold no value
            loops = math.prod(dims[:dims.index(0)]) if 0 in dims else 0
            if loops > rd.size:
                raise _fail(path, f"parameter {name!r} (byte {pos + 1}) has {n_dims} "
                                  f"dimensions; ezc3d would loop {loops:.3g} times over them")
            q += 2 + n_dims
            p = _Param(p_type, dims, q)
            q += p.count * abs(p_type)
            if q > rd.size:  # checked before ezc3d loops over up to 255^127 values
                raise _End(p.pos)
            entries[(gid, name)] = p
        n_desc = rd.unpack("b", q)
        if n_desc < 0:  # ezc3d would allocate a 4 GB string
            raise _fail(path, f"the entry {name!r} (byte {pos + 1}) has a description of "
                              f"length {n_desc}")
        end = q + 1 + n_desc
        rd.take(q + 1, n_desc)
        if nxt and nxt != end:
            raise _fail(path, f"the parameter entry {name!r} (byte {pos + 1}) ends at byte "
                              f"{end + 1} but points to the next entry at byte {nxt + 1}")
        if not nxt:
            break
        pos = nxt
    out = dict.fromkeys(groups.values())
    out.update({(groups.get(gid, ""), name): p for (gid, name), p in entries.items()})
    return out


def _values(rd: _Bytes, p: _Param, n: int = 1) -> list:
    """The first ``n`` values of a numeric parameter (fewer if it has fewer)."""
    if p.type == 4:
        return [rd.float32(p.pos + 4 * i) for i in range(min(n, p.count))]
    fmt = {1: "b", 2: "h"}.get(p.type)
    if fmt is None:
        return []
    return [rd.unpack(fmt, p.pos + p.type * i) for i in range(min(n, p.count))]


def _size_t(x: float) -> int:
    """``static_cast<size_t>(x)`` as ezc3d does it, a wrapped or undefined result as _HUGE."""
    if not math.isfinite(x) or x <= -1 or x >= _HUGE:
        return _HUGE
    return int(x)


def _data_layout(path, rd, params, h, scale, processor) -> C3DLayout:
    """Points, analog channels and samples per frame and the frame count as ezc3d derives
    them (ezc3d.cpp, updateHeader: the parameters win over the header)."""

    def first(group, name, default):
        p = params.get((group, name))
        if p is None:
            return default
        vals = _values(rd, p)
        if not vals:
            raise _fail(path, f"{group}:{name} has no value")
        return vals[0]

    counts = {}
    for group in ("POINT", "ANALOG"):
        used = first(group, "USED", 0)
        if not 0 <= used < 2**15:
            raise _fail(path, f"{group}:USED is {used:g}")
        counts[group] = int(used)
    point_rate, analog_rate = first("POINT", "RATE", 0.0), first("ANALOG", "RATE", 0.0)
    per_frame = h["per_frame"]
    if _size_t(point_rate) == 0:
        per_frame = 1
    else:
        ratio = _size_t(analog_rate / point_rate)
        # (SHADOW's files leave ANALOG:RATE unset: ezc3d keeps the header's 1)
        if ratio != per_frame and not (per_frame == 1 and "SHADOW" in params):
            per_frame = ratio
    n_frames, claim = _frame_count(rd, params, h)
    return C3DLayout(
        processor=processor, data_start=(h["data"] - 1) * BLOCK, points=counts["POINT"],
        analog_channels=counts["ANALOG"] if per_frame else 0, analog_per_frame=per_frame,
        point_value_bytes=4 if first("POINT", "SCALE", -1.0) < 0 else 2,
        analog_value_bytes=4 if scale < 0 else 2, n_frames=n_frames, claim=claim)


def _frame_count(rd, params, h) -> tuple[int | None, str]:
    """(frames the file claims, where that is written); (None, "") if it does not say."""
    first, last = h["first"], h["last"]
    header = (last - first + 1, f"the header says frames {first}..{last}")
    if last < first:
        header = (None, "")
    p = params.get(("POINT", "FRAMES"))
    if p is None or p.type == -1:
        return header
    vals = _values(rd, p, 2)
    if p.type == 4:
        n = _size_t(vals[0]) if vals else 0
    else:  # one word (unsigned), or two words: low, high
        words = [v & 0xFFFF for v in vals]
        n = words[0] + (words[1] << 16 if len(words) == 2 and p.count == 2 else 0)
    if n == 0:
        return header
    if n == 0xFFFF and p.count == 1:  # 65535, or ezc3d's "more than 65535": the header's
        # last frame is then 65535 too, or a long count says how many
        claims = [c for c in [header, *_long_counts(rd, params)] if c[0] is not None]
        if not claims:
            return None, ""
    else:
        claims = [(n, f"POINT:FRAMES says {n} frames")]
    n, claim = max(claims)
    if header[0] == n:
        claim = header[1]
    return n, claim


def _long_counts(rd, params) -> list:
    """Frame counts of long recordings: TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD (two
    16-bit words each), POINT:LONG_FRAMES (float)."""
    out = []
    fields = [params.get(("TRIAL", f"ACTUAL_{x}_FIELD")) for x in ("START", "END")]
    if all(p is not None and p.type == 2 and p.count == 2 for p in fields):
        start, end = ((w[0] & 0xFFFF) + ((w[1] & 0xFFFF) << 16)
                      for w in (_values(rd, p, 2) for p in fields))
        if end >= start:
            out.append((end - start + 1, f"TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD say "
                                         f"frames {start}..{end}"))
    p = params.get(("POINT", "LONG_FRAMES"))
    if p is not None and p.type == 4 and p.count:
        n = _size_t(_values(rd, p)[0])
        out.append((n, f"POINT:LONG_FRAMES says {n} frames"))
    return out


def _check_size(path: Path, lay: C3DLayout, size: int) -> None:
    """Refuse a frame larger than the file, more empty analog samples than ezc3d can build,
    a frame count no file can hold and a data section the file does not hold."""
    frame = lay.frame_bytes
    if lay.points == 0 and lay.analog_channels == 0:  # ezc3d reads no frame
        return
    what = (f"{lay.points} points and {lay.analog_channels} analog channels x "
            f"{lay.analog_per_frame} samples per frame")
    if frame > size:
        raise _fail(path, f"its header and parameters claim {what}, {frame} bytes per "
                          f"frame, more than the whole file ({size} bytes)",
                    "they are corrupt, or the file is truncated")
    held = max(size - lay.data_start, 0)
    frames_read = held // frame if lay.n_frames is None else min(held // frame, lay.n_frames)
    if lay.analog_channels == 0 and frames_read * lay.analog_per_frame > max(size, 2**20):
        # with no channel, ezc3d still builds ANALOG:RATE / POINT:RATE empty samples per
        # frame, about 1 us each, which no byte of the file bounds: more than one per byte
        # (and than 2^20, a second) is a corrupt rate
        raise _fail(path, f"ANALOG:RATE / POINT:RATE gives {lay.analog_per_frame} analog "
                          "samples per frame (with no analog channel)")
    if lay.n_frames is None:
        return
    need = lay.data_start + lay.n_frames * frame
    if need > MAX_FILE_BYTES:
        raise _fail(path, f"{lay.claim}, {need / 2**30:.3g} GB of data (more than a C3D "
                          f"file can hold; the file has {size} bytes)",
                    "the frame count is corrupt")
    if size >= need:
        return
    where = "" if held else (f"; its data would start at byte {lay.data_start + 1}, past "
                             "the end of the file")
    raise TrialError(f"has {held // frame} of {lay.n_frames} frames ({lay.claim}{where}); "
                     f"{_TRUNCATED}", file=path)
