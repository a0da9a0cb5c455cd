"""Classes without a real LTPDA file at hand (fsdata, xydata, cdata, pest, collection, plist,
several objects per file), built by hand as MCOS objects with mat-io, and bad input."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import astropy.units as u
import ltpda_build as B
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.core.errors import FileFormatError, ShapeError, UnitError
from ltpda_py.matfile._units import BASE_UNITS, PREFIXES, ltpda_unit

DATA = Path(__file__).resolve().parents[1] / "data" / "ltpda"
rng = np.random.default_rng(7)


def test_fsdata_with_prefixed_fractional_units(tmp_path):
    f = np.linspace(0.0, 5.0, 51)
    y = rng.normal(size=51)
    un = B.unit(["m", "Hz"], [1.0, -0.5], [1e-12, 1.0])  # pm Hz^-1/2, LTPDA 2.x double prefix
    path = B.save(tmp_path / "asd.mat", objs=B.ao(B.fsdata(f, y, un, enbw=0.15, navs=7.0, fs=10.0), "asd"))
    fsr = lp.read_ltpda(path)
    assert isinstance(fsr, lp.FrequencySeries)
    assert fsr.f.tobytes() == f.tobytes() and fsr.y.tobytes() == y.tobytes()
    assert fsr.units == u.pm * u.Hz ** Fraction(-1, 2)
    assert fsr.units.to(u.m * u.Hz**-0.5) == pytest.approx(1e-12, rel=1e-15)
    assert (fsr.enbw, fsr.navs, fsr.fs) == (0.15, 7, 10.0)
    lp.replay(fsr)
    lp.save(fsr, tmp_path / "asd.nc")
    assert lp.load(tmp_path / "asd.nc").units == fsr.units


def test_xydata_and_cdata(tmp_path):
    x = np.array([0.0, 1.0, 3.0, 7.0])
    y = x**2
    path = B.save(tmp_path / "xy.mat", objs=B.ao(B.xydata(x, y, B.unit(["V"], [1.0]), B.unit(["A"], [1.0],
                                                                                                 [1e-3])), "iv"))
    xy = lp.read_ltpda(path)
    assert isinstance(xy, lp.XYData) and xy.xunits == u.V and xy.units == u.mA
    assert xy.x.tobytes() == x.tobytes()
    c = lp.read_ltpda(B.save(tmp_path / "c.mat", objs=B.ao(B.cdata(np.array([[3.5]]), B.unit(["K"], [1.0]),
                                                                   dy=np.array([[0.25]])), "T")))
    assert isinstance(c, lp.Constant) and c.value.shape == () and float(c) == 3.5 and float(c.dy) == 0.25
    assert c.units == u.K
    m = np.arange(6.0).reshape(2, 3)
    cm = lp.read_ltpda(B.save(tmp_path / "cm.mat", objs=B.ao(B.cdata(m, B.unit([], [])), "M")))
    assert np.array_equal(cm.value, m) and cm.units == u.dimensionless_unscaled
    with pytest.raises(ShapeError, match="dx"):
        lp.read_ltpda(B.save(tmp_path / "dx.mat", objs=B.ao(B.xydata(x, y, B.unit(["s"], [1.0]), B.unit([], []),
                                                                     dx=np.ones((4, 1))), "e")))


def test_tsdata_with_explicit_time_axis_and_dy(tmp_path):
    t = 100.0 + np.arange(20) / 4.0
    y = rng.normal(size=20)
    dy = np.full((20, 1), 0.5)
    ts = lp.read_ltpda(B.save(tmp_path / "t.mat", objs=B.ao(B.tsdata(y, 4.0, t0_ms=1.0e12, toffset_ms=2000.0,
                                                                     x=t.reshape(-1, 1), dy=dy), "x")))
    assert ts.fs == 4.0 and ts.t0 == 102.0 and ts.epoch == "2001-09-09T01:46:40.000Z"
    assert np.array_equal(ts.dy, dy.ravel()) and ts.y.tobytes() == y.tobytes()
    uneven = t.copy()
    uneven[5] += 0.01
    with pytest.raises(ShapeError, match="not evenly sampled"):
        lp.read_ltpda(B.save(tmp_path / "u.mat", objs=B.ao(B.tsdata(y, 4.0, x=uneven.reshape(-1, 1)), "x")))


def test_ltpda3_axis_layout(tmp_path):
    def vec(data, units):
        return B.matio.utils.MatlabOpaque({"data": data, "ddata": B.EMPTY, "units": units, "name": B.s("")},
                                          "ltpda_vector")

    nm = B.unit(["m"], [1.0])
    nm.properties["vals"] = np.array([[-9]], dtype=np.int8)  # LTPDA 3.x: the prefix as an int8 power of ten
    y = rng.normal(size=8)
    ts3 = B.matio.utils.MatlabOpaque({"xaxis": vec(B.EMPTY, B.unit(["s"], [1.0])), "yaxis": vec(y.reshape(-1, 1), nm),
                                      "t0": B.time(0.0), "toffset": np.array([[500.0]]), "fs": np.array([[2.0]]),
                                      "nsecs": np.array([[4.0]])}, "tsdata")
    ts = lp.read_ltpda(B.save(tmp_path / "v3.mat", objs=B.ao(ts3, "v3")))
    assert ts.y.tobytes() == y.tobytes() and ts.t0 == 0.5 and ts.fs == 2.0 and ts.units == u.nm


def test_units_refused_or_exact(tmp_path):
    y = np.zeros(4)
    for names, exps, vals, match in ((["arb"], [1.0], [1.0], "arbitrary"), (["furlong"], [1.0], [1.0], "not known"),
                                     (["m"], [1.0], [3e-3], "power of ten"), (["m"], [0.3333], [1.0], "exact")):
        path = B.save(tmp_path / "bad.mat", objs=B.ao(B.tsdata(y, 1.0, yunits=B.unit(names, exps, vals)), "b"))
        with pytest.raises(UnitError, match=match) as err:
            lp.read_ltpda(path)
        assert "bad.mat" in str(err.value) and "'b'" in str(err.value)
    ok = B.save(tmp_path / "ok.mat", objs=B.ao(B.tsdata(y, 1.0, yunits=B.unit(["kg", "m", "s"], [1, 2, -3],
                                                                               [1, 1e3, 1e-6])), "w"))
    assert lp.read_ltpda(ok).units == u.kg * u.km**2 / u.us**3


def test_pest_chi2_is_unreduced(tmp_path):
    cov = np.array([[0.04, 0.01], [0.01, 0.09]])
    est = lp.read_ltpda(B.save(tmp_path / "p.mat", objs=B.pest(
        [1.5, -2.0], ["a", "tau"], [B.unit(["V"], [1.0]), B.unit(["s"], [1.0])], cov, np.sqrt(np.diag(cov)),
        chi2=1.25, dof=40.0)))
    assert isinstance(est, lp.ParameterEstimate)
    assert est.names == ("a", "tau") and tuple(est.units) == (u.V, u.s)
    assert np.array_equal(est.values, [1.5, -2.0]) and np.array_equal(est.cov, cov)
    assert est.chi2 == 50.0 and est.dof == 40  # LTPDA stores the reduced chi2
    steps = est.history.node.provenance["ltpda_objects"][0]["history"]["steps"]
    assert steps[0]["method"] == "xfit" and steps[0]["plist"] == {"FUNCTION": "P(1)*x"}
    lp.replay(est)
    with pytest.raises(ShapeError, match="dy disagrees"):
        lp.read_ltpda(B.save(tmp_path / "q.mat", objs=B.pest([1.0], ["a"], [B.unit([], [])], np.array([[4.0]]),
                                                            np.array([1.0]), 1.0, 1.0)))


def test_collection_and_several_variables(tmp_path):
    a = B.ao(B.tsdata(np.arange(5.0), 2.0), "a", uuid="ua")
    c = B.ao(B.cdata(np.array([[2.0]]), B.unit(["m"], [1.0])), "c", uuid="uc")
    coll = lp.read_ltpda(B.save(tmp_path / "coll.mat", objs=B.collection([a, c], ["first", "second"])))
    assert isinstance(coll, lp.Collection) and coll.names == ("first", "second")
    assert np.array_equal(coll["first"].y, np.arange(5.0)) and float(coll["second"]) == 2.0
    assert coll["first"].history.selector == "first"
    lp.replay(coll["second"])
    two = lp.read_ltpda(B.save(tmp_path / "two.mat", x=a, y=c))
    assert isinstance(two, lp.Collection) and two.names == ("a", "c") and two.name == "two"
    back = lp.replay(two["c"])
    assert float(back) == 2.0
    infos = two.history.node.provenance["ltpda_objects"]
    assert [i["uuid"] for i in infos] == ["ua", "uc"]
    nested = B.collection([B.collection([a], ["a"]), c], ["inner", "c"])
    with pytest.raises(FileFormatError, match="nested collections"):
        lp.read_ltpda(B.save(tmp_path / "nested.mat", objs=nested))
    with pytest.raises(FileFormatError, match="nested collections"):
        lp.read_ltpda(B.save(tmp_path / "mixed.mat", x=B.collection([a], ["a"]), y=c))


def test_plist_is_plain_parameters(tmp_path):
    pl = lp.read_ltpda(B.save(tmp_path / "pl.mat", objs=B.plist({"NAVS": np.array([[5.0]]), "WIN": B.s("BH92"),
                                                                  "T0": B.time(1.0e12)})))
    assert pl == {"NAVS": 5.0, "WIN": "BH92",
                  "T0": {"$time": {"utc_epoch_milli": 1.0e12, "utc": "2001-09-09T01:46:40.000Z"}}}


@pytest.mark.parametrize("make, match", [
    (lambda p: p.write_text("hello, not a MAT-file" * 20), "not a MATLAB v5/v7 MAT-file"),
    (lambda p: p.write_bytes(b"MATLAB 5.0 MAT-file"), "too short"),
    (lambda p: p.write_bytes((DATA / "in.mat").read_bytes()[:6000]), "truncated or corrupt"),
    (lambda p: p.write_bytes((DATA / "noise.mat").read_bytes()[:-100]), "truncated or corrupt"),
])
def test_bad_files_name_the_file(tmp_path, make, match):
    path = tmp_path / "bad.mat"
    make(path)
    with pytest.raises(FileFormatError, match=match) as err:
        lp.read_ltpda(path)
    assert str(path) in str(err.value)


def test_foreign_content_is_refused(tmp_path):
    import scipy.io as sio

    sio.savemat(tmp_path / "plain.mat", {"x": np.arange(3.0)})
    with pytest.raises(FileFormatError, match="variable 'x' is plain MATLAB data.*not a MAT-file written by LTPDA"):
        lp.read_ltpda(tmp_path / "plain.mat")
    miir = B.matio.utils.MatlabOpaque({"a": np.array([[1.0]]), "name": B.s("f")}, "miir")
    with pytest.raises(FileFormatError, match="LTPDA class 'miir' is not supported"):
        lp.read_ltpda(B.save(tmp_path / "miir.mat", objs=miir))
    other = B.matio.utils.MatlabOpaque({"a": np.array([[1.0]])}, "containers.Thing")
    with pytest.raises(FileFormatError, match="'containers.Thing' is not an LTPDA object"):
        lp.read_ltpda(B.save(tmp_path / "o.mat", objs=other))
    B.matio.save_to_mat(str(tmp_path / "v73.mat"), {"x": np.arange(3.0)}, version="v7.3")
    with pytest.raises(FileFormatError, match="v7.3"):
        lp.read_ltpda(tmp_path / "v73.mat")
    with pytest.raises(FileFormatError, match="no such file"):
        lp.read_ltpda(tmp_path / "missing.mat")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["m", "s", "K", "A", "W", "V", "Hz", "N"]), st.sampled_from(sorted(PREFIXES)),
                          st.sampled_from([-2.0, -1.5, -1.0, -0.5, 0.5, 1.0, 2.0, 3.0])), min_size=1, max_size=4))
def test_unit_conversion_matches_the_si_definition(factors):
    names, powers, exps = zip(*factors)
    got = ltpda_unit({"strs": list(names), "exps": list(exps), "vals": [float(f"1e{p}") for p in powers]}, "u")
    # oracle: SI scale and dimensions built from the definitions, without astropy's prefixed names
    want = u.dimensionless_unscaled
    for n, p, e in factors:
        want = want * u.CompositeUnit(10.0**p, [u.Unit(BASE_UNITS[n])], [1]) ** Fraction(e).limit_denominator(4)
    assert got.physical_type == want.physical_type
    assert got.decompose().scale == pytest.approx(want.decompose().scale, rel=1e-12)
    assert dict(zip(got.decompose().bases, got.decompose().powers)) == dict(
        zip(want.decompose().bases, want.decompose().powers))
