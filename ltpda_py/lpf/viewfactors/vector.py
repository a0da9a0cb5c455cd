"""Vector and moment view factors: the momentum and torque that radiation carries to the TM.

**Vector and moment view factors** (:func:`vector_moment_view_factors`).  For *parallel*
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

:func:`rect_to_cube_vector_view_factors` (used by the radiosity assembly) integrates the
closed-form point-to-face vector view factors (:func:`point_vector_view_factors`) over
each EH patch against all visible faces of the cube at once.
"""

from __future__ import annotations

import numpy as np

from ..geometry import IN_PLANE_AXES as _IN_PLANE
from .quadrature import _kernel, gauss_rectangle
from .rectangles import _as_rects, rectangle_view_factors

__all__ = ["point_vector_view_factors", "rect_to_cube_vector_view_factors",
           "vector_moment_view_factors"]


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
