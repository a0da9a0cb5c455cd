"""The economy assembly of ``lpf.force_block`` version 4 (docs/performance.md, session 14).

Three changes, each checked against an independent computation:

* the shadow between the two walls of one axis for one pair of each reciprocal couple: the
  symmetric blocks then hold exactly one direction of the dense view-factor matrix (the
  ``solver="full"`` assembly, every pair computed), and fewer pairs are shadowed;
* a Richardson level that divides a finer one restricted from it: the restricted operators are
  the area-weighted sums of the dense fine operators over the children (found from the cell
  boxes, not from the mesh's index arithmetic), and close to the assembled coarse ones;
* 4 Gauss points per axis for the TM momentum (a parameter that existed; its effect on the
  gains is measured here).
"""

from __future__ import annotations

import numpy as np
import pytest

from ltpda_py.lpf import exchange as ex
from ltpda_py.lpf.exchange import build_mesh, exchange_operators, nested
from ltpda_py.lpf.exchange.richardson import ECONOMY, ECONOMY_NG_CELL, assembly_options, restricted_levels
from ltpda_py.lpf.exchange.symmetry import _CHI_OUT, _GROUP, _char
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.lpf.viewfactors import grid_obstruction, grid_view_factors, obstructed_grid_view_factors

G0 = Geometry()
H = 24e-3  # a coarse base mesh: every face-pair type, quick


@pytest.fixture(scope="module")
def fine():
    return build_mesh(G0, H, refine=2)


@pytest.fixture(scope="module")
def coarse():
    return build_mesh(G0, H, refine=1)


@pytest.fixture(scope="module")
def dense(fine):
    return exchange_operators(fine, "full")


def _fold(F, mesh, rows, cols, c, divide=None):
    """``Σ_g χ_c(g) F[I, g·J]`` over the mirrors ``g`` (rows ``I``, columns ``J``: sub-patch
    indices), optionally divided by ``divide[J]`` -- the symmetric blocks written out."""
    out = np.zeros((len(rows), len(cols)))
    for g in _GROUP:
        out += _char(c, int(g)) * F[np.ix_(rows, mesh.mirror[g, cols])]
    return out if divide is None else out / divide[None, :]


def _lower(MQ):
    return np.tril(MQ) + np.tril(MQ, -1).T


# ------------------------------------------------------------------------ opposite walls
def test_ranks_shadow_only_the_chosen_pairs(fine):
    """``ranks``: pairs with ``r1 <= r2`` get the shadowed value of the full computation bit for
    bit; the others keep the unobstructed view factor passed in."""
    g1, g2 = fine.grids[0], fine.grids[1]  # the EH +X and -X walls
    F = grid_view_factors(g1, g2)
    full = obstructed_grid_view_factors(g1, g2, G0.half, F, n_prism=3, n_general=2, edge_crossings=False)
    rng = np.random.default_rng(3)
    r1 = rng.integers(0, 40, F.shape[0])
    r2 = rng.integers(0, 40, F.shape[1])
    part = obstructed_grid_view_factors(g1, g2, G0.half, F, n_prism=3, n_general=2, edge_crossings=False,
                                        ranks=(r1, r2))
    chosen = r1[:, None] <= r2[None, :]
    shadowed = full != F
    assert shadowed[chosen].any() and shadowed[~chosen].any()  # the test reaches both kinds
    # prism pairs are exact in closed form and always done; the others follow the ranks
    np.testing.assert_array_equal(part[chosen], full[chosen])
    kept = ~chosen & (part != full)
    assert kept.any()
    np.testing.assert_array_equal(part[kept], F[kept])


