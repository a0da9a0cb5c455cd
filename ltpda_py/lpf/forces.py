"""Force blocks: D-only state-space models from facet temperatures to TM forces and torques.

Each effect (radiation pressure, radiometer) gives a ``6 × N_facets`` gain matrix
(:mod:`.exchange`); its block has inputs ``T_<facet>`` (K) — the names of the thermal model's
facet-temperature outputs, so :func:`ltpda_py.assemble` joins them — and outputs
``F_x, F_y, F_z`` (N) and ``tau_x, tau_y, tau_z`` (N m), suffixed by effect:
``_RP`` (radiation pressure), ``_RM`` (radiometer); the ``total`` block has no suffix.

The gain matrices are also available as plain arrays (:func:`gain_matrix`, or ``block.D``).

Versions of ``lpf.force_block`` (the older ones are kept, so that files holding them replay
bit-exactly):

* 4 (:func:`force_block`): version 3's mesh and quadrature with the economy assembly
  (``economy=True`` of :mod:`.exchange`, the default since session 14): the M = 2 level
  restricted exactly from the M = 4 operators instead of assembled, 4 instead of 8 Gauss points
  per axis for the TM momentum on cells of at most 6 mm, and the shadow between opposite walls
  computed for one pair of each reciprocal couple. 5-13 % less CPU time; the gains differ
  from version 3's by up to 1.0e-6 of the largest entry on the default mesh
  (docs/performance.md, session 14), far inside its error.
* 3 (:func:`force_block_v3`): the gains of the ``"blended"`` radiosity-mesh grading and the shadow
  quadrature without the edge-crossing split points (:func:`~ltpda_py.lpf.exchange.exchange_operators`),
  the defaults of :mod:`.exchange` since session 8: worst torque entry 0.79-0.84e-4 of the
  largest torque (radiation pressure; radiometer 3.9-4.6e-5) instead of 1.1-1.3e-4 against the
  limit of fine meshes, computed faster; its gains differ from version 2's by up to 1.7e-4
  (radiation-pressure torques; forces 3.0e-5, radiometer 1.7e-5 / 8.7e-5) of the largest
  entry, within version 2's own error (docs/performance.md, session 8).
* 2 (:func:`force_block_v2`): ``"graded"`` grading with the edge crossings; radiosity solves
  on a one-thread BLAS, so the gains are the same bits on every machine
  (:mod:`ltpda_py.lpf.exchange.solve`).
* 1 (:func:`force_block_v1`): as 2 with the solves on the caller's BLAS thread count (its last
  bits depended on it).
"""

from __future__ import annotations

import math
import os
from functools import lru_cache
from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..core.registry import operation
from ..ssm.model import StateSpaceModel, make_ssm
from .exchange import DEFAULT_H, DEFAULT_LEVELS, radiation_pressure_gains, radiometer_gains
from .exchange.mesh import build_mesh
from .exchange.solve import caller_blas_solve, solve_threads
from .geometry import SurfaceOptics
from .thermal_model import geometry_from

__all__ = ["force_block", "force_block_v1", "force_block_v2", "force_block_v3", "gain_matrix", "EFFECTS", "AXES",
           "DEFAULT_OPTICS", "SCHEMES"]

AXES = ("F_x", "F_y", "F_z", "tau_x", "tau_y", "tau_z")
EFFECTS = {"radiation_pressure": "_RP", "radiometer": "_RM", "total": ""}

#: Paper Tables 2 and 3 (radiation pressure; radiometer 'equivalent' parameters).
DEFAULT_OPTICS: dict[str, float] = {
    "eps_tm": 0.02, "rho_tm": 0.98, "eps_eh": 0.05, "rho_eh": 0.95,          # radiation pressure
    "rm_rho_tm": 0.8, "rm_rho_eh": 0.8, "rm_eps_tm": 0.02, "rm_eps_eh": 0.05,  # radiometer
    "p": 1e-5, "T0": 293.0,
}


#: Radiometer formulations (``variant``), see :func:`~ltpda_py.lpf.exchange.radiometer_gains`.
VARIANTS: tuple[str, ...] = ("accommodation", "paper_equivalent_emissivity")
#: Bytes of exchange operators per (cell / 8)² of the finest Richardson level (nine n × n float64
#: matrices per symmetry block at its peak): the estimate :func:`gain_matrix` compares with the
#: machine's physical memory before it allocates anything (the default 12 mm mesh, 19 968 cells:
#: ≈ 0.4 GiB; 6 mm, 68 224 cells: ≈ 4.9 GiB).
OPERATOR_BYTES_PER_CELL2: float = 72.0


