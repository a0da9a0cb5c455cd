"""Spectral uncertainties (issue 11): ``dy`` of psd/asd/lpsd and ``psdconf``, checked by pulls.

Oracle: the empirical scatter of the estimates over many seeded white-noise realisations,
whose true one-sided PSD is ``2 sigma^2 / fs``. With R realisations the relative standard
error of an empirical standard deviation is about ``1/sqrt(2R)``; averaged over B bins that
are roughly independent, about ``1/sqrt(2RB)``. The tolerances below are stated per test.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import ltpda_py as lp
from ltpda_py.dsp import spectral as sp
from ltpda_py.dsp._uncertainty import welch_relvar
from ltpda_py.dsp.confidence import psdconf
from ltpda_py.dsp.windows import get_window

FS = 2.0
SIGMA = 1.5
TRUE = 2 * SIGMA**2 / FS  # one-sided PSD of white noise


def _realisations(n: int, r: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, SIGMA, size=(r, n))


@pytest.fixture(scope="module")
def welch_runs():
    """300 realisations of 4096 samples: psd with bh92 (ROV 66.1 %) and Hann at 50 % overlap."""
    data = _realisations(4096, 300, seed=12)
    out = {}
    for window in ("bh92", "hanning"):
        ys, dys = [], []
        for k, x in enumerate(data):
            ts = lp.TimeSeries(x, fs=FS, units="V", name=f"n{k}")
            p = sp.psd(ts, nfft=256, window=window, detrend_order=-1, drop_window_samples=False)
            ys.append(p.y)
            dys.append(p.dy)
        out[window] = (np.array(ys), np.array(dys), p)
    return out


@pytest.mark.parametrize("window", ["bh92", "hanning"])
def test_welch_dy_matches_empirical_scatter(welch_runs, window) -> None:
    ys, dys, p = welch_runs[window]
    interior = slice(3, -3)
    emp = ys.std(axis=0, ddof=1)[interior] / TRUE  # relative scatter per bin
    quoted = (dys / ys).mean(axis=0)[interior]  # quoted relative error (deterministic)
    ratio = emp.mean() / quoted.mean()
    # 300 realisations x ~120 bins: the ratio's standard error is ~0.4 %; allow 2 %
    assert ratio == pytest.approx(1.0, abs=0.02)
    # the overlap correction is what makes it right: naive 1/sqrt(K) is off by ~5 % for BH92
    naive = 1.0 / np.sqrt(p.navs)
    if window == "bh92":
        assert abs(emp.mean() / naive - 1.0) > 0.035
    # pulls against the truth have unit width
    pulls = (ys[:, interior] - TRUE) / (quoted * TRUE)
    assert pulls.std() == pytest.approx(1.0, abs=0.03)
    assert abs(pulls.mean()) < 0.03


def test_welch_dy_at_dc_and_nyquist_doubles_the_variance(welch_runs) -> None:
    ys, dys, _ = welch_runs["hanning"]
    for k in (0, -1):  # chi^2 with 1 degree of freedom per segment: variance twice the interior
        emp = ys[:, k].std(ddof=1) / ys[:, k].mean()
        quoted = (dys[:, k] / ys[:, k]).mean()
        assert emp == pytest.approx(quoted, rel=0.15)  # one bin, 300 realisations: se ~6 %
        assert quoted == pytest.approx(np.sqrt(2) * (dys[:, 10] / ys[:, 10]).mean(), rel=0.05)


def test_welch_relvar_independent_segments_is_one_over_k() -> None:
    w = get_window("hanning", 128)
    v = welch_relvar(w, 128, 0, 10)
    np.testing.assert_allclose(v[2:-2], 0.1, rtol=1e-12)
    # 50 % Hann: rho_1 = 1/36 exactly (Harris 1978): K_eff = K / (1 + 2 (1 - 1/K) / 36)
    v50 = welch_relvar(w, 128, 64, 10)
    np.testing.assert_allclose(v50[5:-5], (1 + 2 * 0.9 / 36) / 10, rtol=1e-10)


def test_asd_dy_is_propagated() -> None:
    x = lp.noise.white(fs=FS, nsecs=2048.0, sigma=SIGMA, units="V", seed=1, name="x")
    p = x.psd(nfft=256)
    a = x.asd(nfft=256)
    np.testing.assert_allclose(a.dy, p.dy / (2 * np.sqrt(p.y)), rtol=1e-12)
    assert a.dy.shape == a.y.shape and p.units == a.units**2


def test_median_average_has_no_dy() -> None:
    x = lp.noise.white(fs=FS, nsecs=2048.0, sigma=SIGMA, units="V", seed=1, name="x")
    assert x.psd(nfft=256, average="median").dy is None


def test_lpsd_dy_matches_empirical_scatter() -> None:
    data = _realisations(3000, 200, seed=21)
    ys, dys = [], []
    for k, x in enumerate(data):
        p = sp.lpsd(lp.TimeSeries(x, fs=FS, units="V", name=f"n{k}"), Kdes=20, Jdes=60)
        ys.append(p.y)
        dys.append(p.dy)
    ys, dys = np.array(ys), np.array(dys)
    emp = ys.std(axis=0, ddof=1) / ys.mean(axis=0)
    quoted = (dys / ys).mean(axis=0)
    # per bin, with 200 realisations, a std has ~5 % (more for few averages) error
    ratio = emp / quoted
    assert np.median(ratio) == pytest.approx(1.0, abs=0.04)
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.04)
    assert np.all(np.abs(ratio - 1.0) < 0.35)
    # first bins: detrending and the pseudo-covariance make 1/sqrt(navs) wrong; the exact
    # formula follows the scatter there too
    assert ratio[0] == pytest.approx(1.0, abs=0.2)


def test_psdconf_coverage_by_realisations() -> None:
    inside = []
    x = _realisations(4096, 100, seed=33)
    for k, xx in enumerate(x):
        pk = sp.psd(lp.TimeSeries(xx, fs=FS, units="V", name=f"m{k}"), nfft=256, detrend_order=-1)
        ci = psdconf(pk, conf=0.9)
        inside.append((ci["lower"].y[3:-3] <= TRUE) & (TRUE <= ci["upper"].y[3:-3]))
    frac = np.mean(inside)
    # 100 realisations x ~120 bins (correlated in neighbours): binomial se ~0.3 %; allow 2 %
    assert frac == pytest.approx(0.9, abs=0.02)


def test_psdconf_values_units_and_replay(tmp_path) -> None:
    x = lp.noise.white(fs=FS, nsecs=2048.0, sigma=SIGMA, units="V", seed=2, name="x")
    p = x.psd(nfft=256)
    ci = psdconf(p, conf=0.95)
    nu = 2 * (p.y / p.dy) ** 2
    np.testing.assert_allclose(ci["dof"].y, nu, rtol=1e-12)
    np.testing.assert_allclose(ci["lower"].y, p.y * nu / stats.chi2.ppf(0.975, nu), rtol=1e-12)
    np.testing.assert_allclose(ci["upper"].y, p.y * nu / stats.chi2.ppf(0.025, nu), rtol=1e-12)
    np.testing.assert_allclose(ci["var"].y, p.dy**2, rtol=1e-12)  # 2 S^2 / nu = dy^2
    assert ci["lower"].units == p.units and ci["var"].units == p.units**2
    again = lp.replay(ci["upper"])
    np.testing.assert_array_equal(again.y, ci["upper"].y)
    lp.save(ci, tmp_path / "ci.nc")
    back = lp.load(tmp_path / "ci.nc")
    np.testing.assert_array_equal(lp.replay(back["lower"]).y, ci["lower"].y)
    lcl = psdconf(x.lpsd(Jdes=100))
    assert np.all(lcl["lower"].y <= x.lpsd(Jdes=100).y)


def test_psdconf_refuses_bad_input() -> None:
    x = lp.noise.white(fs=FS, nsecs=2048.0, sigma=SIGMA, units="V", seed=2, name="x")
    with pytest.raises(lp.ShapeError, match="psd or lpsd"):
        psdconf(x.asd(nfft=256))
    with pytest.raises(lp.ShapeError, match="dy"):
        psdconf(x.psd(nfft=256, average="median"))
    with pytest.raises(lp.ShapeError, match="conf"):
        psdconf(x.psd(nfft=256), conf=95)
    with pytest.raises(TypeError, match="FrequencySeries"):
        psdconf(x)
