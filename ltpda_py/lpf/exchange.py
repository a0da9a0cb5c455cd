"""Radiative / molecular exchange in the TM–EH gap and the linearised force-gain matrices.

Physics (PHYSICS.md, "Multi-reflection, vectorially")
-----------------------------------------------------
Surfaces are grey and diffuse; radiosity (power leaving a patch, W) obeys
``J = E + diag(ρ) Fᵀ J``.  The momentum rate on a TM patch ``j`` is
``P_j = (1/c) [Σ_k J_k U_kj − (2/3) J_j n_j]`` (incident momentum delivered to the patch hit,
recoil 2/3 of the outgoing diffuse power / c), and the torque about the TM centre uses the
moment view factors ``M_kj`` and the patch centroid for the recoil.  Where ``ε + ρ < 1`` the
rest of the incident flux leaves the model after delivering its momentum.  Linearised about
``T0``: radiation pressure emits ``dE_i = 4 ε_i σ T0³ A_i dT_i``; the radiometer effect
(free-molecular gas, accommodation model) 'emits' ``α_i A_i dT_i`` with ``α = 1 − ρ`` and the
momentum scale is chosen so that two infinite parallel plates give PHYSICS.md Eq. 3,
``F/ΔT = p A / (4 T0)`` — i.e. the factor ``1/c`` is replaced by ``3 p / (8 T0)``.  The
paper's literal variant (``variant="paper_equivalent_emissivity"``) weights the emission by
the Table-3 'equivalent emissivities' instead (with the same momentum scale), which for two
plates gives ``ε_w (1+ρ_t)/(1−ρ_w ρ_t)`` times Eq. 3 (0.25 for an EH wall with the Table-3
values) and does not keep a uniformly heated cavity locally force-free.

Gain matrices are ``6 × N_facets``: rows ``F_x, F_y, F_z`` (N/K) and ``τ_x, τ_y, τ_z`` (N·m/K,
about the TM centre) per kelvin of each temperature facet (EH and TM facets alike).

Discretisation (modelling / numerical choices)
----------------------------------------------
With ρ ≈ 0.95–0.98 radiation bounces tens of times and stays within a diffusion length
(≈ 1 cm) of where it was emitted, so radiosity is far from uniform over a 23 mm temperature
facet.  The exchange is solved by a Galerkin method with piecewise-constant radiosity on a
*radiosity mesh* of rectangular sub-patches, independent of the temperature facets, with
exact patch-to-patch view factors (:mod:`ltpda_py.lpf.viewfactors`).  Every face of the
cavity is a tensor-product grid whose break points include the temperature-facet edges, 0
(so that each mirror orbit has 8 members) and, on the EH walls, the projections ``±side/2``
of the TM edges.

Where the error of that method comes from:

* a smooth error from the diffusion profile of radiosity in the interior of the faces;
* a boundary layer on the EH walls near the projected TM edges: a wall point just inside
  the projection sees, round the TM edge, a part of the perpendicular wall that grows like
  ``g_1 g_2 / Y`` with its distance ``Y`` from the edge, so radiosity changes over
  ``g_1 g_2 / side`` ≈ 0.25–0.5 mm;
* the strips of the EH walls beyond the TM projection ("bands", one gap wide) and the TM
  face edges.

The mesh (``grading="graded"``, default) is a fixed map of a uniform parameter grid: on each
half axis, uniform cells of about ``h`` between facet edges, a quadratic grading
``x = a − (a − b)(1 − s)²`` on the last interval before a (projected) TM edge ``a`` and
``x = a + g s²`` across the band of width ``g``.  ``refine = M`` divides every parameter
cell into ``M`` (so all cells shrink together and no cell count is re-rounded), and then the
gains expand in even powers of the parameter spacing, ``G(M) = G∞ + c₁ M⁻² + c₂ M⁻⁴ + …``
(measured: observed order 1.9–2.0 from ``M = 2…6``; three-level fits with exponents
(2, 4) agree from ``M = (2, 3, 4)`` and from ``(4, 5, 6)`` to 2e-5 of the largest force and
1.5e-4 of the largest torque, whereas (2, 3) or (1.5, 2) do not).  The default gains are
the Richardson extrapolation over ``M = (2, 3, 4)`` of the base mesh ``h = 12 mm``
(:data:`DEFAULT_LEVELS`, :data:`DEFAULT_H`), which removes the ``M⁻²`` and ``M⁻⁴`` terms;
:func:`gain_estimate` returns it with the level gains and a (conservative) error estimate.
It agrees with the independent Monte-Carlo tracer (:mod:`.montecarlo`) within its
statistical error (4e-4 with 1e7 rays per facet).  ``grading="uniform"`` (``ceil(L/h)``
equal cells between break points, the straightforward mesh) and ``"cosine"`` are kept for
comparison.

Operators and solution (numerical choices)
------------------------------------------
* **Assembly by face pairs**: the unobstructed view factors of all patch pairs of two faces
  come at once from a table of the corner function (exact, see
  :func:`~ltpda_py.lpf.viewfactors.grid_view_factors`); the EH–EH blocks are then corrected
  for the shadow of the TM (exact classification and closed-form-in-one-direction
  integration for the "prism" pairs, kink-split Gauss–Legendre for the rest; closure
  ``Σ_j F_kj = 1`` then holds to ~1e-5 without any correction, better on finer meshes).  The TM momentum and moment
  per unit power of each EH patch come from closed-form point-to-face vector view factors
  integrated over the patch (:func:`~ltpda_py.lpf.viewfactors.rect_to_cube_vector_view_factors`).
* **Compiled kernels**: the per-pair shadow geometry (classification of visible / blocked /
  partial pairs, kink functions, shadowed point view factors) runs in numba
  (:mod:`ltpda_py.lpf._vf_kernel`; the numpy code is the fallback and the tests compare
  the two); the face pairs are spread over threads (``_ASSEMBLY_THREADS``) and folded onto
  the symmetry blocks there.  Measured: both effects' default gains in ≈ 7 s on 2 cores
  (``benchmarks/bench_lpf_gains.py``).
* **Symmetry** (``solver="symmetric"``, default): the cavity is invariant under the three
  coordinate mirrors (group Z₂³).  Only the rows of the EH patches with all centre
  coordinates > 0 (one per orbit) are assembled, directly into the 8 symmetry-adapted
  blocks; each output (F_x … τ_z) transforms by one character, so only its block is needed
  (6 of 8).
* **Elimination of the TM**: TM patches only see the EH, so ``J_TM = E_TM + ρ_TM P J_EH``
  is substituted; the optics-free product ``P D⁻¹ Pᵀ`` is shared by both effects and cached.
  With reciprocity the remaining EH system is ``D_E (D_E⁻¹ − ρ_EH (M + ρ_TM Q))`` with ``M``,
  ``Q`` symmetric, so each block is solved by one Cholesky factorisation.
* **Adjoint**: one solve per output gives the output's row of the gain matrix for all 48
  facets at once.
* ``solver="full"`` assembles the whole dense ``F`` from the same face-pair blocks and
  solves the full radiosity system (for checks); the pairwise assembly of the first version
  (one analytic view factor per pair, Gauss visible fractions, closure by Sinkhorn) is kept
  as ``assembly="pairwise"`` with ``solver="full"`` for benchmarking only.
* Operators are cached per ``(mesh, solver, ...)`` in-process (``functools.lru_cache``;
  ``Geometry`` and ``RadiosityMesh`` are hashable), so the two effects and repeated calls
  share them.
"""

