"""Radiosity solution and gain matrices: conservation, symmetry, limits, convergence, accuracy.

Accuracy references (measured; see ``benchmarks/bench_lpf_gains.py``): the default gains
(Richardson extrapolation over the refinements M = 2, 3, 4 of the 12 mm graded base mesh)
agree with the same extrapolation from M = 4, 5, 6 to 2e-5 of the largest force and 1.5e-4
of the largest torque (radiation pressure; radiometer 1e-5 / 6e-5), and with a Monte Carlo
of 1e7 rays per facet within its 4e-4 statistical error — the tests below check the
cheaper parts of this.
"""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.constants import c, sigma

from ltpda_py.lpf import exchange as ex
from ltpda_py.lpf.exchange import (
    build_mesh,
    exchange_operators,
    face_pairs,
    gain_estimate,
    radiation_pressure_gains,
    radiometer_gains,
)
from ltpda_py.lpf.exchange.mesh import BLEND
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
    assert e.refine == ex.DEFAULT_LEVELS == (2, 3, 4) and e.h == ex.DEFAULT_H
    # converges from below, monotonically, with order ~2 (the even-power expansion)
    assert abs(e.levels[0][0, 0]) < abs(e.levels[1][0, 0]) < abs(e.levels[2][0, 0]) < abs(e.gains[0, 0])
    assert 1.7 < e.order < 2.3
    # the conservative estimate (vs the two finest levels alone) is below 1e-3
    assert e.rel_error[0] < 1e-3
    assert list(e.sizes) == [build_mesh(G0, ex.DEFAULT_H, refine=k).size for k in (2, 3, 4)]


def test_richardson_weights_remove_the_even_powers():
    """Oracle: G(M) = G∞ + c1 M^-2 + c2 M^-4 is extrapolated exactly; an M^-6 term is
    reduced by the known factor; weights sum to 1."""
    rng = np.random.default_rng(3)
    ginf, c1, c2, c3 = rng.standard_normal((4, 6, 48))
    levels = (2, 3, 4)
    g = np.stack([ginf + c1 / k**2 + c2 / k**4 for k in levels])
    np.testing.assert_allclose(ex._extrapolate_levels(g, levels), ginf, rtol=0, atol=1e-13)
    w = ex._richardson_weights(levels)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    g6 = np.stack([c3 / k**6 for k in levels])
    np.testing.assert_allclose(ex._extrapolate_levels(g6, levels),
                               c3 * sum(wi / k**6 for wi, k in zip(w, levels, strict=True)), atol=1e-15)
    np.testing.assert_allclose(ex._extrapolate_levels(g[1:], (3, 4)),
                               ginf + c2 * (16 / 7 / 4**4 - 9 / 7 / 3**4), atol=1e-13)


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
    m = build_mesh(G0, grading="graded")
    a = G0.half
    for grid in m.grids:
        for b in (grid.bu, grid.bv):
            np.testing.assert_allclose(b, -b[::-1], rtol=0, atol=1e-15)  # mirror-symmetric
            assert np.any(np.abs(b) < 1e-15) and np.min(np.abs(np.abs(b) - a)) < 1e-15
            cells = np.diff(b[b >= 0])
            inside = cells[: np.searchsorted(b[b >= 0], a * (1 - 1e-12))]
            # quadratic grading x = a (1 - (1 - i/k)^2) towards the edge (2 x 2 facets: the
            # whole half axis [0, a] is one graded interval): last / first = 1 / (2k - 1)
            assert inside[-1] / inside[0] == pytest.approx(1 / (2 * len(inside) - 1), rel=1e-9)
    assert m.size == 8 * len(m.reps)
    np.testing.assert_allclose(np.bincount(m.facet, m.area), G0.facets().area, rtol=1e-12)
    m2 = build_mesh(G0, grading="graded", level=1)
    assert m2.size == 4 * m.size  # nested: every cell split in 2 x 2
    m3 = build_mesh(G0, grading="graded", refine=3)
    assert m3.size == 9 * m.size  # the same graded map, every parameter cell split in 3
    for g1, g3 in zip(m.grids, m3.grids, strict=True):
        np.testing.assert_allclose(g3.bu[::3], g1.bu, rtol=0, atol=1e-15)


