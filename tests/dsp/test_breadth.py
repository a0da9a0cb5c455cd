"""Breadth of issue 12: reductions, Fourier transforms, time-grid, cleaning, member-wise apply.

Oracles: numpy (sum, cumsum, extrema, median, var, angle, unwrap, fft), pandas rolling
windows (smoothing), hand-built cases (decimation, zero insertion, padding, mixing, linear
combinations, gaps, spikes), Parseval's theorem, and pulls over seeded realisations for the
uncertainties of median and var.
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pandas as pd
import pytest

import ltpda_py as lp
from ltpda_py.dsp import cleaning, fourier, members
from ltpda_py.dsp import reductions as rd
from ltpda_py.dsp import timegrid as tg


@pytest.fixture(scope="module")
def x():
    return lp.noise.white(fs=4.0, nsecs=100.0, sigma=2.0, units="m", seed=11, name="x")


def _ts(y, fs=1.0, t0=0.0, units="m", dy=None, name="s"):
    return lp.TimeSeries(np.asarray(y), fs=fs, t0=t0, units=units, dy=dy, name=name)


def _roundtrip(obj, tmp_path):
    again = lp.replay(obj)
    np.testing.assert_array_equal(np.asarray(again.value if isinstance(obj, lp.Constant) else again.y),
                                  np.asarray(obj.value if isinstance(obj, lp.Constant) else obj.y))
    lp.save(obj, tmp_path / "o.nc")
    back = lp.load(tmp_path / "o.nc")
    assert back.history.node.id == obj.history.node.id


# ------------------------------------------------------------------------ reductions
def test_reductions_equal_numpy_with_units(x, tmp_path) -> None:
    assert float(x.sum()) == pytest.approx(np.sum(x.y), rel=1e-14) and x.sum().units == u.m
    assert float(x.max()) == np.max(x.y) and float(x.min()) == np.min(x.y)
    assert float(x.median()) == np.median(x.y)
    v = x.var()
    assert float(v) == pytest.approx(np.var(x.y, ddof=1), rel=1e-14) and v.units == u.m**2
    np.testing.assert_allclose(x.cumsum().y, np.cumsum(x.y), rtol=1e-13)
    assert x.cumsum().units == u.m and x.cumsum().fs == x.fs
    for obj in (x.sum(), x.max(), x.median(), x.var(), x.cumsum()):
        _roundtrip(obj, tmp_path)
    f = x.psd(nfft=100)
    assert float(rd.max(f)) == np.max(f.y)  # works on any series


def test_reduction_uncertainties_propagate() -> None:
    s = _ts([1.0, 5.0, 3.0], dy=[0.1, 0.2, 0.3])
    assert float(s.sum().dy) == pytest.approx(np.sqrt(0.01 + 0.04 + 0.09))
    assert float(s.max().dy) == 0.2 and float(s.min().dy) == 0.1
    np.testing.assert_allclose(s.cumsum().dy, np.sqrt(np.cumsum([0.01, 0.04, 0.09])))


def test_median_and_var_dy_by_pulls() -> None:
    rng = np.random.default_rng(5)
    med, dmed, var, dvar = [], [], [], []
    for k in range(1000):
        s = _ts(rng.normal(3.0, 2.0, 201), name=f"r{k}")
        m, v = rd.median(s), rd.var(s)
        med.append(float(m))
        dmed.append(float(m.dy))
        var.append(float(v))
        dvar.append(float(v.dy))
    # 1000 realisations: the empirical std has a 2.2 % standard error; allow 7 %
    assert np.std(med) == pytest.approx(np.mean(dmed), rel=0.07)
    assert np.std(var) == pytest.approx(np.mean(dvar), rel=0.07)
    pulls = (np.array(med) - 3.0) / np.array(dmed)
    assert abs(np.mean(pulls)) < 0.1 and np.std(pulls) == pytest.approx(1.0, abs=0.07)


def test_phase_unwrap_real_imag_conj(tmp_path) -> None:
    t = np.arange(200) / 10.0
    z = _ts(2.0 * np.exp(1j * 2 * np.pi * 0.7 * t), fs=10.0, dy=0.1, name="z")
    ph = z.phase()
    np.testing.assert_allclose(ph.y, np.angle(z.y), rtol=1e-15)
    assert ph.units == u.rad
    np.testing.assert_allclose(ph.dy, 0.05)  # dy / |y|
    un = ph.unwrap()
    np.testing.assert_allclose(un.y, np.unwrap(np.angle(z.y)), rtol=1e-14)
    np.testing.assert_allclose(np.diff(un.y), 2 * np.pi * 0.07, rtol=1e-9)
    deg = lp.TimeSeries(np.rad2deg(ph.y), fs=10.0, units="deg", name="d")
    np.testing.assert_allclose(deg.unwrap().y, np.rad2deg(np.unwrap(ph.y)), rtol=1e-12)
    np.testing.assert_array_equal(z.real().y, z.y.real)
    np.testing.assert_array_equal(z.imag().y, z.y.imag)
    np.testing.assert_array_equal(z.conj().y, np.conjugate(z.y))
    assert z.real().units == u.m and z.real().y.dtype == np.float64
    with pytest.raises(lp.UnitError, match="angle"):
        _ts([0.0, 1.0, 2.0], units="m").unwrap()
    for obj in (ph, un, z.real(), z.imag()):
        _roundtrip(obj, tmp_path)


def test_reductions_refuse_bad_input() -> None:
    with pytest.raises(lp.ShapeError, match="empty"):
        rd.sum(_ts(np.zeros(0)))
    with pytest.raises(lp.ShapeError, match="NaN"):
        rd.median(_ts([1.0, np.nan]))
    with pytest.raises(lp.ShapeError, match="complex"):
        rd.max(_ts([1j, 2.0]))
    with pytest.raises(lp.ShapeError, match="2 samples"):
        rd.var(_ts([1.0]))
    with pytest.raises(TypeError, match="series"):
        rd.sum(lp.Constant(2.0))


# ------------------------------------------------------------------------ Fourier
def test_fft_units_scaling_and_parseval(x, tmp_path) -> None:
    X = x.fft()
    dt = 1.0 / x.fs
    np.testing.assert_allclose(X.y, np.fft.rfft(x.y) * dt, rtol=1e-12, atol=1e-12)
    assert X.units == u.m * u.s and X.fs == x.fs
    np.testing.assert_allclose(X.f, np.fft.rfftfreq(len(x), dt), rtol=1e-15)
    P = x.fft(kind="plain")
    df = x.fs / len(x)
    assert np.sum(np.abs(x.y) ** 2) * dt == pytest.approx(np.sum(np.abs(P.y) ** 2) * df, rel=1e-12)
    back = X.ifft()
    np.testing.assert_allclose(back.y, x.y, rtol=1e-12, atol=1e-13)
    assert back.units == u.m and back.fs == x.fs
    np.testing.assert_allclose(P.ifft().y.real, x.y, atol=1e-12)
    odd = _ts(np.arange(7.0), fs=2.0)
    np.testing.assert_allclose(odd.fft().ifft().y, odd.y, atol=1e-13)
    _roundtrip(X, tmp_path)
    _roundtrip(back, tmp_path)


def test_fft_of_a_sine_has_the_continuous_amplitude() -> None:
    fs, n = 8.0, 800
    s = lp.waveform.sine(fs=fs, nsecs=n / fs, f=1.0, amplitude=3.0, units="V", name="s")
    X = s.fft()
    k = int(np.argmax(np.abs(X.y)))
    assert X.f[k] == 1.0
    assert abs(X.y[k]) == pytest.approx(3.0 * (n / fs) / 2, rel=1e-9)  # A T / 2


def test_fft_refuses_bad_input(x) -> None:
    with pytest.raises(lp.ShapeError, match="complex"):
        fourier.fft(_ts([1j, 2.0, 3.0]))
    with pytest.raises(lp.ShapeError, match="DFT"):
        fourier.ifft(x.psd(nfft=100))  # drops the first bins: not a grid from f = 0
    with pytest.raises(lp.ShapeError, match="kind"):
        x.fft(kind="two")


# ------------------------------------------------------------------------ time grid
def test_downsample_upsample_zeropad_by_hand(tmp_path) -> None:
    s = _ts(np.arange(10.0), fs=2.0, t0=1.0, dy=np.arange(10.0) / 10)
    d = s.downsample(3, offset=1)
    np.testing.assert_array_equal(d.y, [1.0, 4.0, 7.0])
    assert d.fs == pytest.approx(2.0 / 3) and d.t0 == 1.5
    np.testing.assert_array_equal(d.dy, [0.1, 0.4, 0.7])
    up = _ts([1.0, 2.0, 3.0], fs=1.0, t0=5.0).upsample(3, phase=1)
    np.testing.assert_array_equal(up.y, [0, 1, 0, 0, 2, 0, 0, 3, 0])
    assert up.fs == 3.0 and up.t[1] == pytest.approx(5.0)  # sample 0 keeps its time
    z = s.zeropad(n=3, position="pre")
    np.testing.assert_array_equal(z.y, np.r_[0, 0, 0, s.y])
    assert z.t0 == pytest.approx(1.0 - 1.5)
    assert len(s.zeropad(factor=2.0)) == 20
    for obj in (d, up, z):
        _roundtrip(obj, tmp_path)
    with pytest.raises(lp.ShapeError, match="offset"):
        s.downsample(2, offset=2)
    with pytest.raises(lp.ShapeError, match="exactly one"):
        s.zeropad()


def test_fixfs_and_consolidate_against_numpy_interp(tmp_path) -> None:
    a = lp.waveform.sine(fs=10.0, nsecs=20.0, f=0.1, units="m", name="a")
    b = lp.waveform.sine(fs=4.0, nsecs=30.0, f=0.1, units="K", name="b").timeshift(2.0).with_name("b")
    f = a.fixfs(4.0)
    np.testing.assert_allclose(f.y, np.interp(a.t[0] + np.arange(f.y.size) / 4.0, a.t, a.y), rtol=1e-14)
    c = tg.consolidate([a, b])
    assert c.names == ("a", "b")
    ca, cb = c["a"], c["b"]
    assert ca.fs == cb.fs == 10.0 and ca.t0 == cb.t0 == 2.0 and len(ca) == len(cb)
    assert ca.t[-1] <= 19.9 + 1e-12 and ca.units == u.m and cb.units == u.K
    np.testing.assert_array_equal(ca.y, a.y[20:20 + len(ca)])  # on its own grid: exact copy
    np.testing.assert_allclose(cb.y, np.interp(ca.t, b.t, b.y), rtol=1e-12)
    _roundtrip(ca, tmp_path)
    with pytest.raises(lp.ShapeError, match="overlap"):
        tg.consolidate([a, a.timeshift(100.0).with_name("late")])


def test_lincom_and_heterodyne(tmp_path) -> None:
    a = _ts([1.0, 2.0, 3.0], dy=0.1, name="a")
    b = _ts([10.0, 20.0, 30.0], units="mm", dy=1.0, name="b")
    c = tg.lincom([a, b], [2.0, lp.Constant(3.0)])
    np.testing.assert_allclose(c.y, 2 * a.y + 3 * b.y / 1000)
    np.testing.assert_allclose(c.dy, np.hypot(2 * 0.1, 3 * 1.0 / 1000))
    assert c.units == u.m
    rate = tg.lincom([a, _ts([1.0, 1.0, 1.0], units="m s", name="t")], [1.0, lp.Constant(2.0, units="s-1")])
    np.testing.assert_allclose(rate.y, a.y + 2.0)  # [m] + [s-1][m s] = [m]
    with pytest.raises(lp.UnitError):
        tg.lincom([a, _ts([1.0, 1.0, 1.0], units="s", name="t")], [1.0, 1.0])
    with pytest.raises(lp.ShapeError, match="consolidate"):
        tg.lincom([a, _ts([1.0, 2.0], name="short")], [1.0, 1.0])
    _roundtrip(c, tmp_path)
    s = lp.waveform.sine(fs=100.0, nsecs=10.0, f=5.0, amplitude=2.0, phase=0.3, units="V", name="s")
    h = s.heterodyne(5.0)
    np.testing.assert_allclose(h.y, s.y * np.exp(-2j * np.pi * 5.0 * s.t), rtol=1e-14)
    assert np.mean(h.y) == pytest.approx(1.0 * np.exp(1j * (0.3 - np.pi / 2)), abs=1e-9)  # sin = cos(. - pi/2)
    _roundtrip(h, tmp_path)


# ------------------------------------------------------------------------ cleaning
def test_smooth_equals_pandas_rolling(x, tmp_path) -> None:
    for method in ("mean", "median"):
        sm = x.smooth(7, method=method)
        ref = getattr(pd.Series(x.y).rolling(7, center=True, min_periods=1), method)().to_numpy()
        np.testing.assert_allclose(sm.y, ref, rtol=1e-12, atol=1e-12)
    _roundtrip(x.smooth(5), tmp_path)
    with pytest.raises(lp.ShapeError, match="odd"):
        x.smooth(4)


def test_spikecleaning_removes_injected_spikes(tmp_path) -> None:
    t = np.arange(2000) / 10.0
    base = np.sin(2 * np.pi * 0.05 * t) + np.random.default_rng(3).normal(0, 0.01, t.size)
    y = base.copy()
    idx = [100, 555, 1234, 1800]
    y[idx] += [5.0, -4.0, 3.0, 6.0]
    cl = _ts(y, fs=10.0, name="sp").spikecleaning()
    np.testing.assert_allclose(cl.y[idx], base[idx], atol=0.05)
    untouched = np.setdiff1d(np.arange(t.size), idx)
    # a 3.3 sigma threshold also catches a few noise excursions (~0.3 % of the samples here)
    assert np.count_nonzero(cl.y[untouched] != y[untouched]) < 20
    _roundtrip(cl, tmp_path)


def test_gapfill_by_hand(tmp_path) -> None:
    s = _ts([0.0, 1.0, np.nan, np.nan, 4.0, 5.0], name="g")
    g = s.gapfill()
    np.testing.assert_allclose(g.y, [0, 1, 2, 3, 4, 5])
    q = _ts([0.0, 1.0, 4.0, np.nan, 16.0, 25.0], name="q").gapfill(method="pchip")
    assert 4.0 < q.y[3] < 16.0
    _roundtrip(g, tmp_path)
    with pytest.raises(lp.ShapeError, match="starts or ends"):
        _ts([np.nan, 1.0, 2.0]).gapfill()
    with pytest.raises(lp.ShapeError, match="inf"):
        _ts([0.0, np.inf, 2.0]).gapfill()
    assert cleaning.gapfill(_ts([1.0, 2.0])).y.tolist() == [1.0, 2.0]


# ------------------------------------------------------------------------ member-wise
def test_apply_runs_an_operation_on_every_member_in_one_node(x, tmp_path) -> None:
    y = (2.0 * x).with_name("y")
    coll = lp.Collection([x, y], name="pair")
    out = coll.apply("dsp.psd", {"nfft": 100, "window": "hanning"})
    assert out.names == ("x", "y")
    ref = x.psd(nfft=100, window="hanning")
    np.testing.assert_array_equal(out["x"].y, ref.y)
    np.testing.assert_allclose(out["y"].y, 4 * ref.y, rtol=1e-13)
    node = out["x"].history.node
    assert node.op == "dsp.apply" and out["y"].history.node is node
    again = lp.replay(out["y"])
    np.testing.assert_array_equal(again.y, out["y"].y)
    lp.save(out, tmp_path / "c.nc")
    back = lp.load(tmp_path / "c.nc")
    np.testing.assert_array_equal(lp.replay(back["x"]).y, ref.y)
    flt = lp.dsp.filters.iir(order=2, fc=0.5, fs=4.0)
    filt = members.apply(coll, lp.dsp.filters.filter, {"flt": flt})
    np.testing.assert_array_equal(filt["x"].y, x.filter(flt).y)
    with pytest.raises(lp.ShapeError, match="registered"):
        coll.apply("dsp.nope")
    with pytest.raises(lp.ShapeError, match="params"):
        coll.apply("dsp.psd", {"nfft_typo": 3})
    with pytest.raises(lp.ShapeError, match="member 'x'"):
        coll.apply("dsp.psd", {"nfft": 10**6})
