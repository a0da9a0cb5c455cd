"""Format 3 storage (issue 15): storage checksums, arrays written in place, user block 2.

Oracles: the format-2 file written by the previous writer (same data and history ids as a
fresh build), zlib's own inflate for the hand-assembled time-coordinate chunks, h5py's read of
what was written, and the SHA-256 content ids for the fallback without ``blake3``.
"""

from __future__ import annotations

import json
import zlib

import h5py
import numpy as np
import pytest
from format2_fixture import FILE as FORMAT2_FILE
from format2_fixture import build
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ltpda_py as lp
import ltpda_py.io._checksum as checksum_module
import ltpda_py.io.netcdf as netcdf_module
from ltpda_py.io._cf import TIME_CHUNK, write_time_index
from ltpda_py.io._image import SparseImage


def _flat(coll, prefix=""):
    out = {}
    for key, member in coll.items():
        if isinstance(member, lp.Collection):
            out.update(_flat(member, f"{prefix}{key}/"))
        else:
            out[prefix + key] = member
    return out


def test_format_2_file_loads_with_the_same_data_and_ids():
    with h5py.File(FORMAT2_FILE, "r") as f:
        assert f.attrs["ltpda_py_format"] == "2" and f["data/x/y"].fletcher32
    loaded, fresh = _flat(lp.load(FORMAT2_FILE)), _flat(build())
    assert loaded.keys() == fresh.keys()
    for key, obj in fresh.items():
        assert loaded[key].history.id == obj.history.id, key
        for name, arr in obj._data_arrays().items():
            assert loaded[key]._data_arrays()[name].tobytes() == arr.tobytes(), (key, name)


def test_format_2_file_still_detects_a_flipped_data_byte(tmp_path):
    bad = tmp_path / "f2.nc"
    raw = bytearray(FORMAT2_FILE.read_bytes())
    with h5py.File(FORMAT2_FILE, "r") as f:
        offset = f["data/x/y"].id.get_chunk_info(0).byte_offset
    raw[offset + 100] ^= 0x10
    bad.write_bytes(bytes(raw))
    with pytest.raises(lp.FileFormatError, match="checksum does not match"):  # fletcher32, in the probe
        lp.load(bad)


@pytest.fixture
def small_raw(monkeypatch):
    """Arrays of 1 KiB and more are written in place (as 1 MiB arrays are), to keep files small."""
    monkeypatch.setattr(netcdf_module, "RAW_MIN", 1024)


def _big(n=4000, name="big"):
    return lp.TimeSeries(np.random.default_rng(5).standard_normal(n), fs=4.0, units="m", name=name)


def test_large_arrays_are_listed_in_the_user_block_and_written_in_place(tmp_path, small_raw):
    ts = _big()
    path = lp.save(ts, tmp_path / "a.nc")
    head = path.read_bytes()[:512].split(b"\n")
    assert head[0] == b"ltpda_py userblock 2" and head[2] == b"raw 1"
    offset, length = (int(v) for v in head[3].split())
    with h5py.File(path, "r") as f:
        assert f["data/y"].id.get_offset() == offset and length == ts.y.nbytes
        assert f["data/y"].chunks is None and not f["data/y"].fletcher32
    assert path.read_bytes()[offset : offset + length] == ts.y.tobytes()
    back = lp.load(path)
    assert back.y.tobytes() == ts.y.tobytes() and back.history.id == ts.history.id


@pytest.mark.parametrize("where", [0, 1, 3999 * 8 + 7])
def test_flipped_byte_in_a_large_array_names_the_object(tmp_path, small_raw, where):
    path = lp.save(_big(name="sensor"), tmp_path / "a.nc")
    with h5py.File(path, "r") as f:
        offset = f["data/y"].id.get_offset()
    raw = bytearray(path.read_bytes())
    raw[offset + where] ^= 0x01
    path.write_bytes(bytes(raw))
    with pytest.raises(lp.TamperError, match="'sensor'.*'y'.*checksum"):
        lp.load(path)


def test_edited_range_list_or_truncation_is_refused(tmp_path, small_raw):
    path = lp.save(_big(), tmp_path / "a.nc")
    good = path.read_bytes()
    edited = good.replace(b"\nraw 1\n", b"\nraw 0\n", 1)
    assert edited != good
    path.write_bytes(edited)  # the CRC no longer matches: probe, then the checksums decide
    back = lp.load(path)  # nothing but the list changed: everything still verifies
    assert back.y.tobytes() == _big().y.tobytes()
    path.write_bytes(good[:-100])
    with pytest.raises(lp.FileFormatError):
        lp.load(path)


def test_unknown_checksum_algorithm_is_refused(tmp_path):
    path = lp.save(_big(), tmp_path / "a.nc")
    with h5py.File(path, "r+") as f:
        stored = json.loads(f["data"].attrs["data_checksums"])
        f["data"].attrs["data_checksums"] = json.dumps({k: "md5:" + v.split(":")[1] for k, v in stored.items()})
    with pytest.raises(lp.FileFormatError, match="unknown algorithm 'md5'"):
        lp.load(path)


