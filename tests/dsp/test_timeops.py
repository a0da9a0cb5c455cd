"""Time-domain operations on TimeSeries.

Oracles: numpy.polyfit residuals (detrend); analytic sines, polynomials and pulses at the new
or shifted sample times (resample, interpolate, differentiate, integrate, delay); scipy's
window functions; numpy statistics.
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest
import scipy.signal as ss

import ltpda_py as lp
from ltpda_py.dsp import timeops as to

FS = 10.0


def _ts(y, fs=FS, t0=0.0, units="m", name="x", dy=None):
    return lp.TimeSeries(np.asarray(y, dtype=float), fs=fs, t0=t0, units=units, name=name, dy=dy)


@pytest.fixture(scope="module")
def trend():
    t = np.arange(2000) / FS
    rng = np.random.default_rng(1)
    return t, 3.0 + 0.2 * t - 1e-3 * t**2 + 2e-6 * t**3 + rng.normal(0, 0.1, t.size)


# ---------------------------------------------------------------------------- detrend
@pytest.mark.parametrize("order", [-1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9])
def test_detrend_equals_polyfit_residual(trend, order) -> None:
    """LTPDA's ao/detrend accepts orders -1 (nothing removed) to 9."""
    t, y = trend
    d = to.detrend(_ts(y, dy=0.1), order=order)
    if order < 0:
        ref = y
    else:  # numpy's least-squares fit on a scaled domain (well conditioned up to order 9)
        ref = y - np.polynomial.Polynomial.fit(t, y, order)(t)
    np.testing.assert_allclose(d.y, ref, rtol=0, atol=1e-9)
    assert d.units == u.m and d.name == "detrend(x)" and np.all(d.dy == 0.1)


def test_detrend_bad_order(trend) -> None:
    for order in (-2, 10, 1.0):
        with pytest.raises(lp.ShapeError, match="order"):
            to.detrend(_ts(trend[1]), order=order)


# ---------------------------------------------------------------------------- resample
@pytest.mark.parametrize("fs_new", [4.0, 5.0, 25.0, 7.5])
def test_resample_keeps_an_in_band_sine(fs_new) -> None:
    f0 = 0.3
    s = lp.waveform.sine(fs=FS, nsecs=200.0, f=f0, amplitude=2.0, units="V")
    r = to.resample(s, fs_new)
    assert r.fs == fs_new and r.t0 == 0.0 and r.units == u.V
    assert len(r) == int(np.ceil(len(s) * fs_new / FS - 1e-9))
    interior = (r.t > 20) & (r.t < 180)  # away from the zero-padded ends
    # scipy's default anti-alias FIR (Kaiser, beta 5) has a pass-band ripple of ~0.1 %
    np.testing.assert_allclose(r.y[interior], 2.0 * np.sin(2 * np.pi * f0 * r.t[interior]), atol=2.0 * 3e-3)


def test_resample_removes_what_would_alias() -> None:
    s = lp.waveform.sine(fs=FS, nsecs=200.0, f=1.8, amplitude=1.0)  # above the new Nyquist (1 Hz)
    r = to.resample(s, 2.0)
    interior = (r.t > 20) & (r.t < 180)
    assert np.sqrt(np.mean(r.y[interior] ** 2)) < 0.01  # instead of an alias at 0.2 Hz, rms 0.7


def test_resample_bad_ratio() -> None:
    s = lp.waveform.sine(fs=FS, nsecs=10.0, f=0.3)
    with pytest.raises(lp.ShapeError, match="up/down"):
        to.resample(s, np.pi)
    with pytest.raises(lp.ShapeError, match="fs_new"):
        to.resample(s, -1.0)


