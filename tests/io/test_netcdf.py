"""netCDF storage: identity round trips, plain-xarray readability, atomic writes, tampering,
corrupt/truncated files, files in use.

Oracles: the in-memory objects compared field by field; files read back with plain xarray
and h5py; files edited in place with h5py; a second process holding the file open.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
import xarray as xr
from conftest import build_chain
from forge import storage_checksums

import ltpda_py as lp
import ltpda_py.io.netcdf as netcdf_module

# ---------------------------------------------------------------------------- round trips


def _round_trip(obj, tmp_path, name="obj.nc"):
    path = tmp_path / name
    assert lp.save(obj, path) == path
    return lp.load(path)


@pytest.mark.parametrize(
    "make",
    [
        lambda: lp.TimeSeries(
            np.linspace(-1, 1, 17),
            fs=3.0,
            t0=-2.5,
            units="m s-2",
            name="acc",
            description="acceleration",
        ),
        lambda: lp.TimeSeries(
            np.array([1 + 2j, -3j, 0.5]), fs=1.0, units="V", dy=[0.1, 0.2, 0.3], name="z"
        ),
        lambda: lp.TimeSeries(
            [1.0, 2.0], epoch="2016-03-01T00:00:00Z", units="Hz(-1/2)", name="asd"
        ),
        lambda: lp.FrequencySeries(
            [0.0, 0.1, 0.2],
            [1.0, 2.0, 3.0],
            units="K2/Hz",
            enbw=[0.1, 0.1, 0.2],
            navs=3,
            fs=1.0,
            name="psd",
        ),
        lambda: lp.FrequencySeries([0.0, 1.0], [1j, 2.0], units="N/W", enbw=0.5, name="tf"),
        lambda: lp.XYData([0.0, 1.0, 3.0], [4.0, 5.0, 6.0], xunits="m", units="N", name="xy"),
        lambda: lp.Constant(np.arange(6.0).reshape(2, 3), units="kg", dy=0.5, name="mat"),
        lambda: lp.TimeSeries([np.nan, 1.0, -np.inf], name="nonfinite"),
        lambda: lp.TimeSeries([1.0, 2.0], name="unicodé ΔT °C"),
    ],
)
def test_save_load_identity(make, tmp_path, same_object):
    obj = make()
    back = _round_trip(obj, tmp_path)
    same_object(obj, back)
    assert back.description == obj.description
    assert back.history.source == str(tmp_path / "obj.nc")
    assert [n.id for n in back.history.nodes()] == [n.id for n in obj.history.nodes()]
    for arr in back._data_arrays().values():
        assert not arr.flags.writeable
    same_object(obj, lp.replay(back))


def test_scalar_constant_round_trip(tmp_path, same_object):
    c = lp.Constant(1 / 3, units="W/K", name="k")
    back = _round_trip(c, tmp_path)
    same_object(c, back)
    assert back.value.shape == ()


def test_collection_round_trip(tmp_path, same_object):
    ns = build_chain()
    inner = lp.Collection([ns["T"], ns["sq"]], name="inputs")
    coll = lp.Collection(
        [inner, ns["P"], ns["Q"], lp.Constant([3.0], units="W/K", name="k/slash")], name="all"
    )
    back = _round_trip(coll, tmp_path)
    assert isinstance(back, lp.Collection) and back.names == ("inputs", "P", "Q", "k/slash")
    assert back.history.id == coll.history.id
    assert back["inputs"].names == ("T", "H")
    for key in ("P", "Q"):
        same_object(coll[key], back[key])
    same_object(coll["inputs"]["T"], back["inputs"]["T"])
    assert back["k/slash"].value.tolist() == [3.0]


def test_ten_node_chain_round_trips(tmp_path, same_object):
    x = lp.TimeSeries(np.linspace(0, 1, 100), fs=10.0, units="K", name="x")
    for i in range(9):
        x = (x * 1.5 + lp.Constant(0.1 * i, units="K")) if i % 2 else np.sqrt(x * x)
    x = x.with_name("chain")
    assert len(x.history) >= 10
    back = _round_trip(x, tmp_path)
    same_object(x, back)
    assert len(back.history) == len(x.history)
    same_object(x, lp.replay(back))


def test_loaded_file_replays_in_fresh_process(saved_chain, run_python):
    path, obj = saved_chain
    code = (
        "import ltpda_py as lp\n"
        f"b = lp.load({str(path)!r})\n"
        "r = lp.replay(b)\n"
        "print(r.history.id, r.y.tobytes().hex())\n"
    )
    out = run_python(code).stdout.split()
    assert out == [obj.history.id, obj.y.tobytes().hex()]


def test_save_refuses_non_objects_and_respects_overwrite(tmp_path):
    with pytest.raises(TypeError):
        lp.save(np.arange(3.0), tmp_path / "x.nc")
    path = tmp_path / "x.nc"
    lp.save(lp.Constant([1.0]), path)
    with pytest.raises(FileExistsError):
        lp.save(lp.Constant([2.0]), path, overwrite=False)
    np.testing.assert_array_equal(lp.load(path).value, [1.0])
    with pytest.raises(FileNotFoundError):
        lp.load(tmp_path / "missing.nc")


# ---------------------------------------------------------------------------- plain readers


def test_plain_xarray_opens_every_group(tmp_path):
    ns = build_chain()
    coll = lp.Collection([ns["T"], ns["Q"]], name="r")
    path = tmp_path / "r.nc"
    lp.save(coll, path)
    ds = xr.open_dataset(path, group="data/T", engine="h5netcdf")
    try:
        np.testing.assert_array_equal(ds["y"].values, ns["T"].y)
        assert ds["y"].attrs["units"] == "K"
        np.testing.assert_array_equal(ds["dy"].values, ns["T"].dy)
        assert (
            ds.attrs["ltpda_type"] == "TimeSeries"
            and ds.attrs["fs"] == 2.0
            and ds.attrs["t0"] == 10.0
        )
    finally:
        ds.close()
    with xr.open_dataset(path, group="data/Q", engine="h5netcdf") as q:
        # CF spelling on the variable (UDUNITS-2 has no rational powers: it refuses "^(1/2)"
        # instead of misreading astropy's "mK(1/2)"); astropy's exact string beside it
        assert q["y"].attrs["units"] == "mK^(1/2)"
        assert q.attrs["ltpda_units"] == "mK(1/2)"
    with xr.open_dataset(path, group="history", engine="h5netcdf") as h:
        ids = [str(v) for v in h["id"].values]
        assert set(ids) == {n.id for n in coll.history.nodes()} | {
            n.id for n in ns["Q"].history.nodes()
        }
        assert len(ids) == len(set(ids))
        assert set(h.data_vars) >= {"id", "op", "version", "params", "inputs", "provenance"}
        for p in h["params"].values:
            json.loads(str(p))
    with xr.open_dataset(path, group="blobs", engine="h5netcdf") as b:
        assert "aliases" in b.attrs


def test_cf_long_name_on_data_variable(tmp_path):
    """CF's long_name is a variable attribute: generic netCDF tools show it on the data."""
    ts = lp.TimeSeries([1.0, 2.0], units="K", name="T", description="EH1 facet temperature")
    lp.save(ts, tmp_path / "t.nc")
    with xr.open_dataset(tmp_path / "t.nc", group="data", engine="h5netcdf") as ds:
        assert ds["y"].attrs.get("units") == "K"
        assert ds["y"].attrs.get("long_name") == "EH1 facet temperature"