def test_missing_checksums_in_format_3_are_reported(tmp_path):
    path = lp.save(_big(name="q"), tmp_path / "a.nc")
    with h5py.File(path, "r+") as f:
        del f["data"].attrs["data_checksums"]
    with pytest.raises(lp.TamperError, match="'q'.*storage checksums are missing"):
        lp.load(path)


# ------------------------------------------------------------------ without the blake3 package


def test_without_blake3_files_are_written_and_verified_by_content_id(tmp_path, monkeypatch, small_raw):
    monkeypatch.setattr(checksum_module, "_blake3", None)
    ts = _big(name="plain")
    path = lp.save(lp.Collection({"plain": ts, "spec": lp.spectral.psd(ts, window=np.hanning(64)).with_name("spec")},
                                 name="c"), tmp_path / "a.nc")
    with h5py.File(path, "r") as f:
        assert f["data/plain"].attrs["data_checksums"] == "{}"
        assert all("checksum" not in f["blobs"][k].attrs for k in f["blobs"] if "_dim" not in k)
    assert lp.load(path)["plain"].y.tobytes() == ts.y.tobytes()
    with h5py.File(path, "r") as f:
        offset = f["data/plain/y"].id.get_offset()
    raw = bytearray(path.read_bytes())
    raw[offset + 5] ^= 0x20
    path.write_bytes(bytes(raw))
    with pytest.raises(lp.TamperError, match="'plain'.*'y'.*stored hash"):
        lp.load(path)


def test_file_with_blake3_checksums_verifies_without_blake3(tmp_path, monkeypatch, small_raw):
    ts = _big(name="b3")
    path = lp.save(ts, tmp_path / "a.nc")
    monkeypatch.setattr(checksum_module, "_blake3", None)
    assert lp.load(path).history.id == ts.history.id  # verified by the SHA-256 content id
    with h5py.File(path, "r") as f:
        offset = f["data/y"].id.get_offset()
    raw = bytearray(path.read_bytes())
    raw[offset] ^= 0x01
    path.write_bytes(bytes(raw))
    with pytest.raises(lp.TamperError, match="'b3'.*'y'"):
        lp.load(path)


def test_checksum_is_blake3_of_dtype_shape_and_bytes():
    blake3 = pytest.importorskip("blake3")
    arr = np.arange(12.0).reshape(3, 4)
    expected = blake3.blake3(b"<f8|(3, 4)|" + arr.tobytes()).hexdigest()
    assert checksum_module.checksum(arr) == "blake3:" + expected
    assert checksum_module.checksum(arr.T) != checksum_module.checksum(arr)  # shape and order count
    big = np.random.default_rng(1).standard_normal(300_000)  # two threads above 1 MiB: same digest
    assert checksum_module.checksum(big) == "blake3:" + blake3.blake3(b"<f8|(300000,)|" + big.tobytes()).hexdigest()


# ------------------------------------------------------------------ time coordinate, image


class _Chunks:
    def __init__(self):
        self.chunks = {}
        self.id = self

    def write_direct_chunk(self, offset, data):
        self.chunks[offset[0]] = data


@pytest.mark.parametrize("c", [0, 1, 255, 256, 257, 32767])
def test_time_index_chunks_inflate_to_the_shuffled_index(c):
    sink = _Chunks()
    write_time_index(sink, (c + 1) * TIME_CHUNK)
    k = np.arange(c * TIME_CHUNK, (c + 1) * TIME_CHUNK, dtype="<i4")
    assert zlib.decompress(sink.chunks[c * TIME_CHUNK]) == k.view(np.uint8).reshape(-1, 4).T.tobytes()


def test_long_time_coordinate_reads_back(tmp_path):
    n = 3 * TIME_CHUNK + 17
    ts = lp.TimeSeries(np.zeros(n), fs=8.0, t0=2.0, units="m", name="t")
    path = lp.save(ts, tmp_path / "t.nc")
    with h5py.File(path, "r") as f:
        np.testing.assert_array_equal(f["data/time"][()], np.arange(n))


def test_sparse_image_reads_back_what_was_written_and_zeros_elsewhere():
    img = SparseImage()
    img.seek(10)
    img.write(b"abcdef")
    img.seek(12)
    img.write(b"XY")
    img.seek(30)
    img.write(b"z")
    img.seek(8)
    assert img.read(10) == b"\0\0abXYef\0\0"
    img.truncate(13)
    img.seek(0)
    assert img.read(100) == bytes(10) + b"abX"


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["write", "read", "shrink"]), st.integers(0, 3 * SparseImage.PAGE),
                          st.integers(0, 2 * SparseImage.PAGE)), max_size=40))
