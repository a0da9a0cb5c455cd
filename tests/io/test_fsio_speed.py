"""The file-system speed-ups of saving (``io/_fsio.py``) change no byte and leak nothing.

Oracles: the file written with both speed-ups switched off (byte comparison), the kernel's
own view of the descriptors and blocks of this process (``/proc/self/fd``, ``st_blocks``).
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import ltpda_py as lp
import ltpda_py.io._fsio as fsio

LINUX = os.uname().sysname == "Linux"


def _big(seed: int, n: int = 400_000) -> lp.TimeSeries:  # 3.2 MB of data: above the 1 MiB threshold
    return lp.TimeSeries(np.random.default_rng(seed).standard_normal(n), fs=10.0, units="m", name="big")


def _wait_released(timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while any(t.name == "ltpda-release" for t in threading.enumerate()):
        if time.monotonic() > end:
            raise AssertionError("a replaced file was not released")
        time.sleep(0.01)


def _deleted_fds(folder: Path) -> list[str]:
    out = []
    for fd in os.listdir("/proc/self/fd"):
        try:
            where = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if where.startswith(str(folder)) and where.endswith("(deleted)"):
            out.append(where)
    return out


def test_files_are_byte_identical_with_and_without_the_speed_ups(tmp_path, monkeypatch):
    a, b = tmp_path / "fast.nc", tmp_path / "plain.nc"
    first, second = _big(1), _big(2)
    lp.save(first, a)
    lp.save(second, a, overwrite=True)  # replaces a large file: held and released in the background
    monkeypatch.setattr(fsio, "_LARGE", 1 << 62)  # neither fallocate nor the background release
    lp.save(first, b)
    lp.save(second, b, overwrite=True)
    assert a.read_bytes() == b.read_bytes()
    assert a.stat().st_size == b.stat().st_size  # FALLOC_FL_KEEP_SIZE: the writes alone set the size
    back = lp.load(a)
    assert back.y.tobytes() == _big(2).y.tobytes()


@pytest.mark.skipif(not LINUX or not Path("/proc/self/fd").is_dir(), reason="needs Linux /proc")
def test_a_replaced_file_is_released_and_no_descriptor_is_left(tmp_path):
    path = tmp_path / "r.nc"
    lp.save(_big(3), path)
    for seed in (4, 5, 6):
        lp.save(_big(seed), path, overwrite=True)
    _wait_released()
    assert _deleted_fds(tmp_path) == []
    assert lp.load(path).y.tobytes() == _big(6).y.tobytes()


def test_save_works_where_fallocate_fails(tmp_path, monkeypatch):
    calls = []

    def refusing(fd, mode, offset, length):  # e.g. a file system without fallocate: EOPNOTSUPP
        calls.append((mode, offset, length))
        return -1

    monkeypatch.setattr(fsio, "_fallocate", refusing)
    path = tmp_path / "f.nc"
    lp.save(_big(7), path)
    assert calls and all(mode == 1 and length >= fsio._LARGE for mode, _, length in calls)
    assert lp.load(path).y.tobytes() == _big(7).y.tobytes()


@pytest.mark.skipif(not LINUX, reason="fallocate is Linux")
def test_reserve_allocates_blocks_without_changing_the_size(tmp_path):
    path = tmp_path / "x.bin"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fsio._reserve(fd, 0, 8 << 20)
        info = os.fstat(fd)
        if fsio._fallocate is False:
            pytest.skip("no fallocate64 in this libc")
        assert info.st_size == 0
        if info.st_blocks == 0:
            pytest.skip("this file system does not support fallocate (the hint is ignored)")
        assert info.st_blocks * 512 >= 8 << 20
        fsio._reserve(fd, 0, 1000)  # small writes: no system call, no blocks
    finally:
        os.close(fd)


def test_a_fifo_or_small_file_at_the_target_is_not_held(tmp_path):
    small = tmp_path / "small"
    small.write_bytes(b"x" * 100)
    assert fsio._hold_replaced(small) is None
    assert fsio._hold_replaced(tmp_path / "absent") is None
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "fifo"
        os.mkfifo(fifo)
        assert fsio._hold_replaced(fifo) is None  # O_NONBLOCK: no hang; not a regular file
    large = tmp_path / "large"
    large.write_bytes(b"\0" * (fsio._LARGE + 1))
    fd = fsio._hold_replaced(large)
    assert fd is not None
    fsio._release_later(fd)
    _wait_released()
    with pytest.raises(OSError):
        os.fstat(fd)