def _physical_memory() -> float | None:
    """Bytes of physical memory of this machine, or None where the OS does not say."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE")) * float(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def _max_mesh_cells() -> float:
    """Largest finest-level cell count whose operator estimate fits the physical memory (80 000,
    ≈ 6.7 GiB, where the OS does not say)."""
    mem = _physical_memory()
    return 80_000.0 if not mem else 8.0 * math.sqrt(mem / OPERATOR_BYTES_PER_CELL2)

#: The gain scheme of each ``lpf.force_block`` version: (radiosity-mesh grading, edge crossings
#: in the shadow quadrature, economy assembly), see
#: :func:`~ltpda_py.lpf.exchange.radiation_pressure_gains`.
SCHEMES: dict[int, tuple[str, bool, bool]] = {1: ("graded", True, False), 2: ("graded", True, False),
                                              3: ("blended", False, False), 4: ("blended", False, True)}
#: The current version of ``lpf.force_block`` (the scheme of :func:`force_block` and :func:`gain_matrix`).
VERSION: int = 4


def _optics(optics: dict[str, Any] | None) -> dict[str, float]:
    out = dict(DEFAULT_OPTICS)
    if optics:
        unknown = sorted(set(optics) - set(out))
        if unknown:
            raise ShapeError(f"optics: unknown keys {unknown}; expected {sorted(out)}")
        for key, value in optics.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise ShapeError(f"optics[{key!r}]: expected a finite number, got {value!r}")
            out[key] = float(value)
    return out


@lru_cache(maxsize=32)
def _gains_cached(effect: str, geometry_key: tuple, optics_key: tuple, mesh: float, variant: str,
                  threads: int | None = 1, scheme: tuple[str, bool, bool] = SCHEMES[VERSION]) -> np.ndarray:
    """The gains; ``threads`` is :func:`solve_threads` of the call (a key only: the solve reads it)."""
    geometry = geometry_from({"side": geometry_key[0], "gaps": list(geometry_key[1]), "n": geometry_key[2]})
    o = dict(optics_key)
    grading, crossings, economy = scheme
    try:
        if effect == "radiation_pressure":
            g = radiation_pressure_gains(geometry, SurfaceOptics(o["eps_tm"], o["rho_tm"]),
                                         SurfaceOptics(o["eps_eh"], o["rho_eh"]), T0=o["T0"], mesh=mesh,
                                         grading=grading, edge_crossings=crossings, economy=economy)
        elif effect == "radiometer":
            g = radiometer_gains(geometry, p=o["p"], T0=o["T0"], rho_tm=o["rm_rho_tm"], rho_eh=o["rm_rho_eh"],
                                 variant=variant, mesh=mesh, eps_tm=o["rm_eps_tm"], eps_eh=o["rm_eps_eh"],
                                 grading=grading, edge_crossings=crossings, economy=economy)
        else:
            g = (_gains_cached("radiation_pressure", geometry_key, optics_key, mesh, variant, threads, scheme)
                 + _gains_cached("radiometer", geometry_key, optics_key, mesh, variant, threads, scheme))
    except ValueError as exc:
        raise ShapeError(f"force gains: {exc}") from None
    g = np.array(g, dtype=np.float64)
    g.setflags(write=False)
    return g


def gain_matrix(effect: str = "total", geometry: dict[str, Any] | None = None, optics: dict[str, Any] | None = None,
                mesh: float = DEFAULT_H, variant: str = "accommodation", *, version: int = VERSION) -> np.ndarray:
    """The ``6 × N_facets`` gain matrix of an effect as a plain (read-only) array.

    Rows F_x, F_y, F_z (N/K), tau_x, tau_y, tau_z (N m/K about the TM centre); columns the
    facets in geometry order (EH facets, then TM facets). Cached in-process. ``version``: the
    gains of that version of ``lpf.force_block`` (:data:`SCHEMES`; default the current one).
    """
    if isinstance(version, bool) or version not in SCHEMES:
        raise ShapeError(f"version: expected one of {sorted(SCHEMES)}, got {version!r}")
    if effect not in EFFECTS:
        raise ShapeError(f"effect: expected one of {sorted(EFFECTS)}, got {effect!r}")
    if isinstance(mesh, (bool, np.bool_)) or not (isinstance(mesh, (int, float)) and np.isfinite(mesh) and mesh > 0):
        raise ShapeError(f"mesh: expected a radiosity-mesh size > 0 m, got {mesh!r}")
    if not isinstance(variant, str) or variant not in VARIANTS:
        raise ShapeError(f"variant: expected one of {list(VARIANTS)}, got {variant!r}")
    geo = geometry_from(geometry)
    opt = _optics(optics)
    _check_optics(effect, opt, variant)
    _check_mesh_size(geo, float(mesh), SCHEMES[version][0])
    key = (geo.side, tuple(geo.gaps), geo.n)
    return _gains_cached(effect, key, tuple(sorted(opt.items())), float(mesh), variant, solve_threads(),
                         SCHEMES[version])


def _check_optics(effect: str, o: dict[str, float], variant: str) -> None:
    """Range checks of the optics an effect uses, naming the public ``optics`` keys."""
    def unit(*keys: str) -> None:
        for k in keys:
            if not (0.0 <= o[k] <= 1.0):
                raise ShapeError(f"optics[{k!r}]: expected a value in [0, 1], got {o[k]!r}")

    def pair(eps: str, rho: str, surface: str, tol: float) -> None:
        if o[eps] + o[rho] > 1.0 + tol:
            raise ShapeError(f"optics[{eps!r}] + optics[{rho!r}] ({surface} emissivity + reflectivity): "
                             f"expected <= 1, got {o[eps]!r} + {o[rho]!r} = {o[eps] + o[rho]!r}")

    if not o["T0"] > 0:
        raise ShapeError(f"optics['T0']: expected a temperature > 0 K, got {o['T0']!r}")
    if effect in ("radiation_pressure", "total"):
        unit("eps_tm", "rho_tm", "eps_eh", "rho_eh")
        pair("eps_tm", "rho_tm", "TM", 1e-12)
        pair("eps_eh", "rho_eh", "EH", 1e-12)
    if effect in ("radiometer", "total"):
        if not o["p"] >= 0:
            raise ShapeError(f"optics['p']: expected a pressure >= 0 Pa, got {o['p']!r}")
        unit("rm_rho_tm", "rm_rho_eh", "rm_eps_tm", "rm_eps_eh")
        if variant == "paper_equivalent_emissivity":
            pair("rm_eps_tm", "rm_rho_tm", "TM radiometer", 0.0)
            pair("rm_eps_eh", "rm_rho_eh", "EH radiometer", 0.0)


@lru_cache(maxsize=64)
def _finest_cells(geo: Any, h: float, grading: str) -> tuple[float, str]:
    r2 = max(DEFAULT_LEVELS) ** 2
    ext = geo.eh_half
    area = 8.0 * (ext[0] * ext[1] + ext[1] * ext[2] + ext[0] * ext[2]) + 24.0 * geo.half ** 2
    bound = r2 * area / h ** 2
    if bound > _max_mesh_cells():
        return bound, "at least"
    return r2 * build_mesh.__wrapped__(geo, h, grading, 0, 1).size, ""


def _check_mesh_size(geo: Any, h: float, grading: str) -> None:
    """Refuse a radiosity mesh whose finest Richardson level's operators would not fit in the
    machine's physical memory (:data:`OPERATOR_BYTES_PER_CELL2`; a raw MemoryError, or the
    kernel's out-of-memory kill, otherwise).

    Checked before anything is allocated: first a lower bound (every face axis of length
    ``L`` gets at least ``L / h`` cells), then the exact count of the ``refine = 1`` mesh,
    which the level ``refine = r`` multiplies by ``r²``.
    """
    cells, what = _finest_cells(geo, h, grading)
    limit = _max_mesh_cells()
    if cells > limit:
        gib = OPERATOR_BYTES_PER_CELL2 * (cells / 8.0) ** 2 / 2 ** 30
        mem = _physical_memory()
        have = f"this machine has {mem / 2 ** 30:.3g} GiB" if mem else "the limit is 80000 cells"
        raise ShapeError(f"mesh: {h!r} m gives {what}{' ' if what else ''}{cells:.0f} radiosity cells on the finest "
                         f"Richardson level (refine {max(DEFAULT_LEVELS)}): the operators would need ~{gib:.3g} GiB "
                         f"and {have}; use a larger mesh (default {DEFAULT_H} m)")


@operation("lpf.force_block", 4, public_path="lp.lpf.force_block")
def force_block(
    effect: str = "total",
    geometry: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    name: str | None = None,
) -> StateSpaceModel:
    """Static (D-only) force/torque block of one thermal effect, or of both (``"total"``).

    Parameters
    ----------
    effect : {"radiation_pressure", "radiometer", "total"}
        Which effect; ``"total"`` is the sum of both gain matrices.
    geometry : dict, optional
        ``{"side", "gaps", "n"}`` as for :func:`~ltpda_py.lpf.thermal_model.thermal_model`.
    optics : dict, optional
        Overrides of :data:`DEFAULT_OPTICS` (ε, ρ of TM and EH for radiation pressure; ``rm_*``
        for the radiometer effect; pressure ``p`` in Pa; ``T0`` in K).
    mesh : float
        Radiosity-mesh size in m (smaller: more accurate, slower).
    variant : {"accommodation", "paper_equivalent_emissivity"}
        Radiometer formulation (see :func:`~ltpda_py.lpf.exchange.radiometer_gains`).

    Returns
    -------
    StateSpaceModel
        No states; inputs ``T_<facet>`` (K); outputs ``F_x<sfx> ... tau_z<sfx>`` (N, N m).

    Notes
    -----
    Version 4: the gains of the ``"blended"`` mesh with the economy assembly (:data:`SCHEMES`;
    docs/performance.md, session 14); they differ from version 3's by <= 1.0e-6 of the
    largest entry. Versions 1-3 are kept for replay (:func:`force_block_v3` ...).
    """
    return _force_block(effect, geometry, optics, mesh, variant, name, 4)


@operation("lpf.force_block", 3, public_path="lp.lpf.forces.force_block_v3")
def force_block_v3(
    effect: str = "total",
    geometry: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    name: str | None = None,
) -> StateSpaceModel:
    """Version 3 of :func:`force_block`: the gains of the ``"blended"`` mesh without edge
    crossings, every Richardson level assembled with 8-point TM momentum and both estimates of
    each reciprocal couple averaged (:data:`SCHEMES`). Kept so that files holding version 3
    replay bit-exactly; use :func:`force_block`."""
    return _force_block(effect, geometry, optics, mesh, variant, name, 3)


@operation("lpf.force_block", 2, public_path="lp.lpf.forces.force_block_v2")
def force_block_v2(
    effect: str = "total",
    geometry: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    name: str | None = None,
) -> StateSpaceModel:
    """Version 2 of :func:`force_block`: the gains of the ``"graded"`` mesh grading with the
    edge-crossing split points of the shadow quadrature (:data:`SCHEMES`). Kept so that files
    holding version 2 replay bit-exactly; use :func:`force_block`."""
    return _force_block(effect, geometry, optics, mesh, variant, name, 2)


@operation("lpf.force_block", 1, public_path="lp.lpf.forces.force_block_v1")
def force_block_v1(
    effect: str = "total",
    geometry: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    name: str | None = None,
) -> StateSpaceModel:
    """Version 1 of :func:`force_block`: the same block, its radiosity solve on the caller's
    BLAS thread count (the last bits of its gains depend on that count). Kept so that files
    holding version 1 replay bit-exactly where they were made; use :func:`force_block`."""
    with caller_blas_solve():
        return _force_block(effect, geometry, optics, mesh, variant, name, 1)


def _force_block(effect: str, geometry: dict[str, Any] | None, optics: dict[str, Any] | None, mesh: float,
                 variant: str, name: str | None, version: int) -> StateSpaceModel:
    g = gain_matrix(effect, geometry, optics, mesh, variant, version=version)
    geo = geometry_from(geometry)
    names = [f"T_{n}" for n in geo.facets().names]
    sfx = EFFECTS[effect]
    outputs = [a + sfx for a in AXES]
    return make_ssm(np.zeros((0, 0)), np.zeros((0, len(names))), np.zeros((6, 0)), g, None,
                    inputs=names, outputs=outputs, states=[], input_units="K",
                    output_units=["N"] * 3 + ["N m"] * 3, params={"mesh": float(mesh), **_optics(optics)},
                    name=name or f"forces{sfx or '_total'}",
                    description=f"LPF TM {effect.replace('_', ' ')} force/torque gains (per K of each facet)")
