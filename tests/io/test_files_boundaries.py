"""Files at the boundary (issue 9, items 6, 8, 9, 10): member names and groups, complex
non-finite values, unstorable names, disk full, corrupt and crafted files, umask, stale
temporaries, symlinks, old files.

Oracles: the objects compared field by field and byte by byte; files edited or crafted with
h5py (hashes re-sealed with tests/io/forge.py where the defence behind the hashes is tested);
a subprocess under ``RLIMIT_FSIZE``; ``os.stat``; a format-1 file written by the previous
release (tests/data/format1_sample.nc, made with commit 67e81b3).
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import stat

import h5py
import numpy as np
import pytest
from forge import reseal

import ltpda_py as lp

# ------------------------------------------------------------------ collections and names


def _ts(y, name, **kw):
    return lp.TimeSeries(np.asarray(y, dtype=float), fs=1.0, name=name, **kw)


def test_members_a_slash_b_and_a_percent_2F_b_are_both_kept(tmp_path):
    coll = lp.Collection([_ts([1.0, 2.0], "a/b"), _ts([3.0, 4.0, 5.0], "a%2Fb"), _ts([6.0], "%")], name="c")
    lp.save(coll, tmp_path / "c.nc")
    back = lp.load(tmp_path / "c.nc")
    assert back.names == ("a/b", "a%2Fb", "%")
    np.testing.assert_array_equal(back["a/b"].y, [1.0, 2.0])
    np.testing.assert_array_equal(back["a%2Fb"].y, [3.0, 4.0, 5.0])
    np.testing.assert_array_equal(back["%"].y, [6.0])
    with h5py.File(tmp_path / "c.nc", "r") as f:
        assert sorted(f["data"]) == ["%25", "a%252Fb", "a%2Fb"]


def test_swapped_member_groups_are_detected(tmp_path):
    path = tmp_path / "pn.nc"
    lp.save(lp.Collection([_ts([1.0], "p"), _ts([-1.0], "n")], name="pn"), path)
    with h5py.File(path, "r+") as f:
        f.move("data/p", "data/tmp")
        f.move("data/n", "data/p")
        f.move("data/tmp", "data/n")
    with pytest.raises(lp.TamperError, match="swapped"):
        lp.load(path)


def test_swapped_members_with_names_edited_too_are_detected(tmp_path):
    """Even with names swapped and every member's own hash re-sealed, the collection's
    member hashes (which the attacker left alone) catch it."""
    from forge import reseal_group

    path = tmp_path / "pn.nc"
    lp.save(lp.Collection([_ts([1.0], "p"), _ts([-1.0], "n")], name="pn"), path)
    with h5py.File(path, "r+") as f:
        f.move("data/p", "data/tmp")
        f.move("data/n", "data/p")
        f.move("data/tmp", "data/n")
        f["data/p"].attrs["name"], f["data/n"].attrs["name"] = "p", "n"
        reseal_group(f["data/p"])
        reseal_group(f["data/n"])
    with pytest.raises(lp.TamperError, match="member 'p' does not match"):
        lp.load(path)


@pytest.mark.parametrize("values", [
    [complex(1.0, np.inf), complex(2.0, np.nan), complex(np.inf, -np.inf), complex(-0.0, -0.0),
     complex(np.nan, 3.0)],
])
def test_complex_non_finite_round_trip_exactly(values, tmp_path):
    ts = lp.TimeSeries(np.array(values), fs=1.0, name="z")
    back = lp.load(lp.save(ts, tmp_path / "z.nc"))
    assert back.y.tobytes() == ts.y.tobytes()
    # the same values as a literal blob of a leaf that is not saved itself
    derived = lp.split(ts, samples=[1, 4])
    back2 = lp.load(lp.save(derived, tmp_path / "d.nc"))
    leaf = next(n for n in back2.history.nodes() if n.op == "TimeSeries")
    (blob,) = leaf.blobs.values()
    assert blob.tobytes() == ts.y.tobytes()
    assert lp.replay(back2).y.tobytes() == derived.y.tobytes()


@pytest.mark.parametrize("bad", [".", "..", "a\udc80b", "\ud800"])
def test_unstorable_names_refused_when_the_object_is_made(bad):
    with pytest.raises(lp.ShapeError, match="name"):
        _ts([1.0], bad)
    with pytest.raises(lp.ShapeError, match="name"):
        _ts([1.0], "ok").with_name(bad)
    with pytest.raises(lp.ShapeError, match="name"):
        lp.Collection([_ts([1.0], "x")], name=bad)


def test_unstorable_description_is_a_library_error_at_save(tmp_path):
    ts = lp.TimeSeries([1.0], name="x", description="bad \udc80")
    with pytest.raises(lp.ShapeError, match="description"):
        lp.save(ts, tmp_path / "x.nc")
    assert list(tmp_path.iterdir()) == []


def test_dotted_names_that_hdf5_can_store_round_trip(tmp_path):
    coll = lp.Collection([_ts([1.0], ".a"), _ts([2.0], "a."), _ts([3.0], "...")], name="dots")
    back = lp.load(lp.save(coll, tmp_path / "d.nc"))
    assert back.names == (".a", "a.", "...")


# ------------------------------------------------------------------ disk full (item 8)

_DISK_FULL = r"""
import gc, resource, signal, sys
import numpy as np
import ltpda_py as lp
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
prev = sys.argv[1]
lp.save(lp.TimeSeries(np.arange(10.0), fs=1.0, name="previous"), prev)
resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))
big = lp.TimeSeries(np.random.default_rng(1).normal(size=200_000), fs=1.0, name="big")
try:
    lp.save(big, prev)
