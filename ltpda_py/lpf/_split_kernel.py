"""Compiled split quadrature of the shadow of partially visible EH–EH pairs (numba).

:func:`split_shadow` is :func:`ltpda_py.lpf.viewfactors.shadow_quadrature._general_shadow_split`
(with the compiled kink functions and point view factors of :mod:`ltpda_py.lpf._vf_kernel`)
as one pass over the pairs: the same split points (collinearity kinks, pole points, uniform
points, edge crossings by the Illinois regula falsi, the zeros of the kink functions along
each inner line), the same Gauss nodes and weights and the same order of accumulation, so the
result is the same bit for bit (``tests/lpf/test_viewfactors.py`` checks it).  Instead of
whole-array numpy steps (gathers, NaN-padded sorts, ``nonzero``, ``bincount``) each pair's
pieces live in small scratch buffers; the kernel releases the GIL, so the face-pair threads
of :mod:`ltpda_py.lpf.exchange.face_pairs` run it in parallel.
"""

from __future__ import annotations

import math

import numpy as np

from ._vf_kernel import (
    _CU,
    _CV,
    HAVE_NUMBA,
    _bound,
    _event_row,
    _npmax,
    _npmin,
    _point_scales,
    _ref_state,
    _shadowed_row,
    leaf_njit,
)

if HAVE_NUMBA:
    import numba

__all__ = ["split_shadow"]

#: Outer split points before the edge crossings: 8 kinks, 40 pole points, 15 uniform points.
_N_OUTER = 63
#: Kink-function columns (box edges, then cone lines) searched for edge crossings.
_N_EVENTS = 16


def _sorted_pieces(lo, hi, buf, cnt):  # pragma: no cover - compiled
    """Sort ``[lo, buf[:cnt], hi]`` into ``buf[:cnt + 2]`` (insertion sort: a few values) and
    return ``cnt + 2``.  ``_pieces`` sorts NaN-padded columns with the NaNs replaced by ``hi``;
    the callers store only the points inside ``(lo, hi)``, so the pieces of non-zero length,
    the only ones used, are the same."""
    buf[cnt] = lo
    buf[cnt + 1] = hi
    n = cnt + 2
    for i in range(1, n):
        x = buf[i]
        j = i - 1
        while j >= 0 and buf[j] > x:
            buf[j + 1] = buf[j]
            j -= 1
        buf[j + 1] = x
    return n


def _outer_points(w_lo, w_hi, e_lo, e_hi, same, perp, c1, c2, a, ell, buf):  # pragma: no cover - compiled
    """Collinearity kinks, pole points (perpendicular walls) and uniform points of the outer
    interval that lie inside it, into ``buf``; returns their number."""
    cnt = 0
    for ee in range(2):
        e = e_lo if ee == 0 else e_hi
        for sb in range(2):
            cb = -a if sb == 0 else a
            for sw in range(2):
                cw = -a if sw == 0 else a
                if same:
                    s = cw + (e - cw) * (c1 - cb) / (c2 - cb)
                else:
                    s = cb + (c2 - cb) * (c1 - cw) / (e - cw)
                if math.isfinite(s) and s > w_lo and s < w_hi:
                    buf[cnt] = s
                    cnt += 1
    if perp:
        for sp in range(2):
            pole = a if sp == 0 else -a
            for ss in range(2):
                side = 1.0 if ss == 0 else -1.0
                d = (w_lo - pole) if side > 0 else (pole - w_hi)
                use = d > 0 and d < w_hi - w_lo
                p2 = 1.0
                for _k in range(10):
                    p2 = p2 * 2.0
                    pt = pole + side * d * p2
                    if use and pt > w_lo and pt < w_hi:
                        buf[cnt] = pt
                        cnt += 1
    return cnt + _uniform_points(w_lo, w_hi, ell, buf, cnt)


def _uniform_points(w_lo, w_hi, max_len, buf, start):  # pragma: no cover - compiled
    """Interior points of ``[w_lo, w_hi]`` cut into equal pieces no longer than ``max_len`` (at
    most 16 pieces, as ``_uniform_points``) into ``buf[start:]``; returns their number."""
    nn = math.ceil((w_hi - w_lo) / max_len - 1e-9)
    nn = min(max(nn, 1.0), 16.0)
    n = int(nn)
    for j in range(1, n):
        buf[start + j - 1] = w_lo + (w_hi - w_lo) * j / n
    return n - 1


