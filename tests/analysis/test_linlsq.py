"""linlsqsvd: linear least squares by SVD.

Oracles: dsp.fit.lscov (QR) and numpy.linalg.lstsq for full rank; numpy.linalg.lstsq's fitted
values and the exact null vector for a rank-deficient design; pulls over 200 realisations of an
ill-conditioned design (condition number ~1e4).
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.analysis.estimators import linlsqsvd
from ltpda_py.core.errors import ShapeError
from ltpda_py.dsp import fit
from ltpda_py.testing.pulls import check_pulls

N = 400
FS = 1.0


def _regressors():
    t = np.arange(N) / FS
    r1 = lp.TimeSeries(np.sin(2 * np.pi * t / 97.0), fs=FS, units="W", name="P1")
    r2 = lp.TimeSeries(np.sin(2 * np.pi * t / 97.0) + 1e-4 * np.cos(2 * np.pi * t / 31.0), fs=FS, units="W",
                       name="P2")
    r3 = lp.TimeSeries(t / t[-1], fs=FS, units="K", name="T")
    return r1, r2, r3


TRUTH = np.array([1.5, -0.5, 0.2, 0.05])


def _y(regs, seed, sigma=0.01, dy=True):
    rng = np.random.default_rng(seed)
    a = np.column_stack([r.y for r in regs] + [np.ones(N)])
    y = a @ TRUTH + rng.normal(0, sigma, N)
    return lp.TimeSeries(y, fs=FS, units="N", dy=sigma if dy else None, name="F")


@pytest.mark.parametrize("weighted", [True, False])
def test_full_rank_matches_lscov_and_lstsq(weighted) -> None:
    regs = _regressors()
    y = _y(regs, 1, dy=weighted)
    est = linlsqsvd(y, list(regs), constant=True)
    ref = fit.lscov(y, list(regs), constant=True)
    np.testing.assert_allclose(est.values, ref.values, rtol=1e-8)
    np.testing.assert_allclose(est.cov, ref.cov, rtol=1e-6)
    a = np.column_stack([r.y for r in regs] + [np.ones(N)])
    p, *_ = np.linalg.lstsq(a, y.y, rcond=None)
    np.testing.assert_allclose(est.values, p, rtol=1e-7)
    assert est.chi2 == pytest.approx(ref.chi2, rel=1e-9) and est.dof == N - 4
    assert est.model["rank"] == 4 and est.model["null_space"] == [] and est.model["condition"] > 1e3
    s = np.linalg.svd(a / np.linalg.norm(a, axis=0), compute_uv=False)
    np.testing.assert_allclose(est.model["singular_values"], s, rtol=1e-9)
    curve = est.eval(regressors=list(regs))  # dsp's evaluate rebuilds the curve from the model dict
    np.testing.assert_allclose(curve.y, a @ est.values, rtol=1e-12)


def test_pulls_ill_conditioned() -> None:
    regs = _regressors()
    pulls = [(linlsqsvd(_y(regs, 100 + s), list(regs), constant=True).values - TRUTH)
             / linlsqsvd(_y(regs, 100 + s), list(regs), constant=True).errors for s in range(200)]
    check_pulls(np.array(pulls), label="linlsqsvd")


def test_rank_deficient_reports_null_space() -> None:
    r1, _, r3 = _regressors()
    r4 = (r1 + r3.to("K") * lp.Constant(1.0, units="W/K")).with_name("P1+T")
    y = _y(_regressors(), 2)
    with pytest.raises(ShapeError, match="rank deficient"):
        fit.lscov(y, [r1, r3, r4])
    est = linlsqsvd(y, [r1, r3, r4])
    assert est.model["rank"] == 2 and est.dof == N - 2
    (null,) = np.array(est.model["null_space"])
    a = np.column_stack([r1.y, r3.y, r4.y])
    np.testing.assert_allclose(a @ null, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(null) / np.abs(null).max(), [1.0, 1.0, 1.0], rtol=1e-9)
    assert "P1" in est.model["degenerate"][0] and "T" in est.model["degenerate"][0]
    p, *_ = np.linalg.lstsq(a * 100.0, y.y * 100.0, rcond=None)  # any solution gives the same fitted values
    np.testing.assert_allclose(a @ est.values, a @ p, rtol=1e-9, atol=1e-12)
    d2 = np.linalg.norm(a / 0.01, axis=0) ** 2  # minimum-norm convention fixes (D² n)ᵀ p = 0: no spread
    np.testing.assert_allclose(est.cov @ (d2 * null), 0.0, atol=1e-9 * np.abs(est.cov).max() * d2.max())
    assert null @ (d2 * est.values) == pytest.approx(0.0, abs=1e-9 * np.abs(d2 * est.values).max())


def test_replay_save_load(tmp_path) -> None:
    regs = _regressors()
    est = linlsqsvd(_y(regs, 3), list(regs), constant=True, rcond=1e-12, name="lin")
    lp.replay(est)
    lp.save(est, tmp_path / "l.nc")
    back = lp.load(tmp_path / "l.nc")
    assert back.model == est.model and back.name == "lin"
    lp.replay(back)


def test_bad_input() -> None:
    regs = _regressors()
    y = _y(regs, 4)
    with pytest.raises(ShapeError, match="rcond"):
        linlsqsvd(y, list(regs), rcond=2.0)
    with pytest.raises(ShapeError, match="names"):
        linlsqsvd(y, list(regs), names=["a"])
    short = lp.TimeSeries(np.ones(10), fs=FS, units="W", name="s")
    with pytest.raises(ShapeError, match="samples"):
        linlsqsvd(y, [short])
    with pytest.raises(ShapeError, match="non-empty"):
        linlsqsvd(y, [])
    zero = lp.TimeSeries(np.zeros(N), fs=FS, units="W", name="z")
    with pytest.raises(ShapeError, match="all zeros"):
        linlsqsvd(y, [zero])