def test_sparse_image_behaves_as_a_file_across_pages(ops):
    """Oracle: io.BytesIO, a real file object (truncates only shrink: BytesIO does not extend).
    The image reads through its page index (reads were a scan of every write: saving a
    Collection of n members took O(n²), 30 s for 1000 one-sample members)."""
    import io

    img, ref = SparseImage(), io.BytesIO()
    for op, off, n in ops:
        for f in (img, ref):
            f.seek(off)
        if op == "write":
            data = bytes((off + i) % 251 for i in range(n))
            assert img.write(data) == ref.write(data)
        elif op == "read":
            assert img.read(n) == ref.read(n)
        else:
            size = min(off, img.size)
            for f in (img, ref):
                f.seek(size)
                f.truncate()
    for f in (img, ref):
        f.seek(0)
    assert img.read() == ref.read() and img.size == len(ref.getvalue())


def test_checksums_are_remembered_only_for_arrays_nobody_can_write():
    pytest.importorskip("blake3")
    ts = lp.TimeSeries(np.arange(50.0), fs=1.0, name="c")
    assert checksum_module.checksum(ts.y) == checksum_module.checksum(np.arange(50.0))
    assert id(ts.y) in checksum_module._CACHE  # an object's array: locked for good
    base = np.arange(50.0)
    view = base.view()
    view.setflags(write=False)  # read-only, but its owner can still change it
    before = checksum_module.checksum(view)
    base[0] = 7.0
    assert checksum_module.checksum(view) != before and id(view) not in checksum_module._CACHE


# ------------------------------------------------------------------ corruption of in-place arrays


@pytest.fixture(scope="module")
def raw_file(tmp_path_factory):
    """A collection whose arrays (real, complex, a blob) are all written in place (1 KiB threshold)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(netcdf_module, "RAW_MIN", 1024)
        a = _big(3000, "a")
        z = lp.TimeSeries(np.exp(1j * np.linspace(0, 9, 500)), fs=1.0, name="z")
        spec = lp.spectral.psd(a, window=np.hanning(256)).with_name("spec")
        path = tmp_path_factory.mktemp("raw") / "raw.nc"
        lp.save(lp.Collection([a, z, spec], name="c"), path)
    head = path.read_bytes()[:4096].split(b"\n")
    count = int(head[2].split()[1])
    ranges = [tuple(int(v) for v in line.split()) for line in head[3 : 3 + count]]
    assert count >= 5  # a/y, z/y_real, z/y_imag, spec/y, spec/dy (and the window blob)
    return path, ranges


def _owner(path, offset):
    with h5py.File(path, "r") as f:
        found = []
        f.visititems(lambda name, obj: found.append(name) if isinstance(obj, h5py.Dataset) and obj.chunks is None
                     and obj.size and obj.id.get_offset() is not None
                     and obj.id.get_offset() <= offset < obj.id.get_offset() + obj.id.get_storage_size() else None)
    return found


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_flipped_byte_in_any_in_place_array_names_it_without_the_probe(raw_file, tmp_path, data, monkeypatch):
    path, ranges = raw_file
    offset, length = data.draw(st.sampled_from(ranges))
    pos = offset + data.draw(st.integers(0, length - 1))
    (owner,) = _owner(path, pos)
    raw = bytearray(path.read_bytes())
    raw[pos] ^= 1 << data.draw(st.integers(0, 7))
    work = tmp_path / "w.nc"
    work.write_bytes(bytes(raw))
    monkeypatch.setattr("ltpda_py.io._read.probe", lambda p: pytest.fail("the CRC should vouch for the metadata"))
    if owner.startswith("blobs/"):
        with pytest.raises(lp.TamperError, match=f"blob {owner[7:19]}"):
            lp.load(work)
    else:
        group, var = owner.rsplit("/", 1)
        with pytest.raises(lp.TamperError, match=f"'{group.split('/')[-1]}'.*'{var}'.*checksum"):
            lp.load(work)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_corruption_of_a_file_with_in_place_arrays(raw_file, tmp_path, data):
    path, _ = raw_file
    raw = bytearray(path.read_bytes())
    for pos, value in data.draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.integers(0, 255)),
                                         min_size=1, max_size=6)):
        raw[pos] = value
    if data.draw(st.booleans()):
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    work = tmp_path / "w.nc"
    work.write_bytes(bytes(raw))
    try:
        got = lp.load(work)
    except lp.LtpdaError:
        return
    orig = lp.load(path)
    for key in orig.names:
        assert got[key].history.id == orig[key].history.id
        for name, arr in orig[key]._data_arrays().items():
            assert got[key]._data_arrays()[name].tobytes() == arr.tobytes()


def test_object_hashes_are_those_of_format_2(tmp_path):
    """The storage checksums are outside the object hash: the same objects, the same hashes."""
    path = lp.save(build(), tmp_path / "f3.nc")

    def hashes(p):
        out = {}
        with h5py.File(p, "r") as f:
            f.visititems(lambda name, obj: out.__setitem__(name, obj.attrs["object_hash"])
                         if isinstance(obj, h5py.Group) and "object_hash" in obj.attrs else None)
        return out

    old, new = hashes(FORMAT2_FILE), hashes(path)
    assert len(old) == 8 and old == new
