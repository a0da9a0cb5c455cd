"""View factors between two EH face grids around the opaque cube (the production method).

:func:`obstructed_grid_view_factors` takes the exact unobstructed block of
:func:`~.grids.grid_view_factors` and subtracts the shadow of the cube: prism pairs are
classified exactly in their 2-D cross-section and integrated by
:func:`~.shadow_quadrature._prism_shadow`; the other pairs are classified as certainly
visible (both in the closed outer half-space of one cube face, or the bounding box of the
shadow misses the receiver: :func:`_shadow_box_misses`), certainly blocked
(:func:`_swept_box_inside`, exact) or partial (integrated by
:mod:`.shadow_quadrature`).  With numba the classification runs fused in
:func:`ltpda_py.lpf._vf_kernel.classify_pairs` and the split quadrature of the partial pairs
in :func:`ltpda_py.lpf._split_kernel.split_shadow` (the same arithmetic as
``_general_shadow_split``, one pass without the GIL).
"""

from __future__ import annotations

import numpy as np

from ...core.kernel_gate import use_compiled
from .._split_kernel import split_shadow
from .._vf_kernel import HAVE_NUMBA, classify_pairs
from ..geometry import IN_PLANE_AXES as _IN_PLANE
from . import shadows
from .grids import FaceGrid, grid_view_factors
from .quadrature import _gauss01
from .shadow_quadrature import _general_shadow, _general_shadow_split, _prism_shadow
from .shadows import _slab_scales

__all__ = ["obstructed_grid_view_factors"]

#: With the compiled kernels on (``shadows._USE_KERNEL``), integrate the partially visible
#: pairs in one compiled pass (:func:`ltpda_py.lpf._split_kernel.split_shadow`, the same
#: arithmetic as ``_general_shadow_split``); False keeps the array code (tests compare both).
_USE_SPLIT_KERNEL: bool = True


