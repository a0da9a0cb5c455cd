"""Files read by the standards' own clients: UDUNITS-2 (cf_units), pint's CF registry
(cf_xarray), plain xarray and cf_xarray for the CF time axis, the ``prov`` package for
PROV-JSON; output selectors protected by the object hash.

Oracles: cf_units (the UDUNITS-2 C library) converting the written string to SI base units
against astropy's own decomposition; pint likewise; xarray's CF decoding of the time axis
against ``epoch + t0 + k / fs`` computed with numpy datetime64; prov's deserializer.
"""

from __future__ import annotations

import json

import astropy.units as u
import h5py
import numpy as np
import pytest
import xarray as xr

import ltpda_py as lp
from ltpda_py.io._cf import cf_units_string

cf_units = pytest.importorskip("cf_units")

UNITS = ["m / (Hz(1/2) s2)", "K2/Hz", "mK", "uK / Hz(1/2)", "N m", "", "Jy", "ct / s", "uV", "km / h",
         "m s-2", "rad", "deg", "kg m2", "nm", "pW", "0.001 K2", "Hz(1/3)", "W / m2", "deg_C", "mbar", "mg"]


def _si_factor_udunits(text: str, unit: u.UnitBase) -> float:
    """1 <text> in the SI base units of astropy's decomposition, as UDUNITS-2 converts it."""
    dec = unit.decompose()
    si = " ".join(f"{b.to_string()}{'' if p == 1 else int(p)}" for b, p in zip(dec.bases, dec.powers)) or "1"
    return float(cf_units.Unit(text).convert(1.0, cf_units.Unit(si)))


@pytest.mark.parametrize("text", UNITS)
def test_written_units_are_read_correctly_by_udunits(text, tmp_path):
    unit = lp.core.units.parse_unit(text)
    ts = lp.TimeSeries([1.0, 2.0], fs=1.0, units=text, name="x")
    lp.save(ts, tmp_path / "u.nc")
    with h5py.File(tmp_path / "u.nc", "r") as f:
        written = f["data/y"].attrs["units"]
        written = written.decode() if isinstance(written, bytes) else written
        assert f["data"].attrs["ltpda_units"] == lp.core.units.unit_str(unit)
    dec = unit.decompose()
    rational = any(float(p) != int(p) for p in dec.powers) or any(
        float(p) != int(p) for p in getattr(unit, "powers", [1]))
    unknown = any(b not in (u.m, u.kg, u.s, u.A, u.K, u.mol, u.cd, u.rad) for b in dec.bases)
    if unit == u.deg_C:
        assert cf_units.Unit(written).convert(0.0, cf_units.Unit("K")) == pytest.approx(273.15, abs=1e-12)
        return
    if rational or unknown:
        # UDUNITS-2 cannot express it: it must refuse the string, never read another unit
        with pytest.raises(ValueError):
            cf_units.Unit(written)
        return
    assert _si_factor_udunits(written, unit) == pytest.approx(dec.scale, rel=1e-12, abs=0)
    if unit == lp.core.units.DIMENSIONLESS:
        assert written == "1"
    back = lp.load(tmp_path / "u.nc")
    assert back.units == unit


def test_the_reported_misreading_is_gone():
    """UDUNITS-2 read astropy's "m / (Hz(1/2) s2)" as 2 m.s-1 (issue 9)."""
    unit = lp.core.units.parse_unit("m / (Hz(1/2) s2)")
    assert cf_units.Unit(unit.to_string()).definition == "2 m.s-1"  # the old spelling, misread
    with pytest.raises(ValueError):
        cf_units.Unit(cf_units_string(unit))  # the new one is refused instead


@pytest.mark.parametrize("text", UNITS)
def test_written_units_are_read_correctly_by_pint_cf_registry(text):
    cfx = pytest.importorskip("cf_xarray.units")
    unit = lp.core.units.parse_unit(text)
    written = cf_units_string(unit)
    dec = unit.decompose()
    if any(b not in (u.m, u.kg, u.s, u.A, u.K, u.mol, u.cd, u.rad) for b in dec.bases) or unit == u.deg_C:
        return  # astropy-only units (ct, dex): refused by both, checked above with UDUNITS
    try:
        q = cfx.units.Quantity(1.0, written)
    except ValueError as exc:  # pint refuses a leading scale factor ("1e-26 kg s-2"); never misreads
        assert "scaling factor" in str(exc)
        return
    base = q.to_base_units()
    expected = {"[length]": 0, "[mass]": 0, "[time]": 0, "[current]": 0, "[temperature]": 0,
                "[substance]": 0, "[luminosity]": 0}
    names = {u.m: "[length]", u.kg: "[mass]", u.s: "[time]", u.A: "[current]", u.K: "[temperature]",
             u.mol: "[substance]", u.cd: "[luminosity]"}
    for b, p in zip(dec.bases, dec.powers):
        if b in names:
            expected[names[b]] += float(p)
    got = {k: float(v) for k, v in base.dimensionality.items()}
    assert {k: v for k, v in got.items() if v} == {k: v for k, v in expected.items() if v}
    # pint counts radians as dimensionless; compare the scale to astropy's
    assert base.magnitude == pytest.approx(dec.scale, rel=1e-12)


