"""Radiosity solution and gain matrices: conservation, symmetry, limits, convergence, accuracy.

Accuracy references (measured; see ``benchmarks/bench_lpf_gains.py``): the default gains
(Richardson extrapolation from the graded meshes of size 6 mm and 4 mm) agree with an
extrapolation from finer meshes (4 mm and 3 mm) to 7e-4 (radiation-pressure forces) and
4e-5 (radiometer forces) of the largest entry, and with a Monte Carlo of 1e7 rays per facet
within its 4e-4 statistical error (2 σ) — the tests below check the cheaper parts of this.
"""

import numpy as np
import pytest
from scipy.constants import c, sigma

from ltpda_py.lpf import exchange as ex
from ltpda_py.lpf.exchange import (
    build_mesh,
    exchange_operators,
    gain_estimate,
    radiation_pressure_gains,
    radiometer_gains,
)
from ltpda_py.lpf.geometry import Geometry, SurfaceOptics

G0 = Geometry()
H = 8e-3  # coarse radiosity mesh for the structural checks
COARSE = dict(mesh=H, grading="uniform", extrapolate=False)


@pytest.fixture(scope="module")
def rp():
    return radiation_pressure_gains(G0, **COARSE)


@pytest.fixture(scope="module")
def rm():
    return radiometer_gains(G0, **COARSE)


@pytest.fixture(scope="module")
def default_estimate():
    """The default radiation-pressure estimate (both levels) and radiometer gains."""
    return gain_estimate("radiation_pressure", G0), radiometer_gains(G0)


@pytest.fixture(scope="module")
def default_gains(default_estimate):
    """The defaults a pipeline gets (both effects share the operators)."""
    return default_estimate[0].gains, default_estimate[1]


def test_default_gains_are_the_extrapolation(default_estimate):
    e = default_estimate[0]
    np.testing.assert_array_equal(e.gains, radiation_pressure_gains(G0))
    assert abs(e.levels[1][0, 0]) > abs(e.levels[0][0, 0])
    assert e.h[1] == ex.DEFAULT_H and e.h[0] == pytest.approx(1.5 * ex.DEFAULT_H)
    # the bound |G_R - G_fine| of the default radiation-pressure forces is ~1 %
    assert e.rel_error[0] < 0.02


def test_shapes_and_signs(rp, rm):
    assert rp.shape == rm.shape == (6, 48)
    t = G0.facets()
    # heating the +X wall pushes the TM towards -x; heating the TM +X face too (recoil)
    assert rp[0, t.index("EH+X_00")] < 0 and rp[0, t.index("TM+X_00")] < 0
    assert rm[0, t.index("EH-X_11")] > 0


@pytest.mark.parametrize("which", ["rp", "rm", "default_gains"])
def test_isothermal_cavity_is_force_and_torque_free(which, request):
    g = request.getfixturevalue(which)
    for gg in (g if isinstance(g, tuple) else (g,)):
        tot = gg.sum(axis=1)
        assert np.all(np.abs(tot[:3]) < 1e-10 * np.abs(gg[:3]).max())
        assert np.all(np.abs(tot[3:]) < 1e-10 * np.abs(gg[3:]).max())


def _mirror_index(table, axis):
    s = np.ones(3)
    s[axis] = -1
    key = {tuple(np.round(cc * 1e9).astype(int)): i for i, cc in enumerate(table.centre)}
    return np.array([key[tuple(np.round(cc * s * 1e9).astype(int))] for cc in table.centre])


@pytest.mark.parametrize("which", ["rp", "rm"])
def test_mirror_symmetry(which, request):
    g = request.getfixturevalue(which)
    t = G0.facets()
    mx = _mirror_index(t, 0)
    plus = G0.face_indices("EH", "+X")
    np.testing.assert_allclose(g[0, plus], -g[0, mx[plus]], rtol=1e-10)
    # symmetric pattern: the whole +X wall -> only F_x
    col = g[:, plus].sum(axis=1)
    assert np.all(np.abs(col[1:3]) < 1e-10 * abs(col[0]))
    assert np.all(np.abs(col[3:]) < 1e-12 * abs(col[0]))
    # mirror in y: F_y flips, F_x unchanged, τ_z flips
    my = _mirror_index(t, 1)
    np.testing.assert_allclose(g[0], g[0, my], rtol=1e-9, atol=1e-12 * np.abs(g).max())
    np.testing.assert_allclose(g[1], -g[1, my], rtol=1e-9, atol=1e-12 * np.abs(g).max())
    np.testing.assert_allclose(g[5], -g[5, my], rtol=1e-9, atol=1e-12 * np.abs(g[3:]).max())


