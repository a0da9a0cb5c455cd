"""Pipelines and sweeps read known results from the cache (issue 14)."""

from __future__ import annotations

import numpy as np

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.exec import ResultCache, sweep, using_cache
from ltpda_py.pipeline import run_pipeline


def test_recorded_calls_read_the_cache():
    import tempfile

    c = ResultCache(tempfile.mkdtemp(), min_seconds=0.0)
    with using_cache(c):
        a = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, seed=9).psd(nfft=100)
    assert c.hits == 0
    with using_cache(c):
        b = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, seed=9).psd(nfft=100)
        other = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, seed=10)
    assert c.hits == 2 and other.history.source is None  # a new computation is computed, not read
    assert b.history.node.id == a.history.node.id and b.y.tobytes() == a.y.tobytes()
    again = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, seed=9)  # outside: no cache
    assert c.hits == 2 and again.history.source is None


def test_second_pipeline_run_comes_from_the_cache(tmp_path, tiny_pipeline):
    import shutil

    c = ResultCache(tmp_path / "cache", min_seconds=0.0)
    first = run_pipeline(tiny_pipeline, {"sigma": 2.0}, tmp_path / "a", store=c)
    n_first = c.hits
    shutil.rmtree(tmp_path / "cache" / "index")  # no whole run to read: the nodes are read one by one
    second = run_pipeline(tiny_pipeline, {"sigma": 2.0}, tmp_path / "b", store=c)
    assert n_first == 0 and c.hits > 0 and c.run_hits == 0
    third = run_pipeline(tiny_pipeline, {"sigma": 2.0}, tmp_path / "c", store=c)  # the whole run is read
    assert c.run_hits == 1
    for other in (second, third):
        for key in first["results"].names:
            x, y = first["results"][key], other["results"][key]
            assert x.history.node.id == y.history.node.id
            for name, arr in x._data_arrays().items():
                np.testing.assert_array_equal(arr, y._data_arrays()[name])
    assert main(["replay", str(tmp_path / "b" / "results.nc")]) == 0
    assert main(["replay", str(tmp_path / "c" / "results.nc")]) == 0


def test_cli_run_and_replay_with_cache(tmp_path, tiny_pipeline, capsys):
    args = ["run", str(tiny_pipeline), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")]
    assert main(args) == 0
    assert main(args) == 0
    assert main(["replay", str(tmp_path / "o" / "results.nc"), "--cache", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    assert "cache" in out and "objects replayed" in out


def test_sweep_with_cache_reads_member_results(tmp_path, tiny_pipeline):
    kw = {"grid": {"sigma": [1.0, 2.0]}, "keys": ["rms"], "cache": ResultCache(tmp_path / "c", min_seconds=0.0)}
    a = sweep(tiny_pipeline, out=tmp_path / "s1", **kw)
    before = len(list((tmp_path / "c").rglob("*.nc")))
    b = sweep(tiny_pipeline, out=tmp_path / "s2", **kw)
    assert a["rms"].value.tobytes() == b["rms"].value.tobytes() and before > 0
    member = lp.load(tmp_path / "s2" / "member_0001" / "results.nc")
    first = lp.load(tmp_path / "s1" / "member_0001" / "results.nc")
    assert member["rms"].history.node.id == first["rms"].history.node.id
    assert len(list((tmp_path / "c").rglob("*.nc"))) == before  # nothing new to keep
