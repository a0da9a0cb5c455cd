"""Output boundaries found in session 11, each exact now.

Oracles: the object in memory (an exported script run in a fresh process must rebuild it bit
for bit), Python's own identifier folding (NFKC), and xarray's CF decoding of the file.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import unicodedata

import numpy as np
import pytest
import xarray as xr

import ltpda_py as lp


def _run_script(code: str, cwd) -> list:
    out = subprocess.run([sys.executable, "-c", code + "\nprint(repr(result.y.tobytes()))\n"], cwd=cwd,
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    return ast.literal_eval(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("first, second", [("\u00b5", "\u03bc"), ("fi", "\ufb01")])
def test_names_python_folds_into_one_stay_two_variables(tmp_path, first, second):
    """Python reads ``µ`` (micro sign) and ``μ`` as one name (NFKC), likewise ``ﬁ`` and ``fi``;
    the script used to overwrite one with the other and printed 0 for ``a - b``."""
    assert unicodedata.normalize("NFKC", first) == unicodedata.normalize("NFKC", second)  # the premise
    a = lp.TimeSeries([1.0, 2.0], fs=1.0, units="m", name=first)
    b = lp.TimeSeries([10.0, 20.0], fs=1.0, units="m", name=second)
    r = a - b
    assert _run_script(r.history.to_script(), tmp_path) == r.y.tobytes()


@pytest.mark.parametrize("name", ["T²", "½", "①x", "float", "complex", "a-b", "é", "1st"])
def test_every_name_gives_a_script_that_runs_and_rebuilds_the_object(tmp_path, name):
    f = lp.TimeSeries([1.0, 2.0], fs=1.0, units="m", name=name)
    g = lp.TimeSeries([np.nan, 2.0 + 0.0], fs=1.0, units="m", name="g")  # the script writes float('nan')
    r = (f + g) * (1 + 0j)  # and complex(...)
    assert _run_script(r.history.to_script(), tmp_path) == r.y.tobytes()


def test_the_script_checks_that_it_rebuilt_the_same_object(tmp_path):
    r = lp.TimeSeries([1.0, 2.0], fs=1.0, units="m", name="x") * 3.0
    code = r.history.to_script()
    assert f"assert result.history.id == {r.history.id!r}" in code
    edited = code.replace("3.0", "4.0")  # a different number gives a different object: caught
    out = subprocess.run([sys.executable, "-c", edited], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode != 0 and "rebuilt a different object" in out.stderr


def test_a_script_from_a_file_loaded_by_a_relative_path_runs_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    big = lp.TimeSeries(np.arange(200_000.0), fs=1.0, name="big")  # above the inline limit: read from the file
    lp.save(big * 2.0, "rel.nc")
    obj = lp.load("rel.nc")
    assert obj.history.source == str(tmp_path / "rel.nc")
    code = obj.history.to_script()
    assert "lp.io.read_blob(" in code
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    assert _run_script(code, elsewhere) == obj.y.tobytes()


def test_the_cf_time_coordinate_keeps_every_digit_of_the_epoch(tmp_path):
    """Oracle: xarray's CF decoding of the file. The reference time kept only microseconds, so
    the coordinate was 789 ns off and from_xarray refused the library's own file."""
    T = lp.TimeSeries(np.arange(4.0), fs=4.0, units="K", name="T", epoch="2020-01-01T00:00:00.123456789Z")
    lp.save(T, tmp_path / "ep.nc")
    with xr.open_dataset(tmp_path / "ep.nc", group="data", engine="h5netcdf") as ds:
        want = np.datetime64("2020-01-01T00:00:00.123456789", "ns") + np.arange(4) * np.timedelta64(250, "ms")
        np.testing.assert_array_equal(ds.time.values, want)
        back = lp.TimeSeries.from_xarray(ds)
    assert back.epoch == T.epoch and back.t0 == T.t0 and back.fs == T.fs and back.y.tobytes() == T.y.tobytes()


