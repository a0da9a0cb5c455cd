"""The radiosity mesh: conforming, mirror-symmetric sub-patches of the cavity faces.

Radiosity is piecewise constant on rectangular sub-patches independent of the temperature
facets; every face is a tensor-product :class:`~ltpda_py.lpf.viewfactors.FaceGrid` whose
break points include the facet edges, 0 and (on the EH walls) the projected TM edges.  The
``"graded"`` map (default), its refinement ``refine = M`` and why the gains then expand in
even powers of ``1/M`` are described in :mod:`ltpda_py.lpf.exchange` ("Discretisation").
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import FACES, SURFACES, Geometry
from ..viewfactors import FaceGrid
from .symmetry import _GROUP

__all__ = ["DEFAULT_GRADING", "DEFAULT_H", "RadiosityMesh", "build_mesh"]

#: Default base radiosity-mesh size ``h``, m (refined by the factors :data:`DEFAULT_LEVELS`).
DEFAULT_H: float = 1.2e-2
#: Default spacing of the radiosity mesh (``lpf.force_block`` version 3; version 2: ``"graded"``).
DEFAULT_GRADING: str = "blended"
#: Weight of the smoothstep map ``s²(3 − 2s)`` in the ``"blended"`` grading (the rest is the
#: ``"graded"`` map ``1 − (1 − s)²``): the cells next to the facet edge at the start of the
#: graded interval are ``1 − β`` times the graded map's, those in the middle larger
#: (docs/performance.md, "Force gains": the torque entries extrapolate better).
BLEND: float = 0.3


# --------------------------------------------------------------------------------- mesh
@dataclass(frozen=True, eq=False)
class RadiosityMesh:
    """Conforming radiosity mesh of sub-patches (read-only arrays).

    Attributes
    ----------
    geometry : Geometry
    h : float
        Mesh size parameter, m (see :func:`build_mesh`).
    grading : str
        ``"graded"``, ``"blended"``, ``"uniform"`` or ``"cosine"``.
    level, refine : int
        All cell counts are ``refine · 2**level`` times those of ``level=0, refine=1``.
    lo, hi : ndarray, shape (ns, 3)
        Sub-patch corners, m.
    normal : ndarray, shape (ns, 3)
        Unit normals into the gap.
    centre : ndarray, shape (ns, 3)
        Centroids, m.
    area : ndarray, shape (ns,)
        Areas, m².
    is_tm : ndarray of bool, shape (ns,)
    facet : ndarray of int, shape (ns,)
        Index of the temperature facet (geometry numbering) containing each sub-patch.
    mirror : ndarray of int, shape (8, ns)
        ``mirror[g, s]`` is the image of sub-patch ``s`` under the mirrors in bit mask ``g``.
    reps : ndarray of int
        One sub-patch per mirror orbit (the one with all centre coordinates > 0): the
        positive quadrants of the +X, +Y, +Z faces, EH first.
    grids : tuple of FaceGrid
        The 12 face grids (EH +X … −Z, then TM), sub-patches numbered face by face.
    face_start : ndarray of int, shape (13,)
        First sub-patch of each face (and the total).
    """

    geometry: Geometry
    h: float
    grading: str
    level: int
    refine: int
    lo: np.ndarray
    hi: np.ndarray
    normal: np.ndarray
    centre: np.ndarray
    area: np.ndarray
    is_tm: np.ndarray
    facet: np.ndarray
    mirror: np.ndarray
    reps: np.ndarray
    grids: tuple = field(repr=False, default=())
    face_start: np.ndarray = field(repr=False, default=None)

    @property
    def size(self) -> int:
        """Number of sub-patches."""
        return len(self.area)

    @property
    def n_rep_eh(self) -> int:
        """Number of EH orbit representatives (they come first in ``reps``)."""
        return int(np.count_nonzero(~self.is_tm[self.reps]))


def _split(a: float, b: float, k: int, grading: str) -> np.ndarray:
    """``k`` cells on ``[a, b]`` (uniform or cosine), break points without ``a``."""
    s = np.arange(1, k + 1) / k
    if grading == "cosine":
        s = 0.5 * (1.0 - np.cos(np.pi * s))
        s[-1] = 1.0
    return a + (b - a) * s


def _cells(length: float, h: float, factor: float = 1.0) -> int:
    return max(1, math.ceil(factor * length / h - 1e-6))


def _half_axis(edges: np.ndarray, a: float, length: float, eh: bool, h: float, grading: str,
               fac: int) -> np.ndarray:
    """Break points on ``[0, length]`` of one half axis of a face.

    ``edges`` are the temperature-facet edges, ``a`` the TM half side; EH walls (``eh``)
    extend beyond ``a`` by one gap.
    """
    tiny = 1e-9 * length
    fixed = np.unique(np.concatenate([[0.0], edges[edges > tiny], [length]]))
    if grading in ("uniform", "cosine"):
        pts = fixed if not eh else np.unique(np.concatenate([fixed, [a]]))
        out = [pts[:1]]
        for lo, hi in itertools.pairwise(pts):
            out.append(_split(lo, hi, _cells(hi - lo, h) * fac, grading))
        return np.concatenate(out)
    if grading not in ("graded", "blended"):
        raise ValueError(f"grading must be 'graded', 'blended', 'uniform' or 'cosine', got {grading!r}")
    out = [np.zeros(1)]
    main = np.concatenate([[0.0], fixed[(fixed > tiny) & (fixed < a - tiny)], [a]])
    for lo, hi in itertools.pairwise(main):
        if hi < a - tiny:
            out.append(_split(lo, hi, _cells(hi - lo, h) * fac, "uniform"))
            continue
        # last interval before the (projected) TM edge: x = a - (a - lo) (1 - s)^2
        k = max(2, _cells(hi - lo, h, 2.0)) * fac
        if grading == "graded":
            out.append(hi - (hi - lo) * (1.0 - np.arange(1, k + 1) / k) ** 2)
        else:  # blended: a part of the smoothstep map, smaller cells next to the facet edge lo
            s = np.arange(1, k + 1) / k
            out.append(lo + (hi - lo) * (BLEND * s * s * (3.0 - 2.0 * s) + (1.0 - BLEND) * (1.0 - (1.0 - s) ** 2)))
    if eh:  # the strip beyond the projection: x = a + g s^2
        band = np.concatenate([[a], fixed[fixed > a + tiny]])
        for lo, hi in itertools.pairwise(band):
            if lo > a + tiny:
                out.append(_split(lo, hi, _cells(hi - lo, h) * fac, "uniform"))
                continue
            k = max(2, _cells(hi - lo, h, 4.0)) * fac
            out.append(lo + (hi - lo) * (np.arange(1, k + 1) / k) ** 2)
    pts = np.concatenate(out)
    pts[-1] = length
    return pts


def _graded_count(geometry: Geometry, h: float) -> int:
    """Cells of the graded interval of a TM face half axis (sets the Richardson ratio)."""
    a = geometry.half
    e = geometry.face_extent("TM", "+X")[1]
    inner = e[(e > 1e-9 * a) & (e < a * (1 - 1e-9))]
    lo = inner.max() if inner.size else 0.0
    return max(2, _cells(a - lo, h, 2.0))


@functools.lru_cache(maxsize=16)
def build_mesh(
    geometry: Geometry,
    h: float = DEFAULT_H,
    grading: str = DEFAULT_GRADING,
    level: int = 0,
    refine: int = 1,
) -> RadiosityMesh:
    """Build the conforming, mirror-symmetric radiosity mesh.

    Parameters
    ----------
    geometry : Geometry
    h : float
        Mesh size, m (> 0).  ``"uniform"`` / ``"cosine"``: each interval between break points
        (facet edges, 0, ``±side/2``) of length ``L`` gets ``ceil(L / h)`` cells.
        ``"graded"``: the interval ``[b, a]`` between the last facet edge ``b`` (0 for the
        default 2 × 2 facets) and the (projected) TM edge ``a`` gets ``k = ceil(2 (a − b)/h)``
        cells at ``x = a − (a − b)(1 − i/k)²`` (largest cell ≈ ``h`` next to ``b``, smallest
        ``(a − b)/k²`` next to the edge), other facet intervals ``ceil(L/h)`` uniform cells,
        and the strips of the EH walls beyond the projection (one gap ``g`` wide)
        ``ceil(4 g/h)`` cells at ``a + g (i/k)²``.
    grading : {"graded", "blended", "uniform", "cosine"}
        See ``h``; ``"cosine"`` is uniform with cosine (Chebyshev–Lobatto) spacing.
        ``"blended"``: as ``"graded"`` with the graded interval's map
        ``x = b + (a − b) (β s²(3 − 2s) + (1 − β)(1 − (1 − s)²))``, β = :data:`BLEND`: the
        cells next to the facet edge ``b`` are ``1 − β`` times as large (the same cell counts;
        the default since session 8: with levels (2, 3, 4) its worst torque is 0.79–0.84e-4
        of the largest against the limit of fine meshes of both gradings, where ``"graded"``
        is at 1.1–1.3e-4, docs/performance.md).
    level : int
        Refinement level (>= 0): all cell counts times ``2**level`` (nested meshes).
    refine : int
        Further integer multiplier (>= 1) of all cell counts: meshes with the same ``h``
        and different ``refine`` subdivide the same graded map uniformly in its parameter,
        which is what makes Richardson extrapolation in ``1/refine`` clean.
    """
    if isinstance(h, (bool, np.bool_)) or not (isinstance(h, (int, float)) and np.isfinite(h) and h > 0):
        raise ValueError(f"h (radiosity mesh size, m) must be a finite number > 0, got {h!r}")
    if grading not in ("graded", "blended", "uniform", "cosine"):
        raise ValueError(f"grading must be 'graded', 'blended', 'uniform' or 'cosine', got {grading!r}")
    if isinstance(level, bool) or not isinstance(level, (int, np.integer)) or level < 0:
        raise ValueError(f"level must be an int >= 0, got {level!r}")
    if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or refine < 1:
        raise ValueError(f"refine must be an int >= 1, got {refine!r}")
    h = float(h)
    mult = int(refine) * 2 ** int(level)
    a = geometry.half
    n = geometry.n
    grids, starts = [], [0]
    los, his, nrm, fac, tm = [], [], [], [], []
    for si, surf in enumerate(SURFACES):
        for fi, face in enumerate(FACES):
            axis = "XYZ".index(face[1])
            sign = 1.0 if face[0] == "+" else -1.0
            plane, ue, ve = geometry.face_extent(surf, face)
            bks = []
            for e in (ue, ve):
                pos = _half_axis(e, a, float(e[-1]), surf == "EH", h, grading, mult)
                bks.append(np.concatenate([-pos[::-1], pos[1:]]))
            bu, bv = bks
            nu, nv = len(bu) - 1, len(bv) - 1
            iu = np.clip(np.searchsorted(ue, 0.5 * (bu[:-1] + bu[1:])) - 1, 0, n - 1)
            iv = np.clip(np.searchsorted(ve, 0.5 * (bv[:-1] + bv[1:])) - 1, 0, n - 1)
            nsign = sign if surf == "TM" else -sign
            grid = FaceGrid(axis, float(plane), nsign, bu, bv)
            grids.append(grid)
            lo, hi = grid.boxes()
            los.append(lo)
            his.append(hi)
            nvec = np.zeros(3)
            nvec[axis] = nsign
            nrm.append(np.repeat(nvec[None, :], nu * nv, axis=0))
            base = (si * 6 + fi) * n * n
            fac.append((base + iu[:, None] * n + iv[None, :]).ravel())
            tm.append(np.full(nu * nv, surf == "TM"))
            starts.append(starts[-1] + nu * nv)
    lo = np.concatenate(los)
    hi = np.concatenate(his)
    normal = np.concatenate(nrm)
    centre = 0.5 * (lo + hi)
    ext = hi - lo
    ax = np.argmax(np.abs(normal), axis=1)
    ext[np.arange(len(ax)), ax] = 1.0
    area = np.prod(ext, axis=1)
    # mirror maps from the grid structure (break points are symmetric about 0)
    mirror = np.empty((8, len(area)), dtype=np.int64)
    for g in _GROUP:
        for k, grid in enumerate(grids):
            si, fi = divmod(k, 6)
            axis = grid.axis
            flip = (g >> axis) & 1
            k2 = si * 6 + (fi ^ 1 if flip else fi)
            nu, nv = grid.shape
            iu = np.arange(nu)[::-1] if (g >> grid.uv[0]) & 1 else np.arange(nu)
            iv = np.arange(nv)[::-1] if (g >> grid.uv[1]) & 1 else np.arange(nv)
            mirror[g, starts[k] : starts[k + 1]] = (starts[k2] + iu[:, None] * nv
                                                    + iv[None, :]).ravel()
    reps = np.flatnonzero(np.all(centre > 0, axis=1))
    mesh = RadiosityMesh(
        geometry=geometry, h=h, grading=grading, level=int(level), refine=int(refine), lo=lo, hi=hi,
        normal=normal, centre=centre, area=area, is_tm=np.concatenate(tm),
        facet=np.concatenate(fac), mirror=mirror, reps=reps, grids=tuple(grids),
        face_start=np.array(starts),
    )
    for name in ("lo", "hi", "normal", "centre", "area", "is_tm", "facet", "mirror", "reps",
                 "face_start"):
        getattr(mesh, name).flags.writeable = False
    if len(reps) * 8 != len(area):
        raise RuntimeError("radiosity mesh is not mirror-symmetric with free orbits")
    return mesh
