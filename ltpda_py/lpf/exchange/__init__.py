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

The mesh (``grading="graded"``; the default ``"blended"`` below modifies it) is a fixed map
of a uniform parameter grid: on each half axis, uniform cells of about ``h`` between facet
edges, a quadratic grading ``x = a − (a − b)(1 − s)²`` on the last interval before a (projected) TM edge ``a`` and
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
comparison. ``grading="blended"`` (the default since session 8, ``lpf.force_block`` version 3)
mixes 30 % of a smoothstep into the graded interval's map, so that the cells next to the facet
edges at the face centres are 0.7× as large: with the same levels its worst torque entry
extrapolates to 0.79–0.84e-4 of the largest torque instead of 1.1–1.3e-4 against the limit
shared by both gradings (fitted to M = 4 … 8 of both; docs/performance.md, "Force gains").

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
  the symmetry blocks there.  Measured: both effects' default gains in ≈ 1.4–1.9 s on 2
  cores, warm, with the CPU's own OpenBLAS kernels, depending on the host's speed
  (``benchmarks/bench_lpf_gains.py``, docs/performance.md, session 14).
* **Symmetry** (``solver="symmetric"``, default): the cavity is invariant under the three
  coordinate mirrors (group Z₂³).  Only the rows of the EH patches with all centre
  coordinates > 0 (one per orbit) are assembled, directly into the 8 symmetry-adapted
  blocks; each output (F_x … τ_z) transforms by one character, so only its block is needed
  (6 of 8).
* **Elimination of the TM**: TM patches only see the EH, so ``J_TM = E_TM + ρ_TM P J_EH``
  is substituted; the optics-free product ``P D⁻¹ Pᵀ`` is shared by both effects and cached.
  With reciprocity the remaining EH system is ``D_E (D_E⁻¹ − ρ_EH (M + ρ_TM Q))`` with ``M``,
  ``Q`` symmetric, so each block is solved by one Cholesky factorisation, which reads one
  triangle: ``M`` and ``Q`` are kept in one array (``M`` on and below the diagonal, ``Q``
  above, ``Q``'s diagonal apart), a third less memory for the cached operators.
* **Adjoint**: one solve per output gives the output's row of the gain matrix for all 48
  facets at once.
* **Economy assembly** (``economy=True``, the default since session 14, ``lpf.force_block``
  version 4; ``False`` is version 3): a Richardson level whose cells nest in a finer level's is
  restricted from it exactly (the M = 2 level from M = 4, :mod:`.nested`: area-weighted sums,
  the same integrals with the finer quadrature), the TM momentum of each EH patch uses 4
  Gauss points per axis instead of 8 where the cells are at most 6 mm, and the TM shadow
  between the two walls of one axis is computed for one pair of each reciprocal couple
  (``opposite_once`` of :func:`exchange_operators`; the symmetric block takes the other from
  reciprocity instead of averaging both estimates). 5-13 % less CPU; the default gains move
  by <= 1.0e-6 of their largest entry (docs/performance.md, session 14).
* ``solver="full"`` assembles the whole dense ``F`` from the same face-pair blocks and
  solves the full radiosity system (for checks); the pairwise assembly of the first version
  (one analytic view factor per pair, Gauss visible fractions, closure by Sinkhorn) is kept
  as ``assembly="pairwise"`` with ``solver="full"`` for benchmarking only.
* Operators are cached per ``(mesh, solver, ...)`` in-process (``functools.lru_cache``;
  ``Geometry`` and ``RadiosityMesh`` are hashable), so the two effects and repeated calls
  share them.

Where each part lives
---------------------
=====================  ======================================================================
module                 question it answers
=====================  ======================================================================
:mod:`.symmetry`       the mirror group Z₂³ and the characters of the six outputs
:mod:`.mesh`           the radiosity mesh (:func:`build_mesh`, :class:`RadiosityMesh`)
:mod:`.face_pairs`     the view-factor blocks between face pairs (threaded)
:mod:`.operators`      the assembled, cached exchange operators (:func:`exchange_operators`)
:mod:`.pairwise`       the first version's pair-by-pair assembly (benchmark baseline)
:mod:`.solve`          the radiosity solve → gain matrix (:func:`exchange_gains`)
:mod:`.effects`        radiation pressure / radiometer as emission, reflectivity, scale
:mod:`.richardson`     extrapolation over refinements, error estimate (:func:`gain_estimate`)
:mod:`.nested`         a coarse level's operators restricted exactly from a finer nested one
:mod:`.gains`          :func:`radiation_pressure_gains`, :func:`radiometer_gains`
=====================  ======================================================================

Every public name (and the private helpers that tests and benchmarks use) is re-exported
here, so ``from ltpda_py.lpf.exchange import radiation_pressure_gains`` keeps working.
"""

from __future__ import annotations

# The private helpers (``X as X``) are re-exported because tests/ and benchmarks/ import
# them from this path.
from .effects import EH_OPTICS, TM_OPTICS
from .effects import _check_T0 as _check_T0
from .effects import _rm_params as _rm_params
from .effects import _rp_params as _rp_params
from .gains import radiation_pressure_gains, radiometer_gains
from .mesh import DEFAULT_GRADING, DEFAULT_H, RadiosityMesh, build_mesh
from .operators import ExchangeOperators, exchange_operators
from .operators import _symmetric_operators as _symmetric_operators
from .richardson import DEFAULT_LEVELS, GainEstimate, gain_estimate
from .richardson import _extrapolate_levels as _extrapolate_levels
from .richardson import _rel as _rel
from .richardson import _richardson_weights as _richardson_weights
from .solve import _spd_solve as _spd_solve
from .solve import exchange_gains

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