# ---------------------------------------------------------------------------- interpolate
def test_interpolate_methods() -> None:
    t = np.arange(400) / FS
    s = _ts(np.sin(0.5 * t) + 0.1 * t, name="s")
    lin = to.interpolate(_ts(2.0 * t + 1.0), fs_new=3.0)
    np.testing.assert_allclose(lin.y, 2.0 * lin.t + 1.0, rtol=1e-12)
    assert lin.fs == 3.0 and lin.t0 == 0.0 and lin.t[-1] <= t[-1]
    cub = to.interpolate(s, fs_new=7.0, method="cubic")
    np.testing.assert_allclose(cub.y, np.sin(0.5 * cub.t) + 0.1 * cub.t, atol=1e-6)
    pch = to.interpolate(s, fs_new=7.0, method="pchip")
    np.testing.assert_allclose(pch.y, np.sin(0.5 * pch.t) + 0.1 * pch.t, atol=1e-3)  # PCHIP: O(h^3) only
    near = to.interpolate(s, t=[0.12, 5.04], method="nearest")
    np.testing.assert_array_equal(near.y, s.y[[1, 50]])
    assert isinstance(near, lp.XYData) and near.xunits == u.s and near.units == u.m
    grid = lp.waveform.zeros(fs=4.0, nsecs=10.0, t0=5.0)
    on = to.interpolate(s, t=grid)
    assert isinstance(on, lp.TimeSeries) and on.fs == 4.0 and on.t0 == 5.0
    np.testing.assert_allclose(on.y, np.interp(grid.t, t, s.y), rtol=1e-14)


def test_interpolate_bad_inputs() -> None:
    s = _ts(np.arange(100.0))
    with pytest.raises(lp.ShapeError, match="exactly one"):
        to.interpolate(s)
    with pytest.raises(lp.ShapeError, match="exactly one"):
        to.interpolate(s, fs_new=2.0, t=[1.0])
    with pytest.raises(lp.ShapeError, match="outside"):
        to.interpolate(s, t=[5.0, 20.0])
    with pytest.raises(lp.ShapeError, match="increasing"):
        to.interpolate(s, t=[2.0, 1.0])
    with pytest.raises(lp.ShapeError, match="method"):
        to.interpolate(s, fs_new=2.0, method="quintic")


# ---------------------------------------------------------------------------- window
def test_window_matches_scipy_windows() -> None:
    s = _ts(np.ones(101), dy=0.5)
    w = to.window(s, "hann")
    np.testing.assert_allclose(w.y, ss.windows.hann(101, sym=True), atol=1e-15)
    np.testing.assert_allclose(w.dy, 0.5 * ss.windows.hann(101, sym=True), atol=1e-15)
    bh = to.window(s, "bh92", sym=False)
    np.testing.assert_allclose(bh.y, ss.windows.blackmanharris(101, sym=False), atol=1e-15)
    with pytest.raises(lp.ShapeError, match="known windows"):
        to.window(s, "hannn")


# ---------------------------------------------------------------------------- derivatives
def test_differentiate_and_integrate_polynomials() -> None:
    t = 2.0 + np.arange(50) / FS
    q = _ts(3 * t**2 + 2 * t + 1, t0=2.0)
    d1 = to.differentiate(q)
    np.testing.assert_allclose(d1.y, 6 * t + 2, rtol=1e-10)  # 2nd-order stencils: exact for quadratics
    assert d1.units == u.m / u.s and d1.t0 == 2.0
    d2 = to.diff(q, order=2)
    np.testing.assert_allclose(d2.y, 6.0, rtol=1e-8)
    assert d2.units == u.m / u.s**2
    fw = to.differentiate(q, method="forward")
    assert len(fw) == 49 and fw.t0 == pytest.approx(2.05)
    np.testing.assert_allclose(fw.y, 6 * fw.t + 2, rtol=1e-10)  # difference quotient = slope at mid-point
    lin = _ts(2 * t + 1, t0=2.0)
    i = to.integrate(lin, initial=5.0)
    np.testing.assert_allclose(i.y, 5.0 + (t**2 + t) - (2.0**2 + 2.0), rtol=1e-12)  # trapezoid: exact for lines
    assert i.units == u.m * u.s
    r = to.integrate(_ts(np.full(50, 3.0)), method="rectangle")
    np.testing.assert_allclose(r.y, 3.0 * np.arange(50) / FS, rtol=1e-12)
    np.testing.assert_allclose(to.differentiate(to.integrate(q)).y[2:-2], q.y[2:-2], rtol=1e-3)
    with pytest.raises(lp.ShapeError, match="order"):
        to.differentiate(q, order=0)
    with pytest.raises(lp.ShapeError, match="method"):
        to.integrate(q, method="simpson")