except lp.FileWriteError as exc:
    print("LIBRARY-ERROR", str(exc).splitlines()[0])
gc.collect()
del big
gc.collect()
print("CLEAN-EXIT")
"""


def test_file_size_limit_during_save_is_a_clean_library_error(tmp_path, subprocess_env):
    import subprocess
    import sys

    prev = tmp_path / "prev.nc"
    proc = subprocess.run([sys.executable, "-c", _DISK_FULL, str(prev)], capture_output=True, text=True,
                          env=subprocess_env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "LIBRARY-ERROR" in proc.stdout and "CLEAN-EXIT" in proc.stdout
    assert "File too large" in proc.stdout
    assert "Traceback" not in proc.stderr
    assert lp.load(prev).name == "previous"
    assert [p.name for p in tmp_path.iterdir()] == ["prev.nc"]


# ------------------------------------------------------------------ corrupt and crafted files (item 9)


@pytest.fixture
def saved(tmp_path):
    coll = lp.Collection([_ts([1.0, 2.0, 3.0], "a", units="K"), (_ts([4.0, 5.0], "b") * 2.0).with_name("b2")],
                         name="pair")
    path = tmp_path / "pair.nc"
    lp.save(coll, path)
    return path


def _edit(path, tmp_path, label, fn, seal=False):
    dst = tmp_path / f"{label}.nc"
    shutil.copy(path, dst)
    with h5py.File(dst, "r+") as f:
        fn(f)
    if seal:
        reseal(dst)
    return dst


_ROOT_EDITS = {
    "format_as_array": lambda f: f.attrs.__setitem__("ltpda_py_format", np.array([1, 2])),
    "format_as_number": lambda f: f.attrs.__setitem__("ltpda_py_format", 2),
    "data_is_dataset": lambda f: (f.__delitem__("data"), f.create_dataset("data", data=[1.0])),
    "history_is_dataset": lambda f: (f.__delitem__("history"), f.create_dataset("history", data=[1.0])),
    "blobs_missing": lambda f: f.__delitem__("blobs"),
    "history_id_missing": lambda f: f["history"].__delitem__("id"),
    "history_op_missing": lambda f: f["history"].__delitem__("op"),
    "member_group_missing": lambda f: f["data"].__delitem__("a"),
    "ltpda_type_bytes_array": lambda f: f["data/a"].attrs.__setitem__("ltpda_type", np.array([b"x", b"y"])),
}


@pytest.mark.parametrize("label", sorted(_ROOT_EDITS))
def test_corrupt_structure_raises_library_errors(saved, tmp_path, label):
    bad = _edit(saved, tmp_path, label, _ROOT_EDITS[label])
    with pytest.raises((lp.FileFormatError, lp.TamperError)):
        lp.load(bad)


_CRAFTED = {  # hashes re-sealed: these reach the code behind the hash checks
    "members_not_json": lambda f: f["data"].attrs.__setitem__("members", "[not json"),
    "members_not_a_list": lambda f: f["data"].attrs.__setitem__("members", '{"a": 1}'),
    "meta_not_json": lambda f: f["data/a"].attrs.__setitem__("meta", "{"),
    "meta_fs_negative": lambda f: f["data/a"].attrs.__setitem__("meta", '{"fs":-1.0,"t0":0.0}'),
    "meta_fs_string": lambda f: f["data/a"].attrs.__setitem__("meta", '{"fs":"1","t0":0.0}'),
    "dtypes_object": lambda f: f["data/a"].attrs.__setitem__("dtypes", '{"y":"|O"}'),
    "units_garbage": lambda f: f["data/a"].attrs.__setitem__("ltpda_units", "not a unit ((("),
    "selector_dict": lambda f: f["data/a"].attrs.__setitem__("history_selector", '{"x":1}'),
    "inputs_not_pairs": lambda f: f["history/inputs"].__setitem__(1, "[1,2,3]"),
    "deep_provenance": lambda f: f["history/provenance"].__setitem__(0, "[" * 100000 + "]" * 100000),
    "version_text": lambda f: (f["history"].__delitem__("version"),
                               f["history"].create_dataset("version",
                                                           data=np.array([b"x"] * f["history/op"].shape[0]))),
}


@pytest.mark.parametrize("label", sorted(_CRAFTED))
def test_crafted_files_with_valid_hashes_raise_library_errors(saved, tmp_path, label):
    bad = _edit(saved, tmp_path, label, _CRAFTED[label], seal=True)
    try:
        obj = lp.load(bad)
    except (lp.FileFormatError, lp.TamperError):
        return
    # accepted: then it must be the saved content (e.g. unreadable provenance is not identity)
    orig = lp.load(saved)
    assert label == "deep_provenance"
    assert [m.y.tobytes() for m in obj] == [m.y.tobytes() for m in orig]


def _nested_file(path, depth):
    """A crafted file: collections nested ``depth`` deep (hashes sealed)."""
    lp.save(_ts([1.0], "leaf"), path)
    with h5py.File(path, "r+") as f:
        leaf = dict(f["data"].attrs)
        node = leaf["history_node"]
        f.move("data", "leaf_tmp")
        g = f.create_group("data")
        for _ in range(depth):
            g.attrs.update({"ltpda_type": "Collection", "name": "c", "description": "", "history_node": node,
                            "history_selector": "null", "members": '["c"]'})
            g = g.create_group("c")
        f.move("leaf_tmp", g.name + "/leaf")
        g.attrs.update({"ltpda_type": "Collection", "name": "c", "description": "", "history_node": node,
                        "history_selector": "null", "members": '["leaf"]'})
    reseal(path)


def test_info_on_deeply_nested_crafted_file_is_one_line_error(tmp_path, capsys):
    from ltpda_py.cli import main

    path = tmp_path / "deep.nc"
    _nested_file(path, 400)
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "nested deeper" in err and "Recursion" not in err


def test_nesting_within_the_limit_loads(tmp_path):
    path = tmp_path / "ok.nc"
    _nested_file(path, 10)
    obj = lp.load(path)
    for _ in range(11):  # /data and 10 nested collections
        obj = obj[0]
    assert obj.name == "leaf"


# ------------------------------------------------------------------ files as users expect (item 10)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_saved_file_mode_honours_umask(tmp_path, mask):
    old = os.umask(mask)
    try:
        lp.save(_ts([1.0], "x"), tmp_path / "x.nc")
        lp.save(_ts([2.0], "x"), tmp_path / "x.nc")  # replacing keeps the rule
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "x.nc").st_mode) == 0o666 & ~mask


def test_stale_temporaries_of_that_target_are_removed(tmp_path):
    keep = [".other.nc.abcd1234.tmp", "r.nc.abcd1234.tmp", ".r.nc.ABCD1234.tmp", ".r.nc.abc.tmp", ".r.nc.held0000.tmp"]
    stale = [".r.nc.abcd1234.tmp", ".r.nc.x_9y8z7w.tmp"]
    for name in keep + stale:
        (tmp_path / name).write_bytes(b"\x89HDF half-written")
    os.mkdir(tmp_path / ".r.nc.dir00000.tmp")  # not a regular file: left alone
    held = os.open(tmp_path / ".r.nc.held0000.tmp", os.O_RDONLY)
    fcntl.flock(held, fcntl.LOCK_EX)  # a live writer holds this one
    try:
        lp.save(_ts([1.0], "x"), tmp_path / "r.nc")
    finally:
        os.close(held)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([*keep, ".r.nc.dir00000.tmp", "r.nc"])


@pytest.mark.parametrize("name", ["n" * 247 + ".nc", "µ" * 125 + ".nc", "x" * 251 + ".nc"])
def test_names_up_to_name_max_save_and_load(tmp_path, name):
    """A target name within 14 bytes of NAME_MAX (255 bytes here) used to fail: the temporary
    name ``.<name>.XXXXXXXX.tmp`` was too long. Oracle: os.pathconf and the bytes of the name."""
    assert len(os.fsencode(name)) <= os.pathconf(tmp_path, "PC_NAME_MAX")
    assert len(os.fsencode(name)) + 14 > os.pathconf(tmp_path, "PC_NAME_MAX")
    lp.save(_ts([1.0, 2.0], "x"), tmp_path / name)
    lp.save(_ts([3.0], "y"), tmp_path / name)  # replacing it as well
    np.testing.assert_array_equal(lp.load(tmp_path / name).y, [3.0])
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_stale_temporary_of_a_long_target_is_removed_and_others_kept(tmp_path):
    from ltpda_py.io._fsio import _temp_prefix

    name, other = "a" * 246 + ".nc", "a" * 245 + "b.nc"
    prefix = _temp_prefix(tmp_path / name)
    assert prefix != f".{name}." and len(os.fsencode(prefix)) + 12 <= 255
    assert _temp_prefix(tmp_path / other) != prefix  # the digest tells the two targets apart
    stale = tmp_path / f"{prefix}abcd1234.tmp"
    keep = tmp_path / f"{_temp_prefix(tmp_path / other)}abcd1234.tmp"
    stale.write_bytes(b"\x89HDF half-written")
    keep.write_bytes(b"\x89HDF half-written")
    lp.save(_ts([1.0], "x"), tmp_path / name)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, keep.name])


def test_name_longer_than_name_max_is_refused_by_name(tmp_path):
    """Both used to raise pathlib's raw OSError (ENAMETOOLONG from is_symlink / exists)."""
    with pytest.raises(lp.FileWriteError, match=r"path: cannot write .* \(File name too long\)"):
        lp.save(_ts([1.0], "x"), tmp_path / ("z" * 256 + ".nc"))
    with pytest.raises(FileNotFoundError, match="path: .* cannot name a file .File name too long"):
        lp.load(tmp_path / ("z" * 256 + ".nc"))