def _set_point(p, A, c1, outer, o, inner, s):  # pragma: no cover - compiled
    p[A] = c1
    p[outer] = o
    p[inner] = s


def _linear_roots(f0, f1, x0, x1, buf):  # pragma: no cover - compiled
    """Roots strictly inside ``(x0, x1)`` of the 8 linear kink functions (as ``_linear_roots``)
    into ``buf``; returns their number."""
    cnt = 0
    for c in range(8):
        t = f0[c] / (f0[c] - f1[c])
        if math.isfinite(t) and t > 1e-9 and t < 1 - 1e-9 and f0[c] * f1[c] < 0:
            buf[cnt] = x0 + t * (x1 - x0)
            cnt += 1
    return cnt


def _event_col(p, ref, lo2, hi2, b, u, v, c2, a, cu, cv, st, ce):  # pragma: no cover - compiled
    """Column ``ce`` of :func:`ltpda_py.lpf._vf_kernel._event_row` alone (the same
    operations), for the regula falsi, which follows one kink function."""
    inf = st[1] != 0
    smin, smax = _point_scales(p[b], c2, a)
    if ce < 8:
        ax = u if ce < 4 else v
        lo, hi = _bound(p[ax], ref[ax], a, inf, smin, smax)
        s = lo if (ce // 2) % 2 == 0 else hi
        e = lo2[ax] if ce % 2 == 0 else hi2[ax]
        return s - e if (math.isfinite(s) and st[0] != 0) else math.nan
    if st[2] == 0:
        return math.nan
    lo_u, hi_u = _bound(p[u], ref[u], a, inf, smin, smax)
    lo_v, hi_v = _bound(p[v], ref[v], a, inf, smin, smax)
    corner = (ce - 8) % 4
    qx = _npmax(lo2[u], lo_u) if (corner == 0 or corner == 3) else _npmin(hi2[u], hi_u)
    qy = _npmax(lo2[v], lo_v) if corner < 2 else _npmin(hi2[v], hi_v)
    cc = st[3 + (ce - 8) // 4]
    pu = p[u]
    pv = p[v]
    eu = a * cu[cc] - pu
    ev = a * cv[cc] - pv
    return eu * (qy - pv) - ev * (qx - pu)


def _split_shadow(rest, n2, lo1, hi1, lo2, hi2, A, B, outer, inner, c1, c2, a, u, v, wmode, x,
                  w, crossings, out):  # pragma: no cover - compiled
    n = x.shape[0]
    same = A == B
    tol = 1e-12 * a
    ell = abs(c1) - a
    cu = _CU
    cv = _CV
    pts = np.empty(_N_OUTER + 2 + 2 * _N_EVENTS * (_N_OUTER + 1))
    ipts = np.empty(18)
    s0pts = np.empty(10)
    s1pts = np.empty(10)
    p = np.empty(3)
    ref = np.empty(3)
    fa = np.empty(_N_EVENTS)
    fb = np.empty(_N_EVENTS)
    # the halves (box edges, cone lines) as views made once: a slice made in the loop costs a
    # reference-count increment and decrement (atomic) each time (6 % of the kernel, measured)
    fa1, fa2, fb1, fb2 = fa[:8], fa[8:], fb[:8], fb[8:]
    ang = np.empty(4)
    st = np.zeros(5, dtype=np.int64)
    blo = np.empty(2)
    bhi = np.empty(2)
    U = np.empty(8)
    V = np.empty(8)
    NU = np.empty(8)
    NV = np.empty(8)
    dd = np.empty(8)
    first = np.empty(_N_OUTER + 2)
    for k in range(rest.shape[0]):
        i = rest[k] // n2
        j = rest[k] - i * n2
        l1 = lo1[i]
        h1 = hi1[i]
        l2 = lo2[j]
        h2 = hi2[j]
        w_lo = l1[outer]
        w_hi = h1[outer]
        e_ax = outer if same else A
        cnt = _outer_points(w_lo, w_hi, l2[e_ax], h2[e_ax], same, not same, c1, c2, a, ell, pts)
        for q in range(cnt):
            first[q] = pts[q]
        nf = _sorted_pieces(w_lo, w_hi, first, cnt)
        # crossings of the kink lines with the inner edges (regula falsi, Illinois variant);
        # without them (edge_crossings=False) the outer pieces end at the points above only
        v_mid = 0.5 * (l1[inner] + h1[inner])
        for q in range(nf - 1 if crossings else 0):
            o0 = first[q]
            o1 = first[q + 1]
            if not (o1 - o0 > 1e-12 * a):
                continue
            om = 0.5 * (o0 + o1)
            _set_point(ref, A, c1, outer, om, inner, v_mid)
            _ref_state(ref, B, u, v, c2, a, cu, cv, ang, st)
            for ve in range(2):
                v_end = l1[inner] if ve == 0 else h1[inner]
                _set_point(p, A, c1, outer, o0, inner, v_end)
                _event_row(p, ref, l2, h2, B, u, v, c2, a, cu, cv, st, blo, bhi, fa1, fa2)
                _set_point(p, A, c1, outer, o1, inner, v_end)
                _event_row(p, ref, l2, h2, B, u, v, c2, a, cu, cv, st, blo, bhi, fb1, fb2)
                for ce in range(_N_EVENTS):
                    if not (math.isfinite(fa[ce]) and math.isfinite(fb[ce]) and fa[ce] * fb[ce] < 0):
                        continue
                    xa = o0
                    xb = o1
                    ya = fa[ce]
                    yb = fb[ce]
                    side = 0.0
                    for _it in range(4):
                        xm = (xa * yb - xb * ya) / (yb - ya)
                        _set_point(p, A, c1, outer, xm, inner, v_end)
                        ym = _event_col(p, ref, l2, h2, B, u, v, c2, a, cu, cv, st, ce)
                        left = ym * ya > 0
                        if left:
                            xa = xm
                            ya = ym
                            yb = 0.5 * yb if side > 0 else yb
                            side = 1.0
                        else:
                            ya = 0.5 * ya if side < 0 else ya
                            xb = xm
                            yb = ym
                            side = -1.0
                    root = (xa * yb - xb * ya) / (yb - ya)
                    if root == root:
                        pts[cnt] = root
                        cnt += 1
        npts = _sorted_pieces(w_lo, w_hi, pts, cnt)
        acc = 0.0
        i_lo = l1[inner]
        i_hi = h1[inner]
        ni = _sorted_pieces(i_lo, i_hi, ipts, _uniform_points(i_lo, i_hi, ell, ipts, 0))
        for q in range(npts - 1):
            pl = pts[q]
            L = pts[q + 1] - pl
            if not (L > tol):
                continue
            for qo in range(n):
                ov = pl + L * x[qo]
                wt = (L * w[qo]) / (w_hi - w_lo)
                for qi in range(ni - 1):
                    s0 = ipts[qi]
                    s1 = ipts[qi + 1]
                    if not (s1 - s0 > tol):
                        continue
                    # stage 0: zeros of the box-edge kink functions
                    _set_point(ref, A, c1, outer, ov, inner, 0.5 * (s0 + s1))
                    _ref_state(ref, B, u, v, c2, a, cu, cv, ang, st)
                    _set_point(p, A, c1, outer, ov, inner, s0)
                    _event_row(p, ref, l2, h2, B, u, v, c2, a, cu, cv, st, blo, bhi, fa1, fa2)
                    _set_point(p, A, c1, outer, ov, inner, s1)
                    _event_row(p, ref, l2, h2, B, u, v, c2, a, cu, cv, st, blo, bhi, fb1, fb2)
                    n0 = _sorted_pieces(s0, s1, s0pts, _linear_roots(fa1, fb1, s0, s1, s0pts))
                    for q0 in range(n0 - 1):
                        t0 = s0pts[q0]
                        t1 = s0pts[q0 + 1]
                        if not (t1 - t0 > tol):
                            continue
                        # stage 1: zeros of the cone-line kink functions within the piece.  A
                        # piece that is the whole stage-0 interval has its reference point and
                        # end points: the state and both rows computed above are its own
                        if not (n0 == 2 and t0 == s0 and t1 == s1):
                            _set_point(ref, A, c1, outer, ov, inner, 0.5 * (t0 + t1))
                            _ref_state(ref, B, u, v, c2, a, cu, cv, ang, st)
                            _set_point(p, A, c1, outer, ov, inner, t0)
                            _event_row(p, ref, l2, h2, B, u, v, c2, a, cu, cv, st, blo, bhi,
                                       fa1, fa2)
                            _set_point(p, A, c1, outer, ov, inner, t1)
                            _event_row(p, ref, l2, h2, B, u, v, c2, a, cu, cv, st, blo, bhi,
                                       fb1, fb2)
                        n1 = _sorted_pieces(t0, t1, s1pts,
                                            _linear_roots(fa2, fb2, t0, t1, s1pts))
                        for q1 in range(n1 - 1):
                            r0 = s1pts[q1]
                            Li = s1pts[q1 + 1] - r0
                            if not (Li > tol):
                                continue
                            for qn in range(n):
                                _set_point(p, A, c1, outer, ov, inner, r0 + Li * x[qn])
                                wts = (wt * (Li * w[qn])) / (i_hi - i_lo)
                                f = _shadowed_row(p, l2, h2, B, u, v, c2, a, cu, cv, wmode, U, V,
                                                  NU, NV, dd, ang)
                                acc += wts * f
        out[k] = acc


if HAVE_NUMBA:
    _sorted_pieces = leaf_njit(_sorted_pieces)
    _uniform_points = leaf_njit(_uniform_points)
    _outer_points = leaf_njit(_outer_points)
    _set_point = leaf_njit(_set_point)
    _linear_roots = leaf_njit(_linear_roots)
    _event_col = leaf_njit(_event_col)
    _split_shadow = numba.njit(cache=True, nogil=True, error_model="numpy")(_split_shadow)


def split_shadow(rest: np.ndarray, n2: int, lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray,
                 hi2: np.ndarray, A: int, B: int, outer: int, inner: int, c1: float, c2: float,
                 a: float, u: int, v: int, wmode: int, x: np.ndarray, w: np.ndarray,
                 edge_crossings: bool = True) -> np.ndarray:
    """Shadowed view factors of the partially visible pairs ``rest`` (flat ``i * n2 + j``).

    Parameters
    ----------
    rest : ndarray of int64
        Flat pair indices (emitter patch ``i``, receiver patch ``j``).
    n2 : int
        Number of receiver patches.
    lo1, hi1, lo2, hi2 : ndarray, shape (n, 3)
        Patch boxes of the emitter and receiver grids, m.
    A, B : int
        Emitter and receiver normal axes.
    outer, inner : int
        Integration axes on the emitter (as ``_general_shadow_split``).
    c1, c2 : float
        Emitter and receiver plane coordinates, m.
    a : float
        Half side of the cube, m.
    u, v : int
        In-plane axes of the receiver.
    wmode : int
        Emitter normal: 0 the receiver normal, 1 / 2 its first / second in-plane axis.
    x, w : ndarray
        Gauss–Legendre nodes and weights on ``[0, 1]``.
    edge_crossings : bool
        Also split the outer axis where a kink line crosses an inner edge of the emitter
        (the quadrature of ``lpf.force_block`` versions 1 and 2); see
        :func:`~ltpda_py.lpf.viewfactors.shadow_quadrature._general_shadow_split`.

    Returns
    -------
    ndarray, shape (len(rest),)
        ``F`` hidden by the cube for each pair (dimensionless).
    """
    out = np.empty(rest.shape[0])
    _split_shadow(np.ascontiguousarray(rest, dtype=np.int64), int(n2), np.ascontiguousarray(lo1),
                  np.ascontiguousarray(hi1), np.ascontiguousarray(lo2), np.ascontiguousarray(hi2),
                  int(A), int(B), int(outer), int(inner), float(c1), float(c2), float(a), int(u),
                  int(v), int(wmode), np.ascontiguousarray(x, dtype=float),
                  np.ascontiguousarray(w, dtype=float), bool(edge_crossings), out)
    return out