def test_complex_data_stored_as_real_and_imag(tmp_path):
    z = lp.TimeSeries([1 + 2j, 3 - 4j], units="V", name="z")
    lp.save(z, tmp_path / "z.nc")
    with xr.open_dataset(tmp_path / "z.nc", group="data", engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["y_real"].values, [1.0, 3.0])
        np.testing.assert_array_equal(ds["y_imag"].values, [2.0, -4.0])


def test_every_stored_array_has_a_storage_checksum(saved_chain):
    """Format 3: each data variable and each blob carries its BLAKE3 checksum (no fletcher32)."""
    from ltpda_py.io._checksum import checksum

    path, obj = saved_chain
    with h5py.File(path, "r") as f:
        assert f.attrs["ltpda_py_format"] == "3"
        stored = json.loads(f["data"].attrs["data_checksums"])
        assert set(stored) == {"y", "dy"}
        assert stored["y"] == checksum(np.asarray(obj.y)) and stored["y"].startswith("blake3:")
        assert not f["data/y"].fletcher32 and f["data/y"].chunks is None
        blobs = [k for k in f["blobs"] if k.startswith("b") and "_dim" not in k]
        assert blobs and all(f["blobs"][k].attrs["checksum"] == checksum(f["blobs"][k][()]) for k in blobs)