# ---------------------------------------------------------------------------- delays
def test_integer_delay_is_an_exact_shift() -> None:
    y = np.arange(1.0, 11.0)
    s = _ts(y, dy=np.linspace(0.1, 1.0, 10))
    d = to.delay(s, 0.3)  # 3 samples at 10 Hz
    np.testing.assert_array_equal(d.y, np.r_[0, 0, 0, y[:7]])
    np.testing.assert_array_equal(d.dy, np.r_[0, 0, 0, s.dy[:7]])
    a = to.delay(s, -0.2, method="lagrange")
    np.testing.assert_array_equal(a.y, np.r_[y[2:], 0, 0])
    assert d.t0 == s.t0 and d.name == "delay(x)"


@pytest.mark.parametrize("tau", [0.025, 0.37, -0.449])
def test_fractional_delay_of_a_band_limited_pulse(tau) -> None:
    t = np.arange(1000) / FS
    pulse = lambda tt: np.exp(-0.5 * ((tt - 50.0) / 3.0) ** 2) * np.cos(2 * np.pi * 0.4 * tt)  # noqa: E731
    s = _ts(pulse(t), units="V")
    fft = to.delay(s, tau)
    np.testing.assert_allclose(fft.y, pulse(t - tau), atol=1e-10)
    lag = to.delay(s, tau, method="lagrange", order=9)
    np.testing.assert_allclose(lag.y, pulse(t - tau), atol=1e-6)
    assert fft.dy is None and fft.units == u.V


def test_timeshift_moves_the_axis_only() -> None:
    s = _ts([1.0, 2.0, 3.0], t0=1.0, dy=0.1)
    m = to.timeshift(s, 2.5)
    assert m.t0 == 3.5
    np.testing.assert_array_equal(m.y, s.y)
    np.testing.assert_array_equal(m.dy, s.dy)


# ---------------------------------------------------------------------------- statistics
def test_statistics_are_constants_with_units() -> None:
    rng = np.random.default_rng(3)
    y = rng.normal(1.5, 2.0, 1000)
    s = _ts(y, units="K")
    m = to.mean(s)
    assert isinstance(m, lp.Constant) and m.units == u.K and m.name == "mean(x)"
    assert float(m) == pytest.approx(np.mean(y), rel=1e-14)
    assert float(m.dy) == pytest.approx(np.std(y, ddof=1) / np.sqrt(1000), rel=1e-12)
    assert float(to.std(s)) == pytest.approx(np.std(y, ddof=1), rel=1e-14)
    assert float(to.std(s, ddof=0)) == pytest.approx(np.std(y), rel=1e-14)
    assert float(to.rms(s)) == pytest.approx(np.sqrt(np.mean(y**2)), rel=1e-14)
    assert to.std(s).dy is None
    with_dy = to.mean(_ts(y, dy=np.full(1000, 0.5)))
    assert float(with_dy.dy) == pytest.approx(0.5 / np.sqrt(1000), rel=1e-12)
    assert s.mean().history.id == m.history.id


def test_non_finite_data_is_an_error() -> None:
    s = _ts([1.0, np.nan, 3.0, 4.0, 5.0])
    for fn in (to.mean, to.std, to.rms, to.detrend, to.integrate, to.differentiate):
        with pytest.raises(lp.ShapeError, match="non-finite"):
            fn(s)
    with pytest.raises(TypeError, match="TimeSeries"):
        to.mean(lp.Constant(1.0))
