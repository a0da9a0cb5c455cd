"""The compiled fourth differences of the face-grid view factors (``lpf/viewfactors/_grid_kernel.py``).

Oracles: the numpy code the kernel replaces (``grids._USE_GRID_KERNEL = False``: ``np.diff``
four times, the transposed add, the division and ``np.clip``), compared bit for bit (the
``int64`` view too, so that ``-0.0`` against ``0.0`` and the sign of a NaN count); and,
independent of both, the pairwise closed form :func:`rectangle_view_factors` and reciprocity
``A1 F12 = A2 F21``.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltpda_py.core import kernel_gate
from ltpda_py.lpf.exchange import face_pairs as fp
from ltpda_py.lpf.exchange.mesh import build_mesh
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.lpf.viewfactors import FaceGrid, _grid_kernel, grids, rectangle_view_factors

pytestmark = pytest.mark.skipif(not _grid_kernel.HAVE_NUMBA, reason="numba not installed")


def _both(monkeypatch, g1: FaceGrid, g2: FaceGrid) -> tuple[np.ndarray, np.ndarray]:
    """(kernel, numpy) results of ``grid_view_factors(g1, g2)``."""
    monkeypatch.setattr(grids, "_USE_GRID_KERNEL", True)
    k = grids.grid_view_factors(g1, g2)
    monkeypatch.setattr(grids, "_USE_GRID_KERNEL", False)
    r = grids.grid_view_factors(g1, g2)
    monkeypatch.setattr(grids, "_USE_GRID_KERNEL", True)
    return k, r


def _assert_same_bits(k: np.ndarray, r: np.ndarray, what: str = "") -> None:
    assert k.shape == r.shape and k.dtype == r.dtype == np.float64, what
    assert np.array_equal(k, r, equal_nan=True), what
    # bit patterns: -0.0 vs 0.0 and NaN signs/payloads
    assert np.array_equal(k.view(np.int64), r.view(np.int64)), what


def _grid(axis, plane, nsign, bu, bv) -> FaceGrid:
    return FaceGrid(axis, float(plane), float(nsign), np.asarray(bu, dtype=float), np.asarray(bv, dtype=float))


def _mesh_pairs(level: int = 2, full: bool = False) -> list[tuple[FaceGrid, FaceGrid]]:
    """The clipped (emitter, receiver) grids ``_face_pair_blocks`` hands to ``grid_view_factors``:
    of the symmetric operators (quadrant emitters, one order of perpendicular EH pairs) or of
    the full operators (every face to every face)."""
    mesh = build_mesh(Geometry(), 0.012, "graded", 0, level)
    got: list[tuple[FaceGrid, FaceGrid]] = []
    mp = pytest.MonkeyPatch()
    try:
        mp.setattr(fp, "grid_view_factors", lambda e1, r2: (got.append((e1, r2)), np.zeros((1, 1)))[1])
        mp.setattr(fp, "obstructed_grid_view_factors", lambda e1, r2, a, blk, **kw: blk)
        mp.setattr(fp, "_ASSEMBLY_THREADS", 1)
        g = mesh.grids
        if full:
            emitters, skip = [(k, False) for k in range(12)], set()
        else:
            emitters = [(k, True) for k in range(6) if g[k].nsign < 0]
            skip = {(a, b) for a in range(6) for b in range(6) if g[a].axis > g[b].axis}
        for _ in fp._face_pair_blocks(mesh, emitters, 3, 2, skip):
            pass
    finally:
        mp.undo()
    return got


# ------------------------------------------------------------------------- same bits
def test_parallel_facing_faces(monkeypatch):
    for axis in range(3):
        g1 = _grid(axis, -0.02, 1.0, np.linspace(-0.01, 0.01, 7), np.linspace(-0.015, 0.01, 5))
        g2 = _grid(axis, 0.03, -1.0, np.linspace(-0.02, 0.012, 6), np.linspace(-0.01, 0.02, 8))
        k, r = _both(monkeypatch, g1, g2)
        _assert_same_bits(k, r, f"axis {axis}")
        assert np.all(k > 0)
        _assert_same_bits(*_both(monkeypatch, g2, g1), f"axis {axis} reversed")


def test_perpendicular_faces_every_axis_pair(monkeypatch):
    """Every ordered pair of normal axes: ``t`` is the first or the second in-plane axis of
    each grid (the four transposes of the kernel)."""
    seen = set()
    for a1 in range(3):
        for a2 in range(3):
            if a1 == a2:
                continue
            t = 3 - a1 - a2
            # g1 in the plane x[a1] = 0 facing +, g2 in x[a2] = 0 facing +: each in front of
            # the other when the coordinates along the other's normal are > 0
            b = {a1: None, a2: np.geomspace(1e-3, 0.02, 6), t: np.linspace(-0.01, 0.015, 5)}
            c = {a1: np.geomspace(2e-3, 0.018, 7), a2: None, t: np.linspace(-0.012, 0.01, 4)}
            u1, v1 = grids._IN_PLANE[a1]
            u2, v2 = grids._IN_PLANE[a2]
            g1 = _grid(a1, 0.0, 1.0, b[u1], b[v1])
            g2 = _grid(a2, 0.0, 1.0, c[u2], c[v2])
            seen.add((u1 == t, u2 == t))
            k, r = _both(monkeypatch, g1, g2)
            _assert_same_bits(k, r, f"axes {a1}, {a2}")
            assert np.all(k > 0)
    assert seen == {(True, True), (True, False), (False, True), (False, False)}


def test_non_uniform_breaks_and_degenerate_patches(monkeypatch):
    rng = np.random.default_rng(11)
    for _ in range(10):
        bu = np.sort(rng.uniform(-0.02, 0.02, rng.integers(2, 12)))
        bv = np.sort(rng.uniform(-0.02, 0.02, rng.integers(2, 12)))
        cu = np.sort(rng.uniform(-0.03, 0.01, rng.integers(2, 12)))
        cv = np.sort(rng.uniform(-0.01, 0.03, rng.integers(2, 12)))
        axis = int(rng.integers(3))
        g1, g2 = _grid(axis, -0.01, 1.0, bu, bv), _grid(axis, rng.uniform(0.0, 0.02), -1.0, cu, cv)
        _assert_same_bits(*_both(monkeypatch, g1, g2))
    # zero-width patches (0/0 = NaN, x/0 = ±inf through the clip) and decreasing breaks
    # (negative areas: -0.0 from the division, which np.clip turns into +0.0)
    with np.errstate(all="ignore"):
        g1 = _grid(2, 0.0, 1.0, [0.0, 0.01, 0.01, 0.02], [0.0, 0.005, 0.012])
        g2 = _grid(2, 0.01, -1.0, [0.0, 0.004, 0.02], [0.01, 0.0, -0.01, -0.01])
        k, r = _both(monkeypatch, g1, g2)
    _assert_same_bits(k, r)
    assert np.isnan(k).any() and not (np.signbit(k) & (k == 0)).any()
    with np.errstate(all="ignore"):
        k, r = _both(monkeypatch, g2, g1)
    _assert_same_bits(k, r)


def test_clip_semantics_of_the_kernel_are_those_of_numpy():
    """The kernel's first / later and last passes on special values, against the numpy
    expressions: ``0.0 + d`` (the zeros of numpy's accumulator turn -0.0 into +0.0), ``acc + d``,
    the division and ``np.clip`` (-0.0 and negatives become +0.0, NaN keeps its sign)."""
    vals = [-0.0, 0.0, -1.0, 2.0, np.nan, -np.nan, np.inf, -np.inf, 5e-324, -5e-324]
    # T[i, j, k, l] = tab[it[i, j], iw[k, l]] is v at (1, 1, 1, 1) and 0 elsewhere: D3 = v
    it = iw = np.array([[0, 0], [0, 1]])
    for v in vals:
        tab = np.array([[0.0, 0.0], [0.0, v]])
        for first in (True, False):
            for a0 in (-0.0, 0.0, 3.0, -np.nan):
                for q in (1.0, -1.0, 0.0):
                    a = np.full((1, 1), a0)
                    _grid_kernel.accumulate(tab, it, iw, -1.0, True, True, first, True, np.array([q]), a)
                    with np.errstate(all="ignore"):
                        d = grids._diff4(tab[it[:, :, None, None], iw[None, None, :, :]])
                        d *= -1.0
                        acc = np.zeros((1, 1, 1, 1)) if first else np.full((1, 1, 1, 1), a0)
                        acc += d
                        ref = np.clip(acc.reshape(1, 1) / np.array([[q]]), 0.0, None)
                    _assert_same_bits(a, ref, f"v={v} first={first} acc={a0} q={q}")
    assert not np.signbit(np.clip(np.array([-0.0]), 0.0, None)[0])  # what numpy does here


def test_kernel_equals_numpy_on_the_face_pairs_of_a_mesh(monkeypatch):
    """Every block of the radiosity mesh (graded, refine 2) of the symmetric and of the full
    operators: the kernel and numpy give the same bits."""
    pairs = _mesh_pairs(2) + _mesh_pairs(2, full=True)
    kinds = set()
    for n, (g1, g2) in enumerate(pairs):
        k, r = _both(monkeypatch, g1, g2)
        _assert_same_bits(k, r, f"pair {n}: axes {g1.axis} {g2.axis} shapes {g1.shape} {g2.shape}")
        kinds.add(g1.axis == g2.axis)
    assert kinds == {True, False} and len(pairs) > 50


@settings(max_examples=60, deadline=None)
@given(
    a1=st.integers(0, 2), a2=st.integers(0, 2), s1=st.sampled_from([-1.0, 1.0]), s2=st.sampled_from([-1.0, 1.0]),
    p1=st.floats(-0.05, 0.05), p2=st.floats(-0.05, 0.05),
    breaks=st.lists(st.lists(st.floats(-0.05, 0.05), min_size=2, max_size=9, unique=True), min_size=4, max_size=4),
)
def test_hypothesis_same_bits(a1, a2, s1, s2, p1, p2, breaks):
    """Random planes (coplanar included), orientations and (sorted) break points, faces in
    front of each other or not (the formula is evaluated all the same): the same bits."""
    bu, bv, cu, cv = (np.sort(np.asarray(b)) for b in breaks)
    g1, g2 = _grid(a1, p1, s1, bu, bv), _grid(a2, p2, s2, cu, cv)
    mp = pytest.MonkeyPatch()
    try:
        with np.errstate(all="ignore"):
            k, r = _both(mp, g1, g2)
    finally:
        mp.undo()
    _assert_same_bits(k, r)


# ----------------------------------------------------------------- independent oracles
def _normal(g: FaceGrid, n: int) -> np.ndarray:
    v = np.zeros((n, 3))
    v[:, g.axis] = g.nsign
    return v


def test_against_the_pairwise_closed_form_and_reciprocity():
    """Entries of the kernel's blocks against :func:`rectangle_view_factors` (pairwise, its own
    edge loop, no tables) and ``A1 F12 = A2 F21`` (the transposed call): parallel and
    perpendicular pairs of the mesh and the hand-made faces.  Both would fail if the kernel
    and the numpy code it is compared with shared an error."""
    pairs = _mesh_pairs(2) + [
        (_grid(0, -0.02, 1.0, np.linspace(-0.01, 0.01, 7), np.geomspace(1e-3, 0.01, 5)),
         _grid(0, 0.03, -1.0, np.linspace(-0.02, 0.012, 6), np.linspace(-0.01, 0.02, 8))),
        (_grid(0, 0.0, 1.0, np.geomspace(1e-3, 0.02, 6), np.linspace(-0.01, 0.015, 5)),
         _grid(1, 0.0, 1.0, np.geomspace(2e-3, 0.018, 7), np.linspace(-0.012, 0.01, 4))),
    ]
    assert {g1.axis == g2.axis for g1, g2 in pairs} == {True, False}
    for g1, g2 in pairs:
        F = grids.grid_view_factors(g1, g2)
        lo1, hi1 = g1.boxes()
        lo2, hi2 = g2.boxes()
        p, q = (x.ravel() for x in np.meshgrid(np.arange(F.shape[0]), np.arange(F.shape[1]), indexing="ij"))
        ref = rectangle_view_factors(lo1[p], hi1[p], _normal(g1, p.size), lo2[q], hi2[q], _normal(g2, p.size))
        A1 = np.prod(hi1 - lo1 + np.eye(3)[g1.axis], axis=1)
        A2 = np.prod(hi2 - lo2 + np.eye(3)[g2.axis], axis=1)
        # both sum corner functions of size ~span² and divide by the patch area: round-off
        # ~1e-16 span² / A1 (measured <= 1e-16); a wrong sign, index or transpose is O(F)
        span = max(np.ptp(np.concatenate([g1.bu, g1.bv, g2.bu, g2.bv])), abs(g1.plane - g2.plane))
        err = np.abs(F.ravel() - ref)
        assert np.all(err <= 1e-14 * span**2 / A1[p]), float(np.max(err * A1[p] / span**2))
        assert ref.max() > 1e-3 and np.all(F >= 0)
        # reciprocity over the whole block (the transposed call)
        F21 = grids.grid_view_factors(g2, g1)
        np.testing.assert_allclose(A1[:, None] * F, (A2[:, None] * F21).T, rtol=0, atol=1e-14 * span**2)


# ------------------------------------------------------------------- the kernel runs
def test_the_kernel_runs_and_the_gate_falls_back(monkeypatch):
    """With the flag on, ``_diff4`` (numpy only) is not called; the gate answering False, or the
    flag off, takes the numpy path.  The gate is asked with the name declared for deferred
    compilation, and the kernel releases the GIL (the face pairs run on threads)."""
    from ltpda_py.exec.deferred import FALLBACKS
    from ltpda_py.exec.precompile import GROUPS, resolve

    def boom(t):
        raise AssertionError("numpy _diff4 called")

    g1 = _grid(2, 0.0, 1.0, np.linspace(0, 0.01, 4), np.linspace(0, 0.01, 3))
    g2 = _grid(2, 0.01, -1.0, np.linspace(0, 0.01, 5), np.linspace(0, 0.01, 2))
    ref = grids.grid_view_factors(g1, g2)
    monkeypatch.setattr(grids, "_diff4", boom)
    monkeypatch.setattr(grids, "_USE_GRID_KERNEL", True)
    asked = []
    with kernel_gate.gated(lambda name: asked.append(name) or True):
        _assert_same_bits(grids.grid_view_factors(g1, g2), ref)
    assert asked == [grids._GRID_KERNEL]
    assert grids._GRID_KERNEL in FALLBACKS and grids._GRID_KERNEL in {k.name for k in resolve(GROUPS)}
    module, func = grids._GRID_KERNEL.split(":")
    assert module == _grid_kernel.__name__ and getattr(_grid_kernel, func) is _grid_kernel._accumulate
    assert _grid_kernel._accumulate.targetoptions["nogil"] is True
    with kernel_gate.gated(lambda name: False), pytest.raises(AssertionError, match="numpy _diff4"):
        grids.grid_view_factors(g1, g2)
    monkeypatch.setattr(grids, "_USE_GRID_KERNEL", False)
    with pytest.raises(AssertionError, match="numpy _diff4"):
        grids.grid_view_factors(g1, g2)


def test_threads_give_the_same_bits():
    """Several threads in the kernel at once (the face-pair assembly) get the serial results."""
    pairs = _mesh_pairs(2)
    ref = [grids.grid_view_factors(g1, g2) for g1, g2 in pairs]
    out: list = [None] * len(pairs)

    def work(i0):
        for i in range(i0, len(pairs), 4):
            out[i] = grids.grid_view_factors(*pairs[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(out, ref, strict=True):
        _assert_same_bits(a, b)


def test_accumulate_refuses_bad_arguments():
    """The compiled loop does not check indices: the wrapper checks shapes and index ranges."""
    tab, it = np.zeros((1, 1)), np.zeros((2, 2), dtype=np.int64)
    ok = dict(sign=1.0, t_first1=True, t_first2=True, first=True, last=True)
    _grid_kernel.accumulate(tab, it, it, denom=np.ones(1), acc=np.empty((1, 1)), **ok)
    for acc in (np.empty((1, 1, 1)), np.empty((2, 2)).T, np.empty((1, 2)), np.empty((1, 1), dtype=np.float32)):
        with pytest.raises(ValueError, match="acc must be"):
            _grid_kernel.accumulate(tab, it, it, denom=np.ones(1), acc=acc, **ok)
    with pytest.raises(ValueError, match="denom must have shape"):
        _grid_kernel.accumulate(tab, it, it, denom=np.ones(2), acc=np.empty((1, 1)), **ok)
    with pytest.raises(ValueError, match="iw indexes outside tab"):
        _grid_kernel.accumulate(tab, it, it + 1, denom=np.ones(1), acc=np.empty((1, 1)), **ok)
    with pytest.raises(ValueError, match="it indexes outside tab"):
        _grid_kernel.accumulate(tab, it - 1, it, denom=np.ones(1), acc=np.empty((1, 1)), **ok)