def test_blended_mesh_conforms_and_grades_towards_both_ends_of_the_interval():
    graded, m = build_mesh(G0, grading="graded"), build_mesh(G0, grading="blended")
    a = G0.half
    assert m.size == graded.size and m.grading == "blended"
    for grid, ref in zip(m.grids, graded.grids, strict=True):
        for b, rb in ((grid.bu, ref.bu), (grid.bv, ref.bv)):
            np.testing.assert_allclose(b, -b[::-1], rtol=0, atol=1e-15)  # mirror-symmetric
            assert len(b) == len(rb) and np.any(np.abs(b) < 1e-15) and np.min(np.abs(np.abs(b) - a)) < 1e-15
            cells, ref_cells = np.diff(b[b >= 0]), np.diff(rb[rb >= 0])
            inside = cells[: np.searchsorted(b[b >= 0], a * (1 - 1e-12))]
            # x = a (β s²(3 − 2s) + (1 − β)(1 − (1 − s)²)) on the graded interval [0, a]
            k = len(inside)
            s = np.arange(k + 1) / k
            x = a * (BLEND * s * s * (3 - 2 * s) + (1 - BLEND) * (1 - (1 - s) ** 2))
            np.testing.assert_allclose(inside, np.diff(x), rtol=1e-12)
            # next to the facet edge 0 smaller than the graded map's cell (slope 2 (1 − β)
            # instead of 2); next to the TM edge about 1 + 2β times it (both ~ 1/k² there)
            assert inside[0] < ref_cells[0] and inside[-1] / ref_cells[k - 1] == pytest.approx(
                1 + 2 * BLEND, rel=0.2)
    np.testing.assert_allclose(np.bincount(m.facet, m.area), G0.facets().area, rtol=1e-12)
    m3 = build_mesh(G0, grading="blended", refine=3)
    for g1, g3 in zip(m.grids, m3.grids, strict=True):
        np.testing.assert_allclose(g3.bu[::3], g1.bu, rtol=0, atol=1e-15)


def test_blended_grading_extrapolates_the_torques_better():
    """On the 24 mm base mesh (cheap), the (2, 3, 4) extrapolation with the blended grading
    is several times closer to both gradings' (4, 5, 6) extrapolations in the torque rows than
    the graded one is; forces no worse (docs/performance.md: at 12 mm 1.2-1.7x, 0.86-1.0e-4 vs 1.2-1.5e-4)."""
    from ltpda_py.lpf.exchange.effects import _rp_params
    from ltpda_py.lpf.exchange.richardson import _extrapolate_levels, _level_gains, _rel

    G = {gr: _level_gains(G0, 0.024, gr, (2, 3, 4, 5, 6), "symmetric", _rp_params())[0]
         for gr in ("graded", "blended")}
    refs = [_extrapolate_levels(g[2:], (4, 5, 6)) for g in G.values()]
    err = {gr: [_rel(_extrapolate_levels(g[:3], (2, 3, 4)) - r, r) for r in refs] for gr, g in G.items()}
    for (f_b, t_b), (f_g, t_g) in zip(err["blended"], err["graded"], strict=True):
        assert t_b < t_g / 2.5 and f_b < 1.2 * f_g, err


def test_uniform_facets_textbook_method_is_tens_of_percent_off(default_gains):
    """PHYSICS.md: radiosity uniform over the 2 x 2 temperature facets is off by tens of
    per cent for radiation pressure; the meshed solution converges from below."""
    coarse = radiation_pressure_gains(G0, mesh=H, grading="uniform", uniform_facets=True)
    i = G0.facets().index("EH+X_00")
    assert abs(coarse[0, i] / default_gains[0][0, i] - 1) > 0.2
    seq = [radiation_pressure_gains(G0, mesh=h, extrapolate=False)[0, i]
           for h in (24e-3, 12e-3)]
    assert abs(default_gains[0][0, i]) > abs(seq[1]) > abs(seq[0])


