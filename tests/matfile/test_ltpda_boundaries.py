"""LTPDA MAT-files at the boundary: fields the public constructors would refuse are refused at
import too, naming the file, object and field; nothing is truncated, reshaped or dropped.

Found by an adversarial probe in session 12 (every test here failed on the previous code: a
silently wrong value, or a raw numpy/datetime/h5py error). Files are made with the test
builder (``ltpda_build``, mat-io's own writer); oracles are the values written into them.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import FileFormatError, ShapeError

pytest.importorskip("matio")
sys.path.insert(0, str(Path(__file__).parent))
import ltpda_build as B


def _read(tmp_path, obj, name="f.mat", **variables):
    return lp.read_ltpda(B.save(str(tmp_path / name), objs=obj, **variables))


def _ts(mod=None, *args, **kw):
    d = B.tsdata(np.arange(4.0), 10.0, *args, **kw)
    if mod is not None:
        mod(d.properties)
    return B.ao(d, "ts")


# ------------------------------------------------------------------------------ time series
@pytest.mark.parametrize("toffset", [np.nan, np.inf])
def test_non_finite_toffset_is_refused(tmp_path, toffset):
    with pytest.raises(FileFormatError, match=r"f\.mat: objs: ao 'ts' \(tsdata\) toffset: expected a finite"):
        _read(tmp_path, B.ao(B.tsdata(np.arange(4.0), 10.0, 1.3e12, toffset), "ts"))


@pytest.mark.parametrize("x", [np.zeros((4, 1)), np.array([[3.0], [2.0], [1.0], [0.0]])])
def test_stored_time_axis_constant_or_decreasing_is_refused(tmp_path, x):
    """A constant axis used to give fs = inf."""
    obj = _ts(lambda p: p.update(x=x, fs=np.array([[np.nan]]), nsecs=np.array([[np.nan]])))
    with pytest.raises(ShapeError, match="stored time axis is not finite and strictly increasing"):
        _read(tmp_path, obj)


@pytest.mark.parametrize("mod, got", [(lambda p: p.__setitem__("t0", np.array([[1.3e12]])), "ndarray"),
                                      (lambda p: p.pop("t0"), "nothing")])
def test_t0_that_is_no_time_object_is_refused(tmp_path, mod, got):
    """Both used to give the epoch 1970-01-01 without a word."""
    with pytest.raises(FileFormatError, match=f"t0: expected an LTPDA time object .the epoch., got {got}"):
        _read(tmp_path, _ts(mod))


@pytest.mark.parametrize("t0_ms, epoch", [(-6.2e13, "0005-04-19T09:46:40.000Z"),
                                          (-62135596800000.0, "0001-01-01T00:00:00.000Z"),
                                          (1234567890123.0, "2009-02-13T23:31:30.123Z")])
def test_epochs_have_four_digit_years_and_save(tmp_path, t0_ms, epoch):
    """Oracle: the calendar by hand (-6.2e13 ms = 717592 days 9h46m40s before 1970)."""
    ts = _read(tmp_path, B.ao(B.tsdata(np.arange(4.0), 10.0, t0_ms=t0_ms), "ts"))
    assert ts.epoch == epoch
    lp.save(ts, tmp_path / "t.nc")
    assert lp.load(tmp_path / "t.nc").epoch == epoch


@pytest.mark.parametrize("t0_ms, match", [(1e20, "outside the years 1-9999"), (np.nan, "is not finite")])
def test_times_out_of_range_are_refused_naming_the_field(tmp_path, t0_ms, match):
    with pytest.raises(FileFormatError, match=rf"f\.mat: objs: ao 'ts' \(tsdata\) t0: .*{match}"):
        _read(tmp_path, B.ao(B.tsdata(np.arange(4.0), 10.0, t0_ms=t0_ms), "ts"))


def test_empty_utc_epoch_milli_is_refused(tmp_path):
    d = B.tsdata(np.arange(4.0), 10.0)
    d.properties["t0"].properties["utc_epoch_milli"] = B.EMPTY
    with pytest.raises(FileFormatError, match="t0: no time value"):
        _read(tmp_path, B.ao(d, "ts"))


@pytest.mark.parametrize("proctime, match", [(1e20, "outside the years"), (np.nan, "not finite")])
def test_bad_history_times_name_the_file(tmp_path, proctime, match):
    h = B.history("ao", "ao", "h0", {})
    h.properties["proctime"] = np.array([[proctime]])
    with pytest.raises(FileFormatError, match=rf"f\.mat: objs: LTPDA history cannot be read .*{match}"):
        _read(tmp_path, B.ao(B.tsdata(np.arange(4.0), 10.0), "ts", hist=h))


@pytest.mark.parametrize("field, value, error, match", [
    ("fs", np.array([[10.0, 20.0]]), FileFormatError, "fs: expected a numeric scalar"),
    ("toffset", np.array(["5"]), FileFormatError, "toffset: expected a numeric scalar"),
    ("dy", np.array(["abc"]), FileFormatError, "dy: expected real numbers"),
    ("dy", np.array([[0.5 + 3j], [0.5 + 3j], [1.0], [1.0]]), ShapeError, "dy: complex values"),
])
def test_odd_numeric_fields_are_refused_by_name(tmp_path, field, value, error, match):
    with pytest.raises(error, match=match):
        _read(tmp_path, _ts(lambda p: p.__setitem__(field, value)))


def test_nul_in_a_name_is_refused_at_import(tmp_path):
    """It used to be imported, and lp.save then failed inside h5py."""
    with pytest.raises(ShapeError, match="name: must not contain NUL"):
        _read(tmp_path, B.ao(B.tsdata(np.arange(3.0), 1.0), "ab\x00cd"))


# ------------------------------------------------------------------------------ spectra
def _fs(**kw):
    return B.ao(B.fsdata(np.linspace(0, 5, 6), np.arange(6.0) + 1, B.unit(["m"], [1]), **kw), "asd")


@pytest.mark.parametrize("kw, match", [(dict(navs=7.5), "navs: expected whole numbers >= 1, got .*7.5"),
                                       (dict(navs=0.0), "navs: expected whole numbers >= 1"),
                                       (dict(enbw=-1.0), r"enbw: expected finite numbers > 0"),
                                       (dict(fs=-10.0), "fs: expected a sampling frequency > 0")])
def test_fsdata_metadata_is_validated_as_frequency_series_does(tmp_path, kw, match):
    """navs 7.5 used to become 7, and the others were kept as they were."""
    with pytest.raises(ShapeError, match=match):
        _read(tmp_path, _fs(**kw))
    with pytest.raises(ShapeError):  # the same values through the public constructor
        lp.FrequencySeries(f=np.linspace(0, 5, 6), y=np.arange(6.0) + 1, **kw)


def test_per_frequency_enbw_and_navs_are_read(tmp_path):
    """LTPDA's lpsd-style spectra carry one enbw per bin; it used to crash with a bare TypeError."""
    obj = _fs()
    data = obj.properties["data"]
    data.properties["enbw"] = np.linspace(0.1, 0.6, 6)[:, None]
    data.properties["navs"] = np.arange(1.0, 7.0)[None, :]
    fs = _read(tmp_path, obj)
    np.testing.assert_array_equal(fs.enbw, np.linspace(0.1, 0.6, 6))
    np.testing.assert_array_equal(fs.navs, np.arange(1, 7))


