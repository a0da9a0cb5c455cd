"""Operations that combine series sample by sample refuse different epochs (as arithmetic
does), found by a probe in session 11: cross spectra, transfer functions, coherences, dtfe,
xcorr (which also ignored t0), lincom, join and interpolate onto another series accepted series
from different dates and returned numbers for samples that are not simultaneous.

Oracle: the rule of the user guide, "arithmetic refuses two series whose epochs differ; a
series without an epoch is on a relative axis and takes its partner's", and version 1 of
the spectral estimators (replay only), which is unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError
from ltpda_py.dsp import spectral
from ltpda_py.dsp.correlation import xcorr
from ltpda_py.dsp.dtfe import dtfe
from ltpda_py.dsp.select import join
from ltpda_py.dsp.spectral_v1 import cpsd_v1
from ltpda_py.dsp.timegrid import lincom
from ltpda_py.dsp.timeops import interpolate

R = np.random.default_rng(0)
X, Y = R.standard_normal(1000), R.standard_normal(1000)


def _ts(y, epoch=None, t0=0.0, name="s", fs=10.0):
    return lp.TimeSeries(y, fs=fs, units="m", epoch=epoch, t0=t0, name=name)


A, B, REL = _ts(X, "2020-01-01", name="a"), _ts(Y, "2021-01-01", name="b"), _ts(Y, name="rel")

CASES = {
    "cpsd": lambda a, b: spectral.cpsd(a, b, nfft=100), "tfe": lambda a, b: spectral.tfe(a, b, nfft=100),
    "cohere": lambda a, b: spectral.cohere(a, b, nfft=100), "mscohere": lambda a, b: spectral.mscohere(a, b, nfft=100),
    "lcpsd": lambda a, b: spectral.lcpsd(a, b), "ltfe": lambda a, b: spectral.ltfe(a, b),
    "lcohere": lambda a, b: spectral.lcohere(a, b), "dtfe": lambda a, b: dtfe(a, b, f=[0.1, 0.2]),
    "xcorr": lambda a, b: xcorr(a, b, maxlag=3), "lincom": lambda a, b: lincom([a, b], [1, 1]),
    "interpolate": lambda a, b: interpolate(a, t=lp.TimeSeries(np.zeros(10), fs=1.0, epoch=b.epoch, name=b.name)),
}


@pytest.mark.parametrize("op", sorted(CASES))
def test_different_epochs_are_refused_and_a_relative_partner_is_not(op):
    with pytest.raises(ShapeError, match=f"{op}: epochs differ"):
        CASES[op](A, B)
    CASES[op](A, REL)  # a relative axis takes its partner's epoch
    CASES[op](A, _ts(Y, "2020-01-01T00:00:00Z", name="same"))  # the same instant, another spelling


def test_join_refuses_different_epochs():
    with pytest.raises(ShapeError, match="join: epochs differ"):
        join([A, _ts(Y, "2021-01-01", t0=100.0, name="b2")])
    assert len(join([A, _ts(Y, "2020-01-01", t0=100.0, name="next")])) == 2000


def test_xcorr_refuses_different_start_times():
    with pytest.raises(ShapeError, match="xcorr: start times differ"):
        xcorr(_ts(X, t0=10.0, fs=5.0), _ts(Y, t0=500.0, fs=5.0), maxlag=3)


def test_version_1_estimators_are_unchanged_for_replay():
    cpsd_v1(A, B, nfft=100)  # replay of old histories: not refused


@pytest.mark.parametrize("kw, name", [({"fmin": 0.1, "fmax": 1.0}, "fmin, fmax"), ({"Kmin": 50}, "Kmin"),
                                      ({"grid": "paper", "bmin": 5.0}, "bmin")])
def test_lpsd_refuses_a_parameter_of_the_other_grid(kw, name):
    """They were ignored: lpsd(n, fmin=0.1, fmax=1.0) returned the full band, bit for bit the
    default (the probe's finding); the library refuses unused parameters elsewhere (psll)."""
    n = _ts(X, name="n")
    for op in (spectral.lpsd, spectral.lasd):
        with pytest.raises(ShapeError, match=f"^{name}: used only with grid="):
            op(n, **kw)
    with pytest.raises(ShapeError, match=f"^{name}: used only"):
        spectral.lcpsd(n, _ts(Y, name="m"), **kw)
    assert len(spectral.lpsd(n, grid="paper", fmin=0.1, fmax=1.0, Kmin=5).f) > 0  # where they apply
