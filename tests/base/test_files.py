"""Files are written atomically: a run killed mid-write leaves the old file or the new one,
never a part of either (issue 6, §4)."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from kneestab._files import atomic_write_bytes, atomic_write_json

WRITER = """
import sys
from kneestab._files import atomic_write_bytes
path, size = sys.argv[1], int(sys.argv[2])
blocks = [bytes([65 + k]) * size for k in range(2)]
print("ready", flush=True)
k = 0
while True:                      # alternate two large contents until killed
    atomic_write_bytes(path, blocks[k % 2])
    k += 1
"""


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.05, 0.2, 0.5])
def test_a_killed_writer_leaves_a_whole_file(tmp_path, delay):
    target = tmp_path / "report.bin"
    size = 20_000_000
    atomic_write_bytes(target, b"O" * size)           # the old file
    with subprocess.Popen([sys.executable, "-c", WRITER, str(target), str(size)],
                          stdout=subprocess.PIPE, text=True) as proc:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    data = target.read_bytes()
    assert len(data) == size and data in (b"O" * size, b"A" * size, b"B" * size)


def test_json_is_strict_and_replaces_atomically(tmp_path):
    path = atomic_write_json(tmp_path / "r.json", {"a": float("nan"), "b": [1.0, float("inf")]})
    assert path.read_text().replace(" ", "").replace("\n", "") == '{"a":null,"b":[1.0,null]}'
    atomic_write_json(path, {"a": 2})
    assert '"a": 2' in path.read_text()
    assert not list(tmp_path.glob(".*.tmp"))          # no temporary files left behind