def test_symmetric_solver_equals_full_solve():
    """Symmetry-adapted blocks + TM elimination + Cholesky + adjoint == the dense radiosity
    solve with the full view-factor matrix (same face-grid operators)."""
    g = Geometry(n=3)
    kw = dict(mesh=0.015, grading="uniform", extrapolate=False)
    for fn in (radiation_pressure_gains, radiometer_gains):
        a = fn(g, **kw)
        b = fn(g, solver="full", **kw)
        np.testing.assert_allclose(a, b, rtol=0, atol=5e-5 * np.abs(a).max())


def test_pairwise_first_version_agrees_roughly():
    """The first version's pair-by-pair assembly (kept for the benchmark) gives the same
    gains up to its approximate obstructed view factors (~1e-3)."""
    m = build_mesh(G0, 12e-3, "uniform")
    P = ex._rp_params()
    new = ex.exchange_gains(exchange_operators(m, "full"), *P)
    old = ex.exchange_gains(exchange_operators(m, "full", assembly="pairwise"), *P)
    assert ex._rel(new - old, new)[0] < 5e-3


# ----------------------------------------------------------------- infinite parallel plates
PLATES = Geometry(side=0.046, gaps=(2e-6, 2e-6, 2e-6), n=2)
A = 0.046**2
BLACK = 8 / 3 * sigma * 293.0**3 * A / c
PLATE_KW = dict(mesh=0.05, grading="uniform", extrapolate=False)


def _wall_force(gains, geom=PLATES):
    return -gains[0, geom.face_indices("EH", "+X")].sum()


def test_black_plates_reference_value():
    assert BLACK == pytest.approx(2.6846e-11, rel=2e-4)
    f = _wall_force(radiation_pressure_gains(PLATES, SurfaceOptics(1, 0), SurfaceOptics(1, 0),
                                             **PLATE_KW))
    assert f == pytest.approx(BLACK, rel=2e-3)


def test_grey_plates_multireflection_factor():
    tm, eh = SurfaceOptics(0.02, 0.98), SurfaceOptics(0.05, 0.95)
    factor = eh.emissivity * (1 + tm.reflectivity) / (1 - eh.reflectivity * tm.reflectivity)
    assert factor == pytest.approx(1.4348, abs=1e-4)
    f = _wall_force(radiation_pressure_gains(PLATES, tm, eh, **PLATE_KW))
    assert f == pytest.approx(factor * BLACK, rel=5e-3)


@pytest.mark.parametrize("rho", [0.0, 0.8])
def test_radiometer_plates_eq3(rho):
    ref = 1e-5 * A / (4 * 293.0)
    assert ref == pytest.approx(1.8055e-11, rel=2e-4)
    f = _wall_force(radiometer_gains(PLATES, rho_tm=rho, rho_eh=rho, **PLATE_KW))
    assert f == pytest.approx(ref, rel=5e-3)


def test_radiometer_plates_unequal_rho():
    rw, rt = 0.5, 0.9
    ref = 1e-5 * A / (4 * 293.0) * (1 - rw) * (1 + rt) / (1 - rw * rt)
    f = _wall_force(radiometer_gains(PLATES, rho_tm=rt, rho_eh=rw, **PLATE_KW))
    assert f == pytest.approx(ref, rel=5e-3)


def test_paper_variant_scales_emission(rm):
    pv = radiometer_gains(G0, variant="paper_equivalent_emissivity", **COARSE)
    eh, tm = G0.eh_indices, G0.tm_indices
    np.testing.assert_allclose(pv[:, eh], rm[:, eh] * 0.05 / 0.2, rtol=1e-10, atol=1e-30)
    np.testing.assert_allclose(pv[:, tm], rm[:, tm] * 0.02 / 0.2, rtol=1e-10, atol=1e-30)


