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
* **Seeding**: the generator for facet ``i`` is ``numpy.random.default_rng([seed, i])``, so a
  facet's result does not depend on which other facets are traced.

Speed (numerical choices, second version)
-----------------------------------------
* **Symmetry** (``symmetry=True``, default): the cavity is invariant under the three
  coordinate mirrors, which permute the facets; only one facet per mirror orbit is traced
  (6 of the 48 default facets: one per wall direction and surface) — always the one with
  all centre coordinates >= 0, seeded with its own index — and the gains of the others
  follow by mirroring (force components change sign with the mirrored axes, torques as an
  axial vector).  ``symmetry=False`` traces every requested facet.
* **Transport kernel**: positions and directions are kept as separate coordinate arrays
  (structure of arrays), the slab tests are done with one reciprocal per component, the
  arrays are compacted as rays end, and each facet's rays go through in batches of up to
  ``batch`` rays, so that one step of the loop (one bounce of every live ray) costs a few
  tens of whole-array operations.  Pure numpy, float64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.constants import c as SPEED_OF_LIGHT
from scipy.constants import sigma as STEFAN_BOLTZMANN

from .geometry import Geometry, SurfaceOptics

_TM_OPTICS = SurfaceOptics(0.02, 0.98)  # paper Table 2 (kept local: no import of exchange)
_EH_OPTICS = SurfaceOptics(0.05, 0.95)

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
    """

    gains: np.ndarray
    stderr: np.ndarray
    facets: np.ndarray
    n_rays: int
    seed: int
    mean_bounces: float
    traced: np.ndarray = None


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
        Rays traced simultaneously (memory control: ~80 bytes per ray).
    max_bounces : int
        Safety cap on surface hits per batch.
    symmetry : bool
        Trace one facet per mirror orbit and map (see module notes).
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
    hits_total = 0
    for i in traced:
        is_tm = table.surface[i] == "TM"
        power = emission_per_kelvin[1 if is_tm else 0] * table.area[i]
        rng = np.random.default_rng([int(seed), int(i)])
        s1 = np.zeros(6)
        s2 = np.zeros(6)
        done = 0
        while done < n_rays:
            m = min(int(batch), n_rays - done)
            tally, hits = _trace_batch(rng, m, lo[i], hi[i], table.normal[i], is_tm, box,
                                       cube, reflectivity, max_bounces)
            s1 += tally.sum(axis=0)
            s2 += np.einsum("ij,ij->j", tally, tally)
            hits_total += hits
            done += m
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
        mean_bounces=float(mb), traced=traced,
    )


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
) -> MonteCarloGains:
    """Monte-Carlo radiation-pressure gains (same physics as
    :func:`~ltpda_py.lpf.exchange.radiation_pressure_gains`)."""
    if not (np.isfinite(T0) and T0 > 0):
        raise ValueError(f"T0 (temperature, K) must be finite and > 0, got {T0!r}")
    k = 4.0 * STEFAN_BOLTZMANN * T0**3
    return trace_gains(
        geometry, (k * eh.emissivity, k * tm.emissivity), (eh.reflectivity, tm.reflectivity),
        1.0 / SPEED_OF_LIGHT, n_rays=n_rays, seed=seed, facets=facets, symmetry=symmetry,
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
) -> MonteCarloGains:
    """Monte-Carlo radiometer gains, accommodation variant (molecules as rays: re-emitted
    without accommodation with probability ρ, 'emission' ``(1 − ρ) A dT``, momentum scale
    ``3 p / (8 T0)``)."""
    if not (np.isfinite(T0) and T0 > 0):
        raise ValueError(f"T0 (temperature, K) must be finite and > 0, got {T0!r}")
    if not (np.isfinite(p) and p >= 0):
        raise ValueError(f"p (pressure, Pa) must be finite and >= 0, got {p!r}")
    return trace_gains(
        geometry, (1.0 - rho_eh, 1.0 - rho_tm), (rho_eh, rho_tm), 3.0 * p / (8.0 * T0),
        n_rays=n_rays, seed=seed, facets=facets, symmetry=symmetry,
    )
