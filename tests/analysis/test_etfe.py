"""analysis.etfe: the DFT ratio of an injection experiment with its error from a noise PSD.

Oracles: scipy.signal.freqz for a FIR system (at rest at both ends, so the ratio is exact), the
dy formula written out, exact unit factors, and pulls of the errors for AR(1) output noise with
its exact PSD (white noise: tests/matfile/test_ltpda_fit.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import ltpda_py as lp
from ltpda_py.analysis.estimators import etfe
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.testing.pulls import check_pulls

FS, N = 4.0, 2048
TAPS = np.array([0.5, 0.3, -0.2, 0.1])


def _burst(seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    u = np.zeros(N)
    u[100:1800] = rng.standard_normal(1700)
    return u


def _flat(level: float, units: str = "m2 / Hz") -> lp.FrequencySeries:
    f = np.linspace(0.0, FS / 2, 9)
    return lp.FrequencySeries(f, np.full(f.size, level), units=units, name="S")


def test_ratio_of_a_fir_response_is_its_frequency_response():
    u = _burst()
    y = signal.lfilter(TAPS, [1.0], u)  # the response ends inside the record
    h = etfe(lp.TimeSeries(u, fs=FS, units="N", name="u"), lp.TimeSeries(y, fs=FS, units="m", name="y"), _flat(1.0))
    _, want = signal.freqz(TAPS, [1.0], worN=np.asarray(h.f), fs=FS)
    np.testing.assert_allclose(np.asarray(h.y), want, rtol=1e-10, atol=1e-12)
    assert h.units == lp.core.units.parse_unit("m / N")
    f = np.asarray(h.f)
    assert f[0] == FS / N and f[-1] < FS / 2  # no DC, no Nyquist
    dy = np.sqrt(N / FS * 1.0 / 2) / np.abs(np.fft.rfft(u) / FS)[1:-1]
    np.testing.assert_allclose(np.asarray(h.dy), dy, rtol=1e-12)


def test_units_are_converted_exactly():
    u = _burst()
    y = signal.lfilter(TAPS, [1.0], u)
    ts_u = lp.TimeSeries(u, fs=FS, units="mN", name="u")
    ts_y = lp.TimeSeries(y, fs=FS, units="m", name="y")
    h_mn = etfe(ts_u, ts_y, _flat(1.0))
    h_n = etfe(ts_u, ts_y, _flat(1.0), input_units="N")  # mN read as N: factor 1e-3
    np.testing.assert_allclose(np.asarray(h_n.y), np.asarray(h_mn.y) * 1e3, rtol=1e-14)
    h_mm = etfe(ts_u, ts_y, _flat(1e6, "mm2 / Hz"), noise_units="m")  # 1e6 mm²/Hz = 1 m²/Hz
    np.testing.assert_allclose(np.asarray(h_mm.dy), np.asarray(h_mn.dy), rtol=1e-14)
    bare = lp.TimeSeries(u, fs=FS, name="u")
    h_bare = etfe(bare, ts_y, _flat(1.0), input_units="mN")
    assert h_bare.units == h_mn.units and np.array_equal(np.asarray(h_bare.y), np.asarray(h_mn.y))
    with pytest.raises(UnitError, match="input_units"):
        etfe(ts_u, ts_y, _flat(1.0), input_units="m")
    with pytest.raises(UnitError, match="noise_units"):
        etfe(ts_u, ts_y, _flat(1.0, "s2 / Hz"), noise_units="m")
    with pytest.raises(UnitError, match="noise PSD"):
        etfe(ts_u, ts_y, _flat(1.0, "1 / Hz"))


def test_errors_are_calibrated_for_coloured_noise():
    """Output noise coloured by a smooth filter, with its exact PSD: Re and Im of Ĥ/(dy/√2) are
    unit normal (bins of a smooth PSD are nearly independent)."""
    rng = np.random.default_rng(11)
    n = 8192
    u = np.zeros(n)
    u[500:7000] = rng.standard_normal(6500)
    e = signal.lfilter([1.0], [1.0, -0.5], rng.standard_normal(n + 200))[200:]  # AR(1), stationary
    f = np.linspace(0.0, FS / 2, 400)
    s = 2.0 / FS / np.abs(1 - 0.5 * np.exp(-2j * np.pi * f / FS)) ** 2
    psd = lp.FrequencySeries(f, s, units="m2 / Hz", name="S_ar1")
    h = etfe(lp.TimeSeries(u, fs=FS, units="N", name="u"), lp.TimeSeries(e, fs=FS, units="m", name="e"), psd)
    z = np.asarray(h.y) / (np.asarray(h.dy) / np.sqrt(2.0))
    check_pulls(np.concatenate([z.real, z.imag]), label="etfe AR(1)")


def test_replays_and_round_trips(tmp_path):
    u = _burst()
    y = signal.lfilter(TAPS, [1.0], u)
    h = etfe(lp.TimeSeries(u, fs=FS, units="N", name="u"), lp.TimeSeries(y, fs=FS, units="m", name="y"), _flat(2.0),
             fmin=0.1, fmax=1.5)
    again = lp.replay(h)
    assert np.asarray(again.y).tobytes() == np.asarray(h.y).tobytes()
    lp.save(h, tmp_path / "h.nc")
    back = lp.load(tmp_path / "h.nc")
    assert np.asarray(lp.replay(back).dy).tobytes() == np.asarray(h.dy).tobytes()
    assert h.f[0] >= 0.1 and h.f[-1] <= 1.5


def test_refusals():
    u = lp.TimeSeries(_burst(), fs=FS, units="N", name="u")
    y = lp.TimeSeries(_burst(4), fs=FS, units="m", name="y")
    with pytest.raises(ShapeError, match="time grid"):
        etfe(u, lp.TimeSeries(_burst()[:-1], fs=FS, units="m", name="short"), _flat(1.0))
    with pytest.raises(ShapeError, match="no DFT bin"):
        etfe(u, y, _flat(1.0), fmin=1.0001, fmax=1.0002)
    with pytest.raises(ShapeError, match="zero"):
        etfe(lp.TimeSeries(np.zeros(N), fs=FS, units="N", name="z"), y, _flat(1.0))
    with pytest.raises(ShapeError, match="not positive"):
        etfe(u, y, _flat(0.0))
    with pytest.raises(ShapeError, match="real and finite"):
        etfe(u, lp.TimeSeries(np.full(N, np.nan), fs=FS, units="m", name="nan"), _flat(1.0))
    with pytest.raises(ShapeError, match="fmin"):
        etfe(u, y, _flat(1.0), fmin=-1.0)
    with pytest.raises(TypeError, match="input"):
        etfe(np.zeros(N), y, _flat(1.0))