# ------------------------------------------------------------------ mesh and convergence
def test_mesh_conforms_and_grades_towards_the_tm_edges():
    m = build_mesh(G0)
    a = G0.half
    for grid in m.grids:
        for b in (grid.bu, grid.bv):
            np.testing.assert_allclose(b, -b[::-1], rtol=0, atol=1e-15)  # mirror-symmetric
            assert np.any(np.abs(b) < 1e-15) and np.min(np.abs(np.abs(b) - a)) < 1e-15
            cells = np.diff(b[b >= 0])
            inside = cells[: np.searchsorted(b[b >= 0], a * (1 - 1e-12))]
            assert inside[-1] < 0.05 * inside[0]  # quadratic grading towards the edge
    assert m.size == 8 * len(m.reps)
    np.testing.assert_allclose(np.bincount(m.facet, m.area), G0.facets().area, rtol=1e-12)
    m2 = build_mesh(G0, level=1)
    assert m2.size == 4 * m.size  # nested: every cell split in 2 x 2


def test_uniform_facets_textbook_method_is_tens_of_percent_off(default_gains):
    """PHYSICS.md: radiosity uniform over the 2 x 2 temperature facets is off by tens of
    per cent for radiation pressure; the meshed solution converges from below."""
    coarse = radiation_pressure_gains(G0, mesh=H, grading="uniform", uniform_facets=True)
    i = G0.facets().index("EH+X_00")
    assert abs(coarse[0, i] / default_gains[0][0, i] - 1) > 0.2
    seq = [radiation_pressure_gains(G0, mesh=h, extrapolate=False)[0, i]
           for h in (11.5e-3, 7.67e-3)]
    assert abs(default_gains[0][0, i]) > abs(seq[1]) > abs(seq[0])


@pytest.mark.slow
def test_default_gains_against_refined_mesh(default_estimate):
    """The claimed accuracy of the defaults: against the extrapolation from the next finer
    pair of meshes (graded intervals of 12 and 16 cells instead of 8 and 12), forces agree
    to 1.5e-3 (radiation pressure) and 1e-4 (radiometer) of the largest entry, torques to
    1.5e-2 and 5e-3; the three levels 8, 12, 16 converge with an order close to 2."""
    est, rm_default = default_estimate
    h16 = 2 * G0.half / 16
    m = build_mesh(G0, h16)
    ops = exchange_operators(m)
    ref = []
    for params, default, fine in (
        (ex._rp_params(), est.gains, est.levels[1]),
        (ex._rm_params(), rm_default, None),
    ):
        g16 = ex.exchange_gains(ops, *params)
        if fine is None:
            fine = ex.exchange_gains(exchange_operators(build_mesh(G0, ex.DEFAULT_H)), *params)
        ref.append((default, ex._extrapolate(fine, g16, 16 / 12), g16, fine))
    (rp_d, rp_ref, rp16, rp12), (rm_d, rm_ref, _, _) = ref
    f_rp, t_rp = ex._rel(rp_d - rp_ref, rp_ref)
    f_rm, t_rm = ex._rel(rm_d - rm_ref, rm_ref)
    assert f_rp < 1.5e-3 and t_rp < 1.5e-2
    assert f_rm < 1e-4 and t_rm < 5e-3
    order = ex._observed_order(np.stack([est.levels[0], rp12, rp16]), np.array([8.0, 12, 16]))
    assert 1.5 < order < 2.5
    # the two-level bound is conservative
    assert ex._rel(est.error, est.gains)[0] > f_rp


# ------------------------------------------------------------------------------ bad inputs
@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: radiation_pressure_gains(G0, T0=0.0, **COARSE), "T0 .* must be finite and > 0"),
        (lambda: radiometer_gains(G0, p=-1.0, **COARSE), "p .* must be finite and >= 0"),
        (lambda: radiometer_gains(G0, rho_tm=1.2, **COARSE), "rho_tm must be in"),
        (lambda: radiometer_gains(G0, variant="nope", **COARSE), "variant must be"),
        (lambda: radiation_pressure_gains(G0, mesh=0.0), "h .* must be a finite number > 0"),
        (lambda: radiation_pressure_gains(G0, solver="lu", **COARSE), "solver must be"),
        (lambda: build_mesh(G0, H, "log"), "grading must be"),
        (lambda: build_mesh(G0, H, level=-1), "level must be an int >= 0"),
        (lambda: gain_estimate("other", G0), "effect must be"),
        (lambda: gain_estimate("radiometer", G0, levels=4), "levels must be 2 or 3"),
        (lambda: exchange_operators(build_mesh(G0, H), assembly="pairwise"),
         "requires solver='full'"),
    ],
)
def test_bad_inputs(call, match):
    with pytest.raises(ValueError, match=match):
        call()
