"""Analytic, obstructed, vector and moment view factors against independent oracles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltpda_py.lpf.exchange import build_mesh, exchange_operators
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.lpf.viewfactors import (
    obstructed_view_factors,
    rectangle_view_factors,
    vector_moment_view_factors,
    view_factor_parallel,
    view_factor_perpendicular,
)


def howell_c11(a, b, c):
    """Howell catalogue C-11: identical, directly opposed rectangles a × b at distance c."""
    x, y = a / c, b / c
    return (2 / (np.pi * x * y)) * (
        np.log(np.sqrt((1 + x**2) * (1 + y**2) / (1 + x**2 + y**2)))
        + x * np.sqrt(1 + y**2) * np.arctan(x / np.sqrt(1 + y**2))
        + y * np.sqrt(1 + x**2) * np.arctan(y / np.sqrt(1 + x**2))
        - x * np.arctan(x)
        - y * np.arctan(y)
    )


def howell_c14(h, w):
    """Howell C-14: perpendicular rectangles with a common edge (length 1), from the w × 1
    rectangle to the h × 1 one (h, w in units of the common edge)."""
    a = (1 + w**2) * (1 + h**2) / (1 + w**2 + h**2)
    b = (w**2 * (1 + w**2 + h**2) / ((1 + w**2) * (w**2 + h**2))) ** (w**2)
    c = (h**2 * (1 + h**2 + w**2) / ((1 + h**2) * (h**2 + w**2))) ** (h**2)
    return (1 / (np.pi * w)) * (
        w * np.arctan(1 / w) + h * np.arctan(1 / h)
        - np.sqrt(h**2 + w**2) * np.arctan(1 / np.sqrt(h**2 + w**2))
        + 0.25 * np.log(a * b * c)
    )


def brute(lo1, hi1, n1, lo2, hi2, n2, m=60, blocker=None):
    """Midpoint-rule 4-D quadrature of cosθ1 cosθ2 / (π r²) (optionally with a box blocker
    tested by sampling each segment at 64 points)."""

    def grid(lo, hi):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        ax = [k for k in range(3) if hi[k] != lo[k]]
        t = (np.arange(m) + 0.5) / m
        u, v = np.meshgrid(t, t, indexing="ij")
        p = np.repeat(lo[None], m * m, axis=0)
        p[:, ax[0]] += (hi - lo)[ax[0]] * u.ravel()
        p[:, ax[1]] += (hi - lo)[ax[1]] * v.ravel()
        return p, np.prod((hi - lo)[ax])

    p, _ = grid(lo1, hi1)
    q, a2 = grid(lo2, hi2)
    d = q[None, :, :] - p[:, None, :]
    r2 = (d**2).sum(-1)
    k = np.clip(d @ np.asarray(n1, float), 0, None) * np.clip(-(d @ np.asarray(n2, float)), 0,
                                                               None)
    k = k / (np.pi * r2**2)
    if blocker is not None:
        blo, bhi = blocker
        vis = np.ones(k.shape, dtype=bool)
        for s in (np.arange(64) + 0.5) / 64:
            x = p[:, None, :] + s * d
            vis &= ~np.all((x > blo) & (x < bhi), axis=-1)
        k = k * vis
    return k.sum() * a2 / (m * m * m * m)


def test_howell_c11_and_c14_reference_values():
    assert view_factor_parallel((0, 1), (0, 1), (0, 1), (0, 1), 1.0) == pytest.approx(
        0.199825, abs=5e-7)
    assert view_factor_perpendicular((0, 1), (0, 1), (0, 1), (0, 1)) == pytest.approx(
        0.200044, abs=5e-7)


@pytest.mark.parametrize(("a", "b", "c"), [(1, 1, 1), (2, 0.5, 0.3), (0.1, 3, 2)])
def test_howell_c11_formula(a, b, c):
    assert view_factor_parallel((0, a), (0, b), (0, a), (0, b), c) == pytest.approx(
        howell_c11(a, b, c), rel=1e-10)


@pytest.mark.parametrize(("h", "w"), [(1, 1), (0.2, 3), (4, 0.5)])
def test_howell_c14_formula(h, w):
    # emitter w x 1 in z = 0 (y in [0, w]), receiver h x 1 in y = 0 (z in [0, h])
    f = view_factor_perpendicular((0, 1), (0, w), (0, 1), (0, h))
    assert f == pytest.approx(howell_c14(h, w), rel=1e-10)


GENERAL = [
    # parallel, offset and different sizes
    ([0, 0, 0], [1, 2, 0], [0, 0, 1], [0.5, -1, 0.7], [2, 0.5, 0.7], [0, 0, -1]),
    ([0, 0, 0], [0.3, 0.2, 0], [0, 0, 1], [1.0, 0.8, 0.5], [1.4, 1.1, 0.5], [0, 0, -1]),
    # perpendicular, not sharing edges, offset along the common axis
    ([0, 0.3, 0], [1, 2, 0], [0, 0, 1], [0.2, 0, 0.1], [1.5, 0, 0.9], [0, 1, 0]),
    ([0, 0, 0], [1, 1, 0], [0, 0, 1], [-2, 0, 0.5], [-1, 0, 1.5], [0, 1, 0]),
    ([0, 0, 0], [0, 1, 1], [-1, 0, 0], [-1.5, 1.2, 0], [-0.5, 1.2, 1], [0, -1, 0]),
]


@pytest.mark.parametrize("case", GENERAL)
def test_general_offsets_against_brute_force(case):
    f = rectangle_view_factors(*[np.array([c], float) for c in case])[0]
    assert f == pytest.approx(brute(*case, m=50), rel=2e-3)


@pytest.mark.parametrize("case", GENERAL)
def test_reciprocity(case):
    lo1, hi1, n1, lo2, hi2, n2 = [np.array([c], float) for c in case]
    a1 = np.prod([d for d in (hi1 - lo1)[0] if d])
    a2 = np.prod([d for d in (hi2 - lo2)[0] if d])
    f12 = rectangle_view_factors(lo1, hi1, n1, lo2, hi2, n2)[0]
    f21 = rectangle_view_factors(lo2, hi2, n2, lo1, hi1, n1)[0]
    assert a1 * f12 == pytest.approx(a2 * f21, rel=1e-12)


def test_behind_is_zero_and_straddling_rejected():
    z = rectangle_view_factors([[0, 0, 0]], [[1, 1, 0]], [[0, 0, 1]],
                               [[0, 0, -1]], [[1, 1, -1]], [[0, 0, -1]])
    assert z[0] == 0.0
    with pytest.raises(ValueError, match="straddles a plane"):
        rectangle_view_factors([[0, 0, 0]], [[1, 1, 0]], [[0, 0, 1]],
                               [[0, 0, -1]], [[1, 0, 1]], [[0, 1, 0]])


@pytest.mark.parametrize(
    ("case", "rel"),
    [
        # corner pair round a box edge (both within the box's z extent)
        (([1.2, -1.0, -1.0], [1.2, 0.9, 1.0], [-1, 0, 0], [-0.6, 1.3, -1.0], [1.0, 1.3, 1.0],
          [0, -1, 0]), 0.03),
        # perpendicular walls, one reaching beyond the box along z
        (([1.2, 0.5, 0.6], [1.2, 1.0, 1.3], [-1, 0, 0], [0.3, 1.3, -0.5], [1.2, 1.3, 1.3],
          [0, -1, 0]), 0.04),
        # opposite walls seeing each other past the box
        (([1.2, 0.8, -0.5], [1.2, 1.3, 0.5], [-1, 0, 0], [-1.2, 0.6, -0.5], [-1.2, 1.3, 0.5],
          [1, 0, 0]), 0.25),
    ],
)
def test_obstructed_against_brute_force(case, rel):
    """Whole-wall-sized pairs (patch size ≫ gap, the hardest case: a single partial pair);
    the radiosity mesh uses patches of the order of the gap, where errors are much smaller
    (see the closure test)."""
    box = (-np.ones(3), np.ones(3))
    f = obstructed_view_factors(*[np.array([c], float) for c in case], *box, n_leaf=8)[0]
    ref = brute(*case, m=28, blocker=box)
    assert f == pytest.approx(ref, rel=rel)


def test_closure_of_cavity_facets():
    """Σ_j F_kj = 1 for every sub-patch of the closed gap with the exact face-pair assembly
    (no correction applied), TM rows exactly; reciprocity A_k F_kj = A_j F_jk.  The first
    version's pairwise assembly needs its closure correction to get there.  Checked with the
    quadrature of force_block version 2 (graded mesh, edge crossings) on the coarse base mesh;
    the default quadrature (no edge crossings) closes these rows to 2e-4 (the gains move by
    1e-6 of their largest entry, 1/200 of this mesh's discretisation error), the first
    default level M = 2 to 4.9e-5 (with the edge crossings 0.7e-5)."""
    g = Geometry()
    mesh = build_mesh(g, 12e-3, "graded")
    ops = exchange_operators(mesh, "full", edge_crossings=True)
    rowsum = ops.F.sum(axis=1)
    assert np.max(np.abs(rowsum - 1)) < 1e-5
    assert ops.raw_closure_error == pytest.approx(np.max(np.abs(rowsum - 1)), rel=1e-9)
    np.testing.assert_allclose(rowsum[mesh.is_tm], 1.0, atol=1e-12)  # TM rows exact
    af = ops.F * mesh.area[:, None]
    # reciprocity: exact for unobstructed pairs, to the quadrature of the shadows otherwise
    # (measured 1.1e-6 of the largest entry, 3e-5 of a row sum; the symmetric solver
    # symmetrises these blocks)
    np.testing.assert_allclose(af, af.T, rtol=0, atol=3e-6 * af.max())
    assert np.max(np.abs(af - af.T).sum(axis=1) / af.sum(axis=1)) < 1e-4
    # the symmetric operators report the same closure (rows of the orbit representatives)
    assert exchange_operators(mesh, edge_crossings=True).raw_closure_error < 5e-5
    # the default quadrature and mesh
    for m in (build_mesh(g, 12e-3), build_mesh(g, 12e-3, refine=2)):
        rows = np.abs(exchange_operators(m, "full").F.sum(axis=1) - 1)
        assert rows.max() < (2.5e-4 if m.refine == 1 else 6e-5)
    old = exchange_operators(build_mesh(g, 12e-3, "uniform"), "full", assembly="pairwise",
                             enforce_closure=True)
    np.testing.assert_allclose(old.F.sum(axis=1), 1.0, atol=1e-10)


def test_vector_view_factor_against_brute_force():
    lo1, hi1, n1 = [[0, 0, 0.]], [[1, 1, 0.]], [[0, 0, 1.]]
    lo2, hi2, n2 = [[0.5, -0.3, 0.8]], [[1.7, 0.6, 0.8]], [[0, 0, -1.]]
    u, m = vector_moment_view_factors(lo1, hi1, n1, lo2, hi2, n2, origin=[0.1, 0.2, 0.3], ng=6)
    # independent midpoint quadrature
    k = 40
    t = (np.arange(k) + 0.5) / k
    p = np.stack(np.meshgrid(t, t, [0.0], indexing="ij"), -1).reshape(-1, 3)
    q = np.stack(np.meshgrid(0.5 + 1.2 * t, -0.3 + 0.9 * t, [0.8], indexing="ij"),
                 -1).reshape(-1, 3)
    d = q[None] - p[:, None]
    r = np.linalg.norm(d, axis=-1)
    kern = d[..., 2] * d[..., 2] / (np.pi * r**4)
    e = d / r[..., None]
    w = 1.2 * 0.9 / (k**4)
    u_ref = (kern[..., None] * e).sum((0, 1)) * w
    m_ref = (kern[..., None] * np.cross(q[None] - [0.1, 0.2, 0.3], e)).sum((0, 1)) * w
    np.testing.assert_allclose(u[0], u_ref, rtol=2e-3, atol=2e-5)
    np.testing.assert_allclose(m[0], m_ref, rtol=2e-3, atol=2e-5)


def test_vector_closure_of_enclosed_patch():
    """A TM patch enclosed by the EH: Σ_k A_k U_kj = -(2/3) A_j n_j (Lambertian mean cosine)."""
    mesh = build_mesh(Geometry(), 4e-3)
    j = int(np.flatnonzero(mesh.is_tm & (mesh.normal[:, 0] > 0.5))[5])
    k = np.flatnonzero(~mesh.is_tm)
    jj = np.full(k.size, j)
    f = rectangle_view_factors(mesh.lo[k], mesh.hi[k], mesh.normal[k], mesh.lo[jj],
                               mesh.hi[jj], mesh.normal[jj], check=False)
    live = f > 0
    k, jj, f = k[live], jj[live], f[live]
    u, _ = vector_moment_view_factors(mesh.lo[k], mesh.hi[k], mesh.normal[k], mesh.lo[jj],
                                      mesh.hi[jj], mesh.normal[jj], f=f, ng=3)
    total = (mesh.area[k, None] * u).sum(0) / mesh.area[j]
    np.testing.assert_allclose(total, -(2 / 3) * mesh.normal[j], atol=2e-3)
    assert (mesh.area[k] * f).sum() / mesh.area[j] == pytest.approx(1.0, abs=1e-11)


def test_compiled_pair_kernels_equal_numpy(monkeypatch):
    """The numba kernels (ltpda_py/lpf/_vf_kernel.py: pair classification, kink functions,
    shadowed point view factors) compute what the numpy code they stand for computes: the
    obstructed face-pair blocks agree to rounding (1e-11; the Lambert sums add the same
    terms in a different grouping), the kink functions bit for bit on random points,
    including points on the symmetry axes (ties in the silhouette corners)."""
    from ltpda_py.lpf import _vf_kernel
    from ltpda_py.lpf import viewfactors as vf
    from ltpda_py.lpf.viewfactors import shadows

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    mesh = build_mesh(Geometry(), 12e-3, refine=2)
    a = mesh.geometry.half
    pairs = [(0, 2), (0, 1), (0, 4), (2, 3)]  # +X->+Y, +X->-X, +X->+Z, +Y->-Y
    for k1, k2 in pairs:
        g1, g2 = mesh.grids[k1], mesh.grids[k2]
        base = vf.grid_view_factors(g1, g2)
        monkeypatch.setattr(shadows, "_USE_KERNEL", False)
        ref = vf.obstructed_grid_view_factors(g1, g2, a, base, n_prism=3, n_general=1)
        monkeypatch.setattr(shadows, "_USE_KERNEL", True)
        new = vf.obstructed_grid_view_factors(g1, g2, a, base, n_prism=3, n_general=1)
        np.testing.assert_allclose(new, ref, rtol=1e-11, atol=1e-13 * base.max())
        assert np.any(new < base)  # the shadow did something
    rng = np.random.default_rng(0)
    m = 20000
    p = np.column_stack([np.full(m, 0.027), rng.uniform(-0.026, 0.026, m), rng.uniform(-0.027, 0.027, m)])
    ref_pts = p + rng.normal(0, 1e-4, (m, 3))
    ref_pts[:, 0] = 0.027
    ref_pts[:500, 2] = 0.0
    ref_pts[500:1000, 1] = 0.0
    lo2 = np.column_stack([rng.uniform(-0.027, 0.02, m), np.full(m, 0.0259), rng.uniform(-0.027, 0.02, m)])
    hi2 = lo2 + np.column_stack([rng.uniform(0, 5e-3, m), np.zeros(m), rng.uniform(0, 5e-3, m)])
    monkeypatch.setattr(shadows, "_USE_KERNEL", False)
    want = shadows._shadow_events(p, ref_pts, lo2, hi2, 1, 0.0259, a)
    monkeypatch.setattr(shadows, "_USE_KERNEL", True)
    got = shadows._shadow_events(p, ref_pts, lo2, hi2, 1, 0.0259, a)
    for w, g in zip(want, got, strict=True):
        np.testing.assert_array_equal(g, w)
        assert np.isfinite(g).mean() > 0.1


@pytest.mark.parametrize("refine", [2, 3, pytest.param(4, marks=pytest.mark.slow)])
def test_numpy_categories_equal_the_classification_kernel(refine, monkeypatch):
    """The numpy tests of ``grid_obstruction._numpy_categories`` (the fallback of the
    classification kernel while ``ltpda run`` defers its compilation, exec/deferred.py) give
    every EH–EH pair that the exchange operators of the default mesh levels (M = 2, 3, 4 of
    12 mm) classify the category that ``_vf_kernel.classify_pairs`` gives it: visible,
    blocked and partial pairs alike, so both paths integrate the same pairs (the same bits:
    tests/exec/test_deferred_compile.py compares whole operators)."""
    import threading

    from ltpda_py.lpf import _vf_kernel
    from ltpda_py.lpf import exchange as ex
    from ltpda_py.lpf.viewfactors import grid_obstruction as go

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    mesh = build_mesh(Geometry(), 12e-3, refine=refine)
    a = mesh.geometry.half
    kernel, whole = go.classify_pairs, go._obstructed_grid_view_factors
    seen = {"pairs": 0, "counts": np.zeros(3, dtype=int)}
    lock, current = threading.Lock(), threading.local()  # the operators assemble on threads

    def face_pair(g1, g2, *args, **kwargs):
        current.grids = (g1, g2)
        return whole(g1, g2, *args, **kwargs)

    def both(rest, n2, lo1, hi1, lo2, hi2, *args):
        cat = kernel(rest, n2, lo1, hi1, lo2, hi2, *args)
        g1, g2 = current.grids
        ref = go._numpy_categories(rest, n2, lo1, hi1, g1, lo2, hi2, g2, a)
        np.testing.assert_array_equal(cat, ref, err_msg=f"faces {g1.axis}/{g2.axis}, M = {refine}")
        with lock:
            seen["pairs"] += rest.size
            seen["counts"] += np.bincount(cat, minlength=3)
        return cat

    monkeypatch.setattr(go, "classify_pairs", both)
    monkeypatch.setattr(go, "_obstructed_grid_view_factors", face_pair)
    ex._symmetric_operators(mesh, 3, 2, 8)
    assert seen["pairs"] > 100_000 and np.all(seen["counts"] > 1000), seen  # every category occurs


def _angle_corners(qu, qv, a):
    """The silhouette corners the way the kernels chose them before session 8: the four
    angles by libm's ``atan2`` (``math.atan2``, what numba calls; numpy's ``arctan2`` may round
    differently) and the first index of the smallest / largest."""
    from ltpda_py.lpf._vf_kernel import _CU, _CV

    ang = [math.atan2(-qu * (a * cv - qv) + qv * (a * cu - qu), -qu * (a * cu - qu) - qv * (a * cv - qv))
           for cu, cv in zip(_CU, _CV, strict=True)]
    return ang.index(min(ang)), ang.index(max(ang))


def _check_corners(points, a):
    from ltpda_py.lpf import _vf_kernel

    ang = np.empty(4)
    for qu, qv in points:
        if abs(qu) < a and abs(qv) < a:
            continue  # inside the section: never asked
        got = _vf_kernel._silhouette_corners(float(qu), float(qv), a, _vf_kernel._CU, _vf_kernel._CV, ang)
        assert tuple(int(c) for c in got) == _angle_corners(qu, qv, a), (qu, qv)


def test_silhouette_corners_by_region_equal_the_angles():
    """``_silhouette_corners`` picks the extreme corners of the cube section from the region of
    the point (no atan2) away from the side lines and by the angles within 1e-9 a of them: the
    same corners as the atan2 angles everywhere, including on the side lines (ties), just
    inside and outside the 1e-9 a band, far away and on the diagonals."""
    from ltpda_py.lpf import _vf_kernel

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    a = 0.023
    rng = np.random.default_rng(11)
    pts = rng.uniform(-4 * a, 4 * a, (20000, 2))
    edge = []
    for s in (a, -a):
        for d in (0.0, 1e-12 * a, -1e-12 * a, 0.9e-9 * a, 1.1e-9 * a, -1.1e-9 * a, 1e-6 * a):
            for other in rng.uniform(-3 * a, 3 * a, 20):
                edge += [(s + d, other), (other, s + d)]
        edge += [(s, s), (s, -s), (2 * s, 2 * s), (s + 1e-12 * a, s)]
    _check_corners(np.concatenate([pts, np.array(edge)]), a)


@settings(max_examples=300, deadline=None)
@given(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.sampled_from([0.0, 1e-15, 1e-10, 1e-9, 2e-9]))
def test_silhouette_corners_hypothesis(qu, qv, snap):
    """Random points, some snapped onto (or next to) a side line ``|q| = a``."""
    from ltpda_py.lpf import _vf_kernel

    if not _vf_kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    a = 0.023
    if snap:
        qu = math.copysign(a * (1 + snap), qu)
    _check_corners([(qu, qv)], a)
