"""Quadrature of the shadowed part of partially visible EH–EH face-grid pairs.

Three integrators, each exact in its geometry up to the Gauss rule on smooth pieces:

* :func:`_prism_shadow`: *prism* pairs (both rectangles within ``[-a, a]`` along an in-plane
  axis common to both walls), where visibility depends only on the 2-D cross-section; the
  integral along that axis in closed form, the 2-D one by Gauss–Legendre split at the kinks
  of the visible interval (:func:`_collinear_kinks`, :func:`_pole_points`).
* :func:`_general_shadow_split` (default for the rest): Gauss–Legendre over the emitter
  split at the kinks of the integrand (collinearity kinks, pole points, and the crossings of
  kink lines with the emitter edges, :func:`_edge_crossings`), so every piece is analytic.
* :func:`_general_shadow`: plain Gauss–Legendre over the smaller rectangle (reciprocity),
  kept as the unsplit alternative (``split=False``).
"""

from __future__ import annotations

import numpy as np

from ..geometry import IN_PLANE_AXES as _IN_PLANE
from .grids import _unique_values
from .quadrature import _area, _gauss01
from .shadows import _shadow_events, _shadow_interval, _shadowed_point_view_factors

__all__: list[str] = []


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


def _general_shadow_split(lo1, hi1, g1, lo2, hi2, g2, a, n, edge_crossings=True):
    """Shadowed view factors of partially visible pairs by Gauss–Legendre over the emitter
    rectangle split at the kinks of the integrand.

    The emitter is integrated along an *outer* axis (the receiver's normal axis for
    perpendicular walls, else the first in-plane axis) and an *inner* one.  Outer split
    points: the 2-D collinearity kinks (:func:`_collinear_kinks`), geometric points towards
    the cube faces (:func:`_pole_points`, perpendicular walls only) and the crossings of
    kink lines with the inner edges (:func:`_edge_crossings`; only with ``edge_crossings``,
    the quadrature of ``lpf.force_block`` versions 1 and 2).  For every outer node the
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
    if edge_crossings:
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