def test_nan_fsdata_metadata_still_means_unknown(tmp_path):
    fs = _read(tmp_path, _fs(navs=np.nan, enbw=np.nan, fs=np.nan))
    assert fs.navs is None and fs.enbw is None and fs.fs is None


# ------------------------------------------------------------------------------ constants
def test_cdata_dy_of_another_shape_is_refused(tmp_path):
    """A 3x2 dy for a 2x3 value used to be reshaped, pairing values with the wrong dy."""
    val = np.arange(6.0).reshape(2, 3)
    for dy in (np.arange(6.0).reshape(3, 2) + 10, np.array([[0.1, 0.4, 0.2, 0.5, 0.3, 0.6]])):
        with pytest.raises(ShapeError, match=r"dy: shape \(\d, \d\) does not match the values' shape \(2, 3\)"):
            _read(tmp_path, B.ao(B.cdata(val, B.unit(["K"], [1]), dy=dy), "c"))


def test_cdata_dy_of_the_same_shape_and_vector_dy_are_kept(tmp_path):
    val = np.arange(6.0).reshape(2, 3)
    dy = val / 10 + 1
    c = _read(tmp_path, B.ao(B.cdata(val, B.unit(["K"], [1]), dy=dy), "c"))
    np.testing.assert_array_equal(c.dy, dy)
    ts = _read(tmp_path, _ts(lambda p: p.__setitem__("dy", np.array([[0.1, 0.2, 0.3, 0.4]]))), name="g.mat")
    np.testing.assert_array_equal(ts.dy, [0.1, 0.2, 0.3, 0.4])  # a row dy for a column y