from __future__ import annotations

import functools
import itertools
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.linalg
from scipy.constants import c as SPEED_OF_LIGHT
from scipy.constants import sigma as STEFAN_BOLTZMANN

from .geometry import FACES, SURFACES, Geometry, SurfaceOptics
from .viewfactors import (
    FaceGrid,
    grid_view_factors,
    obstructed_grid_view_factors,
    obstructed_view_factors,
    rect_to_cube_vector_view_factors,
    rectangle_view_factors,
    vector_moment_view_factors,
)

__all__ = [
    "DEFAULT_GRADING",
    "DEFAULT_H",
    "DEFAULT_LEVELS",
    "EH_OPTICS",
    "TM_OPTICS",
    "ExchangeOperators",
    "GainEstimate",
    "RadiosityMesh",
    "build_mesh",
    "exchange_gains",
    "exchange_operators",
    "gain_estimate",
    "radiation_pressure_gains",
    "radiometer_gains",
]

#: Default base radiosity-mesh size ``h``, m (refined by the factors :data:`DEFAULT_LEVELS`).
DEFAULT_H: float = 1.2e-2
#: Refinement multipliers of the default Richardson extrapolation.
DEFAULT_LEVELS: tuple[int, ...] = (2, 3, 4)
#: Paper Table 2 optics (radiation pressure): TM and EH.
TM_OPTICS: SurfaceOptics = SurfaceOptics(0.02, 0.98)
EH_OPTICS: SurfaceOptics = SurfaceOptics(0.05, 0.95)
#: Default spacing of the radiosity mesh.
DEFAULT_GRADING: str = "graded"

#: Threads used to assemble the face-pair blocks (the machine's cores, at most 4).
_ASSEMBLY_THREADS: int = max(1, min(4, os.cpu_count() or 1))

_GROUP = np.arange(8)  # bit c set: mirror x_c -> -x_c
#: Character (bit mask of the mirrors that flip its sign) of F_x, F_y, F_z, τ_x, τ_y, τ_z.
_CHI_OUT = (1, 2, 4, 6, 5, 3)


def _signs(g: int) -> np.ndarray:
    return np.array([-1.0 if (g >> c) & 1 else 1.0 for c in range(3)])


