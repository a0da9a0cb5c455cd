"""Face grids and the exact unobstructed view factors between all patches of two faces.

Exchange between whole tensor-product grids of rectangles ("face grids"): every wall or
face of the cavity is one grid, so a block of view factors between two faces is computed
at once from tables of the corner function (exact, :func:`grid_view_factors`); obstruction
by the cube is then applied to the EH–EH blocks (:mod:`.grid_obstruction`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...core.kernel_gate import use_compiled
from ..geometry import IN_PLANE_AXES as _IN_PLANE
from . import _grid_kernel
from .rectangles import _phi

__all__ = ["FaceGrid", "grid_view_factors"]

#: Difference, sign, transpose-add, divide and clip with the compiled kernel
#: (:mod:`._grid_kernel`: the same bits as the numpy code below, one pass over the block
#: instead of about nine over a gathered 4-D table); False: numpy (also without numba, and
#: while ``ltpda run`` defers the kernel's compilation).
_USE_GRID_KERNEL: bool = True
_GRID_KERNEL = "ltpda_py.lpf.viewfactors._grid_kernel:_accumulate"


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
    area1 = np.outer(np.diff(g1.bu), np.diff(g1.bv)).reshape(-1, 1)
    compiled = (_USE_GRID_KERNEL and _grid_kernel.HAVE_NUMBA
                and use_compiled(_GRID_KERNEL))  # False while ltpda run defers its compilation
    if compiled:
        # every element is written by the first pair (acc is not read then); the last pair
        # divides by the denominator computed as the numpy code does, and clips
        acc = np.empty((n1u * n1v, n2u * n2v))
        denom = (2.0 * np.pi * area1).ravel()
    else:
        acc = np.zeros((n1u, n1v, n2u, n2v))
    if a1 == a2:
        d2 = (g1.plane - g2.plane) ** 2
        pairs = [(u1, v1), (v1, u1)]
    else:
        pairs = [(3 - a1 - a2, None)]
    for n, (t, w) in enumerate(pairs):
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
        sign = -_edge_sign(t, w1, a1, g1.nsign) * _edge_sign(t, w2, a2, g2.nsign)
        if compiled:
            _grid_kernel.accumulate(tab, it, iw, sign, u1 == t, u2 == t, n == 0, n == len(pairs) - 1,
                                    denom, acc)
            continue
        d = _diff4(tab[it[:, :, None, None], iw[None, None, :, :]])  # (t1, t2, w1, w2)
        d *= sign
        o1 = (0, 2) if u1 == t else (2, 0)
        o2 = (1, 3) if u2 == t else (3, 1)
        acc += d.transpose(o1 + o2)
    if compiled:
        return acc
    return np.clip(acc.reshape(n1u * n1v, n2u * n2v) / (2.0 * np.pi * area1), 0.0, None)