# ------------------------------------------------------------------------------ estimates
def test_pest_complex_values_are_refused(tmp_path):
    p = B.pest([1.0 + 2j, 2.0], ["a", "b"], [B.unit(["m"], [1]), B.unit(["s"], [1])], np.diag([0.01, 0.04]),
               np.array([0.1, 0.2]), 1.5, 10.0)
    with pytest.raises(ShapeError, match="pest 'fit' y: complex values"):
        _read(tmp_path, p)


def test_pest_fractional_dof_and_wrong_cov_shape_are_refused(tmp_path):
    with pytest.raises(ShapeError, match="dof: expected a whole number >= 0 .* got 3.7"):
        _read(tmp_path, B.pest([1.0], ["a"], [B.unit(["m"], [1])], np.array([[0.01]]), np.array([0.1]), 1.5, 3.7))
    p = B.pest([1.0, 2.0], ["a", "b"], [B.unit(["m"], [1])] * 2, np.eye(3), np.array([1.0, 1.0]), 1.5, 10.0)
    with pytest.raises(ShapeError, match=r"cov: shape \(3, 3\) for 2 parameters"):
        _read(tmp_path, p, name="g.mat")
    p = B.pest([1.0], ["a"], [B.unit(["m"], [1])], np.array([[0.01]]), np.array([0.1]), 1.5, 10.0)
    p.properties["chi2"] = np.array([[1.0, 2.0]])
    with pytest.raises(FileFormatError, match="chi2: expected a numeric scalar"):
        _read(tmp_path, p, name="h.mat")


def test_pest_whole_dof_gives_chi2_times_dof(tmp_path):
    est = _read(tmp_path, B.pest([1.0], ["a"], [B.unit(["m"], [1])], np.array([[0.01]]), np.array([0.1]), 1.5, 4.0))
    assert est.dof == 4 and est.chi2 == 6.0


# ------------------------------------------------------------------------------ collections and depth
def _c(v, name):
    return B.ao(B.cdata(np.array([[v]]), B.unit([], [])), name, uuid=f"u{v}")


def test_member_keys_that_collide_after_disambiguation_keep_every_member(tmp_path):
    """'x', 'x[3]', 'x' and variables 'a', 'a [v3]', 'a' used to lose one object each."""
    coll = _read(tmp_path, B.collection([_c(1.0, "x"), _c(2.0, "x[3]"), _c(3.0, "x")], ["", "", ""]))
    assert sorted(float(v) for v in coll.values()) == [1.0, 2.0, 3.0]
    many = lp.read_ltpda(B.save(str(tmp_path / "v.mat"), v1=_c(1.0, "a"), v2=_c(2.0, "a [v3]"), v3=_c(3.0, "a")))
    assert sorted(float(v) for v in many.values()) == [1.0, 2.0, 3.0]


def test_histories_of_thousands_of_steps_are_read(tmp_path):
    """About 200 nested steps used to be reported as a corrupt file (mat-io's recursion) and
    our own tree walk recursed once per step. Oracle: the number of steps written."""
    n = 1500
    h = B.history("ao", "ao", "h0", {})
    for i in range(1, n):
        h = B.history("scale", "ao", f"h{i}", {"FACTOR": np.array([[2.0]])}, inputs=[h])
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 30000))  # the builder (mat-io's writer) recurses too
    try:
        path = B.save(str(tmp_path / "deep.mat"), objs=B.ao(B.cdata(np.array([[1.0]]), B.unit([], [])), "deep", hist=h))
    finally:
        sys.setrecursionlimit(limit)
    got = lp.read_ltpda(path)
    steps = got.history.node.provenance["ltpda_objects"][0]["history"]["steps"]
    assert len(steps) == n and [s["method"] for s in steps[:2]] == ["ao", "scale"]
    assert sys.getrecursionlimit() == limit


def test_info_summarises_odd_fields_instead_of_crashing(tmp_path):
    from ltpda_py.matfile.info import describe

    obj = _ts(lambda p: p.__setitem__("fs", np.array([[10.0, 20.0]])))
    obj.properties["name"] = np.array([[5.0]])
    text = describe(B.save(str(tmp_path / "i.mat"), objs=obj))
    assert "not text" in text and "fs unreadable" in text
