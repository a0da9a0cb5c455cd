"""Richardson extrapolation of the gains over mesh refinements, with an error estimate.

The gains on the graded mesh refined by ``M`` expand as ``G(M) = G∞ + c₁ M⁻² + c₂ M⁻⁴ + …``;
:func:`gain_estimate` solves for ``G∞`` from the levels :data:`DEFAULT_LEVELS` (weights
:func:`_richardson_weights`) and reports the level gains, a conservative error estimate and
the observed order (see :mod:`ltpda_py.lpf.exchange`, "Discretisation").
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from ..geometry import Geometry
from . import nested, operator_cache
from .effects import _rm_params, _rp_params
from .mesh import DEFAULT_GRADING, DEFAULT_H, build_mesh
from .operators import exchange_operators
from .solve import exchange_gains

__all__ = ["DEFAULT_LEVELS", "ECONOMY", "ECONOMY_NG_CELL", "GainEstimate", "assembly_options", "gain_estimate",
           "restricted_levels"]

#: Refinement multipliers of the default Richardson extrapolation.
DEFAULT_LEVELS: tuple[int, ...] = (2, 3, 4)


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


#: What ``economy=True`` changes in the assembly (:func:`~.operators.exchange_operators`):
#: 4 Gauss points per axis for the TM momentum instead of 8 on meshes whose cells are at most
#: :data:`ECONOMY_NG_CELL` (every level of the default extrapolation) and the opposite walls'
#: shadow for one pair of each reciprocal couple; besides, a level that divides a finer one is
#: restricted from it (:func:`restricted_levels`).
ECONOMY: Mapping[str, Any] = MappingProxyType({"ng": 4, "opposite_once": True})
#: Largest cell side (m) of a mesh whose TM momentum ``economy`` computes with 4 Gauss points per
#: axis: the gains move by 2.4e-8 of their largest entry with 5.4 mm cells, 2.3e-9 with 4.1 mm
#: (6.2e-7 with 8.1 mm, 2.9e-5 with 15.5 mm, where 8 points are kept; docs/performance.md,
#: session 14).
ECONOMY_NG_CELL: float = 6e-3


def assembly_options(economy: bool, solver: str = "symmetric", mesh: Any = None) -> dict:
    """The :func:`~.operators.exchange_operators` keywords of ``economy`` for ``solver`` on
    ``mesh`` (without a mesh: not the 4-point TM momentum)."""
    if not isinstance(economy, (bool, np.bool_)):
        raise ValueError(f"economy must be True or False, got {economy!r}")
    if not economy:
        return {}
    out = dict(ECONOMY)
    if solver != "symmetric":  # the full solver assembles every pair
        del out["opposite_once"]
    if mesh is None or float(np.max(mesh.hi - mesh.lo)) > ECONOMY_NG_CELL:
        del out["ng"]
    return out


def restricted_levels(meshes, solver: str = "symmetric") -> dict[int, int]:
    """``{i: j}``: level ``i`` restricted from the finer level ``j`` (the finest level whose
    cells nest those of ``i``, :func:`~.nested.nested_ratio`); symmetric solver only."""
    if solver != "symmetric":
        return {}
    out = {}
    for i, coarse in enumerate(meshes):
        finer = [j for j, fine in enumerate(meshes) if nested.nested_ratio(fine, coarse) is not None]
        if finer:  # nesting is transitive, so the finest of them is itself assembled
            out[i] = max(finer, key=lambda j: meshes[j].size)
    return out


def _level_gains(geometry, h, grading, levels, solver, params, edge_crossings=False, economy=False):
    meshes = [build_mesh(geometry, h, grading, 0, k) for k in levels]
    opts = [assembly_options(economy, solver, m) for m in meshes]
    restricted = restricted_levels(meshes, solver) if economy else {}
    # missing levels: shared out with concurrent processes, largest first
    for i in sorted(set(range(len(meshes))) - set(restricted), key=lambda i: -meshes[i].size):
        operator_cache.prefetch([meshes[i]], solver, edge_crossings, **opts[i])
    ops = {}
    for i in sorted(range(len(meshes)), key=lambda i: i in restricted):  # assembled levels first
        if i in restricted:
            ops[i] = nested.coarsened_operators(ops[restricted[i]], meshes[i])
        else:
            ops[i] = exchange_operators(meshes[i], solver, edge_crossings=edge_crossings, **opts[i])
    g = np.stack([exchange_gains(ops[i], *params) for i in range(len(meshes))])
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
    edge_crossings: bool = False,
    economy: bool = True,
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
    grading, solver, edge_crossings
        As for :func:`build_mesh` / :func:`exchange_operators`.
    economy : bool
        The cheaper assembly of ``lpf.force_block`` version 4 (default; :data:`ECONOMY` with
        :data:`ECONOMY_NG_CELL`, and a level that divides a finer one restricted from it: the
        default M = 2 from M = 4);
        ``False``: every level assembled with 8-point TM momentum and both estimates of each
        reciprocal couple averaged (version 3). The default gains move by 1.0e-6 of their largest
        entry (docs/performance.md, session 14).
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
    g, sizes = _level_gains(geometry, mesh, grading, levels, solver, params, edge_crossings, economy)
    best, err, order = _estimate(g, levels)
    return GainEstimate(
        gains=best, levels=g, refine=levels, h=float(mesh), error=err,
        rel_error=_rel(err, best), order=order, sizes=sizes, seconds=time.perf_counter() - t0,
    )