def test_an_early_epoch_is_on_the_iso_calendar_in_the_cf_coordinate(tmp_path):
    """The epoch is an ISO 8601 (proleptic Gregorian) instant; CF's "standard" calendar would
    put 1500-03-01 on the Julian calendar, about nine days from the ISO date."""
    cftime = pytest.importorskip("cftime")
    T = lp.TimeSeries(np.arange(2.0), fs=1.0, name="T", epoch="1500-03-01T00:00:00Z")
    lp.save(T, tmp_path / "early.nc")
    coder = xr.coders.CFDatetimeCoder(use_cftime=True)
    with xr.open_dataset(tmp_path / "early.nc", group="data", engine="h5netcdf", decode_times=coder) as ds:
        first = ds.time.values[0]
    assert first == cftime.DatetimeProlepticGregorian(1500, 3, 1)
    assert ds.time.encoding.get("calendar") == "proleptic_gregorian"


@pytest.mark.parametrize("units", ["m / (Hz(1/2) s2)", "ct", "Jy", "mK", ""])
def test_to_xarray_writes_the_cf_spelling_and_reads_back_the_exact_units(units):
    """``to_xarray`` wrote astropy's text into ``units``, which UDUNITS tools misread
    (``m / (Hz(1/2) s2)`` as ``0.5 m.s-1``, ``ct`` as carats). Oracle: cf_units (UDUNITS-2)
    reads the CF spelling as the same unit or refuses it; never a different unit."""
    from ltpda_py.core.cf_units import cf_units_string

    T = lp.TimeSeries([1.0, 2.0], fs=1.0, units=units, name="T", dy=[0.1, 0.1])
    unit = T.units
    for attrs in (T.to_xarray().attrs, T.to_xarray().coords["dy"].attrs,
                  lp.FrequencySeries([1.0], [1.0], units=units).to_xarray().attrs,
                  lp.Constant(1.0, units=units).to_xarray().attrs,
                  lp.XYData([1.0], [1.0], xunits=units).to_xarray().coords["x"].attrs):
        assert attrs["units"] == cf_units_string(unit) and attrs["ltpda_units"] == (str(unit) if units else "")
    back = lp.TimeSeries.from_xarray(T.to_xarray())
    assert back.units == unit and back.dy.tolist() == [0.1, 0.1]
    assert lp.FrequencySeries.from_xarray(lp.FrequencySeries([1.0], [1.0], units=units).to_xarray()).units == unit
    cf_units = pytest.importorskip("cf_units")
    written = T.to_xarray().attrs["units"]
    try:
        parsed = cf_units.Unit(written)
    except ValueError:
        return  # refused (a rational power, an astropy-only unit): never misread
    assert not written.startswith("astropy:"), f"UDUNITS accepted {written!r}"
    si = (1.0 * unit).decompose()  # astropy's value of one unit in SI base units
    assert parsed.convert(1.0, cf_units.Unit(cf_units_string(si.unit))) == pytest.approx(si.value, rel=1e-12)


def test_to_gwpy_frequency_axes_are_rebuilt_to_their_rounding_or_refused():
    """The old check allowed 1e-9 relative per step, so GWpy's rebuilt axis could differ by
    far more than rounding. Oracle: GWpy's own ``frequencies``."""
    pytest.importorskip("gwpy.frequencyseries")
    ts = lp.TimeSeries(np.random.default_rng(0).standard_normal(4096), fs=10.0)
    for fs in (ts.psd(), ts.psd(nfft=1000), lp.FrequencySeries([0.1, 0.2, 0.3], [1.0, 1.0, 1.0])):
        rebuilt = fs.to_gwpy().frequencies.value
        assert np.max(np.abs(rebuilt - fs.f)) <= 4 * np.finfo(float).eps * np.max(fs.f)
    with pytest.raises(lp.ShapeError, match="not evenly spaced"):
        lp.FrequencySeries([1.0, 2.0, 3.0 + 1e-10], [1.0, 1.0, 1.0]).to_gwpy()  # 5e-11 Hz off: was accepted


def test_a_symlink_loop_is_refused_and_stays_a_link(tmp_path, monkeypatch):
    import os

    monkeypatch.chdir(tmp_path)
    os.symlink("loopB", "loopA")
    os.symlink("loopA", "loopB")
    T = lp.TimeSeries([1.0, 2.0], fs=1.0, name="T")
    with pytest.raises(lp.core.errors.FileWriteError, match="path: loopA is a symbolic link"):
        lp.save(T, "loopA")
    assert os.path.islink("loopA") and os.path.islink("loopB")
    os.symlink("target.nc", "dangling")  # a dangling link still writes through, creating its target
    lp.save(T, "dangling")
    assert os.path.islink("dangling") and lp.load("target.nc").y.tobytes() == T.y.tobytes()