def test_dimensionless_written_as_1(tmp_path):
    lp.save(lp.Constant(2.0, name="g"), tmp_path / "g.nc")
    with h5py.File(tmp_path / "g.nc", "r") as f:
        assert f["data/value"].attrs["units"] == "1" and f["data"].attrs["units"] == "1"


# ------------------------------------------------------------------ CF time coordinate


def test_time_axis_decoded_by_plain_xarray_and_cf_xarray(tmp_path):
    cfx = pytest.importorskip("cf_xarray")  # noqa: F841  (registers the .cf accessor)
    ts = lp.TimeSeries(np.arange(7.0), fs=4.0, t0=2.5, epoch="2016-03-01T12:00:00Z", units="K", name="T")
    lp.save(ts, tmp_path / "t.nc")
    with xr.open_dataset(tmp_path / "t.nc", group="data", engine="h5netcdf") as ds:
        assert ds.cf.axes["T"] == ["time"]
        assert ds.cf["T"].attrs["standard_name"] == "time"
        expected = np.datetime64("2016-03-01T12:00:00", "ns") + (
            (2.5 + np.arange(7) / 4.0) * 1e9).astype("timedelta64[ns]")
        np.testing.assert_array_equal(ds["time"].values, expected)
        np.testing.assert_array_equal(ds["y"].values, ts.y)
        assert ds["y"].dims == ("time",)


def test_relative_time_axis_without_epoch(tmp_path):
    pytest.importorskip("cf_xarray")
    ts = lp.TimeSeries(np.arange(5.0), fs=10.0, t0=-1.0, name="rel")
    lp.save(ts, tmp_path / "r.nc")
    with xr.open_dataset(tmp_path / "r.nc", group="data", engine="h5netcdf") as ds:
        assert ds.cf.axes["T"] == ["time"] and ds["time"].attrs["units"] == "s"
        np.testing.assert_allclose(ds["time"].values, -1.0 + np.arange(5) / 10.0, rtol=0, atol=1e-15)


def test_empty_series_time_coordinate(tmp_path):
    ts = lp.TimeSeries(np.zeros(0), fs=2.0, name="empty")
    back = lp.load(lp.save(ts, tmp_path / "e.nc"))
    assert back.y.shape == (0,) and back.fs == 2.0


def test_state_space_matrices_have_units_and_long_names(tmp_path):
    m = lp.StateSpaceModel(A=[[0.0, 1.0], [-4.0, -0.1]], B=[[0.0], [1.0]], C=[[1.0, 0.0]], D=[[0.0]],
                           states=["x", "v"], inputs=["F"], outputs=["pos"],
                           state_units=["m", "m/s"], input_units=["N"], output_units=["m"], name="osc")
    lp.save(m, tmp_path / "m.nc")
    with xr.open_dataset(tmp_path / "m.nc", group="data", engine="h5netcdf") as ds:
        for key in "ABCD":
            assert ds[key].attrs["long_name"]
        # C maps states [m, m/s] to output m: entries m/m = 1 and m/(m/s) = s differ -> no single unit
        assert "units" not in ds["C"].attrs
        assert json.loads(ds["C"].attrs["row_units"]) == ["m"]
        assert json.loads(ds["C"].attrs["column_units"]) == ["m", "m s-1"]
        # D: m / N for every entry
        assert cf_units.Unit(ds["D"].attrs["units"]) == cf_units.Unit("m N-1")
    back = lp.load(tmp_path / "m.nc")
    np.testing.assert_array_equal(back.A, m.A)


# ------------------------------------------------------------------ PROV-JSON


