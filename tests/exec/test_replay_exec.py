"""Replay through the cache and the executors: bit-identical to serial replay (issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import TamperError
from ltpda_py.exec import ResultCache, replay_with
from ltpda_py.exec.replay import plan
from ltpda_py.exec.transport import from_payload, to_payload


def _file(tmp_path):
    n = lp.noise.white(fs=10.0, nsecs=400.0, sigma=1.0, seed=4, units="m", name="n")
    a = (n * 2.0).with_name("a")
    b = n.psd(nfft=200).with_name("b")          # independent branches of one graph
    parts = lp.split(a, times=[[0.0, 100.0], [100.0, 200.0]])
    c = (parts[0] + parts[1].timeshift(-100.0)).with_name("c") if hasattr(parts[1], "timeshift") else parts[0]
    lp.save(lp.Collection([a, b, c.with_name("c")]), tmp_path / "r.nc")
    return list(lp.load(tmp_path / "r.nc").values())


def test_serial_replay_with_cache_skips_work(tmp_path):
    objs = _file(tmp_path)
    cache = ResultCache(tmp_path / "cache", min_seconds=0.0)
    first = replay_with(objs, cache=cache)
    assert all(diff is None for _, _, diff in first)
    order, cached = plan([o.history.node for o in objs], cache)
    assert order == [] and cached == {o.history.node.id for o in objs}
    second = replay_with(objs, cache=cache)
    for (_, new1, _), (_, new2, d2) in zip(first, second):
        assert d2 is None
        np.testing.assert_array_equal(new1.y, new2.y)


def test_changed_stored_data_is_reported(tmp_path):
    objs = _file(tmp_path)
    # an object whose data differ from what its history makes (as if edited in memory)
    bad = objs[0]._replace(y=np.asarray(objs[0].y) + 1.0)._with_history(objs[0].history)
    (_, _, diff), = replay_with([bad])
    assert diff and "not bit-identical" in diff


def test_payload_round_trip_and_tamper(tmp_path):
    objs = _file(tmp_path)
    coll = lp.Collection(objs)
    back = from_payload(to_payload(coll))
    for k in coll.names:
        np.testing.assert_array_equal(back[k].y, coll[k].y)
        assert back[k].history.node.id == coll[k].history.node.id
    p = to_payload(objs[1])
    p["nodes"][0]["params_json"] = p["nodes"][0]["params_json"].replace("4", "5")
    with pytest.raises(TamperError):
        from_payload(p)
    with pytest.raises(TamperError, match="not an ltpda_py object payload"):
        from_payload({"format": "pickle"})


@pytest.mark.slow
def test_dask_replay_is_bit_identical_to_serial(tmp_path, dask_executor):
    objs = _file(tmp_path)
    serial = replay_with(objs)
    parallel = replay_with(objs, executor=dask_executor, cache=ResultCache(tmp_path / "c"))
    for (stored, s_new, s_diff), (_, p_new, p_diff) in zip(serial, parallel):
        assert s_diff is None and p_diff is None
        assert p_new.history.node.id == stored.history.node.id
        for key, arr in s_new._data_arrays().items():
            assert arr.tobytes() == p_new._data_arrays()[key].tobytes()