def _char(chi: int, g: int) -> float:
    """Character χ(g) = (−1)^popcount(χ & g) of the group Z₂³."""
    return -1.0 if bin(chi & g).count("1") % 2 else 1.0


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
        ``"graded"``, ``"uniform"`` or ``"cosine"``.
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
    if grading != "graded":
        raise ValueError(f"grading must be 'graded', 'uniform' or 'cosine', got {grading!r}")
    out = [np.zeros(1)]
    main = np.concatenate([[0.0], fixed[(fixed > tiny) & (fixed < a - tiny)], [a]])
    for lo, hi in itertools.pairwise(main):
        if hi < a - tiny:
            out.append(_split(lo, hi, _cells(hi - lo, h) * fac, "uniform"))
            continue
        # last interval before the (projected) TM edge: x = a - (a - lo) (1 - s)^2
        k = max(2, _cells(hi - lo, h, 2.0)) * fac
        out.append(hi - (hi - lo) * (1.0 - np.arange(1, k + 1) / k) ** 2)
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
    grading : {"graded", "uniform", "cosine"}
        See ``h``; ``"cosine"`` is uniform with cosine (Chebyshev–Lobatto) spacing.
    level : int
        Refinement level (>= 0): all cell counts times ``2**level`` (nested meshes).
    refine : int
        Further integer multiplier (>= 1) of all cell counts: meshes with the same ``h``
        and different ``refine`` subdivide the same graded map uniformly in its parameter,
        which is what makes Richardson extrapolation in ``1/refine`` clean.
    """
    if not (isinstance(h, (int, float)) and np.isfinite(h) and h > 0):
        raise ValueError(f"h (radiosity mesh size, m) must be a finite number > 0, got {h!r}")
    if grading not in ("graded", "uniform", "cosine"):
        raise ValueError(f"grading must be 'graded', 'uniform' or 'cosine', got {grading!r}")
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


# ------------------------------------------------------------------------ operators
@dataclass(frozen=True, eq=False)
class ExchangeOperators:
    """Optics-independent exchange operators on a radiosity mesh.

    Attributes
    ----------
    mesh : RadiosityMesh
    solver : {"symmetric", "full"}
    rows : ndarray of int
        Sub-patches whose view-factor rows were assembled (EH orbit representatives, or
        all sub-patches).
    F : ndarray, shape (ns, ns) or None
        Full view-factor matrix (``solver="full"`` only).
    W : ndarray, shape (ns, 6) or (n_rep_eh, 6)
        Momentum × c (N s / J · c = dimensionless) and moment × c (m) delivered to the TM
        per unit power leaving each EH sub-patch (zero for TM patches); for the symmetric
        solver for the EH representatives only.
    raw_closure_error : float
        ``max_k |Σ_j F_kj − 1|`` over the assembled rows (no correction is applied by the
        face-grid assembly).
    blocks : dict
        Symmetric solver: per character ``χ``, the symmetric matrices ``M`` and ``Q`` and the
        coupling ``P`` (EH reps × TM reps) of the module notes.
    timings : dict
        Seconds spent in assembly, obstruction, vector view factors and products.
    """

    mesh: RadiosityMesh
    rows: np.ndarray
    F: np.ndarray | None
    W: np.ndarray
    raw_closure_error: float = float("nan")
    solver: str = "symmetric"
    blocks: dict = field(default_factory=dict, repr=False)
    timings: dict = field(default_factory=dict, repr=False)


def _face_pair_blocks(mesh: RadiosityMesh, emitters, n_prism: int, n_general: int,
                      skip=frozenset(), post=None):
    """Yield ``(k1, rows, k2, cols, block)``: view factors from (a quadrant of) face ``k1``
    to face ``k2`` for every pair of faces that see each other, except the ``(k1, k2)`` in
    ``skip``; ``emitters`` lists ``(k1, quadrant)``.  With ``post``, yield
    ``post(k1, rows, k2, cols, block)`` instead (computed in the worker threads)."""
    a = mesh.geometry.half
    grids = mesh.grids
    tasks = []
    for k1, quadrant in emitters:
        g1 = grids[k1]
        nu1, nv1 = g1.shape
        iu0 = int(np.searchsorted(g1.bu, 0.0)) if quadrant else 0
        iv0 = int(np.searchsorted(g1.bv, 0.0)) if quadrant else 0
        base1 = g1._replace(bu=g1.bu[iu0:], bv=g1.bv[iv0:])
        iu_all = np.arange(iu0, nu1)
        iv_all = np.arange(iv0, nv1)
        tm1 = k1 >= 6
        for k2, g2 in enumerate(grids):
            if k2 == k1 or (tm1 and k2 >= 6) or (k1, k2) in skip:
                continue
            A, B = g1.axis, g2.axis
            c1, c2, s1, s2 = g1.plane, g2.plane, g1.nsign, g2.nsign
            e1, ju, jv = base1, iu_all, iv_all
            r2 = g2
            ku = np.arange(g2.shape[0])
            kv = np.arange(g2.shape[1])
            if A == B:
                if not (s1 * (c2 - c1) > 0 and s2 * (c1 - c2) > 0):
                    continue
            else:
                # emitter part in front of the receiver plane and vice versa
                b = e1.breaks(B)
                sel = np.flatnonzero(s2 * (0.5 * (b[:-1] + b[1:]) - c2) > 0)
                if sel.size == 0:
                    continue
                e1 = e1.with_breaks(B, b[sel[0] : sel[-1] + 2])
                if B == g1.uv[0]:
                    ju = iu_all[sel]
                else:
                    jv = iv_all[sel]
                b = r2.breaks(A)
                sel = np.flatnonzero(s1 * (0.5 * (b[:-1] + b[1:]) - c1) > 0)
                if sel.size == 0:
                    continue
                r2 = r2.with_breaks(A, b[sel[0] : sel[-1] + 2])
                if A == g2.uv[0]:
                    ku = ku[sel]
                else:
                    kv = kv[sel]
            rows = (mesh.face_start[k1] + ju[:, None] * nv1 + jv[None, :]).ravel()
            cols = (mesh.face_start[k2] + ku[:, None] * g2.shape[1] + kv[None, :]).ravel()
            tasks.append((k1, rows, k2, cols, e1, r2, not tm1 and k2 < 6))

    def block(task):
        k1, rows, k2, cols, e1, r2, obstructed = task
        blk = grid_view_factors(e1, r2)
        if obstructed:
            blk = obstructed_grid_view_factors(e1, r2, a, blk, n_prism=n_prism,
                                               n_general=n_general)
        return (k1, rows, k2, cols, blk) if post is None else post(k1, rows, k2, cols, blk)

    # The face pairs are independent; numpy releases the GIL in the large array
    # operations, so two threads overlap well.  ``map`` keeps the task order, so the
    # accumulation (and the result) is the same bit for bit with any number of workers.
    workers = min(_ASSEMBLY_THREADS, len(tasks)) or 1
    if workers == 1:
        yield from map(block, tasks)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        yield from pool.map(block, tasks)


def _w_rule(mesh: RadiosityMesh) -> int:
    return 8


@functools.lru_cache(maxsize=8)
def exchange_operators(
    mesh: RadiosityMesh,
    solver: Literal["symmetric", "full"] = "symmetric",
    *,
    assembly: Literal["grid", "pairwise"] = "grid",
    n_prism: int = 3,
    n_general: int = 2,
    ng: int = 8,
    enforce_closure: bool = False,
) -> ExchangeOperators:
    """Assemble the exchange operators on a radiosity mesh (cached in-process).

    Parameters
    ----------
    mesh : RadiosityMesh
    solver : {"symmetric", "full"}
        Symmetry-adapted blocks from the orbit representatives (default), or the full
        dense view-factor matrix.
    assembly : {"grid", "pairwise"}
        Face-pair assembly with exact obstruction (default), or the first version's
        pair-by-pair assembly (``solver="full"`` only; for benchmarking).
    n_prism, n_general : int
        Gauss points per piece for partially visible EH–EH pairs (see
        :func:`~ltpda_py.lpf.viewfactors.obstructed_grid_view_factors`).  The pieces are
        split at the kinks of the integrand; with the defaults (3, 2) the rows close to
        ~1e-5 (1e-3 with ``n_general=1``), and (6, 2) changes the gains by < 1e-9.
    ng : int
        Gauss points per axis for the TM momentum of each EH patch.
    enforce_closure : bool
        Pairwise assembly only: rescale the approximate obstructed view factors so that
        closure holds (symmetric Sinkhorn iteration).
    """
    if solver not in ("symmetric", "full"):
        raise ValueError(f"solver must be 'symmetric' or 'full', got {solver!r}")
    if assembly not in ("grid", "pairwise"):
        raise ValueError(f"assembly must be 'grid' or 'pairwise', got {assembly!r}")
    if assembly == "pairwise":
        if solver != "full":
            raise ValueError("assembly='pairwise' requires solver='full'")
        return _pairwise_operators(mesh, ng=3, n_leaf=4, enforce_closure=enforce_closure)
    if solver == "full":
        return _full_operators(mesh, n_prism, n_general, ng)
    return _symmetric_operators(mesh, n_prism, n_general, ng)


def _full_operators(mesh, n_prism, n_general, ng):
    t0 = time.perf_counter()
    N = mesh.size
    F = np.zeros((N, N))
    for _, rows, _, cols, blk in _face_pair_blocks(mesh, [(k, False) for k in range(12)],
                                                   n_prism, n_general):
        F[np.ix_(rows, cols)] = blk
    t1 = time.perf_counter()
    eh = np.flatnonzero(~mesh.is_tm)
    u, m = rect_to_cube_vector_view_factors(mesh.lo[eh], mesh.hi[eh], mesh.normal[eh],
                                            mesh.geometry.half, ng)
    W = np.zeros((N, 6))
    W[eh, :3] = u
    W[eh, 3:] = m
    raw = float(np.max(np.abs(F.sum(axis=1) - 1.0)))
    F.flags.writeable = False
    W.flags.writeable = False
    return ExchangeOperators(mesh=mesh, rows=np.arange(N), F=F, W=W, raw_closure_error=raw,
                             solver="full",
                             timings={"assembly": t1 - t0, "vector": time.perf_counter() - t1})


def _symmetric_operators(mesh, n_prism, n_general, ng):
    t0 = time.perf_counter()
    grids = mesh.grids
    reps = mesh.reps
    nre = mesh.n_rep_eh
    nrt = len(reps) - nre
    rep_pos = np.empty(mesh.size, dtype=np.int64)  # index of each sub-patch's representative
    g_of = np.empty(mesh.size, dtype=np.int64)  # mirror mapping the representative onto it
    for g in _GROUP:
        rep_pos[mesh.mirror[g, reps]] = np.arange(len(reps))
        g_of[mesh.mirror[g, reps]] = g
    chis = [0, *sorted(set(_CHI_OUT))]  # χ = 0 only for the closure diagnostic
    char = np.array([[_char(c, g) for g in _GROUP] for c in range(8)])
    PEE = {c: np.zeros((nre, nre)) for c in chis}
    PET = {c: np.zeros((nre, nrt)) for c in chis}
    # rows: the EH +X, +Y, +Z quadrants.  EH–EH blocks between perpendicular walls are
    # computed for one order only (X→Y, X→Z, Y→Z); the other follows from the symmetry of
    # P_EE D⁻¹ (reciprocity), which halves the obstruction work.
    emitters = [(k, True) for k in range(6) if grids[k].nsign < 0]
    skip = {(k1, k2) for k1 in range(6) for k2 in range(6)
            if grids[k1].axis > grids[k2].axis}
    face_of_rep = np.searchsorted(mesh.face_start, reps, side="right") - 1
    def reduce_block(_k1, rows, k2, cols, blk):
        """Fold one face-pair block onto the orbit representatives, per character (runs in
        the worker threads; the main thread only adds the folded blocks)."""
        rpos = rep_pos[rows]
        is_eh = k2 < 6
        cp = rep_pos[cols] - (0 if is_eh else nre)
        order = np.argsort(cp, kind="stable")
        cp_sorted = cp[order]
        starts = np.flatnonzero(np.r_[True, cp_sorted[1:] != cp_sorted[:-1]])
        uq = cp_sorted[starts]
        sub = blk[:, order]
        gsorted = g_of[cols][order]
        accs = [np.add.reduceat(sub * char[c, gsorted][None, :], starts, axis=1) for c in chis]
        return is_eh, rpos, uq, accs

    for is_eh, rpos, uq, accs in _face_pair_blocks(mesh, emitters, n_prism, n_general, skip,
                                                   post=reduce_block):
        target = PEE if is_eh else PET
        r0, r1 = int(rpos.min()), int(rpos.max()) + 1
        contiguous = np.array_equal(rpos, np.arange(r0, r1))
        for c, acc in zip(chis, accs, strict=True):
            if contiguous:
                target[c][r0:r1, uq] += acc
            else:
                target[c][np.ix_(rpos, uq)] += acc
    t1 = time.perf_counter()
    ehr = reps[:nre]
    tmr = reps[nre:]
    u, m = rect_to_cube_vector_view_factors(mesh.lo[ehr], mesh.hi[ehr], mesh.normal[ehr],
                                            mesh.geometry.half, ng)
    W = np.concatenate([u, m], axis=1)
    t2 = time.perf_counter()
    AE = mesh.area[ehr]
    AT = mesh.area[tmr]
    nT = mesh.normal[tmr]
    axis_of = np.array([grids[k].axis for k in face_of_rep[:nre]])
    lower = axis_of[:, None] > axis_of[None, :]  # entries filled from the transpose
    blocks = {"AE": AE, "AT": AT,
              "cT": np.concatenate([-(2.0 / 3.0) * nT,
                                    -(2.0 / 3.0) * np.cross(mesh.centre[tmr], nT)], axis=1)}
    rowsum = None
    for c in chis:
        M = PEE[c] / AE[None, :]
        M = np.where(lower, M.T, M)
        M = 0.5 * (M + M.T)  # same-axis blocks: average the two reciprocal estimates
        if c == 0:
            rowsum = (M * AE[None, :]).sum(axis=1) + PET[c].sum(axis=1)
            continue
        X = PET[c] / np.sqrt(AT)[None, :]
        blocks[c] = {"M": M, "Q": X @ X.T, "P": PET[c]}
        for arr in blocks[c].values():
            arr.flags.writeable = False
    t3 = time.perf_counter()
    W.flags.writeable = False
    return ExchangeOperators(
        mesh=mesh, rows=ehr, F=None, W=W, raw_closure_error=float(np.max(np.abs(rowsum - 1))),
        solver="symmetric", blocks=blocks,
        timings={"assembly": t1 - t0, "vector": t2 - t1, "products": t3 - t2},
    )


# ---------------------------------------------------------------------------- solve
def exchange_gains(
    ops: ExchangeOperators,
    emission_per_kelvin: tuple[float, float],
    reflectivity: tuple[float, float],
    momentum_scale: float,
    *,
    uniform_facets: bool = False,
) -> np.ndarray:
    """Generic linear exchange → 6 × N_facets gain matrix.

    Parameters
    ----------
    ops : ExchangeOperators
    emission_per_kelvin : (float, float)
        'Emitted' quantity per unit area per kelvin for (EH, TM) patches, e.g. W m⁻² K⁻¹.
    reflectivity : (float, float)
        Diffuse reflectivity of (EH, TM).
    momentum_scale : float
        Factor converting the exchanged quantity to momentum rate (1/c for radiation), s/m.
    uniform_facets : bool
        Assume radiosity uniform over each temperature facet (the coarse textbook method;
        needs ``solver="full"`` operators).
    """
    if uniform_facets:
        if ops.solver != "full":
            raise ValueError("uniform_facets=True needs operators with solver='full'")
        return momentum_scale * _uniform_facet_gains(ops, emission_per_kelvin, reflectivity)
    if ops.solver == "full":
        return momentum_scale * _dense_gains(ops, emission_per_kelvin, reflectivity)
    return momentum_scale * _symmetric_gains(ops, emission_per_kelvin, reflectivity)


def _symmetric_gains(ops, emis, rho):
    mesh = ops.mesh
    nre = mesh.n_rep_eh
    ehr = mesh.reps[:nre]
    tmr = mesh.reps[nre:]
    nf = mesh.geometry.n_facets
    bl = ops.blocks
    AE, AT, cT = bl["AE"], bl["AT"], bl["cT"]
    eE = emis[0] * AE
    eT = emis[1] * AT
    rows_e = np.arange(nre)
    rows_t = np.arange(len(tmr))
    G = np.zeros((6, nf))
    inv8 = 1.0 / math.sqrt(8.0)
    facE = [mesh.facet[mesh.mirror[g, ehr]] for g in _GROUP]
    facT = [mesh.facet[mesh.mirror[g, tmr]] for g in _GROUP]
    for o, c in enumerate(_CHI_OUT):
        bE = np.zeros((nre, nf))
        bT = np.zeros((len(tmr), nf))
        for g in _GROUP:  # each row gets one facet per mirror: plain fancy-index adds
            ch = _char(c, int(g)) * inv8
            bE[rows_e, facE[g]] += ch * eE
            bT[rows_t, facT[g]] += ch * eT
        blk = bl[c]
        S = -rho[0] * (blk["M"] + rho[1] * blk["Q"])
        S[np.diag_indices_from(S)] += 1.0 / AE
        cE = ops.W[:, o] + rho[1] * (blk["P"] @ cT[:, o])
        y = _spd_solve(S, cE)
        # x_E = S^-1 D_E^-1 (b_E + rho_EH D_E P D_T^-1 b_T)
        rhs = bE / AE[:, None] + rho[0] * (blk["P"] @ (bT / AT[:, None]))
        G[o] = math.sqrt(8.0) * (y @ rhs + cT[:, o] @ bT)
    return G


def _spd_solve(S: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``S y = b`` for a symmetric positive definite ``S`` (overwritten).

    LAPACK ``potrf``/``potrs`` on the Fortran-ordered view ``S.T`` (equal to ``S``), which
    saves the copy that :func:`scipy.linalg.cho_factor` makes of a C-ordered matrix.
    """
    c, info = scipy.linalg.lapack.dpotrf(S.T, lower=0, overwrite_a=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"radiosity block not positive definite (potrf info {info})")
    y, info = scipy.linalg.lapack.dpotrs(c, b, lower=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed (info {info})")
    return y


def _emission_matrix(mesh, emis):
    nf = mesh.geometry.n_facets
    e_s = np.where(mesh.is_tm, emis[1], emis[0]) * mesh.area
    E = np.zeros((mesh.size, nf))
    E[np.arange(mesh.size), mesh.facet] = e_s
    return E


def _force_from_radiosity(ops: ExchangeOperators, J: np.ndarray) -> np.ndarray:
    """(6, m) momentum-rate × c and moment × c on the TM for radiosity columns J."""
    mesh = ops.mesh
    tm = mesh.is_tm
    out = ops.W.T @ J
    rec = mesh.normal[tm]
    out[:3] -= (2.0 / 3.0) * rec.T @ J[tm]
    out[3:] -= (2.0 / 3.0) * np.cross(mesh.centre[tm], rec).T @ J[tm]
    return out


def _dense_gains(ops, emis, rho):
    mesh = ops.mesh
    rho_s = np.where(mesh.is_tm, rho[1], rho[0])
    ar = mesh.area
    A = -(rho_s * ar)[:, None] * ops.F / ar[None, :]
    A[np.diag_indices_from(A)] += 1.0
    J = scipy.linalg.solve(A, _emission_matrix(mesh, emis), check_finite=False)
    return _force_from_radiosity(ops, J)


def _uniform_facet_gains(ops, emis, rho):
    mesh = ops.mesh
    nf = mesh.geometry.n_facets
    rho_s = np.where(mesh.is_tm, rho[1], rho[0])
    agg = np.zeros((nf, mesh.size))
    agg[mesh.facet, np.arange(mesh.size)] = 1.0
    af = agg @ mesh.area
    # area-weighted aggregation: A_K F_KL = Σ A_k F_kl
    Fc = (agg * mesh.area) @ ops.F @ agg.T / af[:, None]
    rho_c = (agg @ (rho_s * mesh.area)) / af
    Ec = agg @ _emission_matrix(mesh, emis)
    Jc = np.linalg.solve(np.eye(nf) - rho_c[:, None] * Fc.T, Ec)
    # spread uniformly: J_k = J_K A_k / A_K
    J = (agg.T * (mesh.area[:, None] / af[None, :])) @ Jc
    return _force_from_radiosity(ops, J)


# ---------------------------------------------------------------------- public gains
@dataclass(frozen=True, eq=False)
class GainEstimate:
    """Richardson-extrapolated gain matrix with its error estimate.

    Attributes
    ----------
    gains : ndarray, shape (6, N_facets)
        Extrapolation of the level gains to infinite refinement (the value the public
        functions return with their defaults).
    levels : ndarray, shape (L, 6, N_facets)
        Gains on each level, coarse to fine.
    refine : tuple of int
        Refinement multipliers of the levels (see :func:`build_mesh`).
    h : float
        Base mesh size, m.
    error : ndarray, shape (6, N_facets)
        ``|G − G'|`` with ``G'`` the extrapolation from the finest ``L − 1`` levels alone: a
        conservative error estimate (measured: about 10× the actual error of ``gains``
        for radiation pressure with the default levels; see the module notes).
    rel_error : tuple of float
        ``max|error| / max|gains|`` over the force rows and over the torque rows.
    order : float
        Observed convergence order of the three finest levels (nan with two levels); 2 in
        the asymptotic range.
    sizes : ndarray of int
        Sub-patches of each level.
    seconds : float
        Wall time of the whole estimate (operators of all levels included).
    """

    gains: np.ndarray
    levels: np.ndarray
    refine: tuple
    h: float
    error: np.ndarray
    rel_error: tuple[float, float]
    order: float
    sizes: np.ndarray
    seconds: float


def _rel(err: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """``max|err| / max|ref|`` over the force rows and over the torque rows."""
    return (float(np.max(np.abs(err[:3])) / np.max(np.abs(ref[:3]))),
            float(np.max(np.abs(err[3:])) / max(np.max(np.abs(ref[3:])), 1e-300)))


def _check_levels(levels) -> tuple[int, ...]:
    try:
        out = tuple(int(k) for k in levels)
        ok = all(isinstance(k, (int, np.integer)) and not isinstance(k, bool) for k in levels)
    except TypeError:
        ok, out = False, ()
    if not ok or len(out) < 1 or min(out) < 1 or len(set(out)) != len(out) or list(out) != sorted(out):
        raise ValueError(
            f"levels must be increasing distinct ints >= 1 (refinement multipliers), got {levels!r}"
        )
    return out


def _richardson_weights(levels: tuple[int, ...]) -> np.ndarray:
    """Weights ``w`` with ``Σ w_l G(M_l) = G∞`` when ``G(M) = G∞ + Σ_j c_j M^(−2j)``,
    ``j = 1 … L−1`` (the even-power error expansion of the uniformly refined graded map)."""
    k = np.asarray(levels, dtype=float)
    V = k[:, None] ** (-2.0 * np.arange(len(k))[None, :])
    e0 = np.zeros(len(k))
    e0[0] = 1.0
    return np.linalg.solve(V.T, e0)


def _extrapolate_levels(g: np.ndarray, levels: tuple[int, ...]) -> np.ndarray:
    return np.tensordot(_richardson_weights(levels), g, axes=1)


def _observed_order(g, k):
    """Order p with (G0 − G1)/(G1 − G2) = (k0^-p − k1^-p)/(k1^-p − k2^-p) (norm-wise)."""
    d1 = np.linalg.norm(g[0] - g[1])
    d2 = np.linalg.norm(g[1] - g[2])
    if not (d1 > 0 and d2 > 0):
        return float("nan")
    q = d1 / d2
    f = lambda p: (k[0] ** -p - k[1] ** -p) / (k[1] ** -p - k[2] ** -p) - q  # noqa: E731
    lo, hi = 0.05, 8.0
    if f(lo) * f(hi) > 0:
        return float("nan")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def _level_gains(geometry, h, grading, levels, solver, params):
    meshes = [build_mesh(geometry, h, grading, 0, k) for k in levels]
    g = np.stack([exchange_gains(exchange_operators(m, solver), *params) for m in meshes])
    return g, np.array([m.size for m in meshes])


def _estimate(g: np.ndarray, levels: tuple[int, ...]):
    best = _extrapolate_levels(g, levels)
    if len(levels) == 1:
        return best, np.full_like(best, np.nan), float("nan")
    rest = _extrapolate_levels(g[1:], levels[1:])
    order = float("nan")
    if len(levels) >= 3:
        order = _observed_order(g[-3:], np.asarray(levels[-3:], dtype=float))
    return best, np.abs(best - rest), order


def gain_estimate(
    effect: Literal["radiation_pressure", "radiometer"],
    geometry: Geometry,
    mesh: float = DEFAULT_H,
    *,
    levels: tuple[int, ...] = DEFAULT_LEVELS,
    grading: str = DEFAULT_GRADING,
    solver: Literal["symmetric", "full"] = "symmetric",
    **kwargs,
) -> GainEstimate:
    """Richardson-extrapolated gains of one effect with an error estimate.

    Parameters
    ----------
    effect : {"radiation_pressure", "radiometer"}
    geometry : Geometry
    mesh : float
        Base mesh size ``h``, m (see :func:`build_mesh`).
    levels : tuple of int
        Refinement multipliers (``refine`` of :func:`build_mesh`), increasing; default
        ``(2, 3, 4)``.  ``L`` levels remove the error terms ``M⁻², …, M^(−2(L−1))``.
    grading, solver
        As for :func:`build_mesh` / :func:`exchange_operators`.
    **kwargs
        Optics and parameters of :func:`radiation_pressure_gains` /
        :func:`radiometer_gains`.
    """
    levels = _check_levels(levels)
    if effect == "radiation_pressure":
        params = _rp_params(**kwargs)
    elif effect == "radiometer":
        params = _rm_params(**kwargs)
    else:
        raise ValueError(f"effect must be 'radiation_pressure' or 'radiometer', got {effect!r}")
    t0 = time.perf_counter()
    g, sizes = _level_gains(geometry, mesh, grading, levels, solver, params)
    best, err, order = _estimate(g, levels)
    return GainEstimate(
        gains=best, levels=g, refine=levels, h=float(mesh), error=err,
        rel_error=_rel(err, best), order=order, sizes=sizes, seconds=time.perf_counter() - t0,
    )


def _rp_params(tm: SurfaceOptics = TM_OPTICS, eh: SurfaceOptics = EH_OPTICS,
               T0: float = 293.0):
    T0 = _check_T0(T0)
    k = 4.0 * STEFAN_BOLTZMANN * T0**3
    return ((k * eh.emissivity, k * tm.emissivity), (eh.reflectivity, tm.reflectivity),
            1.0 / SPEED_OF_LIGHT)


def _rm_params(p: float = 1e-5, T0: float = 293.0, rho_tm: float = 0.8, rho_eh: float = 0.8,
               variant: str = "accommodation", *, eps_tm: float = 0.02, eps_eh: float = 0.05):
    T0 = _check_T0(T0)
    if not (np.isfinite(p) and p >= 0):
        raise ValueError(f"p (pressure, Pa) must be finite and >= 0, got {p!r}")
    for name, v in (("rho_tm", rho_tm), ("rho_eh", rho_eh), ("eps_tm", eps_tm),
                    ("eps_eh", eps_eh)):
        if not (0.0 <= v <= 1.0):
            raise ValueError(f"{name} must be in [0, 1], got {v!r}")
    if variant == "accommodation":
        emis = (1.0 - rho_eh, 1.0 - rho_tm)
    elif variant == "paper_equivalent_emissivity":
        if eps_tm + rho_tm > 1 or eps_eh + rho_eh > 1:
            raise ValueError("eps + rho must be <= 1 for each surface")
        emis = (eps_eh, eps_tm)
    else:
        raise ValueError(
            "variant must be 'accommodation' or 'paper_equivalent_emissivity', "
            f"got {variant!r}"
        )
    return emis, (rho_eh, rho_tm), 3.0 * p / (8.0 * T0)


def _gains(geometry, mesh, solver, uniform_facets, grading, extrapolate, levels, params):
    if uniform_facets:
        m = build_mesh(geometry, mesh, grading)
        ops = exchange_operators(m, "full")
        return exchange_gains(ops, *params, uniform_facets=True)
    if not extrapolate:
        return exchange_gains(exchange_operators(build_mesh(geometry, mesh, grading), solver),
                              *params)
    levels = _check_levels(levels)
    g, _ = _level_gains(geometry, mesh, grading, levels, solver, params)
    return _extrapolate_levels(g, levels)


def radiation_pressure_gains(
    geometry: Geometry,
    tm: SurfaceOptics = TM_OPTICS,
    eh: SurfaceOptics = EH_OPTICS,
    T0: float = 293.0,
    mesh: float = DEFAULT_H,
    *,
    solver: Literal["symmetric", "full"] = "symmetric",
    uniform_facets: bool = False,
    grading: str = DEFAULT_GRADING,
    extrapolate: bool = True,
    levels: tuple[int, ...] = DEFAULT_LEVELS,
) -> np.ndarray:
    """Radiation-pressure gain matrix (PHYSICS.md Eq. 2 generalised by multi-reflection).

    Parameters
    ----------
    geometry : Geometry
    tm, eh : SurfaceOptics
        Optics of the TM and EH (defaults: paper Table 2).
    T0 : float
        Linearisation temperature, K (> 0).
    mesh : float
        Base radiosity-mesh size ``h``, m (see :func:`build_mesh`; the extrapolation
        refines it by the factors ``levels``).
    solver : {"symmetric", "full"}
        Symmetry-reduced solve (default) or full dense solve.
    uniform_facets : bool
        Radiosity assumed uniform per temperature facet (coarse method, for comparison;
        dense, on the single mesh ``h``).
    grading : {"graded", "uniform", "cosine"}
        Radiosity-mesh spacing (see :func:`build_mesh`).
    extrapolate : bool
        Richardson extrapolation over the refinement ``levels`` of the base mesh ``h``
        (default); ``False`` returns the gains on the single mesh ``h`` (``refine=1``).
    levels : tuple of int
        Refinement multipliers of the extrapolation (see :func:`gain_estimate`).

    Returns
    -------
    ndarray, shape (6, geometry.n_facets)
        ``F_x, F_y, F_z`` in N/K and ``τ_x, τ_y, τ_z`` in N·m/K about the TM centre, per
        kelvin of each facet.

    See Also
    --------
    gain_estimate : the same with error estimates.
    """
    params = _rp_params(tm, eh, T0)
    return _gains(geometry, mesh, solver, uniform_facets, grading, extrapolate, levels, params)


def radiometer_gains(
    geometry: Geometry,
    p: float = 1e-5,
    T0: float = 293.0,
    rho_tm: float = 0.8,
    rho_eh: float = 0.8,
    variant: Literal["accommodation", "paper_equivalent_emissivity"] = "accommodation",
    mesh: float = DEFAULT_H,
    *,
    eps_tm: float = 0.02,
    eps_eh: float = 0.05,
    solver: Literal["symmetric", "full"] = "symmetric",
    uniform_facets: bool = False,
    grading: str = DEFAULT_GRADING,
    extrapolate: bool = True,
    levels: tuple[int, ...] = DEFAULT_LEVELS,
) -> np.ndarray:
    """Radiometer-effect gain matrix (PHYSICS.md Eq. 3 generalised by multi-reflection).

    Parameters
    ----------
    geometry : Geometry
    p : float
        Residual gas pressure, Pa (>= 0).
    T0 : float
        Temperature, K (> 0).
    rho_tm, rho_eh : float
        Fraction of incident molecules re-emitted without accommodating, in [0, 1].
    variant : {"accommodation", "paper_equivalent_emissivity"}
        ``"accommodation"`` (default): 'emission' ``(1 − ρ) A dT`` — a uniformly heated
        cavity is force-free and infinite plates reproduce Eq. 3 for equal ρ.
        ``"paper_equivalent_emissivity"``: 'emission' ``ε_equiv A dT`` with ``eps_tm`` /
        ``eps_eh`` (paper Table 3, 0.02 / 0.05).
    mesh : float
        Base radiosity-mesh size ``h``, m (as for :func:`radiation_pressure_gains`).
    eps_tm, eps_eh : float
        Equivalent emissivities, used only by the paper variant.
    solver, uniform_facets, grading, extrapolate, levels
        As for :func:`radiation_pressure_gains`.

    Returns
    -------
    ndarray, shape (6, geometry.n_facets)
        Forces (N/K) and torques (N·m/K) as for :func:`radiation_pressure_gains`.
    """
    params = _rm_params(p, T0, rho_tm, rho_eh, variant, eps_tm=eps_tm, eps_eh=eps_eh)
    return _gains(geometry, mesh, solver, uniform_facets, grading, extrapolate, levels, params)


def _check_T0(T0: float) -> float:
    if not (np.isfinite(T0) and T0 > 0):
        raise ValueError(f"T0 (temperature, K) must be finite and > 0, got {T0!r}")
    return float(T0)


# --------------------------------------------------- first version (benchmark baseline)
def _in_front_pairs(lo_r, hi_r, n_r, lo_c, hi_c, tol):
    """(nr, nc) bool: receiver rectangles c have some part strictly in front of rectangle r."""
    ax = np.argmax(np.abs(n_r), axis=1)
    rows = np.arange(len(ax))
    s = n_r[rows, ax]
    plane = lo_r[rows, ax]
    top = np.where(s[:, None] > 0, hi_c[:, ax].T, -lo_c[:, ax].T) - (s * plane)[:, None]
    return top > tol


def _pairwise_operators(mesh: RadiosityMesh, ng: int, n_leaf: int,
                        enforce_closure: bool) -> ExchangeOperators:
    """The first version's assembly: all rows, one pair at a time (analytic view factors,
    Gauss visible fractions for obstructed pairs, ratio-form vector view factors)."""
    t0 = time.perf_counter()
    rows = np.arange(mesh.size)
    geo = mesh.geometry
    box_hi = np.full(3, geo.half)
    box_lo = -box_hi
    tol = 1e-9 * geo.side
    F = np.zeros((mesh.size, mesh.size))
    chunk = max(1, 4_000_000 // mesh.size)
    for s in range(0, mesh.size, chunk):
        r = rows[s : s + chunk]
        front = _in_front_pairs(mesh.lo[r], mesh.hi[r], mesh.normal[r], mesh.lo, mesh.hi, tol)
        front &= _in_front_pairs(mesh.lo, mesh.hi, mesh.normal, mesh.lo[r], mesh.hi[r], tol).T
        tm_r = mesh.is_tm[r][:, None]
        tm_c = mesh.is_tm[None, :]
        front &= ~(tm_r & tm_c)
        ir, ic = np.nonzero(front & (tm_r | tm_c))
        F[s + ir, ic] = rectangle_view_factors(
            mesh.lo[r[ir]], mesh.hi[r[ir]], mesh.normal[r[ir]],
            mesh.lo[ic], mesh.hi[ic], mesh.normal[ic], check=False,
        )
        ir, ic = np.nonzero(front & ~tm_r & ~tm_c)
        F[s + ir, ic] = obstructed_view_factors(
            mesh.lo[r[ir]], mesh.hi[r[ir]], mesh.normal[r[ir]],
            mesh.lo[ic], mesh.hi[ic], mesh.normal[ic], box_lo, box_hi, n_leaf=n_leaf,
        )
    raw_closure = float(np.max(np.abs(F.sum(axis=1) - 1.0)))
    if enforce_closure:
        _enforce_closure(F, mesh)
    eh = np.flatnonzero(~mesh.is_tm)
    tm_idx = np.flatnonzero(mesh.is_tm)
    W = np.zeros((mesh.size, 6))
    chunk = max(1, 400_000 // len(tm_idx))
    for s in range(0, len(eh), chunk):
        r = eh[s : s + chunk]
        fr = F[r][:, tm_idx]
        ir, ic = np.nonzero(fr > 0)
        u, m = vector_moment_view_factors(
            mesh.lo[r[ir]], mesh.hi[r[ir]], mesh.normal[r[ir]],
            mesh.lo[tm_idx[ic]], mesh.hi[tm_idx[ic]], mesh.normal[tm_idx[ic]],
            f=fr[ir, ic], ng=ng,
        )
        np.add.at(W, r[ir], np.concatenate([u, m], axis=1))
    F.flags.writeable = False
    W.flags.writeable = False
    return ExchangeOperators(mesh=mesh, rows=rows, F=F, W=W, raw_closure_error=raw_closure,
                             solver="full", timings={"assembly": time.perf_counter() - t0})


def _enforce_closure(F: np.ndarray, mesh: RadiosityMesh) -> None:
    """In place: rescale EH–EH entries ``A_k F_kj → λ_k λ_j A_k F_kj`` so that every row of
    F sums to 1 (symmetric Sinkhorn iteration; reciprocity is kept)."""
    eh = np.flatnonzero(~mesh.is_tm)
    tm = np.flatnonzero(mesh.is_tm)
    block = F[np.ix_(eh, eh)]
    target = 1.0 - F[np.ix_(eh, tm)].sum(axis=1)
    lam = np.ones(len(eh))
    for _ in range(200):
        new = np.sqrt(lam * target / (block @ lam))
        done = np.max(np.abs(new - lam)) < 1e-14
        lam = new
        if done:
            break
    F[np.ix_(eh, eh)] = block * lam[:, None] * lam[None, :]
