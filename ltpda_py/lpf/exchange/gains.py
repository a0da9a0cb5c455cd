"""The public gain matrices of the two effects (defaults: Richardson-extrapolated).

:func:`radiation_pressure_gains` and :func:`radiometer_gains` build the mesh, the operators
and the solve for one effect; with ``extrapolate=True`` (default) they return the
extrapolation of :mod:`.richardson` over the refinement levels.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..geometry import Geometry, SurfaceOptics
from .effects import EH_OPTICS, TM_OPTICS, _rm_params, _rp_params
from .mesh import DEFAULT_GRADING, DEFAULT_H, build_mesh
from .operators import exchange_operators
from .richardson import DEFAULT_LEVELS, _check_levels, _extrapolate_levels, _level_gains, assembly_options
from .solve import exchange_gains

__all__ = ["radiation_pressure_gains", "radiometer_gains"]


def _gains(geometry, mesh, solver, uniform_facets, grading, extrapolate, levels, params,
           edge_crossings, economy):
    if uniform_facets:
        m = build_mesh(geometry, mesh, grading)
        ops = exchange_operators(m, "full", edge_crossings=edge_crossings, **assembly_options(economy, "full", m))
        return exchange_gains(ops, *params, uniform_facets=True)
    if not extrapolate:
        m = build_mesh(geometry, mesh, grading)
        return exchange_gains(exchange_operators(m, solver, edge_crossings=edge_crossings,
                                                 **assembly_options(economy, solver, m)), *params)
    levels = _check_levels(levels)
    g, _ = _level_gains(geometry, mesh, grading, levels, solver, params, edge_crossings, economy)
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
    edge_crossings: bool = False,
    economy: bool = True,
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
    grading : {"graded", "blended", "uniform", "cosine"}
        Radiosity-mesh spacing (see :func:`build_mesh`).
    extrapolate : bool
        Richardson extrapolation over the refinement ``levels`` of the base mesh ``h``
        (default); ``False`` returns the gains on the single mesh ``h`` (``refine=1``).
    levels : tuple of int
        Refinement multipliers of the extrapolation (see :func:`gain_estimate`).
    edge_crossings : bool
        The shadow quadrature's extra outer split points (see :func:`exchange_operators`):
        ``True`` with ``grading="graded"`` gives the gains of ``lpf.force_block`` version 2.
    economy : bool
        The cheaper assembly of ``lpf.force_block`` version 4 (default; see
        :func:`~ltpda_py.lpf.exchange.gain_estimate`); ``False`` with the other defaults gives
        the gains of version 3, with ``grading="graded"`` and ``edge_crossings=True`` those of
        version 2.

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
    return _gains(geometry, mesh, solver, uniform_facets, grading, extrapolate, levels, params,
                  edge_crossings, economy)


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
    edge_crossings: bool = False,
    economy: bool = True,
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
    solver, uniform_facets, grading, extrapolate, levels, edge_crossings, economy
        As for :func:`radiation_pressure_gains`.

    Returns
    -------
    ndarray, shape (6, geometry.n_facets)
        Forces (N/K) and torques (N·m/K) as for :func:`radiation_pressure_gains`.
    """
    params = _rm_params(p, T0, rho_tm, rho_eh, variant, eps_tm=eps_tm, eps_eh=eps_eh)
    return _gains(geometry, mesh, solver, uniform_facets, grading, extrapolate, levels, params,
                  edge_crossings, economy)
