"""Issue 14's done-when chain at a small scale: an EH1 sweep on Dask gives the bits of the serial
sweep, every member is found in the repository by its parameters, and a second run of the same
sweep comes from the cache (``benchmarks/sweep_done_when.py`` runs it with 100 members)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import ltpda_py as lp
from ltpda_py.exec import ResultCache, member_settings, sweep
from ltpda_py.lpf.exchange.solve import caller_blas_solve
from ltpda_py.lpf.forces import force_block, force_block_v1, force_block_v2, force_block_v3, gain_matrix

EH1 = Path(__file__).resolve().parents[2] / "pipelines" / "eh1_heater_experiment.py"
SMALL = {"mesh": 0.046, "total": 2000.0, "duration": 1000.0, "period": 500.0}  # seconds per member
VARY = {"amplitude": "uniform:0.005:0.015", "optics.eps_eh": "uniform:0.03:0.05"}


def _member_query(settings: dict) -> list[dict]:
    """A member's settings as repository node criteria: they enter two different operations."""
    return [{"op": "lpf.heater_inputs", "params": {"amplitude": settings["amplitude"]}},
            {"op": "lpf.force_block", "params": {"optics.eps_eh": settings["optics.eps_eh"]}}]


@pytest.mark.slow
def test_eh1_sweep_on_dask_repository_and_cache(tmp_path, dask_executor):
    pytest.importorskip("sqlalchemy")
    from ltpda_py.repo import Repository

    kw = {"samples": 3, "seed": 5, "vary": VARY, "base": SMALL, "keys": ["snr_a_x", "P_for_snr"],
          "member_figures": False, "plot": False, "name": "eh1mc"}
    serial = sweep(EH1, out=tmp_path / "serial", **kw)
    repo = Repository(tmp_path / "repo")
    cache = ResultCache(tmp_path / "cache")
    dask = sweep(EH1, out=tmp_path / "dask", executor=dask_executor, repository=repo,
                 submit=["snr_a_x", "P_for_snr", "F_x"], cache=cache, **kw)
    # 1. the same bits as serial execution: every column and the whole history
    assert dask.names == serial.names
    for key in serial.names:
        assert dask[key].value.tobytes() == serial[key].value.tobytes(), key
    assert dask.history.node.id == serial.history.node.id
    member = lp.load(tmp_path / "dask" / "member_0001" / "results.nc")
    twin = lp.load(tmp_path / "serial" / "member_0001" / "results.nc")
    for key in ("F_x", "tau_z_RM", "T_EH+X_00", "asd_a_x"):
        assert member[key].y.tobytes() == twin[key].y.tobytes(), key
    # 2. every member is found in the repository by its parameters (and only that member)
    settings = member_settings(samples=3, seed=5, vary=VARY)
    for i, s in enumerate(settings):
        found = repo.search(experiment="eh1mc", nodes=_member_query(s))
        assert sorted(e.name for e in found) == ["F_x", "P_for_snr", "snr_a_x"]
        assert {e.keywords for e in found} == {("sweep", f"member_{i:04d}")}
        assert json.loads(found[0].description) == s
        snr = repo.get(next(e.id for e in found if e.name == "snr_a_x"))
        assert float(snr.value) == serial["snr_a_x"].value[i]
    # 3. a second run of the same sweep comes from the cache, with the same bits: every member's
    #    run is read whole (its verified results file), none is computed
    entries = sorted(p for p in (tmp_path / "cache").rglob("*") if p.is_file())
    assert len(list((tmp_path / "cache").glob("runs/*/*.nc"))) == 3
    again = sweep(EH1, out=tmp_path / "again", executor=dask_executor, cache=cache, **kw)
    stats = [m["cache"] for m in json.loads((tmp_path / "again" / "sweep.json").read_text())["members"]]
    first = [m["cache"] for m in json.loads((tmp_path / "dask" / "sweep.json").read_text())["members"]]
    assert [a["run"] for a in first] == ["miss"] * 3 and [b["run"] for b in stats] == ["hit"] * 3
    assert all(b["hits"] == b["misses"] == 0 for b in stats)  # no node was looked up, none computed
    assert sorted(p for p in (tmp_path / "cache").rglob("*") if p.is_file()) == entries  # nothing new to keep
    again_member = lp.load(tmp_path / "again" / "member_0001" / "results.nc")
    for key in ("F_x", "tau_z_RM", "T_EH+X_00", "asd_a_x"):
        assert again_member[key].y.tobytes() == twin[key].y.tobytes(), key
    for key in serial.names:
        assert again[key].value.tobytes() == serial[key].value.tobytes(), key
    assert again.history.node.id == serial.history.node.id


def test_force_gains_do_not_depend_on_the_blas_thread_count():
    """lpf.force_block v2 solves on one BLAS thread: the same bits whatever the caller's count
    (what lets Dask workers reproduce a serial run); v1 keeps the caller's count."""
    from ltpda_py.lpf.forces import _gains_cached

    out = {}
    for threads in (1, 2, 3):
        _gains_cached.cache_clear()
        with threadpool_limits(threads, user_api="blas"):
            out[threads] = gain_matrix("radiation_pressure", mesh=0.046, version=2)
            with caller_blas_solve():
                v1 = gain_matrix("radiation_pressure", mesh=0.046, version=2)
        # v1 differs from v2 at most in the last bits (it ran the same solve on `threads` threads)
        np.testing.assert_allclose(v1, out[threads], rtol=0, atol=1e-14 * np.abs(out[threads]).max())
    assert out[1].tobytes() == out[2].tobytes() == out[3].tobytes()
    b4, b3, b2, b1 = (force_block("total", mesh=0.046), force_block_v3("total", mesh=0.046),
                      force_block_v2("total", mesh=0.046), force_block_v1("total", mesh=0.046))
    assert [b.history.node.version for b in (b4, b3, b2, b1)] == [4, 3, 2, 1]
    assert len({b.history.node.id for b in (b4, b3, b2, b1)}) == 4
    for b in (b1, b2, b3, b4):
        assert lp.replay(b).D.tobytes() == b.D.tobytes()
    # version 2 is the old scheme; version 3 the blended mesh without edge crossings; version 4
    # its economy assembly (a few 1e-6 apart on this coarse mesh)
    assert b2.D.tobytes() == gain_matrix("total", mesh=0.046, version=2).tobytes()
    assert b3.D.tobytes() == gain_matrix("total", mesh=0.046, version=3).tobytes() != b2.D.tobytes()
    assert b4.D.tobytes() == gain_matrix("total", mesh=0.046).tobytes() != b3.D.tobytes()
    assert np.abs(b4.D - b3.D).max() < 2e-5 * np.abs(b3.D).max()