@pytest.mark.slow
def test_extrapolation_against_finer_levels():
    """The claim behind the defaults, on a coarser base mesh (24 mm, so that the check stays
    cheap; at 12 mm the agreement is 2e-5 / 1.5e-4, see the benchmark): the extrapolation
    from M = 2, 3, 4 agrees with the one from M = 4, 5, 6 — meshes up to 2.25 times finer —
    to 2e-3 of the largest force and 2e-2 of the largest torque, several times better than the
    finest single level."""
    h = 24e-3
    for effect in ("radiation_pressure", "radiometer"):
        lo = gain_estimate(effect, G0, h, levels=(2, 3, 4))
        hi = gain_estimate(effect, G0, h, levels=(4, 5, 6))
        f, t = ex._rel(lo.gains - hi.gains, hi.gains)
        f_raw, _ = ex._rel(hi.levels[-1] - hi.gains, hi.gains)
        assert f < 2e-3 and t < 2e-2, (effect, f, t)
        assert f < 0.25 * f_raw
        assert 1.7 < hi.order < 2.3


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
        (lambda: gain_estimate("radiometer", G0, levels=4), "levels must be increasing"),
        (lambda: gain_estimate("radiometer", G0, levels=(3, 2)), "levels must be increasing"),
        (lambda: radiometer_gains(G0, levels=(0, 1)), "levels must be increasing"),
        (lambda: build_mesh(G0, H, refine=0), "refine must be an int >= 1"),
        (lambda: exchange_operators(build_mesh(G0, H), assembly="pairwise"),
         "requires solver='full'"),
    ],
)
def test_bad_inputs(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_assembly_is_independent_of_the_thread_count(monkeypatch):
    """The face pairs run on a thread pool; the folded blocks are added from the workers in
    any order (no element gets more than two addends) or by the main thread in task order,
    into targets zeroed row range by row range by the first adder or allocated as zeros:
    one and two threads, and either way of adding, give the same operators and gains bit for
    bit (including the sign of zeros)."""
    from ltpda_py.lpf.exchange import operators

    mesh = build_mesh(G0, 24e-3, refine=2)
    out = []
    for threads, in_workers, lazy in ((1, True, True), (2, True, True), (2, False, True),
                                      (4, True, True), (2, True, False)):
        monkeypatch.setattr(face_pairs, "_ASSEMBLY_THREADS", threads)
        if not in_workers:
            monkeypatch.setattr(operators, "_addends_commute", lambda *a: False)
        if not lazy:  # targets from np.zeros instead of zeroed by the first adder
            monkeypatch.setattr(operators, "_emitter_row_ranges", lambda *a: None)
        ops = ex._symmetric_operators(mesh, 3, 2, 8)
        out.append((ops, ex.exchange_gains(ops, *ex._rp_params())))
        monkeypatch.undo()
    ref_ops, ref_g = out[0]
    for ops, g in out[1:]:
        np.testing.assert_array_equal(g, ref_g)
        for chi, blk in ref_ops.blocks.items():
            if isinstance(blk, dict):
                for name, arr in blk.items():
                    assert np.array_equal(np.signbit(ops.blocks[chi][name]), np.signbit(arr))
                    np.testing.assert_array_equal(ops.blocks[chi][name], arr)
        assert ops.raw_closure_error == ref_ops.raw_closure_error


def _real_face_pair_tasks():
    """A coarse real mesh, the representative of each sub-patch and the face pairs of the
    symmetric assembly (as ``operators._symmetric_operators`` builds them)."""
    mesh = build_mesh(G0, 24e-3, refine=2)
    reps = mesh.reps
    rep_pos = np.empty(mesh.size, dtype=np.int64)
    for g in range(8):
        rep_pos[mesh.mirror[g, reps]] = np.arange(len(reps))
    grids = mesh.grids
    emitters = [(k, True) for k in range(6) if grids[k].nsign < 0]
    skip = {(a, b) for a in range(6) for b in range(6) if grids[a].axis > grids[b].axis}
    return mesh, rep_pos, face_pairs._face_pair_tasks(mesh, emitters, skip)


def test_addends_commute_detects_three_blocks_on_one_element_and_shared_rows():
    """The check that lets the workers add the folded blocks in any order: true for the face
    pairs of a real mesh; false when three blocks reach one element (the order of three
    additions changes the rounding) or when blocks of two emitter faces (two locks) reach
    the same element."""
    from ltpda_py.lpf.exchange import operators

    mesh, rep_pos, tasks = _real_face_pair_tasks()
    assert operators._addends_commute(tasks, rep_pos, mesh.n_rep_eh)
    ident = np.arange(20)

    def task(k1, rows, k2, cols):
        return (k1, np.asarray(rows), k2, np.asarray(cols), None, None, True)

    two = [task(0, range(5), 1, range(10)), task(0, range(3, 8), 1, range(5, 15))]
    assert operators._addends_commute(two, ident, 0)
    three = [*two, task(0, [4], 1, [7])]
    assert not operators._addends_commute(three, ident, 0)
    three_disjoint = [*two, task(0, [4], 1, [16])]  # (4, 16) is reached by one block only
    assert operators._addends_commute(three_disjoint, ident, 0)
    other_emitter = [two[0], task(2, [4], 1, [7])]
    assert not operators._addends_commute(other_emitter, ident, 0)
    # TM receivers (k2 >= 6) are another target: no overlap with the EH blocks
    assert operators._addends_commute([*two, task(0, [4], 6, [7])], ident, 0)


def test_lazily_zeroed_targets_zero_each_row_range_once_and_only_it():
    """The fold's targets start as garbage (``alloc``): rows no key reaches are zeroed at
    once; ``ready(key)`` zeroes the key's rows and nothing else, once (what was added after
    it stays); ``finish`` zeroes the rest.  ``_emitter_row_ranges`` partitions the rows of a
    real mesh among the emitter faces, and refuses (None) ranges that overlap."""
    from ltpda_py.lpf.exchange import operators

    ranges = {(True, 0): (0, 3), (True, 2): (5, 9), (False, 0): (0, 9)}
    z = operators._LazyZeros({True: (9, 4), False: (9, 2)}, 2, ranges,
                             alloc=lambda shape: np.full(shape, np.nan))
    for a in z.targets[True]:
        assert np.isnan(a[:3]).all() and np.isnan(a[5:]).all()
        assert not np.signbit(a[3:5]).any() and (a[3:5] == 0).all()  # no key's rows: +0.0
    z.ready((True, 2))
    for a in z.targets[True]:
        assert (a[5:9] == 0).all() and np.isnan(a[:3]).all()
        a[5:9] += 1.5
    z.ready((True, 2))  # once only
    assert all((a[5:9] == 1.5).all() for a in z.targets[True])
    z.finish()
    for arrs in z.targets.values():
        assert all(np.isfinite(a).all() for a in arrs)
    assert all((a[:3] == 0).all() for a in z.targets[True])
    assert all((a == 0).all() for a in operators._LazyZeros({True: (2, 2)}, 1, None).targets[True])

    mesh, rep_pos, tasks = _real_face_pair_tasks()
    got = operators._emitter_row_ranges(tasks, rep_pos)
    for is_eh in (True, False):
        spans = sorted(v for k, v in got.items() if k[0] == is_eh)
        assert spans[0][0] == 0 and spans[-1][1] == mesh.n_rep_eh
        assert all(a[1] == b[0] for a, b in itertools.pairwise(spans))
        for (eh, k1), (r0, r1) in got.items():  # each key's rows are its tasks' rows
            if eh == is_eh:
                mine = np.concatenate([rep_pos[t[1]] for t in tasks if t[0] == k1 and (t[2] < 6) == eh])
                assert mine.min() == r0 and mine.max() + 1 == r1

    def task(k1, rows, k2):
        return (k1, np.asarray(rows), k2, np.asarray([0]), None, None, True)

    ident = np.arange(20)
    assert operators._emitter_row_ranges([task(0, range(5), 1), task(2, range(5, 9), 1)], ident)
    assert operators._emitter_row_ranges([task(0, range(5), 1), task(2, range(4, 9), 1)], ident) is None
    # TM receivers are another target: the same rows do not overlap
    assert operators._emitter_row_ranges([task(0, range(5), 1), task(2, range(4, 9), 6)], ident)


@settings(max_examples=30, deadline=None)
@given(nr=st.integers(1, 21), seed=st.integers(0, 2**32 - 1), spread=st.booleans())
def test_fold_add_is_numpys_reduceat_added_at_the_rows_and_columns(nr, seed, spread):
    """``fold_add`` adds ``np.add.reduceat`` of the character-weighted columns (numpy's own
    sums) at target rows and columns that are scattered or a range, for tiles of rows that
    are full or not (``nr`` not a multiple of 8), on targets that already hold values."""
    from ltpda_py.lpf import _vf_kernel
    from ltpda_py.lpf.exchange._fold_kernel import fold_add

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, 8, rng.integers(1, 12))  # groups of 1-7 columns
    cp = rng.permutation(np.repeat(np.arange(len(sizes)), sizes))
    nc = len(cp)
    order = np.argsort(cp, kind="stable")
    cs = cp[order]
    starts = np.flatnonzero(np.r_[True, cs[1:] != cs[:-1]])
    blk = rng.random((nr, nc)) * 10.0 ** rng.integers(-9, 0, (nr, nc))
    blk[rng.random((nr, nc)) < 0.1] = 0.0
    g = rng.integers(0, 8, nc)[order]
    ch = np.where(rng.random((7, 8)) < 0.5, -1.0, 1.0)
    shape = (nr + 5, len(starts) + 7)
    rows = rng.permutation(shape[0])[:nr]
    cols = np.sort(rng.permutation(shape[1])[:len(starts)]) if spread else np.arange(3, 3 + len(starts))
    start = rng.random((7, *shape))
    targets = tuple(start[k].copy() for k in range(7))
    fold_add(blk, order, starts, g, ch, rows, cols, targets)
    for k in range(7):
        ref = start[k].copy()
        ref[np.ix_(rows, cols)] += np.add.reduceat(blk[:, order] * ch[k, g][None, :], starts, axis=1)
        np.testing.assert_array_equal(targets[k], ref)


