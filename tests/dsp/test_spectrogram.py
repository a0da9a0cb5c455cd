"""spectrogram (LTPDA ao/spectrogram) against scipy.signal.spectrogram."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

import ltpda_py as lp
from ltpda_py.dsp.spectrogram import spectrogram
from ltpda_py.dsp.windows import get_window


def test_spectrogram_equals_scipy(tmp_path) -> None:
    x = lp.noise.white(fs=4.0, nsecs=100.0, sigma=1.0, units="m", seed=1, name="x")
    m = spectrogram(x, 64, window="hanning", drop_window_samples=False)
    f, t, sxx = ss.spectrogram(x.y, 4.0, window=get_window("hanning", 64), nperseg=64, noverlap=32,
                               detrend="constant", scaling="density", mode="psd")
    assert len(m) == sxx.shape[1]
    for k, name in enumerate(m.names):
        np.testing.assert_allclose(m[name].y, sxx[:, k], rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(m[name].f, f, rtol=1e-15)
        assert m[name].description == f"t = {float(t[k])!r} s" and m[name].navs == 1
    assert m["seg0000"].units == x.psd().units
    bh = x.spectrogram(64)  # BH92: the first 4 bins dropped, as psd
    assert bh["seg0003"].f[0] == pytest.approx(4 * 4.0 / 64)
    np.testing.assert_array_equal(lp.replay(bh["seg0002"]).y, bh["seg0002"].y)
    lp.save(bh, tmp_path / "s.nc")
    assert lp.load(tmp_path / "s.nc")["seg0001"].history.node.id == bh["seg0001"].history.node.id
    with pytest.raises(lp.ShapeError, match="nfft"):
        x.spectrogram(10_000)
