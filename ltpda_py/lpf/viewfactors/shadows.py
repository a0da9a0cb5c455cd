"""The shadow of the cube seen from a point: its outline and the view factor it hides.

From an emitter point ``p`` the cube ``|x| < a`` casts, on a receiver plane, a shadow that is
the convex hull of two homothetic images of the cube's cross-section, i.e. the intersection
of their bounding box (:func:`_slab_scales`, :func:`_shadow_bounds`) with the cone from
``p`` through the cross-section; :func:`shadowed_point_view_factors` clips the receiver
rectangle to it (:func:`_clip_halfplane`) and integrates it with Lambert's polygon formula
(:func:`_lambert`).  :func:`_shadow_events` gives the kink functions of that view factor
along lines of emitter points, which the quadrature in :mod:`.shadow_quadrature` splits at.

Compiled kernels: with numba available (and :data:`_USE_KERNEL` true) the per-point work
runs in :mod:`ltpda_py.lpf._vf_kernel`; the numpy code here is the fallback and the
reference the tests compare the kernels against.
"""

from __future__ import annotations

import numpy as np

from .._vf_kernel import HAVE_NUMBA, shadow_events
from .._vf_kernel import shadowed_point_view_factors as _shadowed_kernel
from ..geometry import IN_PLANE_AXES as _IN_PLANE

__all__ = ["shadowed_point_view_factors"]

#: Classify EH–EH pairs with the compiled kernel when numba is available (tests compare both).
_USE_KERNEL: bool = True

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


def _shadow_interval(pb, pw, c2, a):
    """Shadow ``[lo, hi]`` on the line ``x_B = c2`` (coordinate ``w``) of the square
    ``|x_B|, |x_w| < a`` seen from 2-D points ``(pb, pw)``; ``has`` false if none."""
    has, inf, smin, smax = _slab_scales(pb, c2, a)
    lo, hi = _shadow_bounds(pw, a, inf, smin, smax)
    return lo, hi, has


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
