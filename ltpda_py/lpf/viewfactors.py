"""View factors between axis-aligned rectangles, with obstruction by an axis-aligned box.

Definitions (PHYSICS.md)
------------------------
For flat patches ``k → j`` with unit normals ``n_k``, ``n_j`` (each pointing towards the other's
side) the view factor, vector view factor and moment view factor are

.. math::

    F_{kj} = \\frac{1}{A_k}\\iint \\frac{\\cos\\theta_k\\cos\\theta_j}{\\pi r^2}\\,V\\,dA_k\\,dA_j,
    \\qquad
    \\mathbf U_{kj} = \\frac{1}{A_k}\\iint \\frac{\\cos\\theta_k\\cos\\theta_j}{\\pi r^2}\\,
    \\hat{\\mathbf e}\\,V\\,dA_k\\,dA_j,
    \\qquad
    \\mathbf M_{kj} = \\frac{1}{A_k}\\iint \\frac{\\cos\\theta_k\\cos\\theta_j}{\\pi r^2}\\,
    (\\mathbf x_j - \\mathbf x_c)\\times\\hat{\\mathbf e}\\,V\\,dA_k\\,dA_j,

with ``ê`` the unit vector of travel from ``dA_k`` to ``dA_j`` and ``V ∈ {0, 1}`` the line-of-sight
visibility.

Modelling / numerical choices
-----------------------------
* **Analytic view factors** (:func:`rectangle_view_factors`): the contour-integral (Stokes)
  form :math:`A_k F_{kj} = \\frac{1}{2\\pi}\\oint\\oint \\ln r\\; d\\mathbf s_k\\cdot d\\mathbf s_j`
  (Sparrow; the "corner formula" superposition of Gross, Spindler & Hahne 1981 is the same
  result written per corner).  For axis-aligned rectangles only parallel edge pairs
  contribute; each contributes a closed-form double integral of ``ln r`` over two collinear
  intervals, so parallel *and* perpendicular rectangles with arbitrary offsets are covered by
  one vectorised routine (exact for any pair that is unobstructed and entirely in front of
  each other; touching edges are fine).  The purely polynomial part of the antiderivative
  cancels exactly over a closed contour and is dropped, which limits cancellation error.
* **Obstruction** (:func:`obstructed_view_factors`): a pair whose two rectangles both lie in
  the closed outer half-space of one face of the box is certainly unobstructed (analytic).
  Pairs on perpendicular walls that both lie within the box's extent along the third axis
  ("corner" pairs, the bulk of the obstructed ones) are classified *exactly*: a segment
  round the box edge is visible iff ``X Y <= g_1 g_2`` (distances of its end points from the
  edge, and the two wall–box gaps).  Others are blocked when the box swept by
  ``(1-t) P + t Q`` for one of 19 fixed ``t`` lies inside the open box.  Partially
  obstructed pairs get the analytic unobstructed view factor times the kernel-weighted
  visible fraction from a Gauss–Legendre product rule (``n_leaf`` points per in-plane axis).
  Segments that only graze the box surface are visible.
* **Vector and moment view factors** (:func:`vector_moment_view_factors`).  For *parallel*
  pairs the inner integral over the receiver is done in closed form (point-to-rectangle
  vector view factor, from the solid-angle corner function ``atan(x y / (d r))`` and its
  ``d``-derivative) and the outer integral over the emitter by a Gauss–Legendre rule
  (``max(ng, 4)`` points per axis); the moment follows from the same outer integral since
  ``(x_j − x_c) × ê = (x_k − x_c) × ê``.  This stays exact when the patches are much larger
  than their distance (the infinite-plate limit).  *Perpendicular* pairs use a
  Gauss–Legendre product rule (``ng`` points per in-plane axis on both patches, ``ng⁴``
  point pairs) in *ratio form*: ``U = F · Σ w K ê / Σ w K`` with the exact analytic ``F``.
  The mean direction is a much smoother function than the kernel, so the ratio form is
  accurate even for patches whose size is comparable with their distance; the
  consistency check ``Σ_k A_k U_kj = -(2/3) A_j n_j`` for a patch enclosed by a cavity is in
  the tests.  They are only needed for unobstructed pairs (EH → TM paths never are blocked:
  the TM is convex).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.special import xlogy

from ._vf_kernel import HAVE_NUMBA, classify_pairs, shadow_events
from ._vf_kernel import shadowed_point_view_factors as _shadowed_kernel

__all__ = [
    "FaceGrid",
    "gauss_rectangle",
    "grid_view_factors",
    "obstructed_grid_view_factors",
    "point_vector_view_factors",
    "rect_to_cube_vector_view_factors",
    "shadowed_point_view_factors",
    "obstructed_view_factors",
    "rectangle_view_factors",
    "segments_blocked",
    "vector_moment_view_factors",
    "view_factor_parallel",
    "view_factor_perpendicular",
]

_IN_PLANE = {0: (1, 2), 1: (0, 2), 2: (0, 1)}
#: Classify EH–EH pairs with the compiled kernel when numba is available (tests compare both).
_USE_KERNEL: bool = True


# ---------------------------------------------------------------------------- helpers
def _as_rects(lo: np.ndarray, hi: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, ...]:
    lo = np.atleast_2d(np.asarray(lo, dtype=float))
    hi = np.atleast_2d(np.asarray(hi, dtype=float))
    normal = np.atleast_2d(np.asarray(normal, dtype=float))
    if lo.shape != hi.shape or lo.shape != normal.shape or lo.shape[-1] != 3:
        raise ValueError(
            f"lo, hi and normal must all have shape (N, 3); got {lo.shape}, {hi.shape}, "
            f"{normal.shape}"
        )
    axis = np.argmax(np.abs(normal), axis=1)
    rows = np.arange(len(axis))
    if not np.allclose(np.abs(normal[rows, axis]), 1.0) or not np.allclose(
        lo[rows, axis], hi[rows, axis]
    ):
        raise ValueError("each rectangle must be flat and its normal a unit coordinate vector")
    return lo, hi, normal, axis


def _in_front(lo1, hi1, n1, ax1, lo2, hi2, ax2, tol):
    """True where rectangle 2 lies entirely in the closed front half-space of rectangle 1."""
    rows = np.arange(len(ax1))
    plane1 = lo1[rows, ax1]
    s1 = n1[rows, ax1]
    # extreme coordinate of rectangle 2 along axis ax1 on the back side
    lo2a = lo2[rows, ax1]
    hi2a = hi2[rows, ax1]
    back = np.where(s1 > 0, lo2a, -hi2a) - s1 * plane1
    front = np.where(s1 > 0, hi2a, -lo2a) - s1 * plane1
    return back >= -tol, front > tol


def _phi(s: np.ndarray, d2: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Double antiderivative of ½ ln(s² + D²) with respect to s, polynomial part dropped."""
    s2 = s * s
    return 0.25 * xlogy(s2 - d2, s2 + d2) + d * s * np.arctan2(s, d)


def rectangle_view_factors(
    lo1: np.ndarray,
    hi1: np.ndarray,
    n1: np.ndarray,
    lo2: np.ndarray,
    hi2: np.ndarray,
    n2: np.ndarray,
    *,
    check: bool = True,
) -> np.ndarray:
    """Analytic unobstructed view factors ``F_12`` between axis-aligned rectangles.

    Parameters
    ----------
    lo1, hi1 : array_like, shape (N, 3)
        Lower / upper corners of the emitting rectangles, m (flat: equal along the normal).
    n1 : array_like, shape (N, 3)
        Unit normals of the emitting rectangles (± a coordinate axis) pointing towards the
        side from which they radiate.
    lo2, hi2, n2 : array_like, shape (N, 3)
        Same for the receiving rectangles.
    check : bool
        If true, raise when a receiver straddles the plane of its emitter (or vice versa),
        for which the closed form does not apply.

    Returns
    -------
    ndarray, shape (N,)
        ``F_12`` (dimensionless).  Pairs that cannot see each other because one is behind
        the other (or coplanar) get 0.  Parallel rectangles facing each other and
        perpendicular rectangles (general offsets, shared edges allowed) are exact.
    """
    lo1, hi1, n1, ax1 = _as_rects(lo1, hi1, n1)
    lo2, hi2, n2, ax2 = _as_rects(lo2, hi2, n2)
    if len(ax1) != len(ax2):
        raise ValueError(f"need as many emitters as receivers, got {len(ax1)} and {len(ax2)}")
    scale = np.maximum(np.max(hi1 - lo1, axis=1), np.max(hi2 - lo2, axis=1))
    tol = 1e-9 * scale
    ok21, strict21 = _in_front(lo1, hi1, n1, ax1, lo2, hi2, ax2, tol)
    ok12, strict12 = _in_front(lo2, hi2, n2, ax2, lo1, hi1, ax1, tol)
    if check:
        # straddling: part in front and part behind
        rows = np.arange(len(ax1))
        for lo_r, hi_r, n_e, ax_e, lo_e in ((lo2, hi2, n1, ax1, lo1), (lo1, hi1, n2, ax2, lo2)):
            pl = lo_e[rows, ax_e]
            a = (lo_r[rows, ax_e] - pl) * n_e[rows, ax_e]
            b = (hi_r[rows, ax_e] - pl) * n_e[rows, ax_e]
            bad = (np.minimum(a, b) < -tol) & (np.maximum(a, b) > tol)
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise ValueError(
                    f"rectangle pair {i} straddles a plane (lo1={lo1[i]}, hi1={hi1[i]}, "
                    f"lo2={lo2[i]}, hi2={hi2[i]}); split it at the plane first"
                )
    visible = ok21 & ok12 & strict21 & strict12
    total = np.zeros(len(ax1))
    idx_all = np.flatnonzero(visible)
    for t in range(3):
        sel = idx_all[(ax1[idx_all] != t) & (ax2[idx_all] != t)]
        if sel.size == 0:
            continue
        a1, a2 = lo1[sel, t], hi1[sel, t]
        b1, b2 = lo2[sel, t], hi2[sel, t]
        others = [c for c in range(3) if c != t]
        acc = np.zeros(sel.size)
        for e1 in (0, 1):
            p1, s1 = _edge(lo1[sel], hi1[sel], n1[sel], ax1[sel], t, e1)
            for e2 in (0, 1):
                p2, s2 = _edge(lo2[sel], hi2[sel], n2[sel], ax2[sel], t, e2)
                d2 = sum((p1[:, c] - p2[:, c]) ** 2 for c in others)
                d = np.sqrt(d2)
                j = (
                    _phi(a2 - b1, d2, d)
                    - _phi(a1 - b1, d2, d)
                    - _phi(a2 - b2, d2, d)
                    + _phi(a1 - b2, d2, d)
                )
                acc += s1 * s2 * j
        total[sel] += acc
    area1 = np.prod(np.where(np.eye(3, dtype=bool)[ax1], 1.0, hi1 - lo1), axis=1)
    return np.clip(total / (2.0 * np.pi * area1), 0.0, None)


