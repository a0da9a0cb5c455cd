"""Independent Monte-Carlo ray tracer of the TM–EH cavity (check of :mod:`.exchange`).

Nothing here uses view factors or the radiosity mesh; only the facet table of
:class:`~ltpda_py.lpf.geometry.Geometry` is shared.  It is pointwise: no uniform-radiosity
assumption anywhere.

Method
------
* **Emission**: for each emitting (isothermal) facet, ``n_rays`` rays start at points drawn
  uniformly on the facet, in directions drawn from the Lambertian (cosine) distribution about
  its normal.  Each ray carries the power ``P_i / n_rays`` with ``P_i = e A_i`` the linearised
  emission per kelvin (``4 ε σ T0³ A`` for radiation, ``α A`` for the radiometer effect).
* **Transport**: straight flights inside the gap (the interior of the EH box minus the TM
  cube): the next hit is the nearer of the box exit (per-axis) and the cube entry (slab
  method).  Both give the hit axis ``c`` and a hit normal ``−sign(d_c) e_c`` into the gap.
* **Surface interaction** (analog Russian roulette): the ray is re-emitted diffusely (new
  cosine-distributed direction) with probability ρ of the surface hit, and otherwise ends
  (absorbed with probability ε, or for ε + ρ < 1 leaving the model) — in every case after
  delivering its incident momentum.
* **Momentum bookkeeping** on the TM (per unit power, to be multiplied by ``1/c`` or by the
  radiometer scale): at each TM hit the incident direction ``d`` (and moment
  ``(x − x_c) × d``); at each diffuse re-emission from the TM, and at emission from a TM
  facet, the *expected* recoil ``−(2/3) n`` (and its moment) — the expectation over the
  cosine law, which is exact and removes a source of variance.
* **Statistics**: each ray's total TM momentum and moment is one sample; gains are sample
  means times the emitted power, standard errors are sample standard deviations / √N.
* **Seeding**: numpy engine: the generator for facet ``i`` is
  ``numpy.random.default_rng([seed, i])``; numba engine: one xoshiro256** generator per chunk
  ``k`` of :data:`~._mc_kernel.CHUNK` rays of facet ``i``, seeded from
  ``numpy.random.SeedSequence([seed, i, k])``.  Either way a facet's result does not depend on
  which other facets are traced, and the same seed gives a bit-identical result.

Speed (numerical choices, third version)
----------------------------------------
* **Symmetry** (``symmetry=True``, default): the cavity is invariant under the three
  coordinate mirrors, which permute the facets; only one facet per mirror orbit is traced
  (6 of the 48 default facets: one per wall direction and surface) — always the one with
  all centre coordinates >= 0, seeded with its own index — and the gains of the others
  follow by mirroring (force components change sign with the mirrored axes, torques as an
  axial vector).  ``symmetry=False`` traces every requested facet.
* **Engines** (``engine=``): ``"numba"`` (default via ``"auto"`` when numba is importable)
  is the compiled kernel :mod:`._mc_kernel`: one ray at a time from emission to absorption,
  all in registers (no per-ray arrays), IEEE float64 without fast-math, the numpy kernel's
  ``np.where`` rules written as branch-free selects; the chunks of all traced facets are
  spread over the threads with ``numba.prange`` and their partial sums (Σ tally, Σ tally²,
  hits) are added in chunk order afterwards, so the result is bit-identical for any
  ``numba.get_num_threads()``.  ``"numpy"`` is the original vectorised kernel
  (:func:`_trace_batch`: structure of arrays, one reciprocal per component, arrays compacted
  as rays end, batches of up to ``batch`` rays; one step of the loop, one bounce of every
  live ray, costs a few tens of whole-array operations); it stays as fallback and
  cross-check.  Both implement the same rules (slab tests and tie-breaks, snapping, normals,
  roulette, tallies, per-ray ``max_bounces`` cap; fed the same random numbers, they give the
  same per-ray tallies to the last bit, see ``tests/lpf/test_montecarlo.py``) but draw from
  different random streams, so their results agree **statistically** (within their standard
  errors), not bitwise.
* **Measured** (``benchmarks/bench_lpf_mc.py``, 2 shared cores, load ≈ 1): radiation
  pressure with the Table-2 optics (ρ_EH = 0.95, ρ_TM = 0.98, ≈ 27 surface hits per ray),
  1e6 rays per emitting facet, gains of all 48 facets (6 traced): 4.0 s with numba vs 40-45 s
  with numpy (timed on 1e5 rays, extrapolated linearly), ≈ 10-11×; the radiometer (ρ = 0.8,
  ≈ 5 hits per ray) 0.8 s vs 9 s.  Tracing all 48 facets (``symmetry=False``): 34 s and 7 s.
  About 50 ns per surface hit per thread.  The first call in a fresh environment compiles
  the kernel (12.5 s at load 6.7 on the 2 shared cores, 2.1x less than with the helpers
  IR-inlined, measured side by side; docs/performance.md, "First run"); later processes
  load it from numba's on-disk cache (``cache=True``, ≈ 0.2 s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.constants import c as SPEED_OF_LIGHT
from scipy.constants import sigma as STEFAN_BOLTZMANN

from ..core.progress import progress
from .geometry import FacetTable, Geometry, SurfaceOptics

_TM_OPTICS = SurfaceOptics(0.02, 0.98)  # paper Table 2 (kept local: no import of exchange)
_EH_OPTICS = SurfaceOptics(0.05, 0.95)
_ENGINES = ("auto", "numba", "numpy")

__all__ = [
    "MonteCarloGains",
    "facet_orbits",
    "radiation_pressure_gains_mc",
    "radiometer_gains_mc",
    "trace_gains",
]


@dataclass(frozen=True, eq=False)
class MonteCarloGains:
    """Monte-Carlo gain estimate.

    Attributes
    ----------
    gains : ndarray, shape (6, N_facets)
        ``F_x, F_y, F_z`` (N/K), ``τ_x, τ_y, τ_z`` (N·m/K); columns of facets not requested
        are 0.
    stderr : ndarray, shape (6, N_facets)
        Standard errors of ``gains`` (same units).
    facets : ndarray of int
        Facets with a gain column (the requested ones).
    n_rays : int
        Rays per traced facet.
    seed : int
    mean_bounces : float
        Mean number of surface hits per ray.
    traced : ndarray of int
        Facets actually traced (orbit representatives with ``symmetry=True``).
    engine : str
        Transport kernel used, ``"numba"`` or ``"numpy"``.
    """

    gains: np.ndarray
    stderr: np.ndarray
    facets: np.ndarray
    n_rays: int
    seed: int
    mean_bounces: float
    traced: np.ndarray = None
    engine: str = "numpy"


def facet_orbits(geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Mirror orbits of the facets.

    Returns
    -------
    rep : ndarray of int, shape (N_facets,)
        For each facet, the representative of its orbit (the facet of the orbit whose centre
        has all coordinates >= 0).
    mirror : ndarray of int, shape (N_facets,)
        Bit mask ``g`` of the mirrors (bit ``c``: ``x_c → −x_c``) mapping the representative
        onto the facet.
    """
    t = geometry.facets()
    q = 1e-9 * float(np.max(geometry.eh_half))
    key = {tuple(k): i for i, k in enumerate(np.round(t.centre / q).astype(np.int64).tolist())}
    nf = len(t)
    rep = np.full(nf, -1)
    mir = np.zeros(nf, dtype=int)
    for i in range(nf):
        if np.all(t.centre[i] >= -q):
            for g in range(8):
                s = np.array([-1.0 if (g >> c) & 1 else 1.0 for c in range(3)])
                j = key[tuple(np.round(t.centre[i] * s / q).astype(np.int64).tolist())]
                if rep[j] < 0:
                    rep[j] = i
                    mir[j] = g
    if np.any(rep < 0):
        raise RuntimeError("facets are not mirror-symmetric")
    return rep, mir


