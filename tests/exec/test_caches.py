"""``ltpda cache`` (ltpda_py/exec/caches.py): what the machine-local caches hold, clearing them.

Oracles: the sizes of the files on disk (``os.stat``), the operators assembled again after a
clear (the same bits), numba's own cache statistics, and a lock held by another descriptor.
"""

from __future__ import annotations

import fcntl
import json
import os

import numpy as np
import pytest

from ltpda_py import cli
from ltpda_py.core import _fuse_codegen
from ltpda_py.exec import caches
from ltpda_py.lpf import exchange
from ltpda_py.lpf.geometry import Geometry

KEY = ((2, 0, 0), (0, 2, 1))  # src * c0 + a1


def _disk(folder, pattern="*"):
    files = [p for p in folder.rglob(pattern) if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


@pytest.fixture
def stores(monkeypatch, tmp_path):
    ops, fused = tmp_path / "ops", tmp_path / "fused"
    monkeypatch.setenv("LTPDA_OPERATOR_CACHE", str(ops))
    monkeypatch.setenv("LTPDA_FUSION_CACHE", str(fused))
    return ops, fused


def _coarse_operators():
    exchange.exchange_operators.cache_clear()
    mesh = exchange.build_mesh(Geometry(), 0.024, "graded", 0, 1)
    return exchange.exchange_operators(mesh)


def test_operator_store_report_and_clear_cost_only_time(stores):
    ops_dir, _ = stores
    assert caches.report("operators").files == 0  # no folder yet
    first = _coarse_operators()
    r = caches.report("operators")
    assert r.folder == ops_dir and (r.files, r.nbytes) == _disk(ops_dir) and r.files >= 2
    assert r.limit == 4 * 2**30
    notes = ops_dir / "notes.txt"  # not the store's: left alone
    notes.write_text("mine")
    files, nbytes = caches.clear("operators")
    assert (files, nbytes) == (r.files, r.nbytes) and list(ops_dir.iterdir()) == [notes]
    again = _coarse_operators()  # assembled again: the same bits
    for c, blk in first.blocks.items():
        if isinstance(blk, dict):
            assert all(np.array_equal(blk[k], again.blocks[c][k]) for k in blk)
    assert np.array_equal(first.W, again.W)


def test_held_lock_is_left_and_off_store_reports_nothing(stores, monkeypatch):
    ops_dir, _ = stores
    ops_dir.mkdir()
    held, free = ops_dir / "a.lock", ops_dir / "b.lock"
    held.touch()
    free.touch()
    fd = os.open(held, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        assert caches.clear("operators") == (2 - 1, 0)
        assert held.exists() and not free.exists()
    finally:
        os.close(fd)
    monkeypatch.setenv("LTPDA_OPERATOR_CACHE", "off")
    r = caches.report("operators")
    assert r.folder is None and r.files == 0 and caches.clear("operators") == (0, 0)
    with pytest.raises(ValueError, match="cache: expected one of operators, fused, got 'numba'"):
        caches.report("numba")


def test_fused_kernels_report_and_clear(stores):
    _, fused_dir = stores
    fn = _fuse_codegen._compile(KEY)
    assert not fn.stats.cache_hits  # compiled here, written to numba's cache beside the source
    r = caches.report("fused")
    assert r.folder == fused_dir and (r.files, r.nbytes) == _disk(fused_dir) and r.files >= 3
    assert {p.suffix for p in fused_dir.rglob("chain_*")} >= {".py", ".nbi", ".nbc"}
    (fused_dir / "keep.txt").write_text("mine")
    assert caches.clear("fused") == (r.files, r.nbytes)
    assert sorted(p.name for p in fused_dir.rglob("*") if p.is_file()) == ["keep.txt"]
    assert not _fuse_codegen._compile(KEY).stats.cache_hits  # compiled again, not loaded


def test_fused_kernels_under_numba_cache_dir(stores, monkeypatch, tmp_path):
    from numba.core import config

    _, fused_dir = stores
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba"))
    _fuse_codegen._compile(KEY)
    elsewhere = _disk(tmp_path / "numba", "chain_*.nb?")
    assert elsewhere[0] >= 2 and not (fused_dir / "__pycache__").exists()
    assert caches.report("fused").files == 1 + elsewhere[0]
    caches.clear("fused")
    assert _disk(tmp_path / "numba", "chain_*.nb?")[0] == 0


def test_cli_lists_and_clears(stores, capsys):
    _fuse_codegen._compile(KEY)
    assert cli.main(["cache", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert set(rows) == {"operators", "fused"} and rows["fused"]["files"] >= 3
    assert cli.main(["cache", "--clear", "all"]) == 0
    out = capsys.readouterr().out
    assert "cleared fused:" in out and "cleared operators: 0 files" in out
    assert caches.report("fused").files == 0