def _edge(lo, hi, nrm, ax, t, which):
    """Position (any point) and orientation sign of one of the two edges along axis ``t``.

    Edges are oriented counter-clockwise about the rectangle normal.
    """
    rows = np.arange(len(ax))
    w = 3 - ax - t  # the other in-plane axis
    pos = np.where(which == 0, lo[rows, w], hi[rows, w])
    p = lo.copy()
    p[rows, w] = pos
    # orientation: e_t x e_w along +normal-axis? sign of permutation (t, w, ax)
    perm_sign = np.where(((t - w) % 3 == 2), 1.0, -1.0)  # e_t x e_w = perm_sign * e_ax
    # CCW about e_t x e_w: along +t at low w, -t at high w
    base = 1.0 if which == 0 else -1.0
    o = perm_sign * nrm[rows, ax]
    return p, base * o


def view_factor_parallel(
    x1: tuple[float, float],
    y1: tuple[float, float],
    x2: tuple[float, float],
    y2: tuple[float, float],
    d: float,
) -> float:
    """View factor between parallel facing rectangles with arbitrary offsets.

    Rectangle 1 is ``x1 × y1`` in the plane z = 0 (normal +z), rectangle 2 is ``x2 × y2``
    in the plane z = ``d`` > 0 (normal −z); all lengths in one unit (e.g. m).
    """
    if not d > 0:
        raise ValueError(f"d must be > 0, got {d!r}")
    lo1 = [[x1[0], y1[0], 0.0]]
    hi1 = [[x1[1], y1[1], 0.0]]
    lo2 = [[x2[0], y2[0], d]]
    hi2 = [[x2[1], y2[1], d]]
    return float(rectangle_view_factors(lo1, hi1, [[0, 0, 1.0]], lo2, hi2, [[0, 0, -1.0]])[0])


def view_factor_perpendicular(
    x1: tuple[float, float],
    y1: tuple[float, float],
    x2: tuple[float, float],
    z2: tuple[float, float],
) -> float:
    """View factor between perpendicular rectangles with arbitrary offsets.

    Rectangle 1 is ``x1 × y1`` in the plane z = 0 (normal +z, ``y1 >= 0``), rectangle 2 is
    ``x2 × z2`` in the plane y = 0 (normal +y, ``z2 >= 0``); the planes meet on the x axis.
    """
    if min(y1) < 0 or min(z2) < 0:
        raise ValueError("y1 and z2 must be >= 0 (each rectangle in front of the other)")
    lo1 = [[x1[0], y1[0], 0.0]]
    hi1 = [[x1[1], y1[1], 0.0]]
    lo2 = [[x2[0], 0.0, z2[0]]]
    hi2 = [[x2[1], 0.0, z2[1]]]
    return float(rectangle_view_factors(lo1, hi1, [[0, 0, 1.0]], lo2, hi2, [[0, 1.0, 0]])[0])


