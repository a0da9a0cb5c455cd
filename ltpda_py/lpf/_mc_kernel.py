"""Compiled (numba) transport kernel of the Monte-Carlo ray tracer (:mod:`.montecarlo`).

The physics and bookkeeping are those of the numpy kernel ``montecarlo._trace_batch``, written
one ray at a time (same slab tests, same tie-breaking between axes, same snapping of the hit
coordinate onto the hit plane, same normal into the gap, same analog Russian roulette and the
same per-ray tally of incident directions and expected diffuse recoils on the TM, same
``max_bounces`` cap per ray).  Arithmetic is IEEE float64 (``fastmath=False``,
``error_model="numpy"`` so that ``1/0 = ±inf`` as in numpy).

Random numbers
--------------
xoshiro256** (Blackman & Vigna), doubles from the top 53 bits (``(x >> 11) · 2⁻⁵³``, in
[0, 1)).  The rays of a facet are cut into chunks of :data:`CHUNK` rays; chunk ``k`` of facet
``i`` has its own generator, seeded with
``numpy.random.SeedSequence([seed, i, k]).generate_state(4, numpy.uint64)``.  Chunks are traced
in parallel (``numba.prange``) and each writes its partial sums to its own row; the rows are
added in chunk order afterwards, so the result does not depend on the number of threads or on
their scheduling, and chunk ``k`` of a facet holds the same rays whatever ``n_rays`` is (for
``n_rays`` beyond the chunk).

Draw order per ray: three uniforms for the start point (x, y, z), then the start direction
(pairs of uniforms, Malley's method with rejection from the square); per surface hit one
uniform for the roulette, then (if the ray survives) the new direction.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["CHUNK", "chunk_states", "trace_facets"]

#: Rays per chunk (one generator and one row of partial sums per chunk).
CHUNK: int = 4096

_TWO_M53 = 1.0 / 9007199254740992.0  # 2**-53


def chunk_states(seed: int, facet: int, n_chunks: int) -> np.ndarray:
    """Seeds of the chunk generators of one facet.

    Parameters
    ----------
    seed : int
        Base seed (>= 0).
    facet : int
        Facet index (>= 0).
    n_chunks : int
        Number of chunks.

    Returns
    -------
    ndarray of uint64, shape (n_chunks, 4)
        xoshiro256 states ``SeedSequence([seed, facet, k]).generate_state(4, uint64)``; never
        all zero (an all-zero draw, probability 2⁻²⁵⁶, is replaced by a fixed non-zero word).
    """
    out = np.empty((int(n_chunks), 4), dtype=np.uint64)
    for k in range(int(n_chunks)):
        out[k] = np.random.SeedSequence([int(seed), int(facet), k]).generate_state(4, np.uint64)
        if not out[k].any():
            out[k, 0] = np.uint64(0x9E3779B97F4A7C15)
    return out


# The helpers below are plain compiled functions (LLVM inlines them into the kernel);
# numba IR inlining (``inline="always"``, the first version) gave the same bits and speed
# but 2.1x the compile time in a fresh environment (docs/performance.md, "First run").
@numba.njit(cache=True)
def _rotl(x: np.uint64, k: np.uint64) -> np.uint64:
    return (x << k) | (x >> (np.uint64(64) - k))


@numba.njit(cache=True)
def _uniform(s: np.ndarray) -> float:
    """Next double in [0, 1) from the xoshiro256** state ``s`` (uint64[4], updated)."""
    s0 = s[0]
    s1 = s[1]
    s2 = s[2]
    s3 = s[3]
    result = _rotl(s1 * np.uint64(5), np.uint64(7)) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, np.uint64(45))
    s[0] = s0
    s[1] = s1
    s[2] = s2
    s[3] = s3
    return np.float64(result >> np.uint64(11)) * _TWO_M53


@numba.njit(cache=True)
def _nan_min(a: float, b: float) -> float:
    """``numpy.minimum`` of two scalars (NaN propagates)."""
    r = a if a < b else b
    r = b if b != b else r
    return a if a != a else r


@numba.njit(cache=True)
def _nan_max(a: float, b: float) -> float:
    """``numpy.maximum`` of two scalars (NaN propagates)."""
    r = a if a > b else b
    r = b if b != b else r
    return a if a != a else r


@numba.njit(cache=True)
def _sign(v: float) -> float:
    """``numpy.sign`` of a scalar (0 for 0, NaN for NaN)."""
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else (v if v != v else 0.0))


@numba.njit(cache=True)
def _cosine_direction(s: np.ndarray, axis: int, sign: float) -> tuple[float, float, float]:
    """Lambertian direction about ``sign · e_axis`` (Malley's method, as the numpy kernel)."""
    while True:
        t1 = _uniform(s) * 2.0 - 1.0
        t2 = _uniform(s) * 2.0 - 1.0
        if t1 * t1 + t2 * t2 <= 1.0:
            break
    cn = np.sqrt(max(1.0 - t1 * t1 - t2 * t2, 0.0)) * sign
    dx = cn if axis == 0 else t1
    dy = cn if axis == 1 else (t1 if axis == 0 else t2)
    dz = cn if axis == 2 else t2
    return dx, dy, dz


@numba.njit(cache=True, parallel=True, fastmath=False, error_model="numpy")
def trace_facets(
    lo: np.ndarray, hi: np.ndarray, axis0: np.ndarray, sign0: np.ndarray, is_tm: np.ndarray, n_rays: int,
    chunk_facet: np.ndarray, chunk_start: np.ndarray, states: np.ndarray, box: np.ndarray, cube: float,
    rho_eh: float, rho_tm: float, max_bounces: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trace all chunks of rays of several facets; per-facet sums of the per-ray TM tallies.

    Parameters
    ----------
    lo, hi : ndarray, shape (nt, 3)
        Lower and upper corners of the traced facets, m.
    axis0 : ndarray of int64, shape (nt,)
        Normal axis of each facet.
    sign0 : ndarray, shape (nt,)
        Sign (±1.0) of the normal (into the gap) along ``axis0``.
    is_tm : ndarray of bool, shape (nt,)
        Facet on the TM (emission tallies the expected recoil ``−(2/3) n``).
    n_rays : int
        Rays per facet.
    chunk_facet : ndarray of int64, shape (nc,)
        Facet row (0 ... nt−1) of each chunk; chunks of a facet are consecutive, in order.
    chunk_start : ndarray of int64, shape (nc,)
        Index of the first ray of each chunk within its facet (multiples of :data:`CHUNK`).
    states : ndarray of uint64, shape (nc, 4)
        Generator state of each chunk (copied; the input is not modified).
    box : ndarray, shape (3,)
        Half-widths of the EH cavity, m.
    cube : float
        Half side of the TM cube, m.
    rho_eh, rho_tm : float
        Re-emission probabilities of EH and TM hits.
    max_bounces : int
        Cap on surface hits per ray.

    Returns
    -------
    s1, s2 : ndarray, shape (nt, 6)
        Sums over rays of the tally ``(u_x, u_y, u_z, (x × u)_x, (x × u)_y, (x × u)_z)`` and of
        its square (tally in units of emitted momentum per unit power; moments in m).
    hits : ndarray of int64, shape (nt,)
        Total surface hits.
    """
    nt = lo.shape[0]
    nc = chunk_facet.shape[0]
    part1 = np.zeros((nc, 6))
    part2 = np.zeros((nc, 6))
    part_hits = np.zeros(nc, dtype=np.int64)
    bx = box[0]
    by = box[1]
    bz = box[2]
    a = cube
    rec_w = -(2.0 / 3.0)
    for c in numba.prange(nc):
        f = chunk_facet[c]
        st = states[c].copy()
        m = min(CHUNK, n_rays - chunk_start[c])
        lx = lo[f, 0]
        ly = lo[f, 1]
        lz = lo[f, 2]
        wx = hi[f, 0] - lx
        wy = hi[f, 1] - ly
        wz = hi[f, 2] - lz
        ax0 = axis0[f]
        sg0 = sign0[f]
        tm0 = is_tm[f]
        # expected recoil of emission from a TM facet: -(2/3) n
        r0 = rec_w * sg0 if ax0 == 0 else rec_w * 0.0
        r1 = rec_w * sg0 if ax0 == 1 else rec_w * 0.0
        r2 = rec_w * sg0 if ax0 == 2 else rec_w * 0.0
        a1_0 = 0.0
        a1_1 = 0.0
        a1_2 = 0.0
        a1_3 = 0.0
        a1_4 = 0.0
        a1_5 = 0.0
        a2_0 = 0.0
        a2_1 = 0.0
        a2_2 = 0.0
        a2_3 = 0.0
        a2_4 = 0.0
        a2_5 = 0.0
        nh = 0
        for _ray in range(m):
            x = lx + wx * _uniform(st)
            y = ly + wy * _uniform(st)
            z = lz + wz * _uniform(st)
            dx, dy, dz = _cosine_direction(st, ax0, sg0)
            t0 = 0.0
            t1 = 0.0
            t2 = 0.0
            t3 = 0.0
            t4 = 0.0
            t5 = 0.0
            if tm0:
                t0 += r0
                t1 += r1
                t2 += r2
                t3 += y * r2 - z * r1
                t4 += z * r0 - x * r2
                t5 += x * r1 - y * r0
            for _b in range(max_bounces):
                nh += 1
                ix = 1.0 / dx
                iy = 1.0 / dy
                iz = 1.0 / dz
                # exit of the EH box: the wall ahead along each axis
                tx = (np.copysign(bx, dx) - x) * ix
                ty = (np.copysign(by, dy) - y) * iy
                tz = (np.copysign(bz, dz) - z) * iz
                # entry into / exit from the TM cube's slabs (entry plane at -sign(d) a)
                nx_ = (np.copysign(a, -dx) - x) * ix
                ny_ = (np.copysign(a, -dy) - y) * iy
                nz_ = (np.copysign(a, -dz) - z) * iz
                t_out = _nan_min(_nan_min((np.copysign(a, dx) - x) * ix,
                                          (np.copysign(a, dy) - y) * iy),
                                 (np.copysign(a, dz) - z) * iz)
                mx = nx_ >= _nan_max(ny_, nz_)
                my = (not mx) and (ny_ >= nz_)
                t_in = nx_ if mx else (ny_ if my else nz_)
                bxm = tx <= _nan_min(ty, tz)
                bym = (not bxm) and (ty <= tz)
                t_box = tx if bxm else (ty if bym else tz)
                on_tm = (t_in <= t_out) and (t_in > 0) and (t_in < t_box)
                m0 = mx if on_tm else bxm
                m1 = my if on_tm else bym
                t = t_in if on_tm else t_box
                x += t * dx
                y += t * dy
                z += t * dz
                # snap the hit coordinate onto the surface; normal into the gap
                m2 = not (m0 or m1)
                dsel = dx if m0 else (dy if m1 else dz)
                sgn = _sign(dsel)
                plane = sgn * (-a if on_tm else (bx if m0 else (by if m1 else bz)))
                x = plane if m0 else x
                y = plane if m1 else y
                z = plane if m2 else z
                hax = 0 if m0 else (1 if m1 else 2)
                nsign = -sgn
                keep = _uniform(st) < (rho_tm if on_tm else rho_eh)
                # on the TM: incident momentum, plus the expected recoil -(2/3) n of a
                # diffuse re-emission from the TM
                w = rec_w * nsign if keep else 0.0
                ux = dx + (w if m0 else 0.0)
                uy = dy + (w if m1 else 0.0)
                uz = dz + (w if m2 else 0.0)
                t0 = t0 + ux if on_tm else t0
                t1 = t1 + uy if on_tm else t1
                t2 = t2 + uz if on_tm else t2
                t3 = t3 + (y * uz - z * uy) if on_tm else t3
                t4 = t4 + (z * ux - x * uz) if on_tm else t4
                t5 = t5 + (x * uy - y * ux) if on_tm else t5
                if not keep:
                    break
                dx, dy, dz = _cosine_direction(st, hax, nsign)
            a1_0 += t0
            a1_1 += t1
            a1_2 += t2
            a1_3 += t3
            a1_4 += t4
            a1_5 += t5
            a2_0 += t0 * t0
            a2_1 += t1 * t1
            a2_2 += t2 * t2
            a2_3 += t3 * t3
            a2_4 += t4 * t4
            a2_5 += t5 * t5
        part1[c, 0] = a1_0
        part1[c, 1] = a1_1
        part1[c, 2] = a1_2
        part1[c, 3] = a1_3
        part1[c, 4] = a1_4
        part1[c, 5] = a1_5
        part2[c, 0] = a2_0
        part2[c, 1] = a2_1
        part2[c, 2] = a2_2
        part2[c, 3] = a2_3
        part2[c, 4] = a2_4
        part2[c, 5] = a2_5
        part_hits[c] = nh
    # combine in chunk order (sequential: independent of the thread count)
    s1 = np.zeros((nt, 6))
    s2 = np.zeros((nt, 6))
    hits = np.zeros(nt, dtype=np.int64)
    for j in range(nc):
        g = chunk_facet[j]
        for k in range(6):
            s1[g, k] += part1[j, k]
            s2[g, k] += part2[j, k]
        hits[g] += part_hits[j]
    return s1, s2, hits
