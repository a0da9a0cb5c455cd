"""The content-addressed result cache (issue 14): verified reads, bounded size, concurrent writers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.exec import ResultCache

REPO = Path(__file__).resolve().parents[2]


def _obj(seed=1, n=1000):
    return lp.noise.white(fs=1.0, nsecs=n, sigma=1.0, seed=seed, units="m", name="n").psd(nfft=100)


def test_put_get_round_trip(tmp_path):
    c = ResultCache(tmp_path)
    a = _obj()
    assert c.get(a.history.node.id) is None and c.misses == 1
    c.put(a)
    b = c.get(a.history.node.id)
    np.testing.assert_array_equal(b.y, a.y)
    assert b.history.node.id == a.history.node.id and c.hits == 1
    assert a.history.node.id in c


def test_damaged_or_foreign_entries_are_dropped_not_returned(tmp_path):
    c = ResultCache(tmp_path)
    a, other = _obj(1), _obj(2)
    path = c.put(a)
    import h5py

    with h5py.File(path, "r+") as f:  # one stored value changed: the data hash no longer matches
        ys = []
        f.visit(lambda name: ys.append(name) if name.split("/")[-1] == "y" else None)
        f[ys[0]][3] += 1.0
    assert c.get(a.history.node.id) is None
    assert not path.exists()
    # an entry holding another node's result (a renamed file) is refused too
    src = c.put(other)
    src.rename(c.path(a.history.node.id))
    assert c.get(a.history.node.id) is None


def test_size_bound_evicts_least_recently_used(tmp_path):
    import os
    import time

    probe = ResultCache(tmp_path / "probe")
    one = probe.put(_obj(0)).stat().st_size
    c = ResultCache(tmp_path / "c", max_bytes=int(2.5 * one))
    objs = [_obj(s) for s in range(1, 5)]
    for i, o in enumerate(objs):
        p = c.put(o)
        os.utime(p, (time.time() - 100 + i, time.time() - 100 + i))
    assert c.size() <= c.max_bytes
    present = [o.history.node.id in c for o in objs]
    assert present == [False, False, True, True]


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="max_bytes"):
        ResultCache(tmp_path, max_bytes=0)
    c = ResultCache(tmp_path)
    with pytest.raises(ValueError, match="node_id"):
        c.get("../../etc/passwd")
    with pytest.raises(lp.LtpdaError, match="whole output"):
        c.put(lp.split(lp.noise.white(fs=1.0, nsecs=10, sigma=1.0, seed=1), times=[[0, 5], [5, 10]])[0])


WRITER = """
import sys, ltpda_py as lp
from ltpda_py.exec import ResultCache
c = ResultCache(sys.argv[1])
for rep in range(3):
    for seed in range(4):
        c.put(lp.noise.white(fs=1.0, nsecs=2000, sigma=1.0, seed=seed, units="m", name="n").psd(nfft=200))
"""


def test_concurrent_writers_leave_only_valid_entries(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path)], cwd=REPO, stderr=subprocess.PIPE,
                              text=True) for _ in range(3)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    c = ResultCache(tmp_path)
    for seed in range(4):
        ref = lp.noise.white(fs=1.0, nsecs=2000, sigma=1.0, seed=seed, units="m", name="n").psd(nfft=200)
        got = c.get(ref.history.node.id)
        assert got is not None
        np.testing.assert_array_equal(got.y, ref.y)
    assert not [p for p in tmp_path.rglob("*") if p.is_file() and p.name.startswith(".")]
