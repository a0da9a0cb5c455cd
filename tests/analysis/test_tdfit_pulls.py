"""Pull check of tdfit's covariance: 40 seeded realisations of a small model with coloured noise.

The width of the pulls (estimate - truth) / sigma must be compatible with 1: a sigma wrong by
a factor 2 (checked below by fitting with a noise model of the wrong level) fails the check.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from scipy.signal import lfilter

import ltpda_py as lp
from ltpda_py.ssm.family import FamilyParameter, model_family
from ltpda_py.ssm.model import make_ssm


@model_family("tests.pulls_rc", 1, (FamilyParameter("tau", 100.0, "s", 1.0, 1e5),
                                    FamilyParameter("gain", 2.0, "K / W", 0.0, 1e3)))
def rc(parameters=None, name: str = "rc"):
    p = parameters
    return make_ssm([[-1.0 / p["tau"]]], [[p["gain"] / p["tau"]]], [[1.0]], [[0.0]], None, inputs=["P"],
                    outputs=["T"], states=["T"], input_units="W", output_units="K", state_units="K", params=p,
                    name=name)


N = 2000
TRUE = np.array([250.0, 3.0])  # not the start values (100, 2)
NOISE = {"kind": "sum", "terms": [{"kind": "powerlaw", "level": 1e-8, "exponent": 0.0},
                                  {"kind": "powerlaw", "level": 2e-11, "exponent": -1.0}]}  # corner 2 mHz
# (a redder noise over this short record, corner 10 mHz, gives a width of 1.35 ± 0.11 for tau:
# the periodogram whitening is approximate there; see docs/analysis.md)


def _realisation(seed, noise_model):
    t = np.arange(N)
    u = np.where((t % 500) < 250, 0.01, 0.0)
    a = np.exp(-1.0 / TRUE[0])
    y = lfilter([0.0, TRUE[1] * (1 - a)], [1.0, -a], u)
    n = lp.noise.colored(fs=1.0, nsecs=float(N), psd=NOISE, units="K", seed=seed)
    T = lp.TimeSeries(y, fs=1.0, units="K", name="T") + n
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": lp.TimeSeries(u, fs=1.0, units="W", name="P")}, noise=noise_model)
    return (est.values - TRUE) / est.errors


@pytest.fixture(scope="module")
def pulls():
    return np.array([_realisation(seed, NOISE) for seed in range(40)])


def test_pulls_are_unit_normal(pulls):
    assert np.all(np.abs(pulls.mean(axis=0)) < 0.5), pulls.mean(axis=0)
    width = pulls.std(axis=0, ddof=1)
    assert np.all((width > 0.72) & (width < 1.35)), width
    for k in range(pulls.shape[1]):
        assert stats.kstest(pulls[:, k], "norm").pvalue > 1e-3


def test_a_sigma_wrong_by_two_fails_the_same_check():
    wrong = {"kind": "sum", "terms": [dict(t, level=4 * t["level"]) for t in NOISE["terms"]]}  # sigma x 2
    p = np.array([_realisation(seed, wrong) for seed in range(40)])
    width = p.std(axis=0, ddof=1)
    assert np.all(width < 0.72), width  # would be rejected by test_pulls_are_unit_normal
