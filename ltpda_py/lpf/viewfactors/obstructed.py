"""View factors between rectangle pairs partly hidden by an opaque box (pair by pair).

**Obstruction** (:func:`obstructed_view_factors`): a pair whose two rectangles both lie in
the closed outer half-space of one face of the box is certainly unobstructed (analytic).
Pairs on perpendicular walls that both lie within the box's extent along the third axis
("corner" pairs, the bulk of the obstructed ones) are classified *exactly*: a segment
round the box edge is visible iff ``X Y <= g_1 g_2`` (distances of its end points from the
edge, and the two wall–box gaps).  Others are blocked when the box swept by
``(1-t) P + t Q`` for one of 19 fixed ``t`` lies inside the open box.  Partially
obstructed pairs get the analytic unobstructed view factor times the kernel-weighted
visible fraction from a Gauss–Legendre product rule (``n_leaf`` points per in-plane axis).
Segments that only graze the box surface are visible.

This is the first version's pairwise method (kept for checks and the benchmark baseline of
:mod:`ltpda_py.lpf.exchange.pairwise`); the production assembly works on whole face grids
(:mod:`.grid_obstruction`).
"""

from __future__ import annotations

import numpy as np

from .quadrature import _area, _kernel, gauss_rectangle
from .rectangles import _as_rects, rectangle_view_factors

__all__ = ["obstructed_view_factors", "segments_blocked"]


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
