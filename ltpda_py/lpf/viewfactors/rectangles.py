"""Closed-form view factors between axis-aligned rectangles (no obstruction).

**Analytic view factors** (:func:`rectangle_view_factors`): the contour-integral (Stokes)
form :math:`A_k F_{kj} = \\frac{1}{2\\pi}\\oint\\oint \\ln r\\; d\\mathbf s_k\\cdot d\\mathbf s_j`
(Sparrow; the "corner formula" superposition of Gross, Spindler & Hahne 1981 is the same
result written per corner).  For axis-aligned rectangles only parallel edge pairs
contribute; each contributes a closed-form double integral of ``ln r`` over two collinear
intervals, so parallel *and* perpendicular rectangles with arbitrary offsets are covered by
one vectorised routine (exact for any pair that is unobstructed and entirely in front of
each other; touching edges are fine).  The purely polynomial part of the antiderivative
cancels exactly over a closed contour and is dropped, which limits cancellation error.

:func:`view_factor_parallel` and :func:`view_factor_perpendicular` are the scalar
conveniences for one pair.  The same corner function :func:`_phi` evaluated on whole face
grids at once is :mod:`.grids`.
"""

from __future__ import annotations

import numpy as np
from scipy.special import xlogy

__all__ = ["rectangle_view_factors", "view_factor_parallel", "view_factor_perpendicular"]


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