def _mirror_gains(col: np.ndarray, g: int) -> np.ndarray:
    """Gain column (6, ...) of the mirror image under mask ``g`` (forces polar, torques
    axial vectors)."""
    s = np.array([-1.0 if (g >> c) & 1 else 1.0 for c in range(3)])
    det = float(np.prod(s))
    out = np.array(col, dtype=float, copy=True)
    out[:3] *= s[:, None] if out.ndim == 2 else s
    out[3:] *= (s * det)[:, None] if out.ndim == 2 else s * det
    return out


def trace_gains(
    geometry: Geometry,
    emission_per_kelvin: tuple[float, float],
    reflectivity: tuple[float, float],
    momentum_scale: float,
    *,
    n_rays: int = 100_000,
    seed: int = 0,
    facets: np.ndarray | list[int] | None = None,
    batch: int = 1_000_000,
    max_bounces: int = 1_000_000,
    symmetry: bool = True,
    engine: Literal["auto", "numba", "numpy"] = "auto",
) -> MonteCarloGains:
    """Trace rays from each facet and tally momentum and moment on the TM.

    Parameters
    ----------
    geometry : Geometry
    emission_per_kelvin : (float, float)
        Emission per unit area per kelvin of (EH, TM) facets, e.g. W m⁻² K⁻¹.
    reflectivity : (float, float)
        Diffuse re-emission probability ρ of (EH, TM).
    momentum_scale : float
        Momentum rate per unit exchanged power (``1/c`` for radiation), s/m.
    n_rays : int
        Rays per traced facet (>= 2).
    seed : int
        Base seed (explicit; see module notes).
    facets : sequence of int, optional
        Facets whose gain columns are wanted (default: all).
    batch : int
        Rays traced simultaneously by the numpy engine (memory control: ~80 bytes per ray);
        not used by the numba engine (fixed chunks of ``_mc_kernel.CHUNK`` rays).
    max_bounces : int
        Safety cap on surface hits per ray.
    symmetry : bool
        Trace one facet per mirror orbit and map (see module notes).
    engine : {"auto", "numba", "numpy"}
        Transport kernel: the compiled numba kernel, the pure-numpy one, or ``"auto"`` (numba
        if it can be imported, else numpy).  Same physics, different random streams: the two
        agree statistically, not bitwise (see module notes).

    Returns
    -------
    MonteCarloGains
        With ``engine`` the kernel actually used (``"numba"`` or ``"numpy"``).
    """
    if isinstance(n_rays, bool) or not isinstance(n_rays, (int, np.integer)) or n_rays < 2:
        raise ValueError(f"n_rays must be an int >= 2, got {n_rays!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    for v in reflectivity:
        if not 0.0 <= v <= 1.0:
            raise ValueError(f"reflectivity must be in [0, 1], got {reflectivity!r}")
    if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
        raise ValueError(f"batch must be an int >= 1, got {batch!r}")
    if isinstance(max_bounces, bool) or not isinstance(max_bounces, (int, np.integer)) or max_bounces < 0:
        raise ValueError(f"max_bounces must be a non-negative int, got {max_bounces!r}")
    engine = _resolve_engine(engine)
    table = geometry.facets()
    nf = len(table)
    facets = np.arange(nf) if facets is None else np.asarray(facets, dtype=int).ravel()
    if facets.size and (facets.min() < 0 or facets.max() >= nf):
        raise ValueError(f"facets must be indices in [0, {nf}), got {facets!r}")
    facets = np.unique(facets)
    if symmetry:
        rep, mir = facet_orbits(geometry)
        traced = np.unique(rep[facets])
    else:
        rep, mir = np.arange(nf), np.zeros(nf, dtype=int)
        traced = facets
    box = np.asarray(geometry.eh_half, float)
    cube = geometry.half
    lo, hi = table.corners()
    g_tr = np.zeros((6, nf))
    s_tr = np.zeros((6, nf))
    if engine == "numba":
        sums1, sums2, hits_total = _sums_numba(table, traced, lo, hi, box, cube, reflectivity,
                                               int(n_rays), int(seed), int(max_bounces))
    else:
        sums1, sums2, hits_total = _sums_numpy(table, traced, lo, hi, box, cube, reflectivity,
                                               int(n_rays), int(seed), int(batch), int(max_bounces))
    for i, s1, s2 in zip(traced, sums1, sums2):
        is_tm = table.surface[i] == "TM"
        power = emission_per_kelvin[1 if is_tm else 0] * table.area[i]
        mean = s1 / n_rays
        var = np.maximum(s2 / n_rays - mean * mean, 0.0) * n_rays / (n_rays - 1)
        g_tr[:, i] = momentum_scale * power * mean
        s_tr[:, i] = momentum_scale * power * np.sqrt(var / n_rays)
    gains = np.zeros((6, nf))
    stderr = np.zeros((6, nf))
    for j in facets:
        gains[:, j] = _mirror_gains(g_tr[:, rep[j]], int(mir[j]))
        stderr[:, j] = s_tr[:, rep[j]]
    mb = hits_total / max(1, n_rays * traced.size)
    return MonteCarloGains(
        gains=gains, stderr=stderr, facets=facets, n_rays=int(n_rays), seed=int(seed),
        mean_bounces=float(mb), traced=traced, engine=engine,
    )


def _resolve_engine(engine: object) -> str:
    """Validate ``engine`` and resolve ``"auto"``; raise if numba is asked for but missing."""
    if not isinstance(engine, str) or engine not in _ENGINES:
        raise ValueError(f"engine must be one of {_ENGINES}, got {engine!r}")
    if engine == "numpy":
        return engine
    try:
        import numba  # noqa: F401

        from . import _mc_kernel  # noqa: F401
    except ImportError as exc:
        if engine == "numba":
            raise ImportError(f"engine='numba' needs the numba package ({exc})") from exc
        return "numpy"
    return "numba"


def _sums_numpy(
    table: FacetTable, traced: np.ndarray, lo: np.ndarray, hi: np.ndarray, box: np.ndarray, cube: float,
    reflectivity: tuple[float, float], n_rays: int, seed: int, batch: int, max_bounces: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Per-facet sums (s1, s2: (nt, 6)) of the per-ray tallies and total hits, numpy engine."""
    sums1 = np.zeros((traced.size, 6))
    sums2 = np.zeros((traced.size, 6))
    hits_total = 0
    for r, i in progress(list(enumerate(traced)), desc="Monte Carlo (numpy)", unit="facet"):
        is_tm = table.surface[i] == "TM"
        rng = np.random.default_rng([seed, int(i)])
        done = 0
        while done < n_rays:
            m = min(batch, n_rays - done)
            tally, hits = _trace_batch(rng, m, lo[i], hi[i], table.normal[i], is_tm, box,
                                       cube, reflectivity, max_bounces)
            sums1[r] += tally.sum(axis=0)
            sums2[r] += np.einsum("ij,ij->j", tally, tally)
            hits_total += hits
            done += m
    return sums1, sums2, hits_total


def _sums_numba(
    table: FacetTable, traced: np.ndarray, lo: np.ndarray, hi: np.ndarray, box: np.ndarray, cube: float,
    reflectivity: tuple[float, float], n_rays: int, seed: int, max_bounces: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Same as :func:`_sums_numpy` with the compiled kernel (chunked, thread-count independent)."""
    from . import _mc_kernel as kern

    nt = traced.size
    if nt == 0:
        return np.zeros((0, 6)), np.zeros((0, 6)), 0
    n_chunks = -(-n_rays // kern.CHUNK)
    axis0 = np.asarray(table.axis[traced], dtype=np.int64)
    sign0 = np.ascontiguousarray(table.normal[traced, axis0], dtype=float)
    states = np.concatenate([kern.chunk_states(seed, int(i), n_chunks) for i in traced])
    chunk_facet = np.repeat(np.arange(nt, dtype=np.int64), n_chunks)
    chunk_start = np.tile(np.arange(n_chunks, dtype=np.int64) * kern.CHUNK, nt)
    s1, s2, hits = kern.trace_facets(
        np.ascontiguousarray(lo[traced]), np.ascontiguousarray(hi[traced]), axis0, sign0,
        np.asarray(table.surface[traced] == "TM"), n_rays, chunk_facet, chunk_start, states,
        np.ascontiguousarray(box, dtype=float), float(cube), float(reflectivity[0]),
        float(reflectivity[1]), max_bounces,
    )
    return s1, s2, int(hits.sum())


def _cosine_directions(rng, n, axis, sign):
    """Lambertian directions (three arrays) about normals ``sign · e_axis`` (per ray).

    Malley's method: a uniform point ``(t1, t2)`` of the unit disk (rejection from the
    square) gives the in-plane components, ``sqrt(1 − t1² − t2²)`` the normal one.
    """
    t1 = np.empty(n)
    t2 = np.empty(n)
    filled = 0
    while filled < n:
        need = n - filled
        u = rng.random((2, int(need * 1.3) + 16)) * 2.0 - 1.0
        ok = np.flatnonzero(u[0] * u[0] + u[1] * u[1] <= 1.0)[:need]
        t1[filled : filled + ok.size] = u[0, ok]
        t2[filled : filled + ok.size] = u[1, ok]
        filled += ok.size
    cn = np.sqrt(np.maximum(1.0 - t1 * t1 - t2 * t2, 0.0)) * sign
    dx = np.where(axis == 0, cn, t1)
    dy = np.where(axis == 1, cn, np.where(axis == 0, t1, t2))
    dz = np.where(axis == 2, cn, t2)
    return dx, dy, dz


def _trace_batch(rng, m, lo, hi, normal, is_tm, box, cube, rho, max_bounces):
    """Trace ``m`` rays from one facet; return per-ray (m, 6) TM tallies and hit count."""
    tal = np.zeros((6, m))
    r = rng.random((3, m))
    x = lo[0] + (hi[0] - lo[0]) * r[0]
    y = lo[1] + (hi[1] - lo[1]) * r[1]
    z = lo[2] + (hi[2] - lo[2]) * r[2]
    ax0 = int(np.argmax(np.abs(normal)))
    s0 = float(normal[ax0])
    dx, dy, dz = _cosine_directions(rng, m, np.full(m, ax0), np.full(m, s0))
    if is_tm:
        rec = -(2.0 / 3.0) * np.asarray(normal, float)
        tal[:3] += rec[:, None]
        tal[3] += y * rec[2] - z * rec[1]
        tal[4] += z * rec[0] - x * rec[2]
        tal[5] += x * rec[1] - y * rec[0]
    idx = np.arange(m)
    bx, by, bz = box
    a = cube
    rho_eh, rho_tm = rho
    hits = 0
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(max_bounces):
            n = idx.size
            if n == 0:
                break
            hits += n
            ix, iy, iz = 1.0 / dx, 1.0 / dy, 1.0 / dz
            # exit of the EH box: the wall ahead along each axis
            tx = (np.copysign(bx, dx) - x) * ix
            ty = (np.copysign(by, dy) - y) * iy
            tz = (np.copysign(bz, dz) - z) * iz
            # entry into / exit from the TM cube's slabs (entry plane at -sign(d) a)
            nx_ = (np.copysign(a, -dx) - x) * ix
            ny_ = (np.copysign(a, -dy) - y) * iy
            nz_ = (np.copysign(a, -dz) - z) * iz
            t_out = np.minimum(np.minimum((np.copysign(a, dx) - x) * ix,
                                          (np.copysign(a, dy) - y) * iy),
                               (np.copysign(a, dz) - z) * iz)
            mx = nx_ >= np.maximum(ny_, nz_)
            my = ~mx & (ny_ >= nz_)
            t_in = np.where(mx, nx_, np.where(my, ny_, nz_))
            bxm = tx <= np.minimum(ty, tz)
            bym = ~bxm & (ty <= tz)
            t_box = np.where(bxm, tx, np.where(bym, ty, tz))
            on_tm = (t_in <= t_out) & (t_in > 0) & (t_in < t_box)
            m0 = np.where(on_tm, mx, bxm)
            m1 = np.where(on_tm, my, bym)
            m2 = ~(m0 | m1)
            t = np.where(on_tm, t_in, t_box)
            x += t * dx
            y += t * dy
            z += t * dz
            # snap the hit coordinate onto the surface; normal into the gap
            dsel = np.where(m0, dx, np.where(m1, dy, dz))
            sgn = np.sign(dsel)
            plane = sgn * np.where(on_tm, -a, np.where(m0, bx, np.where(m1, by, bz)))
            x = np.where(m0, plane, x)
            y = np.where(m1, plane, y)
            z = np.where(m2, plane, z)
            axis = m1 + 2 * m2
            nsign = -sgn
            keep = rng.random(n) < np.where(on_tm, rho_tm, rho_eh)
            k = np.flatnonzero(on_tm)
            if k.size:
                # incident momentum, plus the expected recoil -(2/3) n of a diffuse
                # re-emission from the TM
                ik = idx[k]
                w = np.where(keep[k], -(2.0 / 3.0) * nsign[k], 0.0)
                ak = axis[k]
                ux = dx[k] + np.where(ak == 0, w, 0.0)
                uy = dy[k] + np.where(ak == 1, w, 0.0)
                uz = dz[k] + np.where(ak == 2, w, 0.0)
                px, py, pz = x[k], y[k], z[k]
                tal[0, ik] += ux
                tal[1, ik] += uy
                tal[2, ik] += uz
                tal[3, ik] += py * uz - pz * uy
                tal[4, ik] += pz * ux - px * uz
                tal[5, ik] += px * uy - py * ux
            if not keep.any():
                break
            idx, x, y, z = idx[keep], x[keep], y[keep], z[keep]
            axis, nsign = axis[keep], nsign[keep]
            dx, dy, dz = _cosine_directions(rng, idx.size, axis, nsign)
    return tal.T, hits


def radiation_pressure_gains_mc(
    geometry: Geometry,
    tm: SurfaceOptics = _TM_OPTICS,
    eh: SurfaceOptics = _EH_OPTICS,
    T0: float = 293.0,
    *,
    n_rays: int = 100_000,
    seed: int = 0,
    facets: np.ndarray | list[int] | None = None,
    symmetry: bool = True,
    engine: Literal["auto", "numba", "numpy"] = "auto",
) -> MonteCarloGains:
    """Monte-Carlo radiation-pressure gains (same physics as
    :func:`~ltpda_py.lpf.exchange.radiation_pressure_gains`).

    Parameters
    ----------
    geometry : Geometry
    tm, eh : SurfaceOptics
        Grey diffuse optics of the TM and EH surfaces (default paper Table 2).
    T0 : float
        Reference temperature, K (emission per kelvin ``4 ε σ T0³``).
    n_rays, seed, facets, symmetry, engine
        As in :func:`trace_gains`.

    Returns
    -------
    MonteCarloGains
        Gains in N/K and N·m/K.
    """
    k = 4.0 * STEFAN_BOLTZMANN * _check_T0(T0) ** 3
    return trace_gains(
        geometry, (k * eh.emissivity, k * tm.emissivity), (eh.reflectivity, tm.reflectivity),
        1.0 / SPEED_OF_LIGHT, n_rays=n_rays, seed=seed, facets=facets, symmetry=symmetry,
        engine=engine,
    )


def radiometer_gains_mc(
    geometry: Geometry,
    p: float = 1e-5,
    T0: float = 293.0,
    rho_tm: float = 0.8,
    rho_eh: float = 0.8,
    *,
    n_rays: int = 100_000,
    seed: int = 0,
    facets: np.ndarray | list[int] | None = None,
    symmetry: bool = True,
    engine: Literal["auto", "numba", "numpy"] = "auto",
) -> MonteCarloGains:
    """Monte-Carlo radiometer gains, accommodation variant (molecules as rays: re-emitted
    without accommodation with probability ρ, 'emission' ``(1 − ρ) A dT``, momentum scale
    ``3 p / (8 T0)``).

    Parameters
    ----------
    geometry : Geometry
    p : float
        Residual gas pressure, Pa.
    T0 : float
        Reference temperature, K.
    rho_tm, rho_eh : float
        Probability of re-emission without accommodation at the TM and EH (dimensionless).
    n_rays, seed, facets, symmetry, engine
        As in :func:`trace_gains`; the result is a :class:`MonteCarloGains` in N/K and N·m/K
        as for :func:`radiation_pressure_gains_mc`.
    """
    _check_T0(T0)
    if not (np.isfinite(p) and p >= 0):
        raise ValueError(f"p (pressure, Pa) must be finite and >= 0, got {p!r}")
    return trace_gains(
        geometry, (1.0 - rho_eh, 1.0 - rho_tm), (rho_eh, rho_tm), 3.0 * p / (8.0 * T0),
        n_rays=n_rays, seed=seed, facets=facets, symmetry=symmetry,
        engine=engine,
    )


def _check_T0(T0: float) -> float:
    """``T0`` (K) as a float, or ValueError unless finite and > 0."""
    if not (np.isfinite(T0) and T0 > 0):
        raise ValueError(f"T0 (temperature, K) must be finite and > 0, got {T0!r}")
    return float(T0)