def obstructed_grid_view_factors(*args, **kwargs) -> np.ndarray:
    """View factors between two EH face grids around the opaque cube (see
    :func:`_obstructed_grid_view_factors` for the parameters)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return _obstructed_grid_view_factors(*args, **kwargs)


def _obstructed_grid_view_factors(
    g1: FaceGrid,
    g2: FaceGrid,
    half: float,
    F: np.ndarray | None = None,
    *,
    n_prism: int = 6,
    n_general: int = 3,
    split: bool = True,
    node_size: float = 4e-4,
    n_min: int = 2,
    n_max: int = 8,
    edge_crossings: bool = True,
    overwrite_F: bool = False,
    ranks: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """View factors between two EH face grids around the opaque cube ``|x| < half``.

    Parameters
    ----------
    g1, g2 : FaceGrid
        Emitter and receiver grids (cavity walls: every patch of one in front of the other).
    half : float
        Half side of the cube (TM), m.
    F : ndarray, optional
        Unobstructed view factors :func:`grid_view_factors` (computed if omitted).
    n_prism : int
        Gauss points per piece for prism pairs.
    n_general : int
        Gauss points per piece of the split quadrature of the other partially visible pairs.
    split : bool
        Split quadrature at the kinks of the integrand (default), else a plain Gauss rule:
    node_size, n_min, n_max : float, int, int
        the plain rule's ``ceil(size / node_size)`` points per axis on the smaller rectangle,
        clipped to ``[n_min, n_max]``.
    edge_crossings : bool
        Split quadrature: also split the outer axis where a kink line crosses an inner edge
        of the emitter (regula falsi; the quadrature of ``lpf.force_block`` versions 1 and 2).
        Without it the gains move by <= 4e-7 of their largest entry (docs/performance.md).
    overwrite_F : bool
        The result may be written into ``F`` (a C-ordered float64 array) instead of a copy.
    ranks : (ndarray of int, ndarray of int), optional
        ``(r1, r2)``, one rank per patch of ``g1`` and of ``g2``: the shadow of the pairs
        beyond the prism pairs is computed only where ``r1[i] <= r2[j]``; the others keep
        the unobstructed view factor of ``F`` (their value is not meaningful: the caller
        takes them from the reciprocal pairs).

    Returns
    -------
    ndarray, shape (n1, n2)

    Notes
    -----
    * *Prism* pairs — both rectangles within ``[-half, half]`` along an in-plane axis ``t``
      common to both walls — see each other only in the 2-D cross-section ⊥ ``t``; they are
      classified exactly there and the partially visible ones integrated by
      :func:`_prism_shadow` (closed form along ``t``).
    * The rest: certainly visible when both lie in the closed outer half-space of one cube
      face, certainly blocked when the box swept by ``(1-τ) P + τ Q`` lies inside the cube
      for some ``τ`` (:func:`_swept_box_inside`, exact); otherwise the shadowed part is integrated by
      :func:`_general_shadow` and subtracted from the unobstructed ``F``.
    """
    if F is None:
        F, overwrite_F = grid_view_factors(g1, g2), True
    if overwrite_F and F.dtype == np.float64 and F.flags.c_contiguous and F.flags.writeable:
        out = F  # the caller's block is not needed any more: no copy (fresh memory is slow here)
    else:
        out = np.array(F, dtype=float, copy=True)
    n1u, n1v = g1.shape
    n2u, n2v = g2.shape
    o4 = out.reshape(n1u, n1v, n2u, n2v)
    done = np.zeros(o4.shape, dtype=bool)
    u1, v1 = g1.uv
    u2, v2 = g2.uv
    for t in (ax for ax in (u1, v1) if ax in (u2, v2)):
        c1 = 0.5 * (g1.breaks(t)[:-1] + g1.breaks(t)[1:])
        c2 = 0.5 * (g2.breaks(t)[:-1] + g2.breaks(t)[1:])
        i1 = np.flatnonzero(np.abs(c1) < half)
        i2 = np.flatnonzero(np.abs(c2) < half)
        if i1.size == 0 or i2.size == 0:
            continue
        if i1[-1] - i1[0] + 1 != i1.size or i2[-1] - i2[0] + 1 != i2.size:
            raise ValueError("face grids need increasing break points")
        s1 = g1.with_breaks(t, g1.breaks(t)[i1[0] : i1[-1] + 2])
        s2 = g2.with_breaks(t, g2.breaks(t)[i2[0] : i2[-1] + 2])
        _vis, blk, part, shadow = _prism_shadow(s1, s2, t, half, n_prism)
        w1, w2 = 3 - g1.axis - t, 3 - g2.axis - t
        # the 4-D block (u1, v1, u2, v2) seen in the order (w1, t1, w2, t2): a transposed view
        # of o4 and done (i1, i2 are ranges: the patch centres are sorted), which the
        # assignments below change in place (the same values as index grids would give)
        a_w1, a_t1 = (0, 1) if u1 == w1 else (1, 0)
        a_w2, a_t2 = (2, 3) if u2 == w2 else (3, 2)
        cut = [slice(None)] * 4
        cut[a_t1] = slice(int(i1[0]), int(i1[-1]) + 1)
        cut[a_t2] = slice(int(i2[0]), int(i2[-1]) + 1)
        perm = (a_w1, a_t1, a_w2, a_t2)
        view = o4[tuple(cut)].transpose(perm)
        dview = done[tuple(cut)].transpose(perm)
        fresh = ~dview
        view[blk[:, None, :, None] & fresh] = 0.0
        pw1, pw2 = np.divmod(part, blk.shape[1])
        keep = fresh[pw1, :, pw2, :]  # (n_part, n_t1, n_t2); part holds distinct pairs
        vals = view[pw1, :, pw2, :]
        vals[keep] -= shadow[keep]
        view[pw1, :, pw2, :] = vals
        dview[...] = True
    rest = np.flatnonzero(~done.reshape(-1))
    if rest.size == 0:
        return np.clip(out, 0.0, None, out=out)
    lo1, hi1 = g1.boxes()
    lo2, hi2 = g2.boxes()
    flat = out.reshape(-1)
    rest = rest[flat[rest] > 0]
    if ranks is not None:  # only one pair of each reciprocal couple (the caller's choice)
        p1, p2 = np.divmod(rest, n2u * n2v)
        rest = rest[np.asarray(ranks[0])[p1] <= np.asarray(ranks[1])[p2]]
    compiled = shadows._USE_KERNEL and HAVE_NUMBA
    if compiled and _classify_ready():
        # the same three tests fused in one compiled pass (see ltpda_py/lpf/_vf_kernel.py)
        cat = classify_pairs(rest, n2u * n2v, lo1, hi1, lo2, hi2, half, g2.axis, g2.plane,
                             *g1.uv, *_IN_PLANE[g2.axis])
    else:  # the numpy tests: the same categories, pair by pair (tests/lpf/test_viewfactors.py)
        cat = _numpy_categories(rest, n2u * n2v, lo1, hi1, g1, lo2, hi2, g2, half)
    flat[rest[cat == 1]] = 0.0
    rest = rest[cat == 2]
    if rest.size == 0:
        return np.clip(out, 0.0, None, out=out)
    if compiled and split and _USE_SPLIT_KERNEL and _kernel_ready():
        flat[rest] -= _split_shadow_kernel(rest, n2u * n2v, lo1, hi1, g1, lo2, hi2, g2, half,
                                           n_general, edge_crossings)
        return np.clip(out, 0.0, None, out=out)
    p1, p2 = np.divmod(rest, n2u * n2v)
    flat[rest] -= _partial_shadow(lo1[p1], hi1[p1], g1, lo2[p2], hi2[p2], g2, half, split, n_general,
                                  node_size, n_min, n_max, edge_crossings)
    return np.clip(out, 0.0, None, out=out)


def _numpy_categories(rest: np.ndarray, n2: int, lo1: np.ndarray, hi1: np.ndarray, g1: FaceGrid,
                      lo2: np.ndarray, hi2: np.ndarray, g2: FaceGrid, half: float) -> np.ndarray:
    """Category of each flat pair index of ``rest`` by the numpy tests (0 certainly visible,
    1 certainly blocked, 2 partial): what :func:`ltpda_py.lpf._vf_kernel.classify_pairs`
    computes in one compiled pass, in the same floating-point operations.

    Parameters
    ----------
    rest : ndarray of int64
        Flat pair indices ``i * n2 + j`` (emitter patch ``i``, receiver patch ``j``).
    n2 : int
        Number of receiver patches.
    lo1, hi1, lo2, hi2 : ndarray, shape (n, 3)
        Patch boxes of the emitter grid ``g1`` and the receiver grid ``g2``, m.
    half : float
        Half side of the cube, m.

    Returns
    -------
    ndarray of int8
        The category of each pair.
    """
    p1, p2 = np.divmod(rest, n2)
    L1, H1, L2, H2 = lo1[p1], hi1[p1], lo2[p2], hi2[p2]
    cat = np.zeros(rest.size, dtype=np.int8)
    # certainly visible: both in the closed outer half-space of one cube face, or the
    # bounding box of the shadow misses the receiver from every emitter point
    sure = np.zeros(rest.size, dtype=bool)
    for c in range(3):
        sure |= (np.minimum(L1[:, c], L2[:, c]) >= half) | (np.maximum(H1[:, c], H2[:, c]) <= -half)
    cand = np.flatnonzero(~sure)
    cand = cand[~_shadow_box_misses(L1[cand], H1[cand], g1, L2[cand], H2[cand], g2, half)]
    # certainly blocked: the box swept by (1-τ) P + τ Q inside the cube for a fixed τ
    blocked = _swept_box_inside(L1[cand], H1[cand], L2[cand], H2[cand], half)
    cat[cand] = np.where(blocked, 1, 2)
    return cat


def _classify_ready() -> bool:
    """False while ``ltpda run`` defers the classification kernel (not compiled yet): the
    numpy tests, the same categories, run meanwhile (:func:`ltpda_py.core.kernel_gate.use_compiled`)."""
    return use_compiled("ltpda_py.lpf._vf_kernel:_classify")


def _kernel_ready() -> bool:
    """False while ``ltpda run`` defers the split kernel (not compiled yet): the array code,
    the same bits, runs meanwhile (:func:`ltpda_py.core.kernel_gate.use_compiled`)."""
    return use_compiled("ltpda_py.lpf._split_kernel:_split_shadow")


def _split_shadow_kernel(rest, n2, lo1, hi1, g1, lo2, hi2, g2, half, n, edge_crossings=True):
    """``_general_shadow_split`` of the flat pairs ``rest`` in one compiled pass."""
    A, B = g1.axis, g2.axis
    outer, inner = (B, 3 - A - B) if A != B else _IN_PLANE[A]
    u, v = _IN_PLANE[B]
    wmode = 0 if A == B else (1 if A == u else 2)
    x, w = _gauss01(n)
    return split_shadow(rest, n2, lo1, hi1, lo2, hi2, A, B, outer, inner, g1.plane, g2.plane,
                        half, u, v, wmode, x, w, edge_crossings)


def _partial_shadow(L1, H1, g1, L2, H2, g2, half, split, n_general, node_size, n_min, n_max,
                    edge_crossings=True):
    if split:
        return _general_shadow_split(L1, H1, g1, L2, H2, g2, half, n_general, edge_crossings)
    return _general_shadow(L1, H1, g1, L2, H2, g2, half, node_size, n_min, n_max)


def _swept_box_inside(L1, H1, L2, H2, a):
    """True where, for some ``τ ∈ (0, 1)``, the box ``(1 − τ) R₁ + τ R₂`` swept by the points
    ``(1 − τ) P + τ Q`` (``P ∈ R₁``, ``Q ∈ R₂``) lies strictly inside the cube ``|x| < a``:
    then every segment between the rectangles passes through the cube (fully blocked).

    Each of the six conditions ``(1 − τ) L₁ + τ L₂ > −a``, ``(1 − τ) H₁ + τ H₂ < a`` is linear in
    ``τ``, i.e. a half-line; the pair is blocked when their intersection with ``(0, 1)`` is
    not empty (exact, no sampling of ``τ``).
    """
    t_lo = np.zeros(len(L1))
    t_hi = np.ones(len(L1))
    for c in range(3):
        # f(τ) = f0 + τ (f1 − f0) must be > 0 (lower faces) and > 0 (upper faces, sign flipped)
        for f0, f1 in ((L1[:, c] + a, L2[:, c] + a), (a - H1[:, c], a - H2[:, c])):
            df = f1 - f0
            with np.errstate(divide="ignore", invalid="ignore"):
                root = -f0 / df
            rising = df > 0
            t_lo = np.where(rising, np.maximum(t_lo, root), t_lo)
            t_hi = np.where(df < 0, np.minimum(t_hi, root), t_hi)
            t_hi = np.where((df == 0) & (f0 <= 0), -1.0, t_hi)  # never satisfied
    return t_lo < t_hi


def _shadow_box_misses(lo1, hi1, g1, lo2, hi2, g2, a):
    """True where the bounding box of the shadow of the cube cast from any point of the
    emitter rectangle misses the receiver rectangle (then the pair is fully visible).

    The box edges are, on each piece of the emitter between the planes ``±a``, monotone in
    every emitter coordinate, so their extremes over the rectangle are at its corners.
    """
    b = g2.axis
    u, v = _IN_PLANE[b]
    mid = 0.5 * (lo1 + hi1)
    has, inf, _, _ = _slab_scales(mid[:, b], g2.plane, a)
    m = len(lo1)
    lo_u = np.full(m, np.inf)
    hi_u = np.full(m, -np.inf)
    lo_v = np.full(m, np.inf)
    hi_v = np.full(m, -np.inf)
    eu, ev = g1.uv
    for cu in (lo1[:, eu], hi1[:, eu]):
        for cv in (lo1[:, ev], hi1[:, ev]):
            p = lo1.copy()
            p[:, eu] = cu
            p[:, ev] = cv
            d = g2.plane - p[:, b]
            tp = (a - p[:, b]) / d
            tm = (-a - p[:, b]) / d
            smin = 1.0 / np.minimum(np.maximum(tp, tm), 1.0)
            smax = 1.0 / np.maximum(np.minimum(tp, tm), 0.0)
            for ax, acc_lo, acc_hi in ((u, lo_u, hi_u), (v, lo_v, hi_v)):
                pc, rc = p[:, ax], mid[:, ax]
                lo = np.where(rc > -a, np.where(inf, -np.inf, pc + smax * (-a - pc)),
                              pc + smin * (-a - pc))
                hi = np.where(rc < a, np.where(inf, np.inf, pc + smax * (a - pc)),
                              pc + smin * (a - pc))
                np.minimum(acc_lo, lo, out=acc_lo)
                np.maximum(acc_hi, hi, out=acc_hi)
    return (~has | (hi_u <= lo2[:, u]) | (lo_u >= hi2[:, u]) | (hi_v <= lo2[:, v])
            | (lo_v >= hi2[:, v]))