@pytest.mark.parametrize("n", [1, 63, 64, 130])
def test_packed_operators_give_the_whole_matrix_radiosity_system_bit_for_bit(n):
    """``M`` and ``Q`` kept in one array (``operators._pack_upper``) and the lower triangle of
    ``S = diag(1/AE) − ρ_EH (M + ρ_TM Q)`` formed from it (``solve._radiosity_lower``) equal
    the whole-matrix numpy expression entry by entry, for sizes around the block of 64; above
    the diagonal blocks ``S`` is not written (the factorisation reads the lower triangle)."""
    from ltpda_py.lpf.exchange.operators import _pack_upper
    from ltpda_py.lpf.exchange.solve import _radiosity_lower

    rng = np.random.default_rng(n)
    a, b = rng.normal(size=(2, n, n)) * 10.0 ** rng.integers(-6, 0, (2, n, n))
    M, Q = a + a.T, b + b.T
    AE = rng.uniform(1e-6, 1e-4, n)
    rho = (0.95, 0.98)
    MQ = M.copy()
    _pack_upper(MQ, Q)
    il, iu = np.tril_indices(n), np.triu_indices(n, 1)
    np.testing.assert_array_equal(MQ[il], M[il])
    np.testing.assert_array_equal(MQ[iu], Q[iu])
    S = np.full((n, n), np.nan)
    _radiosity_lower(S, MQ, np.diag(Q).copy(), rho, AE)
    ref = -rho[0] * (M + rho[1] * Q)
    ref[np.diag_indices(n)] += 1.0 / AE
    np.testing.assert_array_equal(S[il], ref[il])
    above = np.arange(n)[None, :] >= (np.arange(n)[:, None] // 64 + 1) * 64
    assert np.isnan(S[above]).all()


def test_fold_add_refuses_targets_that_do_not_fit():
    """``fold_add`` names what is wrong instead of writing out of bounds."""
    from ltpda_py.lpf import _vf_kernel
    from ltpda_py.lpf.exchange._fold_kernel import fold_add

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    blk = np.ones((2, 4))
    args = (blk, np.arange(4), np.array([0, 2]), np.zeros(4, int), np.ones((2, 8)))
    good = (np.zeros((3, 3)), np.zeros((3, 3)))
    fold_add(*args, np.array([0, 2]), np.array([1, 2]), good)
    np.testing.assert_array_equal(good[0], [[0, 2, 2], [0, 0, 0], [0, 2, 2]])
    with pytest.raises(ValueError, match="outside the targets"):
        fold_add(*args, np.array([0, 3]), np.array([1, 2]), good)
    with pytest.raises(ValueError, match="outside the targets"):
        fold_add(*args, np.array([0, 1]), np.array([-1, 2]), good)
    with pytest.raises(ValueError, match="one writeable C-contiguous"):
        fold_add(*args, np.array([0, 1]), np.array([1, 2]), (good[0],))
    with pytest.raises(ValueError, match="one writeable C-contiguous"):
        fold_add(*args, np.array([0, 1]), np.array([1, 2]), (good[0], np.zeros((3, 3)).T))
    with pytest.raises(ValueError, match="one target row per block row"):
        fold_add(*args, np.array([0]), np.array([1, 2]), good)
    with pytest.raises(ValueError, match="different shapes"):
        fold_add(*args, np.array([0, 1]), np.array([1, 2]), (good[0], np.zeros((3, 4))))


@pytest.mark.parametrize("n", [1, 7, 300])
def test_direct_lapack_is_scipys_wrapper_bit_for_bit(n, monkeypatch):
    """The GIL-free potrf/potrs calls (solve._lapack) against scipy's lapack wrappers: the same
    factor and solution bits, and the wrappers are what runs when the direct calls are missing."""
    import scipy.linalg

    from ltpda_py.lpf.exchange import solve

    assert solve._lapack() is not None, "scipy.linalg.cython_lapack has dpotrf/dpotrs with int32"
    rng = np.random.default_rng(n)
    a = rng.standard_normal((n, n))
    s = a @ a.T + n * np.eye(n)
    b = rng.standard_normal(n)
    wrapped = s.copy()
    c, info = scipy.linalg.lapack.dpotrf(wrapped.T, lower=0, overwrite_a=1, clean=0)
    ref, info2 = scipy.linalg.lapack.dpotrs(c, b, lower=0)
    assert info == info2 == 0
    direct = s.copy()
    got = solve._spd_solve(direct, b)
    assert got.tobytes() == ref.tobytes() and direct.tobytes() == wrapped.tobytes()
    monkeypatch.setattr(solve, "_LAPACK", [None])
    assert solve._spd_solve(s.copy(), b).tobytes() == ref.tobytes()


def test_gains_are_the_same_bits_for_any_number_of_solve_threads(monkeypatch):
    from ltpda_py.lpf.exchange import solve

    mesh = build_mesh(G0, 24e-3, refine=2)
    ops = ex._symmetric_operators(mesh, 3, 2, 8)
    out = []
    for workers in (1, 2, 3):
        monkeypatch.setattr(solve, "max_workers", lambda w=workers: w)
        out.append(ex.exchange_gains(ops, *ex._rm_params()))
    monkeypatch.setattr(solve, "_LAPACK", [None])  # scipy's wrappers, one thread
    out.append(ex.exchange_gains(ops, *ex._rm_params()))
    assert all(g.tobytes() == out[0].tobytes() for g in out)


def test_spd_solve_matches_scipy_and_rejects_indefinite():
    rng = np.random.default_rng(2)
    a = rng.standard_normal((40, 40))
    s = a @ a.T + 40 * np.eye(40)
    b = rng.standard_normal(40)
    ref = np.linalg.solve(s, b)
    np.testing.assert_allclose(ex._spd_solve(s.copy(), b), ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        ex._spd_solve(-s, b)


@pytest.mark.parametrize("crossings, once", [(True, False), (False, False), (False, True)])
def test_compiled_split_and_fold_equal_the_array_code(crossings, once, monkeypatch):
    """The compiled shadow split quadrature (``_split_kernel``) and block folding
    (``_fold_kernel``) compute what the numpy array code they replace computes, bit for bit:
    operators and gains of a mesh with every face-pair type (parallel and perpendicular EH
    walls, EH–TM), each path switched alone; with and without the edge-crossing split points
    (the quadratures of force_block versions 2 and 3), and with the opposite walls' shadow
    computed once per reciprocal couple (version 4)."""
    from ltpda_py.lpf import _vf_kernel
    from ltpda_py.lpf.exchange import operators
    from ltpda_py.lpf.viewfactors import grid_obstruction

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    mesh = build_mesh(G0, 24e-3, refine=2)
    out = {}
    for split, fold in ((False, False), (True, False), (False, True), (True, True)):
        monkeypatch.setattr(grid_obstruction, "_USE_SPLIT_KERNEL", split)
        monkeypatch.setattr(operators, "_USE_FOLD_KERNEL", fold)
        ops = ex._symmetric_operators(mesh, 3, 2, 8, crossings, once)
        out[split, fold] = (ops, ex.exchange_gains(ops, *ex._rp_params()))
    ref_ops, ref_g = out[False, False]
    for key, (ops, g) in out.items():
        for chi, blk in ref_ops.blocks.items():
            if isinstance(blk, dict):
                for name, arr in blk.items():
                    np.testing.assert_array_equal(ops.blocks[chi][name], arr, err_msg=f"{key} {chi} {name}")
        np.testing.assert_array_equal(g, ref_g, err_msg=str(key))
    # the shadow did something: the unobstructed rows would not close (by ~0.1); on this
    # coarse mesh the rows close to 0.9e-4 with the edge crossings, 1.1e-4 without, 2.1e-4 with
    # one estimate per opposite-wall couple (the average of two cancels part of the error)
    assert ref_ops.raw_closure_error < (3e-4 if once else 2e-4)
    # the two quadratures differ, by little (docs/performance.md, session 8)
    other = ex.exchange_gains(ex._symmetric_operators(mesh, 3, 2, 8, not crossings, once), *ex._rp_params())
    d = np.abs(other - ref_g).max() / np.abs(ref_g).max()
    assert 0 < d < 1e-5


def test_fold_kernel_equals_reduceat_and_refuses_large_groups():
    """``fold_block`` = ``np.add.reduceat`` of the character-weighted columns, bit for bit, on
    random blocks with groups of 1-7 columns (numpy's own summation order); larger groups
    are refused (numpy switches to pairwise summation at 8)."""
    from ltpda_py.lpf import _vf_kernel
    from ltpda_py.lpf.exchange._fold_kernel import fold_block

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(5)
    done = 0
    while done < 20:
        nc, nr = 300, 20
        cp = rng.integers(0, 150, nc)
        order = np.argsort(cp, kind="stable")
        cs = cp[order]
        starts = np.flatnonzero(np.r_[True, cs[1:] != cs[:-1]])
        if np.max(np.diff(np.r_[starts, nc])) > 7:
            continue
        blk = rng.random((nr, nc)) * 10.0 ** rng.integers(-9, 0, (nr, nc))
        g = rng.integers(0, 8, nc)[order]
        ch = np.where(rng.random((7, 8)) < 0.5, -1.0, 1.0)
        ref = np.stack([np.add.reduceat(blk[:, order] * ch[c, g][None, :], starts, axis=1)
                        for c in range(7)])
        np.testing.assert_array_equal(fold_block(blk, order, starts, g, ch), ref)
        done += 1
    with pytest.raises(ValueError, match="groups of more than 7"):
        fold_block(np.ones((1, 8)), np.arange(8), np.array([0]), np.zeros(8, int), np.ones((1, 8)))


@settings(max_examples=80, deadline=None)
@given(n=st.integers(1, 400), seed=st.integers(0, 2**32 - 1), block=st.sampled_from([5, 64, 256]))
def test_reciprocal_average_in_place_is_the_array_expression_bit_for_bit(n, seed, block):
    """The in-place, block-pair symmetrisation of the EH blocks (operators._reciprocal_average)
    against the whole-array numpy expression it replaced."""
    from ltpda_py.lpf.exchange.operators import _reciprocal_average

    r = np.random.default_rng(seed)
    P = r.standard_normal((n, n)) * 10.0 ** r.integers(-5, 5, (n, n))
    AE = r.uniform(0.1, 3.0, n)
    axis = r.integers(0, 3, n)
    lower = axis[:, None] > axis[None, :]
    M = P / AE[None, :]
    M = np.where(lower, M.T, M)
    ref = 0.5 * (M + M.T)
    work = P.copy()
    out = _reciprocal_average(work, AE, lower, block)
    assert out is work and out.tobytes() == ref.tobytes()