def test_opposite_walls_once_hold_one_direction_of_the_dense_pairs(fine, dense):
    """With ``opposite_once`` the blocks between the walls of one axis are
    ``Σ_g χ(g) F(I → g·J) / A_J`` of the dense matrix for ``I <= J`` and its transpose below
    (no average): to rounding. Without it they are the average of both directions."""
    once = exchange_operators(fine, opposite_once=True)
    both = exchange_operators(fine)
    nre = fine.n_rep_eh
    ehr = fine.reps[:nre]
    face = np.searchsorted(fine.face_start, ehr, side="right") - 1
    axis = np.array([fine.grids[k].axis for k in face])
    A = fine.area[ehr]
    idx = np.arange(nre)
    for c in sorted(set(_CHI_OUT)):
        raw = _fold(dense.F, fine, ehr, ehr, c, A)
        one_way = np.where(idx[:, None] <= idx[None, :], raw, raw.T)
        average = 0.5 * (raw + raw.T)
        for ax in range(3):
            sel = np.ix_(axis == ax, axis == ax)
            scale = np.abs(raw[sel]).max()
            np.testing.assert_allclose(_lower(once.blocks[c]["MQ"])[sel], one_way[sel], rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(_lower(both.blocks[c]["MQ"])[sel], average[sel], rtol=0, atol=1e-12 * scale)
        # the two estimates differ by the quadrature (the point of the test), a little
        d = np.abs(_lower(once.blocks[c]["MQ"]) - _lower(both.blocks[c]["MQ"])).max()
        assert 0 < d < 1e-4 * np.abs(raw).max()  # 1.7e-5 on this coarse mesh
        # the other blocks do not change
        other = axis[:, None] != axis[None, :]
        np.testing.assert_array_equal(_lower(once.blocks[c]["MQ"])[other], _lower(both.blocks[c]["MQ"])[other])
        np.testing.assert_array_equal(once.blocks[c]["P"], both.blocks[c]["P"])


def test_opposite_walls_once_shadows_fewer_pairs(fine, monkeypatch):
    """The point of ``opposite_once``: fewer pairs of the opposite walls go to the shadow
    quadrature (about half of those beyond the prism pairs), the others as many."""
    counts: dict = {}
    real = grid_obstruction._split_shadow_kernel

    def counting(rest, n2, lo1, hi1, g1, lo2, hi2, g2, *args):
        key = (counts["mode"], g1.axis == g2.axis)
        counts[key] = counts.get(key, 0) + len(rest)
        return real(rest, n2, lo1, hi1, g1, lo2, hi2, g2, *args)

    monkeypatch.setattr(grid_obstruction, "_split_shadow_kernel", counting)
    monkeypatch.setattr(grid_obstruction, "_kernel_ready", lambda: True)
    if not grid_obstruction.HAVE_NUMBA:
        pytest.skip("numba not installed")
    for mode in (False, True):
        counts["mode"] = mode
        ex._symmetric_operators(fine, 3, 2, 8, False, mode)
    assert counts[True, False] == counts[False, False] > 0
    assert 0.4 * counts[False, True] < counts[True, True] < 0.6 * counts[False, True]


# ---------------------------------------------------------------------- nested levels
def test_nested_ratio_and_restricted_levels():
    m = {k: build_mesh(G0, H, refine=k) for k in (1, 2, 3, 4)}
    assert nested.nested_ratio(m[2], m[1]) == 2
    assert nested.nested_ratio(m[4], m[2]) == 2
    assert nested.nested_ratio(m[4], m[1]) == 4
    assert nested.nested_ratio(m[4], m[3]) is None
    assert nested.nested_ratio(m[2], m[2]) is None
    assert nested.nested_ratio(m[1], m[2]) is None
    assert nested.nested_ratio(build_mesh(G0, H, "graded", refine=2), m[1]) is None
    assert nested.nested_ratio(build_mesh(G0, 2 * H, refine=2), m[1]) is None
    assert restricted_levels([m[2], m[3], m[4]]) == {0: 2}
    assert restricted_levels([m[1], m[2], m[4]]) == {0: 2, 1: 2}
    assert restricted_levels([m[2], m[3], m[4]], "full") == {}
    assert restricted_levels([m[2], m[3]]) == {}
    with pytest.raises(ValueError, match="not unions"):
        nested.coarsened_operators(exchange_operators(m[3]), m[2])
    with pytest.raises(ValueError, match="economy must be True or False"):
        assembly_options("yes")
    fine = build_mesh(G0, H, refine=4)  # cells of at most 4.1 mm
    assert assembly_options(True, "full", fine) == {"ng": ECONOMY["ng"]}
    assert assembly_options(True, "symmetric", fine) == dict(ECONOMY)
    assert assembly_options(True, "symmetric", m[1]) == {"opposite_once": True}  # 15.5 mm cells
    assert assembly_options(True, "full") == {} and assembly_options(False, "symmetric", fine) == {}


def test_parents_are_the_coarse_cells_that_contain_the_fine_ones(fine, coarse):
    """The restriction's child → parent map, against the cell boxes: each fine representative
    lies in exactly one coarse representative box on its plane, each coarse one has r² = 4
    children whose areas add up to its own."""
    par = nested._parents(fine, coarse, 2)
    c = fine.centre[fine.reps]
    lo, hi = coarse.lo[coarse.reps], coarse.hi[coarse.reps]
    inside = np.all((c[:, None, :] >= lo[None]) & (c[:, None, :] <= hi[None]), axis=2)
    inside &= np.all(fine.normal[fine.reps][:, None, :] == coarse.normal[coarse.reps][None], axis=2)
    assert np.all(inside.sum(axis=1) == 1)
    np.testing.assert_array_equal(par, np.argmax(inside, axis=1))
    assert np.all(np.bincount(par) == 4)
    np.testing.assert_allclose(np.bincount(par, weights=fine.area[fine.reps]), coarse.area[coarse.reps],
                               rtol=1e-13)


def test_restricted_operators_are_area_weighted_sums_of_the_dense_fine_ones(fine, coarse, dense):
    """``coarsened_operators`` against the dense fine matrix restricted by the cell boxes and
    folded by hand: the EH→TM coupling ``P``, ``Q = X Xᵀ`` and the TM momentum ``W`` to
    rounding (one closed form each way), the EH blocks ``M`` to the shadow quadrature's
    reciprocity (the symmetric assembly takes one direction of the perpendicular walls)."""
    sym = exchange_operators(fine)
    ops = nested.coarsened_operators(sym, coarse)
    assert ops.mesh is coarse and ops.timings == {"restricted_from": 2}
    # R: coarse cell I ← fine cell i with the area weights, from the boxes (all cells)
    cen = fine.centre
    R = np.zeros((coarse.size, fine.size))
    for I in range(coarse.size):
        ins = np.all((cen >= coarse.lo[I]) & (cen <= coarse.hi[I]), axis=1)
        ins &= np.all(fine.normal == coarse.normal[I], axis=1)
        R[I, ins] = fine.area[ins] / fine.area[ins].sum()
    S = (R > 0).astype(float)  # plain sums over the receiving children
    Fc = R @ dense.F @ S.T
    nre = coarse.n_rep_eh
    ehr, tmr = coarse.reps[:nre], coarse.reps[nre:]
    AE, AT = coarse.area[ehr], coarse.area[tmr]
    Wc = R[np.ix_(ehr, np.flatnonzero(~fine.is_tm))] @ dense.W[~fine.is_tm]
    np.testing.assert_allclose(ops.W, Wc, rtol=0, atol=1e-13 * np.abs(Wc).max())
    for c in sorted(set(_CHI_OUT)):
        P = _fold(Fc, coarse, ehr, tmr, c)
        np.testing.assert_allclose(ops.blocks[c]["P"], P, rtol=0, atol=1e-13 * np.abs(P).max())
        X = P / np.sqrt(AT)[None, :]
        Q = X @ X.T
        got_q = np.triu(ops.blocks[c]["MQ"], 1)
        np.testing.assert_allclose(got_q, np.triu(Q, 1), rtol=0, atol=1e-12 * np.abs(Q).max())
        np.testing.assert_allclose(ops.blocks[c]["Qd"], np.diag(Q), rtol=0, atol=1e-12 * np.abs(Q).max())
        M = _fold(Fc, coarse, ehr, ehr, c, AE)
        M = 0.5 * (M + M.T)
        np.testing.assert_allclose(_lower(ops.blocks[c]["MQ"]), M, rtol=0, atol=2e-5 * np.abs(M).max())


def test_restricted_operators_are_cached_only_while_the_fine_ones_live(coarse):
    """The in-process cache of restricted operators does not keep the (large) fine operators
    alive: once nothing else refers to them, the entry is gone."""
    import gc
    import weakref

    fine_ops = ex._symmetric_operators(build_mesh(G0, H, refine=2), 3, 2, 8)
    first = nested.coarsened_operators(fine_ops, coarse)
    assert nested.coarsened_operators(fine_ops, coarse) is first
    ref = weakref.ref(fine_ops)
    del fine_ops
    gc.collect()
    assert ref() is None
    nested.cache_clear()


def test_restricted_level_gains_are_close_to_the_assembled_ones(fine, coarse):
    """The restricted coarse operators give the assembled coarse level's gains to the shadow
    quadrature's accuracy (the fine level's quadrature is the better one)."""
    params = ex._rp_params()
    a = ex.exchange_gains(exchange_operators(coarse), *params)
    r = ex.exchange_gains(nested.coarsened_operators(exchange_operators(fine), coarse), *params)
    d = np.abs(a - r).max() / np.abs(a).max()
    assert 0 < d < 2e-4


# ------------------------------------------------------------------------- the scheme
def test_economy_gains_are_version_3_within_a_few_parts_per_million():
    """The default (economy) gains against ``economy=False`` (version 3): the Richardson levels
    of the coarse base mesh differ by the quadrature changes only, inside the discretisation
    error (here ~1e-3). ``ng = 4`` alone: on the first default level (4.1 mm cells) the gains
    move by < 1e-8, on the 15.5 mm cells of this coarse mesh by 3e-5 (the error of the Gauss
    rule grows with the patch: docs/performance.md, session 14), which is why ``economy`` keeps
    8 points there."""
    kw = dict(mesh=H)
    for fn, params in ((ex.radiation_pressure_gains, ex._rp_params()), (ex.radiometer_gains, ex._rm_params())):
        new, old = fn(G0, **kw), fn(G0, economy=False, **kw)
        d = np.abs(new - old).max() / np.abs(old).max()
        assert 0 < d < 1e-4
        for mesh, tol in ((build_mesh(G0, 12e-3, refine=2), 1e-8), (build_mesh(G0, H), 1e-4)):
            ng4, ng8 = (ex.exchange_gains(exchange_operators(mesh, opposite_once=True, ng=ng), *params)
                        for ng in (4, 8))
            assert 0 < np.abs(ng4 - ng8).max() < tol * np.abs(ng8).max()
    # the 4-point rule only where the cells are small (ECONOMY_NG_CELL): a single coarse level
    # keeps 8 points, bit for bit; a level of 5.4 mm cells gets 4
    params = ex._rp_params()
    coarse, finer = build_mesh(G0, H), build_mesh(G0, H, refine=3)
    assert np.max(finer.hi - finer.lo) <= ECONOMY_NG_CELL < np.max(coarse.hi - coarse.lo)
    single = ex.radiation_pressure_gains(G0, mesh=H, extrapolate=False)
    ng8 = ex.exchange_gains(exchange_operators(coarse, opposite_once=True, ng=8), *params)
    assert single.tobytes() == ng8.tobytes()
    got = ex.exchange_gains(exchange_operators(finer, **assembly_options(True, "symmetric", finer)), *params)
    ng4 = ex.exchange_gains(exchange_operators(finer, opposite_once=True, ng=4), *params)
    assert got.tobytes() == ng4.tobytes()
    with pytest.raises(ValueError, match="economy must be True or False"):
        ex.radiation_pressure_gains(G0, economy=1, **kw)
    with pytest.raises(ValueError, match="opposite_once must be True or False"):
        exchange_operators(build_mesh(G0, H), opposite_once="yes")
    with pytest.raises(ValueError, match="ng must be an int >= 1"):
        exchange_operators(build_mesh(G0, H), ng=0)


def test_checks_run_before_the_in_process_caches(coarse, fine):
    """A bad value equal to a cached good one (``4.0 == 4``, ``1 == True``) is refused, not
    answered from the cache; the restriction's cache computes once for concurrent callers and
    names its arguments; ``prefetch`` refuses keywords it does not know (found by a probe)."""
    from concurrent.futures import ThreadPoolExecutor

    from ltpda_py.lpf.exchange import operator_cache

    exchange_operators(coarse, ng=4, opposite_once=True, edge_crossings=True)
    for kw, match in (({"ng": 4.0}, "ng must be an int"), ({"opposite_once": 1}, "opposite_once must be"),
                      ({"edge_crossings": 1}, "edge_crossings must be")):
        with pytest.raises(ValueError, match=match):
            exchange_operators(coarse, **{"ng": 4, "opposite_once": True, "edge_crossings": True, **kw})
    fine_ops = ex._symmetric_operators(fine, 3, 2, 8)
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda _: nested.coarsened_operators(fine_ops, coarse), range(8)))
    assert all(o is got[0] for o in got)
    with pytest.raises(TypeError, match="fine_ops: expected ExchangeOperators"):
        nested.coarsened_operators("x", coarse)
    with pytest.raises(TypeError, match="coarse: expected a RadiosityMesh"):
        nested.coarsened_operators(fine_ops, "x")
    with pytest.raises(TypeError, match="unknown assembly keywords"):
        operator_cache.prefetch([coarse], foo=1)
