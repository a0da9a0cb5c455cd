"""The on-disk store of the exchange operators (``lpf/exchange/operator_cache.py``).

The oracle throughout is the assembly itself: ``_symmetric_operators`` called directly (which
the store never sees), compared byte for byte with what the store returns."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from threadpoolctl import threadpool_limits

from ltpda_py.lpf import exchange as ex
from ltpda_py.lpf.exchange import build_mesh, exchange_operators, nested, radiation_pressure_gains
from ltpda_py.lpf.exchange import operator_cache as oc
from ltpda_py.lpf.geometry import Geometry

G0 = Geometry()
H = 0.046  # small meshes: the store's logic, not the physics, is under test
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def store(tmp_path, monkeypatch):
    root = tmp_path / "operators"
    monkeypatch.setenv(oc.ENV_DIR, str(root))
    exchange_operators.cache_clear()
    yield root
    exchange_operators.cache_clear()


def _assert_same_operators(got, ref):
    def same(a, b, what):
        assert a.dtype == b.dtype and a.shape == b.shape, what
        assert a.tobytes() == b.tobytes(), what
        assert (a.flags.writeable, a.flags.c_contiguous) == (b.flags.writeable, b.flags.c_contiguous), what

    same(got.W, ref.W, "W")
    same(got.rows, ref.rows, "rows")
    assert got.F is None and ref.F is None and got.solver == ref.solver == "symmetric"
    assert list(got.blocks) == list(ref.blocks)
    for c, blk in ref.blocks.items():
        if isinstance(blk, dict):
            for name, arr in blk.items():
                same(got.blocks[c][name], arr, f"{name}{c}")
        else:
            same(got.blocks[c], blk, c)
    assert got.raw_closure_error == ref.raw_closure_error
    assert got.mesh is ref.mesh


def _entries(root):
    return sorted(p.name for p in root.glob("*.ops"))


def test_stored_operators_are_the_assembled_bits(store):
    mesh = build_mesh(G0, H, refine=2)
    ref = ex._symmetric_operators(mesh, 3, 2, 8)
    built = exchange_operators(mesh, "symmetric")  # assembled, then stored
    assert "load" not in built.timings and len(_entries(store)) == 1
    exchange_operators.cache_clear()
    loaded = exchange_operators(mesh, "symmetric")  # read back from the file
    assert "load" in loaded.timings
    _assert_same_operators(built, ref)
    _assert_same_operators(loaded, ref)
    params = ex._rp_params()
    assert ex.exchange_gains(loaded, *params).tobytes() == ex.exchange_gains(ref, *params).tobytes()


def test_gains_are_the_same_bits_with_the_store_off_cold_and_warm(store, monkeypatch):
    monkeypatch.setenv(oc.ENV_DIR, "off")
    assert oc.cache_dir() is None
    off = radiation_pressure_gains(G0, mesh=H)
    assert not store.exists()  # switched off: nothing written
    monkeypatch.setenv(oc.ENV_DIR, str(store))
    out = []
    for _ in range(2):  # cold (assembles and stores the levels), then warm (reads them)
        exchange_operators.cache_clear()
        nested.cache_clear()
        out.append(radiation_pressure_gains(G0, mesh=H))
        # the economy scheme (default) assembles M = 3 and 4 and restricts M = 2 from M = 4
        assert len(_entries(store)) == 2
    assert off.tobytes() == out[0].tobytes() == out[1].tobytes()
    exchange_operators.cache_clear()
    v3 = radiation_pressure_gains(G0, mesh=H, economy=False)  # all three assembled and stored
    assert len(_entries(store)) == 5 and v3.tobytes() != off.tobytes()


@pytest.mark.parametrize("damage", ["flip", "truncate", "other_key", "garbage_header"])
def test_a_damaged_entry_is_deleted_and_recomputed_never_used(store, damage):
    mesh = build_mesh(G0, H, refine=2)
    ref = ex._symmetric_operators(mesh, 3, 2, 8)
    exchange_operators(mesh, "symmetric")
    key, _ = oc.operator_key(mesh, 3, 2, 8)
    path = store / f"{key}.ops"
    raw = bytearray(path.read_bytes())
    if damage == "flip":  # one bit of the last array
        raw[-5] ^= 0x10
        path.write_bytes(raw)
    elif damage == "truncate":
        path.write_bytes(raw[:-100])
    elif damage == "other_key":  # a valid entry under another key's name
        other = build_mesh(G0, H, refine=1)
        exchange_operators(other, "symmetric")
        okey, _ = oc.operator_key(other, 3, 2, 8)
        path.write_bytes((store / f"{okey}.ops").read_bytes())
    else:
        path.write_bytes(raw[:100].replace(b"{", b"[") + raw[100:])
    assert oc.load(store, key, mesh) is None
    assert not path.exists()  # dropped
    exchange_operators.cache_clear()
    again = exchange_operators(mesh, "symmetric")
    assert "load" not in again.timings  # recomputed, not read
    _assert_same_operators(again, ref)
    assert path.exists()  # and stored again, intact
    _assert_same_operators(oc.load(store, key, mesh), ref)


def test_the_key_covers_mesh_parameters_switches_code_and_blas(store, monkeypatch):
    from ltpda_py.lpf.exchange import operators

    m2, m3 = build_mesh(G0, H, refine=2), build_mesh(G0, H, refine=3)
    base, made_of = oc.operator_key(m2, 3, 2, 8)
    assert oc.operator_key(m2, 3, 2, 8)[0] == base  # deterministic
    assert made_of["mesh_size"] == m2.size and made_of["code"] == oc._code_digest()
    others = {"mesh": oc.operator_key(m3, 3, 2, 8)[0], "n_prism": oc.operator_key(m2, 6, 2, 8)[0],
              "ng": oc.operator_key(m2, 3, 2, 4)[0]}
    monkeypatch.setattr(operators, "_USE_FOLD_KERNEL", not operators._USE_FOLD_KERNEL)
    others["switch"] = oc.operator_key(m2, 3, 2, 8)[0]
    monkeypatch.undo()
    monkeypatch.setattr(oc, "_CODE", "0" * 64)  # as if the assembly's source had changed
    others["code"] = oc.operator_key(m2, 3, 2, 8)[0]
    monkeypatch.undo()
    threads = {i["num_threads"] for i in oc._BLAS.info()}
    with threadpool_limits(1 if threads != {1} else 2, user_api="blas"):
        others["blas threads"] = oc.operator_key(m2, 3, 2, 8)[0]
    assert oc.operator_key(m2, 3, 2, 8)[0] == base
    assert all(k != base for k in others.values()), others
    assert len(set(others.values())) == len(others)


def test_source_files_of_the_assembly_are_in_the_code_digest():
    files = {str(p.relative_to(oc._LPF)) for pattern in oc._SOURCES for p in oc._LPF.glob(pattern)}
    for needed in ("viewfactors/grid_obstruction.py", "viewfactors/shadows.py", "_vf_kernel.py",
                   "_split_kernel.py", "exchange/operators.py", "exchange/face_pairs.py", "exchange/mesh.py"):
        assert needed in files


def test_a_builder_in_progress_is_waited_for_not_duplicated(store):
    """While another holder has the build claim, ``fetch`` waits and then reads its entry."""
    mesh = build_mesh(G0, H, refine=2)
    ref = ex._symmetric_operators(mesh, 3, 2, 8)
    key, made_of = oc.operator_key(mesh, 3, 2, 8)
    holding = threading.Event()

    def other_builder():
        with oc._claim(store, key, wait=False) as held:
            assert held
            holding.set()
            time.sleep(0.5)
            oc.store(store, key, made_of, ref)

    t = threading.Thread(target=other_builder)
    t.start()
    holding.wait()

    def must_not_build():
        raise AssertionError("built although another builder held the claim")

    got = oc.fetch(mesh, 3, 2, 8, must_not_build)
    t.join()
    _assert_same_operators(got, ref)
    assert "load" in got.timings


def test_prefetch_skips_what_another_process_builds(store):
    meshes = [build_mesh(G0, H, refine=k) for k in (1, 2, 3)]
    big = max(meshes, key=lambda m: m.size)
    key, _ = oc.operator_key(big, 3, 2, 8)
    with oc._claim(store, key, wait=False) as held:  # "another process" is building the largest
        assert held
        oc.prefetch(meshes)
        built = {oc.operator_key(m, 3, 2, 8)[0] for m in meshes if m is not big}
        assert set(_entries(store)) == {f"{k}.ops" for k in built}


def test_least_recently_used_entries_are_evicted(store, monkeypatch):
    big, small = build_mesh(G0, H, refine=2), build_mesh(G0, H, refine=1)
    exchange_operators(big, "symmetric")
    (first,) = _entries(store)
    size = (store / first).stat().st_size
    os.utime(store / first, (time.time() - 100, time.time() - 100))
    monkeypatch.setenv(oc.ENV_BYTES, str(size + 10))  # room for the larger entry only
    exchange_operators(small, "symmetric")
    assert first not in _entries(store) and len(_entries(store)) == 1
    monkeypatch.setenv(oc.ENV_BYTES, str(size // 2))  # an entry larger than the bound is not kept
    exchange_operators.cache_clear()
    exchange_operators(big, "symmetric")
    assert first not in _entries(store)


def test_default_folder_and_switch(monkeypatch, tmp_path):
    monkeypatch.delenv(oc.ENV_DIR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert oc.cache_dir() == tmp_path / "ltpda_py" / "operators"
    for off in ("off", "0", "none", ""):
        monkeypatch.setenv(oc.ENV_DIR, off)
        assert oc.cache_dir() is None


_CHILD = """
import json, os, sys
from ltpda_py.lpf.exchange import build_mesh, exchange_operators
from ltpda_py.lpf.geometry import Geometry
ops = exchange_operators(build_mesh(Geometry(), 0.046, refine=3), "symmetric")
blob = b"".join(a.tobytes() for c, b in ops.blocks.items() if isinstance(b, dict) for a in b.values())
import hashlib
print(json.dumps({"built": "load" not in ops.timings, "bits": hashlib.sha256(blob + ops.W.tobytes()).hexdigest()}))
"""


@pytest.mark.slow
def test_concurrent_processes_build_once_and_agree(tmp_path):
    """Four processes that need the same entry at once: one assembles it, the others wait for
    it or read it; all get the same bits, and the store holds one intact entry."""
    env = {**os.environ, "PYTHONPATH": str(REPO), oc.ENV_DIR: str(tmp_path / "ops")}
    procs = [subprocess.Popen([sys.executable, "-c", _CHILD], env=env, stdout=subprocess.PIPE, text=True)
             for _ in range(4)]
    outs = [json.loads(p.communicate(timeout=300)[0].strip().splitlines()[-1]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert sum(o["built"] for o in outs) == 1
    assert len({o["bits"] for o in outs}) == 1
    mesh = build_mesh(G0, H, refine=3)
    ref = ex._symmetric_operators(mesh, 3, 2, 8)
    blob = b"".join(a.tobytes() for c, b in ref.blocks.items() if isinstance(b, dict) for a in b.values())
    import hashlib

    assert outs[0]["bits"] == hashlib.sha256(blob + ref.W.tobytes()).hexdigest()
    assert len(list((tmp_path / "ops").glob("*.ops"))) == 1 and not list((tmp_path / "ops").glob(".tmp-*"))