# ---------------------------------------------------------------------------- quadrature
def gauss_rectangle(lo: np.ndarray, hi: np.ndarray, ng: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre product points on flat axis-aligned rectangles.

    Parameters
    ----------
    lo, hi : ndarray, shape (N, 3)
        Corners, m; the normal axis is the one where ``lo == hi``.
    ng : int
        Points per in-plane axis.

    Returns
    -------
    points : ndarray, shape (N, ng², 3)
    weights : ndarray, shape (ng²,)
        Normalised weights (sum 1), i.e. averages over the rectangle.
    """
    x, w = np.polynomial.legendre.leggauss(ng)
    t = 0.5 * (x + 1.0)
    w = 0.5 * w
    tt = np.stack(np.meshgrid(t, t, indexing="ij"), axis=-1).reshape(-1, 2)
    ww = np.outer(w, w).ravel()
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    ext = hi - lo
    ax = np.argmin(np.abs(ext), axis=1)
    pts = np.repeat(lo[:, None, :], tt.shape[0], axis=1)
    for a in range(3):
        m = np.flatnonzero(ax == a)
        if m.size == 0:
            continue
        for rank, r in enumerate(_IN_PLANE[a]):
            pts[m, :, r] = lo[m, r][:, None] + ext[m, r][:, None] * tt[:, rank][None, :]
    return pts, ww


def _kernel(p: np.ndarray, q: np.ndarray, np_: np.ndarray, nq: np.ndarray):
    """cosθ_p cosθ_q / (π r²) for point arrays broadcasting to (..., 3); returns K, d, r."""
    d = q - p
    r2 = np.einsum("...i,...i->...", d, d)
    cp = np.einsum("...i,...i->...", d, np_)
    cq = -np.einsum("...i,...i->...", d, nq)
    k = np.where((cp > 0) & (cq > 0), cp * cq, 0.0) / (np.pi * np.maximum(r2, 1e-300) ** 2)
    return k, d, np.sqrt(r2)


def segments_blocked(
    p: np.ndarray, q: np.ndarray, box_lo: np.ndarray, box_hi: np.ndarray, *, rtol: float = 1e-9
) -> np.ndarray:
    """Whether segments ``p → q`` pass through the open interior of an axis-aligned box.

    Parameters
    ----------
    p, q : ndarray, shape (..., 3)
        Segment end points, m.
    box_lo, box_hi : array_like, shape (3,)
        Box corners, m.
    rtol : float
        The box is shrunk by ``rtol × size`` so that grazing segments count as visible.

    Returns
    -------
    ndarray of bool, shape (...)
    """
    box_lo = np.asarray(box_lo, float)
    box_hi = np.asarray(box_hi, float)
    shrink = rtol * np.max(box_hi - box_lo)
    lo = box_lo + shrink
    hi = box_hi - shrink
    d = q - p
    t0 = np.zeros(d.shape[:-1])
    t1 = np.ones(d.shape[:-1])
    for c in range(3):
        dc = d[..., c]
        pc = p[..., c]
        par = np.abs(dc) < 1e-300
        inside = (pc > lo[c]) & (pc < hi[c])
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[c] - pc) / dc
            tb = (hi[c] - pc) / dc
        tmin = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
        tmax = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
        t0 = np.maximum(t0, tmin)
        t1 = np.minimum(t1, tmax)
    return t0 < t1


def _sure_visible(lo1, hi1, lo2, hi2, box_lo, box_hi):
    """Both rectangles in the closed outer half-space of one face of the box."""
    vis = np.zeros(len(lo1), dtype=bool)
    for c in range(3):
        vis |= (np.minimum(lo1[:, c], lo2[:, c]) >= box_hi[c]) | (
            np.maximum(hi1[:, c], hi2[:, c]) <= box_lo[c]
        )
    return vis


def obstructed_view_factors(
    lo1: np.ndarray,
    hi1: np.ndarray,
    n1: np.ndarray,
    lo2: np.ndarray,
    hi2: np.ndarray,
    n2: np.ndarray,
    box_lo: np.ndarray,
    box_hi: np.ndarray,
    *,
    n_leaf: int = 4,
    corner_depth: int = 3,
    chunk: int = 20000,
) -> np.ndarray:
    """View factors ``F_12`` between axis-aligned rectangles outside an opaque box.

    Each rectangle must lie outside the open box, and each pair must be entirely in front of
    each other (as on the walls of a box-shaped cavity around the box, split conformingly at
    the planes of the box faces).

    Parameters
    ----------
    lo1, hi1, n1, lo2, hi2, n2 : ndarray, shape (N, 3)
        As in :func:`rectangle_view_factors`.
    box_lo, box_hi : array_like, shape (3,)
        Corners of the opaque axis-aligned box (the TM), m.
    n_leaf : int
        Gauss points per in-plane axis for the visible fraction of partially obstructed pairs.
    corner_depth : int
        Bisection levels for partially visible corner pairs.

    Returns
    -------
    ndarray, shape (N,)
        Obstructed view factors (dimensionless).

    Notes
    -----
    Pairs are classified as

    * certainly visible: both rectangles in the closed outer half-space of one box face;
    * *corner* pairs: on perpendicular walls, both within the box's extent along the third
      axis.  With ``X``, ``Y`` the distances of the two points from the box edge they look
      round and ``g_1``, ``g_2`` the wall–box distances, a segment is visible exactly when
      ``X Y <= g_1 g_2``; fully visible / blocked pairs follow from the extreme corners;
    * others: blocked when, for one of 19 fixed segment parameters ``t``, the box swept by
      ``(1-t) P + t Q`` lies inside the open box; otherwise partial.

    Partial pairs get the analytic ``F`` times the kernel-weighted visible fraction from an
    ``n_leaf² × n_leaf²`` Gauss–Legendre product rule (visibility per point pair: the exact
    ``X Y`` criterion for corner pairs, a slab test of the segment otherwise).
    """
    lo1, hi1, n1, ax1 = _as_rects(lo1, hi1, n1)
    lo2, hi2, n2, ax2 = _as_rects(lo2, hi2, n2)
    box_lo = np.asarray(box_lo, float)
    box_hi = np.asarray(box_hi, float)
    out = np.zeros(len(lo1))
    for s in range(0, len(lo1), chunk):
        e = slice(s, s + chunk)
        out[e] = _obstructed_chunk(
            lo1[e], hi1[e], n1[e], ax1[e], lo2[e], hi2[e], n2[e], ax2[e], box_lo, box_hi,
            n_leaf, corner_depth,
        )
    return out


def _corner_coords(lo1, hi1, n1, ax1, lo2, hi2, n2, ax2, box_lo, box_hi):
    """Distances X (of rect 2 along ax1), Y (of rect 1 along ax2) from the box edge, gaps."""
    r = np.arange(len(ax1))
    s1 = np.sign(n1[r, ax1])  # EH normal points into the gap: wall at -s1 side
    s2 = np.sign(n2[r, ax2])
    # wall of rect 1 lies on side -s1 along ax1; box edge coordinate on that side
    e1 = np.where(s1 < 0, box_hi[ax1], box_lo[ax1])
    e2 = np.where(s2 < 0, box_hi[ax2], box_lo[ax2])
    side1 = -s1
    side2 = -s2
    g1 = side1 * (lo1[r, ax1] - e1)
    g2 = side2 * (lo2[r, ax2] - e2)
    # X = distance of rect-2 points from the edge along ax1, measured into the box
    xa = side1 * (e1 - lo2[r, ax1])
    xb = side1 * (e1 - hi2[r, ax1])
    ya = side2 * (e2 - lo1[r, ax2])
    yb = side2 * (e2 - hi1[r, ax2])
    return (np.minimum(xa, xb), np.maximum(xa, xb), np.minimum(ya, yb), np.maximum(ya, yb),
            g1, g2, e1, e2, side1, side2)


def _corner_partial(lo1, hi1, n1, ax1, lo2, hi2, n2, ax2, box_lo, box_hi, depth, n_leaf):
    """Partially visible corner pairs: bisect in (Y, X) and classify exactly, ``depth`` levels.

    Only the coordinate of rectangle 1 along the normal axis of rectangle 2 and that of
    rectangle 2 along the normal axis of rectangle 1 enter the visibility, so sub-pairs are
    made by bisecting those two extents (4 children); fully visible or blocked sub-pairs are
    exact (analytic ``F``), partial leaves use the Gauss visible fraction.
    """
    area0 = _area(lo1, hi1)
    acc = np.zeros(len(lo1))
    owner = np.arange(len(lo1))
    for level in range(depth + 1):
        f0 = rectangle_view_factors(lo1, hi1, n1, lo2, hi2, n2, check=False)
        a_sub = _area(lo1, hi1)
        xmin, xmax, ymin, ymax, g1, g2, *_ = _corner_coords(
            lo1, hi1, n1, ax1, lo2, hi2, n2, ax2, box_lo, box_hi
        )
        gg = g1 * g2
        blocked = np.maximum(xmin, 0) * np.maximum(ymin, 0) >= gg
        visible = (xmax <= 0) | (ymax <= 0) | (xmax * ymax <= gg)
        np.add.at(acc, owner[visible], a_sub[visible] * f0[visible])
        part = np.flatnonzero(~blocked & ~visible & (f0 > 0))
        if part.size == 0:
            break
        if level == depth:
            frac = _visible_fraction(
                lo1[part], hi1[part], n1[part], lo2[part], hi2[part], n2[part],
                box_lo, box_hi, n_leaf, corner=True,
            )
            np.add.at(acc, owner[part], a_sub[part] * f0[part] * frac)
            break
        r = np.arange(part.size)
        p_ax1, p_ax2 = ax1[part], ax2[part]
        l1, h1, l2, h2 = lo1[part], hi1[part], lo2[part], hi2[part]
        m1 = 0.5 * (l1[r, p_ax2] + h1[r, p_ax2])
        m2 = 0.5 * (l2[r, p_ax1] + h2[r, p_ax1])
        new = []
        for c1 in (0, 1):
            for c2 in (0, 1):
                a, b, c, d = l1.copy(), h1.copy(), l2.copy(), h2.copy()
                if c1:
                    a[r, p_ax2] = m1
                else:
                    b[r, p_ax2] = m1
                if c2:
                    c[r, p_ax1] = m2
                else:
                    d[r, p_ax1] = m2
                new.append((a, b, c, d))
        lo1 = np.concatenate([x[0] for x in new])
        hi1 = np.concatenate([x[1] for x in new])
        lo2 = np.concatenate([x[2] for x in new])
        hi2 = np.concatenate([x[3] for x in new])
        n1 = np.tile(n1[part], (4, 1))
        n2 = np.tile(n2[part], (4, 1))
        ax1 = np.tile(p_ax1, 4)
        ax2 = np.tile(p_ax2, 4)
        owner = np.tile(owner[part], 4)
    return acc / area0


def _obstructed_chunk(lo1, hi1, n1, ax1, lo2, hi2, n2, ax2, box_lo, box_hi, n_leaf,
                      corner_depth):
    f0 = rectangle_view_factors(lo1, hi1, n1, lo2, hi2, n2, check=False)
    res = f0.copy()
    live = f0 > 0
    cand = live & ~_sure_visible(lo1, hi1, lo2, hi2, box_lo, box_hi)
    if not np.any(cand):
        return res
    idx = np.flatnonzero(cand)
    a1, a2 = ax1[idx], ax2[idx]
    third = np.where(a1 != a2, 3 - a1 - a2, 0)
    r = np.arange(idx.size)
    inside_c = (
        (a1 != a2)
        & (lo1[idx, third] >= box_lo[third]) & (hi1[idx, third] <= box_hi[third])
        & (lo2[idx, third] >= box_lo[third]) & (hi2[idx, third] <= box_hi[third])
    )
    # ---- corner pairs: exact X·Y criterion
    ci = idx[inside_c]
    if ci.size:
        xmin, xmax, ymin, ymax, g1, g2, *_ = _corner_coords(
            lo1[ci], hi1[ci], n1[ci], ax1[ci], lo2[ci], hi2[ci], n2[ci], ax2[ci],
            box_lo, box_hi,
        )
        gg = g1 * g2
        blocked = np.maximum(xmin, 0) * np.maximum(ymin, 0) >= gg
        visible = (xmax <= 0) | (ymax <= 0) | (xmax * ymax <= gg)
        res[ci[blocked]] = 0.0
        part = ci[~blocked & ~visible]
        if part.size:
            res[part] = _corner_partial(
                lo1[part], hi1[part], n1[part], ax1[part], lo2[part], hi2[part], n2[part],
                ax2[part], box_lo, box_hi, corner_depth, n_leaf,
            )
    # ---- other pairs: swept-box blocked test, else partial
    oi = idx[~inside_c]
    if oi.size:
        blocked = np.zeros(oi.size, dtype=bool)
        for t in np.linspace(0.05, 0.95, 19):
            blo = (1 - t) * lo1[oi] + t * lo2[oi]
            bhi = (1 - t) * hi1[oi] + t * hi2[oi]
            blocked |= np.all((blo > box_lo) & (bhi < box_hi), axis=1)
        res[oi[blocked]] = 0.0
        part = oi[~blocked]
        if part.size:
            res[part] *= _visible_fraction(
                lo1[part], hi1[part], n1[part], lo2[part], hi2[part], n2[part],
                box_lo, box_hi, n_leaf, corner=False,
            )
    del r
    return res


def _area(lo, hi):
    ext = hi - lo
    ax = np.argmin(np.abs(ext), axis=1)
    ext = ext.copy()
    ext[np.arange(len(ax)), ax] = 1.0
    return np.prod(ext, axis=1)


def _visible_fraction(lo1, hi1, n1, lo2, hi2, n2, box_lo, box_hi, ng, *, corner, chunk=2000):
    """Kernel-weighted visible fraction of rectangle pairs by Gauss–Legendre quadrature."""
    out = np.empty(len(lo1))
    for s in range(0, len(lo1), chunk):
        e = slice(s, s + chunk)
        p, w = gauss_rectangle(lo1[e], hi1[e], ng)
        q, _ = gauss_rectangle(lo2[e], hi2[e], ng)
        pp = p[:, :, None, :]
        qq = q[:, None, :, :]
        k, _, _ = _kernel(pp, qq, n1[e][:, None, None, :], n2[e][:, None, None, :])
        k = k * (w[:, None] * w[None, :])
        if corner:
            ax1 = np.argmax(np.abs(n1[e]), axis=1)
            ax2 = np.argmax(np.abs(n2[e]), axis=1)
            *_, g1, g2, e1, e2, side1, side2 = _corner_coords(
                lo1[e], hi1[e], n1[e], ax1, lo2[e], hi2[e], n2[e], ax2, box_lo, box_hi
            )
            r = np.arange(len(ax1))
            xq = (side1 * e1)[:, None] - side1[:, None] * q[r, :, ax1]  # (m, ng²)
            yp = (side2 * e2)[:, None] - side2[:, None] * p[r, :, ax2]
            v = (np.maximum(yp, 0)[:, :, None] * np.maximum(xq, 0)[:, None, :]
                 <= (g1 * g2)[:, None, None])
        else:
            v = ~segments_blocked(pp, qq, box_lo, box_hi)
        num = (k * v).sum(axis=(1, 2))
        den = k.sum(axis=(1, 2))
        out[e] = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.5)
    return out


def _point_to_parallel_rect(p, lo2, hi2, ax):
    """Vector view factor from points p (m, nq, 3) to parallel rectangles (closed form).

    With local coordinates ``x, y`` of the rectangle corners relative to the foot of the point
    and ``d`` the plane distance, ``r² = x² + y² + d²``, the corner functions are
    ``(S − d ∂S/∂d)/3`` with ``S = atan(x y / (d r))`` for the normal component and
    ``−(d²/3) y / ((x² + d²) r)`` (resp. x ↔ y) for the in-plane components, all over π.
    """
    mm, nq, _ = p.shape
    out = np.zeros((mm, nq, 3))
    for a in range(3):
        sel = np.flatnonzero(ax == a)
        if sel.size == 0:
            continue
        ua, va = _IN_PLANE[a]
        pp = p[sel]
        dz = lo2[sel, a][:, None] - pp[:, :, a]
        d = np.abs(dz)
        d2 = d * d
        un = np.zeros_like(d)
        uu = np.zeros_like(d)
        uv = np.zeros_like(d)
        for xs, sx in ((lo2[sel, ua], -1.0), (hi2[sel, ua], 1.0)):
            x = xs[:, None] - pp[:, :, ua]
            for ys, sy in ((lo2[sel, va], -1.0), (hi2[sel, va], 1.0)):
                y = ys[:, None] - pp[:, :, va]
                r = np.sqrt(x * x + y * y + d2)
                sgn = sx * sy
                S = np.arctan2(x * y, d * r)
                dS = -x * y * (r * r + d2) / (r * (x * x + d2) * (y * y + d2))
                un += sgn * (S - d * dS) / 3.0
                uu += sgn * (-(d2 / 3.0) * y / ((x * x + d2) * r))
                uv += sgn * (-(d2 / 3.0) * x / ((y * y + d2) * r))
        res = np.zeros((sel.size, nq, 3))
        res[:, :, a] = np.sign(dz) * un / np.pi
        res[:, :, ua] = uu / np.pi
        res[:, :, va] = uv / np.pi
        out[sel] = res
    return out


def vector_moment_view_factors(
    lo1: np.ndarray,
    hi1: np.ndarray,
    n1: np.ndarray,
    lo2: np.ndarray,
    hi2: np.ndarray,
    n2: np.ndarray,
    origin: np.ndarray = (0.0, 0.0, 0.0),
    *,
    f: np.ndarray | None = None,
    ng: int = 3,
    chunk: int = 4000,
) -> tuple[np.ndarray, np.ndarray]:
    """Vector and moment view factors for unobstructed rectangle pairs.

    Parameters
    ----------
    lo1, hi1, n1, lo2, hi2, n2 : ndarray, shape (N, 3)
        Emitter and receiver rectangles as in :func:`rectangle_view_factors`.
    origin : array_like, shape (3,)
        Moment reference point ``x_c``, m (the TM centre).
    f : ndarray, shape (N,), optional
        Exact view factors (computed with :func:`rectangle_view_factors` if omitted).
    ng : int
        Gauss–Legendre points per in-plane axis on each rectangle.

    Returns
    -------
    U : ndarray, shape (N, 3)
        Vector view factors (dimensionless), ``|U| <= F``.
    M : ndarray, shape (N, 3)
        Moment view factors, m.
    """
    lo1, hi1, n1, _ = _as_rects(lo1, hi1, n1)
    lo2, hi2, n2, _ = _as_rects(lo2, hi2, n2)
    if f is None:
        f = rectangle_view_factors(lo1, hi1, n1, lo2, hi2, n2)
    origin = np.asarray(origin, float)
    u = np.zeros((len(lo1), 3))
    m = np.zeros((len(lo1), 3))
    ax1 = np.argmax(np.abs(n1), axis=1)
    ax2 = np.argmax(np.abs(n2), axis=1)
    par = (f > 0) & (ax1 == ax2)
    live = np.flatnonzero((f > 0) & ~par)
    pidx = np.flatnonzero(par)
    ngp = max(ng, 4)
    for s in range(0, pidx.size, chunk):
        e = pidx[s : s + chunk]
        p, w = gauss_rectangle(lo1[e], hi1[e], ngp)  # (m, ngp², 3)
        upt = _point_to_parallel_rect(p, lo2[e], hi2[e], ax2[e])
        u[e] = np.einsum("q,mqi->mi", w, upt)
        m[e] = np.einsum("q,mqi->mi", w, np.cross(p - origin, upt))
    for s in range(0, live.size, chunk):
        e = live[s : s + chunk]
        p, w = gauss_rectangle(lo1[e], hi1[e], ng)
        q, _ = gauss_rectangle(lo2[e], hi2[e], ng)
        pp = p[:, :, None, :]
        qq = q[:, None, :, :]
        k, d, r = _kernel(pp, qq, n1[e][:, None, None, :], n2[e][:, None, None, :])
        k = k * (w[:, None] * w[None, :])
        den = k.sum(axis=(1, 2))
        ehat = d / np.maximum(r, 1e-300)[..., None]
        kw = k[..., None] * ehat
        mom = np.cross(qq - origin, ehat) * k[..., None]
        good = den > 0
        scale = np.where(good, f[e] / np.where(good, den, 1.0), 0.0)
        u[e] = kw.sum(axis=(1, 2)) * scale[:, None]
        m[e] = mom.sum(axis=(1, 2)) * scale[:, None]
    return u, m


# ============================================================================ face grids
# Exchange between whole tensor-product grids of rectangles ("face grids"): every wall or
# face of the cavity is one grid, so a block of view factors between two faces is computed
# at once from tables of the corner function (exact), obstruction by the cube is applied to
# the EH–EH blocks, and the TM momentum of each EH patch comes from point-to-face vector
# view factors integrated by Gauss–Legendre over the patch.


class FaceGrid(NamedTuple):
    """A flat axis-aligned face split into a tensor-product grid of rectangles.

    Attributes
    ----------
    axis : int
        Normal axis (0, 1, 2).
    plane : float
        Coordinate of the face along ``axis``, m.
    nsign : float
        Sign (±1) of the unit normal along ``axis`` (pointing to the side it radiates to).
    bu, bv : ndarray
        Break points along the first and second in-plane axis (axis order), m; patches are
        ordered with the first in-plane index varying slowest.
    """

    axis: int
    plane: float
    nsign: float
    bu: np.ndarray
    bv: np.ndarray

    @property
    def uv(self) -> tuple[int, int]:
        """The two in-plane axes (axis order)."""
        return _IN_PLANE[self.axis]

    def breaks(self, axis: int) -> np.ndarray:
        """Break points along in-plane ``axis``."""
        u, v = self.uv
        if axis == u:
            return self.bu
        if axis == v:
            return self.bv
        raise ValueError(f"axis {axis} is not in the plane of a face normal to {self.axis}")

    def with_breaks(self, axis: int, b: np.ndarray) -> FaceGrid:
        """The same face with the break points along in-plane ``axis`` replaced."""
        return self._replace(bu=b) if axis == self.uv[0] else self._replace(bv=b)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.bu) - 1, len(self.bv) - 1

    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners (n_patches, 3) of the patches, m."""
        u, v = self.uv
        nu, nv = self.shape
        lo = np.empty((nu, nv, 3))
        hi = np.empty((nu, nv, 3))
        lo[..., self.axis] = hi[..., self.axis] = self.plane
        lo[..., u] = self.bu[:-1, None]
        hi[..., u] = self.bu[1:, None]
        lo[..., v] = self.bv[None, :-1]
        hi[..., v] = self.bv[None, 1:]
        return lo.reshape(-1, 3), hi.reshape(-1, 3)


def _unique_values(x: np.ndarray, quantum: float) -> tuple[np.ndarray, np.ndarray]:
    """Unique values of ``x`` up to ``quantum`` and the inverse index (shape of ``x``)."""
    key = np.round(x / quantum).astype(np.int64)
    _, first, inv = np.unique(key.ravel(), return_index=True, return_inverse=True)
    return x.ravel()[first], inv.reshape(x.shape)


def _diff4(t: np.ndarray) -> np.ndarray:
    for ax in range(4):
        t = np.diff(t, axis=ax)
    return t


def _edge_sign(t: int, w: int, axis: int, nsign: float) -> float:
    """Orientation of the low-``w`` edge along ``t`` of a rectangle (counter-clockwise
    about its normal): the factor ``perm_sign · n`` of :func:`_edge`."""
    return (1.0 if (t - w) % 3 == 2 else -1.0) * nsign


def grid_view_factors(g1: FaceGrid, g2: FaceGrid) -> np.ndarray:
    """Exact unobstructed view factors between all patches of two face grids.

    Every patch of ``g2`` must lie in front of every patch of ``g1`` and vice versa (split
    the grids at the planes of each other first).  The contour-integral form of
    :func:`rectangle_view_factors` is evaluated for all pairs at once: the double integral
    of ``ln r`` over two parallel edges is a signed sum of the corner function ``φ`` over
    the four end-point differences, so ``A₁ F₁₂`` of every pair is the mixed fourth
    difference of one table of ``φ`` over the break points; ``φ`` is evaluated only on the
    distinct (difference, distance) values, which on uniform grids is a small fraction.

    Returns
    -------
    ndarray, shape (n1, n2)
        ``F[p, q]`` from patch ``p`` of ``g1`` to patch ``q`` of ``g2`` (patches in grid
        order).
    """
    a1, a2 = g1.axis, g2.axis
    u1, v1 = g1.uv
    u2, _v2 = g2.uv
    n1u, n1v = g1.shape
    n2u, n2v = g2.shape
    span = max(np.ptp(np.concatenate([g1.bu, g1.bv, g2.bu, g2.bv])), abs(g1.plane - g2.plane))
    q1, q2 = 1e-13 * span, 1e-13 * span * span
    acc = np.zeros((n1u, n1v, n2u, n2v))
    if a1 == a2:
        d2 = (g1.plane - g2.plane) ** 2
        pairs = [(u1, v1), (v1, u1)]
    else:
        pairs = [(3 - a1 - a2, None)]
    for t, w in pairs:
        b1t, b2t = g1.breaks(t), g2.breaks(t)
        st, it = _unique_values(b1t[:, None] - b2t[None, :], q1)
        if a1 == a2:
            dw = (g1.breaks(w)[:, None] - g2.breaks(w)[None, :]) ** 2 + d2
            w1, w2 = w, w
        else:
            w1, w2 = a2, a1
            dw = (g1.breaks(w1)[:, None] - g2.plane) ** 2 + (g2.breaks(w2)[None, :] - g1.plane) ** 2
        sw, iw = _unique_values(dw, q2)
        tab = _phi(st[:, None], sw[None, :], np.sqrt(sw)[None, :])
        d = _diff4(tab[it[:, :, None, None], iw[None, None, :, :]])  # (t1, t2, w1, w2)
        d *= -_edge_sign(t, w1, a1, g1.nsign) * _edge_sign(t, w2, a2, g2.nsign)
        o1 = (0, 2) if u1 == t else (2, 0)
        o2 = (1, 3) if u2 == t else (3, 1)
        acc += d.transpose(o1 + o2)
    area1 = np.outer(np.diff(g1.bu), np.diff(g1.bv)).reshape(-1, 1)
    return np.clip(acc.reshape(n1u * n1v, n2u * n2v) / (2.0 * np.pi * area1), 0.0, None)


# ---------------------------------------------------------------------------- shadows
_CORNER_U = np.array([-1.0, 1.0, 1.0, -1.0])
_CORNER_V = np.array([-1.0, -1.0, 1.0, 1.0])


def _slab_scales(pB, c2, a):
    """Scales ``s = 1/τ`` at which segments from ``x_B = pB`` to the plane ``x_B = c2`` enter
    and leave the slab ``|x_B| < a`` (``s_max`` infinite if they start inside)."""
    d = c2 - pB
    tp = (a - pB) / d
    tm = (-a - pB) / d
    tlo = np.maximum(np.minimum(tp, tm), 0.0)
    thi = np.minimum(np.maximum(tp, tm), 1.0)
    has = thi > tlo
    inf = tlo <= 0.0
    smin = 1.0 / np.where(has, thi, 1.0)
    smax = 1.0 / np.where(inf | ~has, 1.0, tlo)
    return has, inf, smin, smax


def _shadow_bounds(pc, a, inf, smin, smax):
    """Extent along one in-plane axis of the shadow of the cube (union of the homothetic
    images ``p + s (B − p)``, ``s_min ≤ s ≤ s_max``, of its cross-section ``B``)."""
    cl = -a - pc
    ch = a - pc
    lo = np.where(cl < 0, np.where(inf, -np.inf, pc + smax * cl), pc + smin * cl)
    hi = np.where(ch > 0, np.where(inf, np.inf, pc + smax * ch), pc + smin * ch)
    return lo, hi


def _clip_halfplane(U, V, ok, A, B, C):
    """Clip convex polygons (rows of U, V; repeated vertices allowed) by ``A u + B v <= C``."""
    _m, k = U.shape
    d = A[:, None] * U + B[:, None] * V - C[:, None]
    inside = d <= 0.0
    all_in = inside.all(axis=1)
    none_in = ~inside.any(axis=1)
    OU = np.concatenate([U, U[:, -1:]], axis=1)
    OV = np.concatenate([V, V[:, -1:]], axis=1)
    ok = ok & ~none_in
    cut = np.flatnonzero(ok & ~all_in)
    if cut.size:
        u, v, dd, ins = U[cut], V[cut], d[cut], inside[cut]
        un, vn, dn = np.roll(u, -1, 1), np.roll(v, -1, 1), np.roll(dd, -1, 1)
        cross = ins != np.roll(ins, -1, 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(cross, dd / (dd - dn), 0.0)
        cu = np.stack([u, u + t * (un - u)], 2).reshape(cut.size, 2 * k)
        cv = np.stack([v, v + t * (vn - v)], 2).reshape(cut.size, 2 * k)
        val = np.stack([ins, cross], 2).reshape(cut.size, 2 * k)
        cnt = val.sum(axis=1)
        pos = np.cumsum(val, axis=1) - 1
        ru, rv = np.empty((cut.size, k + 1)), np.empty((cut.size, k + 1))
        r, c = np.nonzero(val & (pos <= k))
        ru[r, pos[r, c]] = cu[r, c]
        rv[r, pos[r, c]] = cv[r, c]
        last = np.clip(cnt - 1, 0, k)
        fill = np.arange(k + 1)[None, :] > last[:, None]
        rows = np.arange(cut.size)
        ru = np.where(fill, ru[rows, last][:, None], ru)
        rv = np.where(fill, rv[rows, last][:, None], rv)
        OU[cut], OV[cut] = ru, rv
        ok[cut] &= cnt >= 3
    return OU, OV, ok


def _lambert(pu, pv, h, U, V, normal_axis: str):
    """View factor from points at height ``h`` above a plane to polygons in it.

    ``(pu, pv)`` are the in-plane coordinates of the points, ``U, V`` (m, k) the polygon
    vertices (closed, in order, repeated vertices allowed) and ``normal_axis`` says whether
    the emitter normal is the plane normal (``"n"``) or the first/second in-plane axis
    (``"u"``/``"v"``).  Lambert's formula ``(1/2π) Σ θ_i n·g_i/|g_i|``.
    """
    x = U - pu[:, None]
    y = V - pv[:, None]
    xn = np.roll(x, -1, 1)
    yn = np.roll(y, -1, 1)
    hh = h[:, None]
    gz = x * yn - y * xn
    gx = hh * (y - yn)
    gy = hh * (xn - x)
    gn = np.sqrt(gx * gx + gy * gy + gz * gz)
    th = np.arctan2(gn, x * xn + y * yn + hh * hh)
    ng = {"n": gz, "u": gx, "v": gy}[normal_axis]
    s = np.where(gn > 0, th * ng / np.where(gn > 0, gn, 1.0), 0.0).sum(axis=1)
    return np.abs(s) / (2.0 * np.pi)


def shadowed_point_view_factors(p, emitter_axis, lo2, hi2, receiver_axis, receiver_plane,
                                half):
    """See :func:`_shadowed_point_view_factors`."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return _shadowed_point_view_factors(p, emitter_axis, lo2, hi2, receiver_axis,
                                            receiver_plane, half)


def _shadowed_point_view_factors(p, emitter_axis, lo2, hi2, receiver_axis, receiver_plane,
                                 half):
    """View factor from points to the parts of rectangles hidden by the cube ``|x| < half``.

    Parameters
    ----------
    p : ndarray, shape (m, 3)
        Points (on a face with normal along ``emitter_axis``), m.
    emitter_axis : int
        Axis of the emitters' normals; every receiver rectangle must be in front of them.
    lo2, hi2 : ndarray, shape (m, 3)
        Receiver rectangles, all in the plane ``x[receiver_axis] = receiver_plane``.
    half : float
        Half side of the opaque cube centred at the origin, m.

    Returns
    -------
    ndarray, shape (m,)
        ``F(p → rectangle ∩ shadow(p))``: the shadow of the cube on the receiver plane seen
        from ``p`` is the convex hull of two homothetic images of the cube's cross-section,
        i.e. the intersection of their bounding box with the cone from ``p`` through the
        cross-section; the clipped polygon's view factor follows from Lambert's formula.
    """
    b = receiver_axis
    u, v = _IN_PLANE[b]
    if _USE_KERNEL and HAVE_NUMBA:
        wmode = 0 if emitter_axis == b else (1 if emitter_axis == u else 2)
        return _shadowed_kernel(p, lo2, hi2, b, u, v, receiver_plane, half, wmode)
    pb, pu, pv = p[:, b], p[:, u], p[:, v]
    has, inf, smin, smax = _slab_scales(pb, receiver_plane, half)
    su0, su1 = _shadow_bounds(pu, half, inf, smin, smax)
    sv0, sv1 = _shadow_bounds(pv, half, inf, smin, smax)
    ru0 = np.maximum(lo2[:, u], su0)
    ru1 = np.minimum(hi2[:, u], su1)
    rv0 = np.maximum(lo2[:, v], sv0)
    rv1 = np.minimum(hi2[:, v], sv1)
    ok = has & (ru1 > ru0) & (rv1 > rv0)
    out = np.zeros(len(p))
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return out
    pu, pv, ru0, ru1, rv0, rv1 = pu[idx], pv[idx], ru0[idx], ru1[idx], rv0[idx], rv1[idx]
    U = np.stack([ru0, ru1, ru1, ru0], 1)
    V = np.stack([rv0, rv0, rv1, rv1], 1)
    ok = np.ones(idx.size, dtype=bool)
    outside = (np.abs(pu) >= half) | (np.abs(pv) >= half)
    if np.any(outside):
        du = half * _CORNER_U[None, :] - pu[:, None]
        dv = half * _CORNER_V[None, :] - pv[:, None]
        ang = np.arctan2(-pu[:, None] * dv + pv[:, None] * du, -pu[:, None] * du - pv[:, None] * dv)
        rows = np.arange(idx.size)
        for col, sg in ((np.argmin(ang, 1), 1.0), (np.argmax(ang, 1), -1.0)):
            eu, ev = du[rows, col], dv[rows, col]
            A = np.where(outside, sg * ev, 0.0)
            B = np.where(outside, -sg * eu, 0.0)
            C = np.where(outside, sg * (ev * pu - eu * pv), 1.0)
            U, V, ok = _clip_halfplane(U, V, ok, A, B, C)
    which = "n" if emitter_axis == b else ("u" if emitter_axis == u else "v")
    f = _lambert(pu, pv, receiver_plane - pb[idx], U, V, which)
    out[idx] = np.where(ok, f, 0.0)
    return out


def _gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


# ----------------------------------------------------------------- obstructed grid blocks
def _shadow_interval(pb, pw, c2, a):
    """Shadow ``[lo, hi]`` on the line ``x_B = c2`` (coordinate ``w``) of the square
    ``|x_B|, |x_w| < a`` seen from 2-D points ``(pb, pw)``; ``has`` false if none."""
    has, inf, smin, smax = _slab_scales(pb, c2, a)
    lo, hi = _shadow_bounds(pw, a, inf, smin, smax)
    return lo, hi, has


def _collinear_kinks(w_lo, w_hi, same_axis, c1, c2, e_lo, e_hi, a):
    """Points of the emitter interval where the emitter point, a corner of the square and an
    end of the receiver interval are collinear (2-D cross-section): the kinks of the visible
    part as a function of the emitter coordinate.  NaN where outside ``(w_lo, w_hi)``."""
    out = []
    for e in (e_lo, e_hi):
        for cb in (-a, a):
            for cw in (-a, a):
                with np.errstate(divide="ignore", invalid="ignore"):
                    if same_axis:
                        s = cw + (e - cw) * (c1 - cb) / (c2 - cb)
                    else:
                        s = cb + (c2 - cb) * (c1 - cw) / (e - cw)
                out.append(np.where(np.isfinite(s) & (s > w_lo) & (s < w_hi), s, np.nan))
    return np.stack(out, axis=1)


def _pole_points(w_lo, w_hi, poles, kmax=10):
    """Geometric split points towards a pole just outside ``[w_lo, w_hi]``: the shadow edge
    on a perpendicular wall varies like ``1/(w − pole)`` near the cube faces ``±a``."""
    out = []
    for pole in poles:
        for side in (1.0, -1.0):
            d = (w_lo - pole) if side > 0 else (pole - w_hi)
            use = (d > 0) & (d < w_hi - w_lo)
            for k in range(1, kmax + 1):
                pt = pole + side * d * 2.0**k
                out.append(np.where(use & (pt > w_lo) & (pt < w_hi), pt, np.nan))
    return np.stack(out, axis=1)


def _uniform_points(w_lo, w_hi, max_len, max_pieces=16):
    """Equally spaced split points so that no piece of ``[w_lo, w_hi]`` exceeds ``max_len``
    (at most ``max_pieces`` pieces; NaN-padded columns)."""
    n = np.clip(np.ceil((w_hi - w_lo) / max_len - 1e-9), 1, max_pieces).astype(int)
    k = int(n.max())
    if k <= 1:
        return np.full((len(w_lo), 0), np.nan)
    j = np.arange(1, k)[None, :]
    pts = w_lo[:, None] + (w_hi - w_lo)[:, None] * j / n[:, None]
    return np.where(j < n[:, None], pts, np.nan)


def _pieces(w_lo, w_hi, points):
    pts = np.concatenate([w_lo[:, None], points, w_hi[:, None]], axis=1)
    pts = np.sort(np.where(np.isnan(pts), w_hi[:, None], pts), axis=1)
    return pts[:, :-1], pts[:, 1:]


def _gt_corner(s, rho):
    """Double antiderivative of ``(ρ² + s²)⁻²`` in ``s``."""
    return s * np.arctan2(s, rho) / (2.0 * rho**3)


def _prism_shadow(g1, g2, t, a, n):
    """Shadowed view factors of the pairs of a *prism* region (both grids within ``[-a, a]``
    along ``t``, an in-plane axis of both), where visibility depends only on the 2-D
    cross-section ⊥ ``t``.  The integral along ``t`` is done in closed form, the 2-D one by
    Gauss–Legendre split at the kinks of the visible interval (exponential convergence).

    Returns
    -------
    vis, blk : ndarray of bool, shape (n_w1, n_w2)
        Pairs of cross-section intervals entirely visible / blocked.
    part : ndarray of int
        Flat indices ``i * n_w2 + k`` of the partially visible ones.
    shadow : ndarray, shape (len(part), n_t1, n_t2)
        Shadowed part of ``F`` for every pair of ``t`` intervals of those.
    """
    A, B = g1.axis, g2.axis
    c1, c2 = g1.plane, g2.plane
    w1, w2 = 3 - A - t, 3 - B - t
    bw1, bw2 = g1.breaks(w1), g2.breaks(w2)
    n1, n2 = len(bw1) - 1, len(bw2) - 1
    i_lo = np.repeat(bw1[:-1], n2)
    i_hi = np.repeat(bw1[1:], n2)
    k_lo = np.tile(bw2[:-1], n1)
    k_hi = np.tile(bw2[1:], n1)
    kinks = _collinear_kinks(i_lo, i_hi, A == B, c1, c2, k_lo, k_hi, a)
    if A != B:
        kinks = np.concatenate([kinks, _pole_points(i_lo, i_hi, (a, -a))], axis=1)
    ell = abs(c1) - a  # the integrands vary on the scale of the wall–cube gap
    kinks = np.concatenate([kinks, _uniform_points(i_lo, i_hi, ell)], axis=1)
    p_lo, p_hi = _pieces(i_lo, i_hi, kinks)
    live = (p_hi - p_lo) > 1e-12 * (np.abs(p_lo) + np.abs(p_hi) + a)
    mid = 0.5 * (p_lo + p_hi)
    pb, pw = (np.full(mid.shape, c1), mid) if A == B else (mid, np.full(mid.shape, c1))
    s_lo, s_hi, has = _shadow_interval(pb, pw, c2, a)
    ov = has & (np.minimum(s_hi, k_hi[:, None]) > np.maximum(s_lo, k_lo[:, None])) & live
    full = has & (s_lo <= k_lo[:, None]) & (s_hi >= k_hi[:, None])
    vis = ~ov.any(axis=1)
    blk = (full | ~live).all(axis=1)
    part = np.flatnonzero(~vis & ~blk)
    bt1, bt2 = g1.breaks(t), g2.breaks(t)
    if part.size == 0:
        return vis.reshape(n1, n2), blk.reshape(n1, n2), part, np.zeros((0, len(bt1) - 1,
                                                                       len(bt2) - 1))
    x, w = _gauss01(n)
    pr, pc = np.nonzero(ov[part])
    own = np.repeat(pr, n)
    lo_, hi_ = p_lo[part][pr, pc], p_hi[part][pr, pc]
    q1 = (lo_[:, None] + (hi_ - lo_)[:, None] * x[None, :]).ravel()
    wq1 = ((hi_ - lo_)[:, None] * w[None, :]).ravel()
    pb, pw = (np.full(q1.shape, c1), q1) if A == B else (q1, np.full(q1.shape, c1))
    s_lo, s_hi, has = _shadow_interval(pb, pw, c2, a)
    gl = np.maximum(s_lo, k_lo[part][own])
    gh = np.minimum(s_hi, k_hi[part][own])
    sel = np.flatnonzero(has & (gh > gl))
    own, q1, wq1, gl, gh = own[sel], q1[sel], wq1[sel], gl[sel], gh[sel]
    # split the shadowed receiver interval into pieces no longer than the gap
    ell2 = abs(c2) - a
    s_lo, s_hi = _pieces(gl, gh, _uniform_points(gl, gh, ell2))
    r_, c_ = np.nonzero(s_hi - s_lo > 0)
    own, q1, wq1 = own[r_], q1[r_], wq1[r_]
    gl, gh = s_lo[r_, c_], s_hi[r_, c_]
    q2 = (gl[:, None] + (gh - gl)[:, None] * x[None, :]).ravel()
    wt = (wq1[:, None] * (gh - gl)[:, None] * w[None, :]).ravel()
    own = np.repeat(own, n)
    q1 = np.repeat(q1, n)
    if A == B:
        dA = c2 - c1
        rho2 = dA * dA + (q2 - q1) ** 2
        alpha = g1.nsign * dA
        beta = -g2.nsign * dA
    else:
        dA = q2 - c1
        dB = c2 - q1
        rho2 = dA * dA + dB * dB
        alpha = g1.nsign * dA
        beta = -g2.nsign * dB
    rho = np.sqrt(rho2)
    pref = wt * alpha * beta / np.pi
    st, it = _unique_values(bt2[None, :] - bt1[:, None], 1e-13 * (np.ptp(bt1) + np.ptp(bt2) + a))
    acc = np.zeros((part.size, len(st)))
    np.add.at(acc, own, _gt_corner(st[None, :], rho[:, None]) * pref[:, None])
    tab = acc[:, it]
    shadow = -(tab[:, 1:, 1:] - tab[:, 1:, :-1] - tab[:, :-1, 1:] + tab[:, :-1, :-1])
    area1 = (i_hi[part] - i_lo[part])[:, None, None] * np.diff(bt1)[None, :, None]
    return vis.reshape(n1, n2), blk.reshape(n1, n2), part, shadow / area1


def _general_shadow(lo1, hi1, g1, lo2, hi2, g2, a, node_size, n_min, n_max):
    """Shadowed view factors of arbitrary partially visible pairs: Gauss–Legendre over the
    smaller rectangle of each pair (reciprocity) of the exact point-to-shadow view factor,
    with ``clip(ceil(size / node_size), n_min, n_max)`` points per axis."""
    area1, area2 = _area(lo1, hi1), _area(lo2, hi2)
    swap = area2 < area1
    out = np.zeros(len(lo1))
    for flip in (False, True):
        sel = np.flatnonzero(swap == flip)
        if sel.size == 0:
            continue
        ge, gr = (g2, g1) if flip else (g1, g2)
        le, he, lr, hr = ((lo2, hi2, lo1, hi1) if flip else (lo1, hi1, lo2, hi2))
        le, he, lr, hr = le[sel], he[sel], lr[sel], hr[sel]
        ue, ve = ge.uv
        size = np.maximum(he[:, ue] - le[:, ue], he[:, ve] - le[:, ve])
        nn = np.clip(np.ceil(size / node_size), n_min, n_max).astype(int)
        res = np.zeros(sel.size)
        for n in np.unique(nn):
            s = np.flatnonzero(nn == n)
            x, w = _gauss01(int(n))
            ww = np.outer(w, w).ravel()
            m = s.size
            p = np.repeat(le[s][:, None, :], n * n, axis=1)
            xu = np.repeat(x, n)
            xv = np.tile(x, n)
            p[:, :, ue] = le[s, ue][:, None] + (he[s, ue] - le[s, ue])[:, None] * xu[None, :]
            p[:, :, ve] = le[s, ve][:, None] + (he[s, ve] - le[s, ve])[:, None] * xv[None, :]
            f = _shadowed_point_view_factors(
                p.reshape(-1, 3), ge.axis, np.repeat(lr[s], n * n, 0), np.repeat(hr[s], n * n, 0),
                gr.axis, gr.plane, a,
            ).reshape(m, n * n)
            res[s] = f @ ww
        if flip:
            res *= area2[sel] / area1[sel]
        out[sel] = res
    return out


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
    node_size, n_min, n_max : float, int, int
        Gauss rule for the other partially visible pairs: ``ceil(size / node_size)`` points
        per axis on the smaller rectangle, clipped to ``[n_min, n_max]``.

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
        F = grid_view_factors(g1, g2)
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
        s1 = g1.with_breaks(t, g1.breaks(t)[i1[0] : i1[-1] + 2])
        s2 = g2.with_breaks(t, g2.breaks(t)[i2[0] : i2[-1] + 2])
        _vis, blk, part, shadow = _prism_shadow(s1, s2, t, half, n_prism)
        w1, w2 = 3 - g1.axis - t, 3 - g2.axis - t
        # index grids of the 4-D block (u1, v1, u2, v2) for (w1, t1, w2, t2)
        n_w1, n_w2 = blk.shape
        W1, T1, W2, T2 = np.meshgrid(np.arange(n_w1), i1, np.arange(n_w2), i2, indexing="ij")
        idx = [None] * 4
        idx[0 if u1 == w1 else 1] = W1
        idx[0 if u1 == t else 1] = T1
        idx[2 if u2 == w2 else 3] = W2
        idx[2 if u2 == t else 3] = T2
        fresh = ~done[tuple(idx)]
        zero = blk[:, None, :, None] & fresh
        o4[tuple(i[zero] for i in idx)] = 0.0
        pw1, pw2 = np.divmod(part, n_w2)
        sub = tuple(i[pw1, :, pw2, :] for i in idx)  # (n_part, n_t1, n_t2) each
        keep = fresh[pw1, :, pw2, :]
        o4[tuple(i[keep] for i in sub)] -= shadow[keep]
        done[tuple(idx)] = True
    rest = np.flatnonzero(~done.reshape(-1))
    if rest.size == 0:
        return np.clip(out, 0.0, None)
    lo1, hi1 = g1.boxes()
    lo2, hi2 = g2.boxes()
    flat = out.reshape(-1)
    rest = rest[flat[rest] > 0]
    if _USE_KERNEL and HAVE_NUMBA:
        # the same three tests fused in one compiled pass (see ltpda_py/lpf/_vf_kernel.py)
        cat = classify_pairs(rest, n2u * n2v, lo1, hi1, lo2, hi2, half, g2.axis, g2.plane,
                             *g1.uv, *_IN_PLANE[g2.axis])
        flat[rest[cat == 1]] = 0.0
        rest = rest[cat == 2]
        if rest.size == 0:
            return np.clip(out, 0.0, None)
        p1, p2 = np.divmod(rest, n2u * n2v)
        L1, H1, L2, H2 = lo1[p1], hi1[p1], lo2[p2], hi2[p2]
        flat[rest] -= _partial_shadow(L1, H1, g1, L2, H2, g2, half, split, n_general,
                                      node_size, n_min, n_max)
        return np.clip(out, 0.0, None)
    p1, p2 = np.divmod(rest, n2u * n2v)
    L1, H1, L2, H2 = lo1[p1], hi1[p1], lo2[p2], hi2[p2]
    # certainly visible: both in the closed outer half-space of one cube face, or the
    # bounding box of the shadow misses the receiver from every emitter point
    sure = np.zeros(rest.size, dtype=bool)
    for c in range(3):
        sure |= (np.minimum(L1[:, c], L2[:, c]) >= half) | (np.maximum(H1[:, c], H2[:, c]) <= -half)
    cand = np.flatnonzero(~sure)
    cand = cand[~_shadow_box_misses(L1[cand], H1[cand], g1, L2[cand], H2[cand], g2, half)]
    if cand.size == 0:
        return np.clip(out, 0.0, None)
    L1, H1, L2, H2, rest = L1[cand], H1[cand], L2[cand], H2[cand], rest[cand]
    # certainly blocked: the box swept by (1-τ) P + τ Q inside the cube for a fixed τ
    blocked = _swept_box_inside(L1, H1, L2, H2, half)
    flat[rest[blocked]] = 0.0
    p = np.flatnonzero(~blocked)
    if p.size:
        flat[rest[p]] -= _partial_shadow(L1[p], H1[p], g1, L2[p], H2[p], g2, half, split,
                                         n_general, node_size, n_min, n_max)
    return np.clip(out, 0.0, None)


def _partial_shadow(L1, H1, g1, L2, H2, g2, half, split, n_general, node_size, n_min, n_max):
    if split:
        return _general_shadow_split(L1, H1, g1, L2, H2, g2, half, n_general)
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


# ---------------------------------------------------------------- vector view factors
def point_vector_view_factors(p, n_p, lo2, hi2, axis):
    """Vector view factors from points to rectangles normal to ``axis`` (closed form).

    Parameters
    ----------
    p : ndarray, shape (m, 3)
        Points, m.
    n_p : ndarray, shape (m, 3)
        Unit normals of the points, each ± a coordinate axis, with the rectangle in front.
    lo2, hi2 : ndarray, shape (m, 3)
        Rectangles normal to ``axis`` (int).

    Returns
    -------
    ndarray, shape (m, 3)
        ``(1/π) ∫ cosθ_p cosθ_q ê / r² dA_q``.  With ``T_ij = ∫ ê_i ê_j dΩ`` over the solid
        angle of the rectangle, ``U = T n_p / π``; the corner functions of ``T`` are
        ``(S − d ∂S/∂d)/3`` (normal–normal), ``−(d²/3) y/((x²+d²) r)`` (normal–in-plane),
        ``d/(3r)`` (in-plane mixed) and ``(S − d x y/((x²+d²) r))/3`` (in-plane diagonal),
        ``S = atan(x y/(d r))``.
    """
    p = np.asarray(p, float)
    n_p = np.asarray(n_p, float)
    out = np.zeros((len(p), 3))
    par = np.abs(n_p[:, axis]) > 0.5
    if np.any(par):
        s = np.flatnonzero(par)
        out[s] = _point_to_parallel_rect(p[s][:, None, :], lo2[s], hi2[s],
                                         np.full(s.size, axis))[:, 0, :]
    ua, va = _IN_PLANE[axis]
    dz = lo2[:, axis] - p[:, axis]
    d = np.abs(dz)
    d2 = d * d
    for ax_n, ax_o in ((ua, va), (va, ua)):
        s = np.flatnonzero(np.abs(n_p[:, ax_n]) > 0.5)
        if s.size == 0:
            continue
        txx = np.zeros(s.size)
        txy = np.zeros(s.size)
        txn = np.zeros(s.size)
        dd, dd2 = d[s], d2[s]
        for xs, sx in ((lo2[s, ax_n], -1.0), (hi2[s, ax_n], 1.0)):
            x = xs - p[s, ax_n]
            for ys, sy in ((lo2[s, ax_o], -1.0), (hi2[s, ax_o], 1.0)):
                y = ys - p[s, ax_o]
                r = np.sqrt(x * x + y * y + dd2)
                sg = sx * sy
                txx += sg * (np.arctan2(x * y, dd * r) - dd * x * y / ((x * x + dd2) * r)) / 3.0
                txy += sg * dd / (3.0 * r)
                txn += sg * (-(dd2 / 3.0) * y / ((x * x + dd2) * r))
        sig = n_p[s, ax_n]
        out[s, ax_n] += sig * txx / np.pi
        out[s, ax_o] += sig * txy / np.pi
        out[s, axis] += sig * np.sign(dz[s]) * txn / np.pi
    return out


def rect_to_cube_vector_view_factors(lo, hi, normal, half, ng=6, origin=(0.0, 0.0, 0.0)):
    """Vector and moment view factors from cavity-wall rectangles to the whole cube.

    ``U_k = (1/A_k) ∫_k Σ_faces U(p → face) dA_p`` and ``M_k`` likewise with
    ``(p − x_c) × U`` (``(x_q − x_c) × ê = (x_p − x_c) × ê``): the momentum (× c) and moment
    delivered to the cube per unit power leaving ``k``.  Faces are visible from a wall patch
    when in front of it (the cube is convex and the walls enclose it); the inner integral is
    the closed form of :func:`point_vector_view_factors`, the outer a Gauss–Legendre rule
    with ``ng`` points per axis (the integrand is analytic on the patch: converges
    exponentially, ~1e-10 at patch size ≈ gap with 6 points).

    Returns
    -------
    U, M : ndarray, shape (m, 3)
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    normal = np.asarray(normal, float)
    origin = np.asarray(origin, float)
    m = len(lo)
    pts, w = gauss_rectangle(lo, hi, ng)  # (m, q, 3)
    q = pts.shape[1]
    U = np.zeros((m, q, 3))
    for b in range(3):
        for sb in (1.0, -1.0):
            flo = np.full(3, -half)
            fhi = np.full(3, half)
            flo[b] = fhi[b] = sb * half
            # the face is seen by the patches lying in front of its plane: the facing wall and
            # the strips of the perpendicular walls beyond the cube
            sel = np.flatnonzero((sb * lo[:, b] >= half * (1 - 1e-12))
                                 & (sb * hi[:, b] >= half * (1 - 1e-12)))
            if sel.size == 0:
                continue
            pp = pts[sel].reshape(-1, 3)
            nn = np.repeat(normal[sel], q, axis=0)
            U[sel] += point_vector_view_factors(
                pp, nn, np.tile(flo, (len(pp), 1)), np.tile(fhi, (len(pp), 1)), b
            ).reshape(sel.size, q, 3)
    u = np.einsum("q,mqi->mi", w, U)
    mom = np.einsum("q,mqi->mi", w, np.cross(pts - origin, U))
    return u, mom


# ---------------------------------------------------------- general pairs: event splitting
def _shadow_events(p, ref, lo2, hi2, b, c2, a):
    """Kink functions of ``F(p → rectangle ∩ shadow(p))``, with the discrete choices (slab
    crossing, unbounded sides, silhouette corners of the cone) frozen at the points ``ref``.

    Returns ``(e1, e2)``: the differences between the shadow's bounding-box edges and the
    rectangle's edges (8 columns), and the signed distances of the vertices of the
    box-clipped rectangle from the two cone lines (8 columns); NaN where not applicable.
    Along a line of emitter points on which the choices do not change, each is linear (or,
    for perpendicular walls and the outer coordinate, linear-fractional), so its zeros are
    the kinks of the integrand.
    """
    u, v = _IN_PLANE[b]
    if _USE_KERNEL and HAVE_NUMBA:
        return shadow_events(p, ref, lo2, hi2, b, u, v, c2, a)
    has, inf, _, _ = _slab_scales(ref[:, b], c2, a)
    d = c2 - p[:, b]
    tp = (a - p[:, b]) / d
    tm = (-a - p[:, b]) / d
    with np.errstate(divide="ignore"):
        smin = 1.0 / np.minimum(np.maximum(tp, tm), 1.0)
        smax = 1.0 / np.maximum(np.minimum(tp, tm), 0.0)
    e1 = []
    bounds = {}
    for ax in (u, v):
        pc, rc = p[:, ax], ref[:, ax]
        lo = np.where(rc > -a, np.where(inf, -np.inf, pc + smax * (-a - pc)), pc + smin * (-a - pc))
        hi = np.where(rc < a, np.where(inf, np.inf, pc + smax * (a - pc)), pc + smin * (a - pc))
        bounds[ax] = (lo, hi)
        for s in (lo, hi):
            for e in (lo2[:, ax], hi2[:, ax]):
                e1.append(np.where(np.isfinite(s) & has, s - e, np.nan))
    ru0 = np.maximum(lo2[:, u], bounds[u][0])
    ru1 = np.minimum(hi2[:, u], bounds[u][1])
    rv0 = np.maximum(lo2[:, v], bounds[v][0])
    rv1 = np.minimum(hi2[:, v], bounds[v][1])
    qu, qv = ref[:, u], ref[:, v]
    outside = has & ((np.abs(qu) >= a) | (np.abs(qv) >= a))
    du = a * _CORNER_U[None, :] - qu[:, None]
    dv = a * _CORNER_V[None, :] - qv[:, None]
    ang = np.arctan2(-qu[:, None] * dv + qv[:, None] * du, -qu[:, None] * du - qv[:, None] * dv)
    rows = np.arange(len(p))
    e2 = []
    pu, pv = p[:, u], p[:, v]
    for col in (np.argmin(ang, 1), np.argmax(ang, 1)):
        eu = a * _CORNER_U[col] - pu
        ev = a * _CORNER_V[col] - pv
        for qx, qy in ((ru0, rv0), (ru1, rv0), (ru1, rv1), (ru0, rv1)):
            e2.append(np.where(outside, eu * (qy - pv) - ev * (qx - pu), np.nan))
    del rows
    return np.stack(e1, 1), np.stack(e2, 1)


def _linear_roots(f0, f1, x0, x1):
    """Root (linear interpolation) strictly inside ``(x0, x1)`` where f changes sign."""
    with np.errstate(invalid="ignore", divide="ignore"):
        t = f0 / (f0 - f1)
    ok = np.isfinite(t) & (t > 1e-9) & (t < 1 - 1e-9) & (f0 * f1 < 0)
    return np.where(ok, x0[:, None] + t * (x1 - x0)[:, None], np.nan)


def _edge_crossings(lo1, hi1, g1, lo2, hi2, g2, a, outer, inner, p_lo, p_hi, n_iter=4):
    """Outer coordinates where a kink line of the integrand crosses an inner edge of the
    emitter rectangle (regula falsi, Illinois variant, on the kink functions)."""
    m = len(lo1)
    pr, pc = np.nonzero(p_hi - p_lo > 1e-12 * a)
    o0, o1 = p_lo[pr, pc], p_hi[pr, pc]
    v_mid = 0.5 * (lo1[pr, inner] + hi1[pr, inner])
    found = []
    for v_end in (lo1[pr, inner], hi1[pr, inner]):
        def ev(o, rows, vend, omid, vmid):
            p = np.empty((len(rows), 3))
            p[:, g1.axis] = g1.plane
            p[:, outer] = o
            p[:, inner] = vend
            ref = p.copy()
            ref[:, outer] = omid
            ref[:, inner] = vmid
            e1, e2 = _shadow_events(p, ref, lo2[rows], hi2[rows], g2.axis, g2.plane, a)
            return np.concatenate([e1, e2], 1)
        om = 0.5 * (o0 + o1)
        fa = ev(o0, pr, v_end, om, v_mid)
        fb = ev(o1, pr, v_end, om, v_mid)
        ci, ce = np.nonzero(np.isfinite(fa) & np.isfinite(fb) & (fa * fb < 0))
        if ci.size == 0:
            continue
        rows = pr[ci]
        xa, xb = o0[ci].copy(), o1[ci].copy()
        ya, yb = fa[ci, ce], fb[ci, ce]
        side = np.zeros(ci.size)
        args = (rows, v_end[ci], om[ci], v_mid[ci])
        k = np.arange(ci.size)
        for _ in range(n_iter):
            xm = (xa * yb - xb * ya) / (yb - ya)
            ym = ev(xm, *args)[k, ce]
            left = ym * ya > 0  # root between xm and xb
            xa = np.where(left, xm, xa)
            ya = np.where(left, ym, np.where(side < 0, 0.5 * ya, ya))
            xb = np.where(left, xb, xm)
            yb = np.where(left, np.where(side > 0, 0.5 * yb, yb), ym)
            side = np.where(left, 1.0, -1.0)
        root = (xa * yb - xb * ya) / (yb - ya)
        cnt = np.bincount(rows, minlength=m)
        arr = np.full((m, int(cnt.max())), np.nan)
        order = np.argsort(rows, kind="stable")
        rs = rows[order]
        arr[rs, np.arange(rs.size) - np.searchsorted(rs, rs)] = root[order]
        found.append(arr)
    if not found:
        return np.full((m, 0), np.nan)
    return np.concatenate(found, 1)


def _general_shadow_split(lo1, hi1, g1, lo2, hi2, g2, a, n):
    """Shadowed view factors of partially visible pairs by Gauss–Legendre over the emitter
    rectangle split at the kinks of the integrand.

    The emitter is integrated along an *outer* axis (the receiver's normal axis for
    perpendicular walls, else the first in-plane axis) and an *inner* one.  Outer split
    points: the 2-D collinearity kinks (:func:`_collinear_kinks`), geometric points towards
    the cube faces (:func:`_pole_points`, perpendicular walls only) and the crossings of
    kink lines with the inner edges (:func:`_edge_crossings`).  For every outer node the
    inner interval is split at the zeros of the kink functions of :func:`_shadow_events`
    (box edges first, then cone lines within each piece), which are linear there.  Each
    piece then carries an analytic integrand: ``n`` points per piece and axis give
    exponential convergence (relative error ~1e-5 with ``n = 3``).
    """
    m = len(lo1)
    A, B = g1.axis, g2.axis
    if A != B:
        outer, inner = B, 3 - A - B
        e_lo, e_hi = lo2[:, A], hi2[:, A]
    else:
        outer, inner = _IN_PLANE[A]
        e_lo, e_hi = lo2[:, outer], hi2[:, outer]
    c1 = g1.plane
    w_lo, w_hi = lo1[:, outer], hi1[:, outer]
    pts = _collinear_kinks(w_lo, w_hi, A == B, c1, g2.plane, e_lo, e_hi, a)
    if A != B:
        pts = np.concatenate([pts, _pole_points(w_lo, w_hi, (a, -a))], 1)
    ell = abs(c1) - a  # the integrands vary on the scale of the wall–cube gap
    pts = np.concatenate([pts, _uniform_points(w_lo, w_hi, ell)], 1)
    p_lo, p_hi = _pieces(w_lo, w_hi, pts)
    pts = np.concatenate([pts, _edge_crossings(lo1, hi1, g1, lo2, hi2, g2, a, outer, inner,
                                               p_lo, p_hi)], 1)
    p_lo, p_hi = _pieces(w_lo, w_hi, pts)
    x, w = _gauss01(n)
    tol = 1e-12 * a
    own, pc = np.nonzero(p_hi - p_lo > tol)
    L = (p_hi - p_lo)[own, pc]
    o_own = np.repeat(own, n)
    o_val = (p_lo[own, pc][:, None] + L[:, None] * x[None, :]).ravel()
    o_wt = (L[:, None] * w[None, :]).ravel() / (w_hi - w_lo)[o_own]

    def points(rows, outer_val, inner_val):
        p = np.empty((len(rows), 3))
        p[:, A] = c1
        p[:, outer] = outer_val
        p[:, inner] = inner_val
        return p

    i_lo, i_hi = lo1[o_own, inner], hi1[o_own, inner]
    q_lo, q_hi = _pieces(i_lo, i_hi, _uniform_points(i_lo, i_hi, ell))
    k, pc = np.nonzero(q_hi - q_lo > tol)
    segs = (q_lo[k, pc], q_hi[k, pc])
    rows, ov, wt = o_own[k], o_val[k], o_wt[k]
    for stage in (0, 1):
        s0, s1 = segs
        ref = points(rows, ov, 0.5 * (s0 + s1))
        ea = _shadow_events(points(rows, ov, s0), ref, lo2[rows], hi2[rows], B, g2.plane, a)
        eb = _shadow_events(points(rows, ov, s1), ref, lo2[rows], hi2[rows], B, g2.plane, a)
        r = _linear_roots(ea[stage], eb[stage], s0, s1)
        q_lo, q_hi = _pieces(s0, s1, r)
        k, pc = np.nonzero(q_hi - q_lo > tol)
        segs = (q_lo[k, pc], q_hi[k, pc])
        rows, ov, wt = rows[k], ov[k], wt[k]
    s0, s1 = segs
    Li = s1 - s0
    rows_n = np.repeat(rows, n)
    p = points(rows_n, np.repeat(ov, n), (s0[:, None] + Li[:, None] * x[None, :]).ravel())
    wts = (np.repeat(wt, n) * (Li[:, None] * w[None, :]).ravel()) / (hi1[rows_n, inner]
                                                                    - lo1[rows_n, inner])
    f = _shadowed_point_view_factors(p, A, lo2[rows_n], hi2[rows_n], B, g2.plane, a)
    return np.bincount(rows_n, wts * f, minlength=m)