def test_prov_package_reads_the_export():
    prov_model = pytest.importorskip("prov.model")
    from conftest import build_chain

    q = build_chain()["Q"]
    doc = lp.io.graph.to_prov(q)
    pd = prov_model.ProvDocument.deserialize(content=json.dumps(doc), format="json")
    records = list(pd.get_records())
    acts = [r for r in records if isinstance(r, prov_model.ProvActivity)]
    assert len(acts) == len(q.history.nodes())
    for act in acts:
        import datetime as dt

        assert isinstance(act.get_startTime(), dt.datetime)
    agents = [r for r in records if isinstance(r, prov_model.ProvAgent)]
    software = [a for a in agents if prov_model.PROV["SoftwareAgent"] in a.get_asserted_types()]
    assert len(software) == 1 and lp.__version__ in str(software[0].label)
    derivations = [r for r in records if isinstance(r, prov_model.ProvDerivation)]
    # every graph edge (parent output -> consumer) gives derivations of the consumer's outputs
    consumers = {n.id for n in q.history.nodes() if n.inputs}
    derived_by = {str(r.get_attribute("prov:activity").pop()).removeprefix("ltpda:node-") for r in derivations}
    assert derived_by == consumers
    final = pd.get_record(f"ltpda:out-{q.history.id}")[0]
    attrs = {str(k): v for k, v in final.attributes}
    assert attrs["ltpda:name"] == "Q" and attrs["ltpda:units"] == lp.core.units.unit_str(q.units)
    from ltpda_py.core.canonical import blob_id

    assert json.loads(attrs["ltpda:data_hashes"]) == {k: blob_id(a) for k, a in q._data_arrays().items()}
    other = lp.io.graph.to_prov(q.with_name("Q2"))
    hashes = [e.get("ltpda:content_hash") for e in other["entity"].values() if e.get("ltpda:name") == "Q2"]
    assert hashes and hashes[0] != attrs["ltpda:content_hash"]  # the name is part of the content hash


def test_prov_of_a_loaded_collection_names_every_member(tmp_path):
    prov_model = pytest.importorskip("prov.model")
    a = lp.TimeSeries([1.0, 2.0], fs=1.0, units="K", name="a b/c")
    coll = lp.Collection([a, (a * 2.0).with_name("twice")], name="set")
    back = lp.load(lp.save(coll, tmp_path / "s.nc"))
    doc = lp.io.graph.to_prov(back)
    prov_model.ProvDocument.deserialize(content=json.dumps(doc), format="json")
    named = {e["ltpda:name"]: e for e in doc["entity"].values() if "ltpda:name" in e}
    assert {"a b/c", "twice", "set"} <= set(named)
    assert named["twice"]["ltpda:units"] == "K"


# ------------------------------------------------------------------ selectors in the object hash


def test_edited_output_selector_is_refused_at_load(tmp_path):
    """Leaving ``history_selector`` out of the object hash would let this load silently."""
    ts = lp.TimeSeries(np.arange(10.0), fs=1.0, name="s")
    parts = lp.split(ts, samples=[[0, 5], [5, 10]])
    first = parts[0]
    lp.save(first, tmp_path / "p.nc")
    with h5py.File(tmp_path / "p.nc", "r+") as f:
        sel = json.loads(f["data"].attrs["history_selector"])
        other = next(k for k in parts.names if k != sel)
        f["data"].attrs["history_selector"] = json.dumps(other)
    with pytest.raises(lp.TamperError, match="object hash"):
        lp.load(tmp_path / "p.nc")


def test_unedited_selector_loads(tmp_path):
    ts = lp.TimeSeries(np.arange(10.0), fs=1.0, name="s")
    parts = lp.split(ts, samples=[[0, 5], [5, 10]])
    back = lp.load(lp.save(parts[1], tmp_path / "p.nc"))
    assert back.history.selector == parts[1].history.selector
    assert lp.replay(back).y.tobytes() == parts[1].y.tobytes()


@pytest.mark.parametrize("n", [65535, 65536, 3 * 65536 + 7])
def test_long_time_coordinate_is_the_exact_sample_index(n, tmp_path):
    """Chunks written directly (shared deflate prefix, see io/_cf.py) decode as a plain index."""
    ts = lp.TimeSeries(np.zeros(n), fs=8.0, t0=-3.0, name="long")
    lp.save(ts, tmp_path / "l.nc")
    with h5py.File(tmp_path / "l.nc", "r") as f:
        k = f["data/time"][()]
        assert f["data/time"].compression == "gzip" and f["data/time"].shuffle
        assert k.dtype == np.int32
        np.testing.assert_array_equal(k, np.arange(n))
    with xr.open_dataset(tmp_path / "l.nc", group="data", engine="h5netcdf") as ds:
        np.testing.assert_allclose(ds["time"].values, -3.0 + np.arange(n) / 8.0, rtol=1e-15, atol=1e-12)


def test_netcdf_c_reads_the_file_with_its_user_block(tmp_path):
    """ncdump (netCDF-C, Debian package netcdf-bin) opens the file despite the 512-byte user block."""
    import shutil
    import subprocess

    ncdump = shutil.which("ncdump")
    if ncdump is None:
        pytest.skip("ncdump (netcdf-bin) not installed")
    ts = lp.TimeSeries(np.arange(5.0), fs=2.0, t0=1.0, units="m / (Hz(1/2) s2)", name="x")
    lp.save(ts, tmp_path / "x.nc")
    out = subprocess.run([ncdump, "-h", str(tmp_path / "x.nc")], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'y:units = "m Hz^(-1/2) s-2"' in out.stdout and 'time:axis = "T"' in out.stdout
