"""Boundaries of the LPF API found by the analysis probe (defects 13-15).

Oracles: the requirement formula written out with numpy (PHYSICS.md), and the closed-form
matched-filter SNR of a sinusoid on a DFT bin, SNR² = A² T / S(f0).
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError


def _requirement(f, level=3e-14, f_knee=3e-3):
    return level * (1.0 + (np.asarray(f) / f_knee) ** 2)


# ----------------------------------------------------------------------------- heater_inputs
def test_heater_inputs_refuse_a_string_for_the_groups():
    with pytest.raises(ShapeError, match=r"heaters: expected a list of heater-group names"):
        lp.lpf.heater_inputs(heaters="H1")
    with pytest.raises(ShapeError, match="heaters"):
        lp.lpf.heater_inputs(heaters=7)
    one = lp.lpf.heater_inputs(heaters=["H1"], total=4000.0)
    assert list(one.names) == ["H1"]
    assert list(lp.lpf.heater_inputs(total=4000.0).names) == ["H1", "H2"]


# ----------------------------------------------------------------------------- snr
def _sinusoid(amplitude=1e-14, f0=5e-3, n=10000):
    return lp.TimeSeries(amplitude * np.sin(2 * np.pi * f0 * np.arange(float(n))), fs=1.0, units="m s-2", name="a")


def test_snr_of_a_sinusoid_against_the_closed_form():
    a = _sinusoid()
    for level, f_knee in ((3e-14, 3e-3), (1e-14, 1e-2)):
        expect = np.sqrt(1e-28 * 10000.0 / _requirement(5e-3, level, f_knee) ** 2)
        np.testing.assert_allclose(float(lp.lpf.snr(a, level=level, f_knee=f_knee).value), expect, rtol=1e-9)


@pytest.mark.parametrize("kw", [{"level": -3e-14}, {"level": 0.0}, {"level": np.inf}, {"f_knee": 0.0},
                                {"f_knee": -3e-3}, {"f_knee": "3e-3"}, {"fmin": "0.001"}, {"fmax": np.nan},
                                {"fmin": -1e-3}, {"level": True}])
def test_snr_refuses_bad_requirement_parameters(kw):
    name = next(iter(kw))
    with pytest.raises(ShapeError, match=name):
        lp.lpf.snr(_sinusoid(), **kw)


# ----------------------------------------------------------------------------- requirement_asd
def test_requirement_asd_against_the_formula():
    r = lp.lpf.requirement_asd(fmin=1e-3, fmax=3e-2, n=5, level=2e-14, f_knee=4e-3)
    f = np.geomspace(1e-3, 3e-2, 5)
    np.testing.assert_allclose(r.f, f, rtol=1e-15)
    np.testing.assert_allclose(r.y, _requirement(f, 2e-14, 4e-3), rtol=1e-15)


@pytest.mark.parametrize("kw, name", [({"fmin": 0.1, "fmax": 0.01}, "fmin"), ({"level": -3e-14}, "level"),
                                      ({"n": 2.5}, "n"), ({"fmin": 0.0}, "fmin"), ({"n": 0}, "n"),
                                      ({"n": True}, "n"), ({"fmax": np.inf}, "fmax"), ({"f_knee": 0}, "f_knee"),
                                      ({"f": ["a", "b"]}, "f")])
def test_requirement_asd_refuses_bad_arguments(kw, name):
    with pytest.raises(ShapeError, match=name):
        lp.lpf.requirement_asd(**kw)