# ---------------------------------------------------------------------------- atomic writes


def test_failed_save_leaves_old_file_intact(tmp_path, monkeypatch):
    """The disk fails half-way through the write: library error, old file and nothing else left."""
    import errno

    import ltpda_py.io._fsio as fsio

    path = tmp_path / "r.nc"
    lp.save(lp.TimeSeries([1.0, 2.0], name="old"), path)
    before = path.read_bytes()
    real_write = os.write

    def half_then_full(fd, data):
        real_write(fd, bytes(data[: len(data) // 2]))
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(fsio.os, "write", half_then_full)
    with pytest.raises(lp.FileWriteError, match="No space left"):
        lp.save(lp.TimeSeries([3.0, 4.0, 5.0], name="new"), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc"], "temporary file left behind"
    monkeypatch.undo()
    assert lp.load(path).name == "old"


def test_interrupted_save_leaves_no_file(tmp_path, monkeypatch):
    def interrupt(filepath, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(netcdf_module, "_write", interrupt)
    with pytest.raises(KeyboardInterrupt):
        lp.save(lp.TimeSeries([1.0], name="x"), tmp_path / "new.nc")
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------- tampering


def _copy(path, tmp_path, label):
    dst = tmp_path / f"tampered_{label}.nc"
    shutil.copy(path, dst)
    return dst


def _history_row(f, op):
    ops = [v.decode() if isinstance(v, bytes) else v for v in f["history/op"][()]]
    return ops.index(op)


def _set_str(ds, i, text):
    ds[i] = text


def test_tampered_data_value(saved_chain, tmp_path):
    path, _obj = saved_chain
    bad = _copy(path, tmp_path, "data")
    with h5py.File(bad, "r+") as f:
        f["data/y"][5] = f["data/y"][5] * (1 + 1e-15) + 1e-300
    with pytest.raises(lp.TamperError) as err:
        lp.load(bad)
    assert "'Q'" in str(err.value) and "y" in str(err.value)


def test_tampered_uncertainty(tmp_path):
    ts = lp.TimeSeries([1.0, 2.0, 3.0], dy=0.1, name="T")
    path = tmp_path / "t.nc"
    lp.save(ts, path)
    with h5py.File(path, "r+") as f:
        f["data/dy"][0] = 0.0
    with pytest.raises(lp.TamperError, match="dy"):
        lp.load(path)


def test_tampered_parameter_string(saved_chain, tmp_path):
    path, _obj = saved_chain
    bad = _copy(path, tmp_path, "param")
    with h5py.File(bad, "r+") as f:
        i = _history_row(f, "noise.white")
        params = f["history/params"][i]
        params = params.decode() if isinstance(params, bytes) else params
        assert '"seed":7' in params
        _set_str(f["history/params"], i, params.replace('"seed":7', '"seed":8'))
        nid = f["history/id"][i]
        nid = nid.decode() if isinstance(nid, bytes) else nid
    with pytest.raises(lp.TamperError) as err:
        lp.load(bad)
    assert nid[:12] in str(err.value) and "noise.white" in str(err.value)


@pytest.mark.parametrize("what", ["other_node", "unknown_node"])
def test_tampered_input_id(saved_chain, tmp_path, what):
    path, _obj = saved_chain
    bad = _copy(path, tmp_path, what)
    with h5py.File(bad, "r+") as f:
        ids = [v.decode() if isinstance(v, bytes) else v for v in f["history/id"][()]]
        inputs = [json.loads(v) for v in f["history/inputs"][()]]
        i, other = next(
            (k, x)
            for k, inp in enumerate(inputs)
            if inp
            for x in ids[:k]
            if x not in {p for p, _ in inp}
        )
        inputs[i][0][0] = other if what == "other_node" else "f" * 40
        _set_str(f["history/inputs"], i, json.dumps(inputs[i]))
    with pytest.raises(lp.TamperError) as err:
        lp.load(bad)
    assert ids[i][:12] in str(err.value)


def test_tampered_op_and_version(saved_chain, tmp_path):
    path, _ = saved_chain
    bad = _copy(path, tmp_path, "op")
    with h5py.File(bad, "r+") as f:
        i = _history_row(f, "core.to")
        _set_str(f["history/op"], i, "core.with_name")
    with pytest.raises(lp.TamperError, match=r"core\.with_name"):
        lp.load(bad)
    bad2 = _copy(path, tmp_path, "version")
    with h5py.File(bad2, "r+") as f:
        f["history/version"][0] = 2
    with pytest.raises(lp.TamperError):
        lp.load(bad2)


def test_tampered_blob(saved_chain, tmp_path):
    path, _ = saved_chain
    bad = _copy(path, tmp_path, "blob")
    with h5py.File(bad, "r+") as f:
        names = [
            k
            for k in f["blobs"]
            if k.startswith("b") and "_dim" not in k and f["blobs"][k].ndim == 1
        ]
        assert names, "the chain's literal array should be stored as a blob"
        f["blobs"][names[0]][1] += 1.0
        bid = names[0][1:]
    with pytest.raises(lp.TamperError, match=bid[:12]):
        lp.load(bad)


def test_tampered_aliased_leaf_data_and_its_hash(tmp_path):
    """Editing a leaf's data *and* its recorded hash breaks the blob alias."""
    ts = lp.TimeSeries(np.arange(5.0), units="K", name="T")
    path = tmp_path / "t.nc"
    lp.save(ts, path)
    from ltpda_py.core.canonical import blob_id

    new = np.arange(5.0) + 1.0
    with h5py.File(path, "r+") as f:
        f["data/y"][...] = new
        f["data"].attrs["data_hashes"] = json.dumps({"y": blob_id(new)})
    with pytest.raises(lp.TamperError):
        lp.load(path)


def test_tampered_derived_data_and_hash_caught_by_replay(saved_chain, tmp_path):
    path, obj = saved_chain
    from ltpda_py.core.canonical import blob_id
    from ltpda_py.io.netcdf import _object_hash

    new = obj.y.copy()
    new[0] += 1.0
    with h5py.File(path, "r+") as f:
        f["data/y"][...] = new
        f["data"].attrs["data_hashes"] = json.dumps(
            {"y": blob_id(new), "dy": json.loads(f["data"].attrs["data_hashes"])["dy"]}
        )
        # a thorough tamperer also rewrites the storage checksum and the object hash: only replay
        # can catch that
        f["data"].attrs["data_checksums"] = json.dumps(storage_checksums(f["data"], ["y", "dy"], set()))
        f["data"].attrs["object_hash"] = _object_hash(dict(f["data"].attrs))
    back = lp.load(path)
    with pytest.raises(lp.ReplayError, match=obj.history.id[:12]):
        lp.replay(back)


@pytest.mark.parametrize(
    "attr, value", [("units", "W"), ("meta", '{"fs":4.0,"t0":10.0}'), ("name", "R")]
)
def test_tampered_object_metadata_reported(saved_chain, tmp_path, attr, value):
    """Units, sampling and name are part of the stored object: an edit must not go unnoticed."""
    path, _obj = saved_chain
    with h5py.File(path, "r+") as f:
        f["data"].attrs[attr] = value
        if attr == "units":
            f["data/y"].attrs["units"] = value
    try:
        back = lp.load(path)
    except lp.TamperError:
        return  # reported at load: best
    with pytest.raises(lp.ReplayError):
        lp.replay(back)  # at the very least, replay must see it


def test_tampered_object_metadata_reported_at_load(saved_chain, tmp_path):
    """The issue: loading checks data hashes so an edited data array is reported - units too.

    A loaded object whose units were edited is otherwise silently used with wrong units.
    """
    path, _obj = saved_chain
    with h5py.File(path, "r+") as f:
        f["data"].attrs["units"] = "W"
        f["data/y"].attrs["units"] = "W"
    with pytest.raises(lp.TamperError, match="Q"):
        lp.load(path)


def test_tampered_history_node_reference(saved_chain, tmp_path):
    path, _ = saved_chain
    with h5py.File(path, "r+") as f:
        f["data"].attrs["history_node"] = "0" * 40
    with pytest.raises(lp.TamperError, match="'Q'"):
        lp.load(path)


def test_provenance_edit_is_not_identity(saved_chain):
    path, obj = saved_chain
    with h5py.File(path, "r+") as f:
        prov = json.loads(f["history/provenance"][0])
        prov["user"] = "someone-else"
        _set_str(f["history/provenance"], 0, json.dumps(prov))
    back = lp.load(path)
    assert back.history.id == obj.history.id
    assert back.history.nodes()[0].provenance["user"] == "someone-else"


# ---------------------------------------------------------------------------- corrupt files


def test_truncated_file(saved_chain, tmp_path):
    path, _ = saved_chain
    data = path.read_bytes()
    for frac in (0.5, 0.9, 0.1):
        bad = tmp_path / f"trunc_{frac}.nc"
        bad.write_bytes(data[: int(len(data) * frac)])
        with pytest.raises(lp.FileFormatError):
            lp.load(bad)


def test_garbage_and_foreign_files(tmp_path):
    (tmp_path / "empty.nc").write_bytes(b"")
    (tmp_path / "junk.nc").write_bytes(os.urandom(4096))
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(tmp_path / "foreign.nc", engine="h5netcdf")
    for name in ("empty.nc", "junk.nc", "foreign.nc"):
        with pytest.raises(lp.FileFormatError):
            lp.load(tmp_path / name)


def test_bit_rot_in_chunk_caught(saved_chain, tmp_path):
    """Flip a byte inside the stored data (below HDF5): the CRC-32 or the storage checksum catches it."""
    path, _obj = saved_chain
    with h5py.File(path, "r") as f:
        offset = f["data/y"].id.get_offset()
    raw = bytearray(path.read_bytes())
    raw[offset + 8] ^= 0x40
    path.write_bytes(bytes(raw))
    with pytest.raises((lp.FileFormatError, lp.TamperError)):
        lp.load(path)


# ---------------------------------------------------------------------------- files in use


def test_saving_over_file_open_in_this_process(tmp_path):
    path = tmp_path / "open.nc"
    lp.save(lp.Constant([1.0], name="a"), path)
    before = path.read_bytes()
    with h5py.File(path, "r"):
        with pytest.raises(lp.FileInUseError, match="open"):
            lp.save(lp.Constant([2.0], name="b"), path)
    assert path.read_bytes() == before


def test_saving_over_file_open_in_another_process(tmp_path, subprocess_env):
    path = tmp_path / "held.nc"
    lp.save(lp.Constant([1.0], name="a"), path)
    before = path.read_bytes()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, h5py; f = h5py.File(sys.argv[1], 'r'); "
            "print('open', flush=True); sys.stdin.read()",
            str(path),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=subprocess_env,
    )
    try:
        assert holder.stdout.readline().strip() == "open"
        with pytest.raises(lp.FileInUseError):
            lp.save(lp.Constant([2.0], name="b"), path)
        assert path.read_bytes() == before
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    time.sleep(0.05)
    lp.save(lp.Constant([2.0], name="b"), path)  # released: now it works
    assert lp.load(path).name == "b"


def test_load_releases_the_file(tmp_path):
    path = tmp_path / "r.nc"
    lp.save(lp.Constant([1.0], name="a"), path)
    back = lp.load(path)
    lp.save((back * 2).with_name("b"), path)  # no handle left open by load
    assert lp.load(path).name == "b"
