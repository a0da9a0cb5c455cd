"""All six rows (forces AND torques) of both gain matrices against the Monte-Carlo tracer.

Oracle: :mod:`ltpda_py.lpf.montecarlo`, a pointwise ray trace that uses neither view factors
nor the radiosity mesh (its own torques are checked against direct quadrature in
``test_montecarlo.py::test_black_cavity_matches_quadrature``). The deterministic gains are the
Richardson extrapolation over the refinements of the small 24 mm base mesh that the other
tests use.

Tolerance, per entry ``(row, facet)`` of the ``6 × 48`` matrix::

    |G_MC − G_det| <= K · σ_MC + ε_det

with ``σ_MC`` the tracer's own standard error of that entry (sample standard deviation of the
per-ray tallies / √N) and ``ε_det`` the deterministic method's own conservative error estimate
(``GainEstimate.error``: the extrapolation from the finer levels alone differs by that much).
``K = 4.5``: for 288 entries of independent Gaussian z-scores the chance that one exceeds 4.5
is 288 · 6.8e-6 ≈ 0.2 % (the run is seeded, so the outcome is fixed).

The test has power: a wrong sign of the moment arm in the torque gains changes torque entries
by about the largest torque, i.e. > 100 σ_MC here; the guard below asserts that margin so a
too-small ``n_rays`` cannot silently make the comparison vacuous.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from ltpda_py.lpf.exchange import gain_estimate
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.lpf.montecarlo import radiation_pressure_gains_mc, radiometer_gains_mc

G0 = Geometry()
MESH = 0.024  # the small base mesh of the other tests (extrapolated over refine = 2, 3, 4)
K = 4.5
N_RAYS = 100_000
ROWS = ("F_x", "F_y", "F_z", "tau_x", "tau_y", "tau_z")
MC = {"radiation_pressure": radiation_pressure_gains_mc, "radiometer": radiometer_gains_mc}


@functools.cache
def _pair(effect: str):
    det = gain_estimate(effect, G0, mesh=MESH)
    mc = MC[effect](G0, n_rays=N_RAYS, seed=2024)  # all 48 facets (6 traced, mirrored)
    return det, mc


@pytest.mark.parametrize("effect", sorted(MC))
def test_all_six_rows_agree_with_monte_carlo(effect):
    det, mc = _pair(effect)
    assert mc.facets.size == G0.n_facets
    diff = np.abs(mc.gains - det.gains)
    tol = K * mc.stderr + det.error
    bad = np.argwhere(diff > tol)
    names = G0.facets().names
    assert bad.size == 0, [
        (ROWS[r], names[i], f"z={(mc.gains[r, i] - det.gains[r, i]) / mc.stderr[r, i]:.1f}") for r, i in bad
    ]


@pytest.mark.parametrize("effect", sorted(MC))
def test_torque_comparison_has_power(effect):
    """The torque rows are resolved: the largest torque is > 100 MC standard errors and > 10
    deterministic error estimates, so an error of the size of a flipped moment arm (≈ the
    largest torque) cannot hide inside the tolerance above."""
    det, mc = _pair(effect)
    for rows in (slice(0, 3), slice(3, 6)):
        scale = np.abs(det.gains[rows]).max()
        assert scale > 100 * np.median(mc.stderr[rows])
        assert scale > 10 * det.error[rows].max()
        assert np.all(mc.stderr[rows] > 0)