def test_save_through_symlink_replaces_target_and_keeps_link(tmp_path):
    target = tmp_path / "store" / "real.nc"
    target.parent.mkdir()
    lp.save(_ts([1.0], "old"), target)
    link = tmp_path / "link.nc"
    link.symlink_to(target)
    assert lp.save(_ts([2.0, 3.0], "new"), link) == link
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert lp.load(target).name == "new" and lp.load(link).name == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.nc", "store"]
    assert [p.name for p in target.parent.iterdir()] == ["real.nc"]


def test_save_through_dangling_symlink_creates_the_target(tmp_path):
    link = tmp_path / "link.nc"
    link.symlink_to(tmp_path / "made.nc")
    lp.save(_ts([1.0], "x"), link)
    assert link.is_symlink() and lp.load(tmp_path / "made.nc").name == "x"


def test_overwrite_false_through_symlink(tmp_path):
    lp.save(_ts([1.0], "x"), tmp_path / "t.nc")
    (tmp_path / "l.nc").symlink_to(tmp_path / "t.nc")
    with pytest.raises(FileExistsError):
        lp.save(_ts([1.0], "y"), tmp_path / "l.nc", overwrite=False)


# ------------------------------------------------------------------ old files


def test_format_1_file_of_the_previous_release_still_loads(repo_root):
    """Written by commit 67e81b3 (astropy strings in ``units``, only "/" escaped in group names)."""
    path = repo_root / "tests" / "data" / "format1_sample.nc"
    coll = lp.load(path)
    assert coll.names == ("asd", "a/b", "gain", "doubled")
    assert coll["asd"].units == lp.core.units.parse_unit("mK(1/2)")
    assert coll["a/b"].units == lp.core.units.parse_unit("m / (Hz(1/2) s2)")
    np.testing.assert_array_equal(coll["a/b"].y, [1 + 2j, -1j])
    assert coll["gain"].units == lp.core.units.DIMENSIONLESS
    ids = {k: v.history.id for k, v in coll.items()}
    assert ids == {"asd": "471ec6b3df9859d2b2dffd46eeb0800205b3b741", "a/b": "8f47db0cea6f8467a1f7ffd6044dbba531572c6d",
                   "gain": "6adb2edd7c65f59e85bfb29c49f0bd78fae6a194",
                   "doubled": "1396a81cd99cc3b4cd8cfef3eaffbb5e9777a5fc"}
    assert lp.replay(coll["doubled"]).y.tobytes() == coll["doubled"].y.tobytes()
    with h5py.File(path, "r") as f:
        assert f.attrs["ltpda_py_format"] == "1"


def test_format_1_file_swapped_members_still_detected(repo_root, tmp_path):
    bad = tmp_path / "f1.nc"
    shutil.copy(repo_root / "tests" / "data" / "format1_sample.nc", bad)
    with h5py.File(bad, "r+") as f:
        f.move("data/asd", "data/tmp")
        f.move("data/gain", "data/asd")
        f.move("data/tmp", "data/gain")
    with pytest.raises(lp.TamperError, match="swapped"):
        lp.load(bad)


def test_resaved_file_is_format_3(tmp_path, repo_root):
    coll = lp.load(repo_root / "tests" / "data" / "format1_sample.nc")
    lp.save(coll, tmp_path / "f2.nc")
    with h5py.File(tmp_path / "f2.nc", "r") as f:
        assert f.attrs["ltpda_py_format"] == "3"
        assert json.loads(f["data"].attrs["member_hashes"]).keys() == {"asd", "a/b", "gain", "doubled"}
    back = lp.load(tmp_path / "f2.nc")
    assert {k: v.history.id for k, v in back.items()} == {k: v.history.id for k, v in coll.items()}
