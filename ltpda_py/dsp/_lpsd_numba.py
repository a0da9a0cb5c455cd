"""Compiled LPSD segment sums (numba): the two kernel-row dot products of every segment.

:func:`segment_products` computes ``Z[k, c] = x[s_k : s_k + L] . cols[c]`` for the two kernel
rows of one frequency (detrend-projected ``w cos``, ``w sin``; see
:mod:`ltpda_py.dsp._lpsd_kernel`), the same sums as the numpy/BLAS path
:func:`ltpda_py.dsp._lpsd_kernel._segment_products`. Four segments are summed in one pass over
the kernel rows (each row element is loaded once for four segments, the segments overlap, so
their data stay in cache), and the inner loop is vectorised with reassociated partial sums
(``fastmath`` reassoc/contract only: no assumption about NaN or infinities). Every hot loop
indexes a view from 0 with its loop counter: ``x[s + n]`` with a signed start would carry
numba's negative-index wraparound into each load and turn the vector loads into element-wise
gathers (3.5x slower segment sums, measured). The summation
order therefore differs from BLAS's; ``tests/dsp/test_lpsd_kernel.py`` checks that the two
paths agree to 1e-12 relative (of the root-sum-square of the terms) and that the spectra agree.
Compiled once and cached on disk (``cache=True``); the numpy path is used when numba is not
importable or :data:`ltpda_py.dsp._lpsd_kernel._USE_NUMBA` is false.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import i0

try:
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a dependency; kept for robustness
    numba = None
    HAVE_NUMBA = False

def _ro(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """A read-only C-contiguous view (a copy only if needed): every kernel input has the type of a
    frozen AO's data, so each kernel is compiled for one set of argument types."""
    if type(a) is np.ndarray and a.dtype == dtype and a.flags.c_contiguous and not a.flags.writeable:
        return a
    v = np.ascontiguousarray(a, dtype=dtype).view()
    v.flags.writeable = False
    return v


__all__ = ["HAVE_NUMBA", "kaiser", "kernel_rows", "relvar", "segment_products"]


def _products(x, starts, u, v, out):  # pragma: no cover - compiled
    length = u.size
    k = starts.size
    g = 0
    while g + 4 <= k:
        # views indexed from 0 by the loop counter: no negative-index wraparound, so the loads
        # of the four segments are vector loads (indexing x[s + n] would gather element-wise)
        s0, s1, s2, s3 = starts[g], starts[g + 1], starts[g + 2], starts[g + 3]
        y0 = x[s0 : s0 + length]
        y1 = x[s1 : s1 + length]
        y2 = x[s2 : s2 + length]
        y3 = x[s3 : s3 + length]
        a0 = a1 = a2 = a3 = 0.0
        b0 = b1 = b2 = b3 = 0.0
        for n in range(length):
            un = u[n]
            vn = v[n]
            x0 = y0[n]
            x1 = y1[n]
            x2 = y2[n]
            x3 = y3[n]
            a0 += x0 * un
            b0 += x0 * vn
            a1 += x1 * un
            b1 += x1 * vn
            a2 += x2 * un
            b2 += x2 * vn
            a3 += x3 * un
            b3 += x3 * vn
        out[g, 0] = a0
        out[g, 1] = b0
        out[g + 1, 0] = a1
        out[g + 1, 1] = b1
        out[g + 2, 0] = a2
        out[g + 2, 1] = b2
        out[g + 3, 0] = a3
        out[g + 3, 1] = b3
        g += 4
    while g < k:
        s0 = starts[g]
        y0 = x[s0 : s0 + length]
        a0 = 0.0
        b0 = 0.0
        for n in range(length):
            x0 = y0[n]
            a0 += x0 * u[n]
            b0 += x0 * v[n]
        out[g, 0] = a0
        out[g, 1] = b0
        g += 1


if HAVE_NUMBA:
    # compiled lazily on first use (one specialisation: the inputs are passed as read-only views)
    _products = numba.njit(
        cache=True, nogil=True, boundscheck=False, fastmath={"reassoc", "contract"},
    )(_products)  # fmt: skip


def segment_products(x: np.ndarray, starts: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``Z[k, c] = x[starts[k] : starts[k] + L] . cols[c]``, shape (K, 2).

    Parameters
    ----------
    x : numpy.ndarray
        C-contiguous float64 data (dimensionless here: the caller carries the units).
    starts : numpy.ndarray
        int64 segment starts with ``0 <= starts[k]`` and ``starts[k] + L <= x.size``.
    cols : numpy.ndarray
        (2, L) kernel rows, each row contiguous.

    Returns
    -------
    numpy.ndarray
        (K, 2) float64 sums.
    """
    length = cols.shape[1]
    st = np.ascontiguousarray(starts, dtype=np.int64)
    if cols.shape[0] != 2 or st.size == 0 or st[0] < 0 or st[-1] + length > x.size:
        raise ValueError("segment_products: starts/cols do not fit the data")  # internal guard
    out = np.empty((st.size, 2))
    _products(_ro(x), _ro(st, np.int64), _ro(cols[0]), _ro(cols[1]), out)
    return out


# --------------------------------------------------------------------------- Kaiser window

# Cephes i0 Chebyshev coefficients (as scipy.special.i0, numpy.i0): A on [0, 8], B on (8, inf).
_I0A = np.array([
    -4.4153416464793395e-18, 3.3307945188222384e-17, -2.431279846547955e-16,
    1.715391285555133e-15, -1.1685332877993451e-14, 7.676185498604936e-14,
    -4.856446783111929e-13, 2.95505266312964e-12, -1.726826291441556e-11,
    9.675809035373237e-11, -5.189795601635263e-10, 2.6598237246823866e-09,
    -1.300025009986248e-08, 6.046995022541919e-08, -2.670793853940612e-07,
    1.1173875391201037e-06, -4.4167383584587505e-06, 1.6448448070728896e-05,
    -5.754195010082104e-05, 0.00018850288509584165, -0.0005763755745385824,
    0.0016394756169413357, -0.004324309995050576, 0.010546460394594998,
    -0.02373741480589947, 0.04930528423967071, -0.09490109704804764,
    0.17162090152220877, -0.3046826723431984, 0.6767952744094761,
])
_I0B = np.array([
    -7.233180487874754e-18, -4.830504485944182e-18, 4.46562142029676e-17,
    3.461222867697461e-17, -2.8276239805165836e-16, -3.425485619677219e-16,
    1.7725601330565263e-15, 3.8116806693526224e-15, -9.554846698828307e-15,
    -4.150569347287222e-14, 1.54008621752141e-14, 3.8527783827421426e-13,
    7.180124451383666e-13, -1.7941785315068062e-12, -1.3215811840447713e-11,
    -3.1499165279632416e-11, 1.1889147107846439e-11, 4.94060238822497e-10,
    3.3962320257083865e-09, 2.266668990498178e-08, 2.0489185894690638e-07,
    2.8913705208347567e-06, 6.889758346916825e-05, 0.0033691164782556943,
    0.8044904110141088,
])


def _kaiser_half(m, denom, beta, ib, out):  # pragma: no cover - compiled
    """``out[j] = i0(t_j) / ib``, ``t_j = beta sqrt(max(1 - r^2, 0))``, ``r = 2 j / denom - 1``,
    for j < m, with ``i0`` exactly as Cephes/scipy: ``exp(t) chbevl(t/2 - 2, A)`` for t <= 8,
    ``exp(t) chbevl(32/t - 2, B) / sqrt(t)`` above, the same operations in the same order.

    Evaluated in blocks; ``t`` grows with j, so each block splits into a prefix on the [0, 8]
    series and a suffix on (8, inf). Cephes' ``chbevl`` recurrence ``b2 = b1; b1 = b0;
    b0 = y b1 - b2 + c`` is stepped for all elements of a block together, so that the inner
    loops run over the elements and are vectorised (``exp`` excepted); every loop is indexed
    from 0 over a view (no negative-index wraparound)."""
    nb = 512
    t = np.empty(nb)
    y = np.empty(nb)
    ch = np.empty(nb)
    p = np.empty(nb)
    q = np.empty(nb)
    for j0 in range(0, m, nb):
        cnt = min(nb, m - j0)
        for j in range(cnt):
            r = 2.0 * float(j0 + j) / denom - 1.0
            s = 1.0 - r * r
            if s < 0.0:
                s = 0.0
            t[j] = beta * math.sqrt(s)
        split = 0
        while split < cnt and t[split] <= 8.0:
            split += 1
        for part in range(2):
            lo, hi, coef = (0, split, _I0A) if part == 0 else (split, cnt, _I0B)
            tv = t[lo:hi]
            yv = y[lo:hi]
            cv = ch[lo:hi]
            n = hi - lo
            for j in range(n):
                yv[j] = tv[j] / 2.0 - 2.0 if part == 0 else 32.0 / tv[j] - 2.0
            for j in range(n):  # b0 in p, b1 in q
                p[j] = coef[0]
                q[j] = 0.0
            last = coef.size - 1
            for i in range(1, last):
                c = coef[i]
                for j in range(n):  # the new b0 over b1's buffer; the old b0 is the new b1
                    q[j] = yv[j] * p[j] - q[j] + c
                p, q = q, p
            c = coef[last]
            for j in range(n):  # the last step, then 0.5 (b0 - b2), b2 being the b1 before it
                cv[j] = 0.5 * ((yv[j] * p[j] - q[j] + c) - q[j])
        for j in range(cnt):
            ch[j] = math.exp(t[j]) * ch[j]
        o = out[j0 : j0 + cnt]
        for j in range(split):
            o[j] = ch[j] / ib
        ob = o[split:cnt]
        tb = t[split:cnt]
        cb = ch[split:cnt]
        for j in range(cnt - split):
            ob[j] = cb[j] / math.sqrt(tb[j]) / ib


if HAVE_NUMBA:
    # error_model="numpy": no division-by-zero branch per element, which would keep the loops scalar
    _kaiser_half = numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")(_kaiser_half)


def kaiser(n: int, alpha: float) -> np.ndarray:
    """Periodic Kaiser window of ``n >= 2`` samples, bit-identical to
    :func:`ltpda_py.dsp.windows.get_window` ("kaiser", periodic): the same half grid, the same
    Cephes ``i0`` operations (``scipy.special.i0``, which also gives the normalisation
    ``i0(beta)`` here) and the same mirroring, compiled. Tested element by element against
    ``get_window`` in ``tests/dsp/test_lpsd_kernel.py``."""
    m = n // 2 + 1
    beta = float(np.pi * alpha)
    w = np.empty(n)
    _kaiser_half(int(m), float(n), beta, float(i0(beta)), w[:m])
    w[m:] = w[n - m : 0 : -1]
    return w


# --------------------------------------------------------------------------- relative variance


def _lag_dots(u, v, d):  # pragma: no cover - compiled
    """|A(d)|², |B(d)|² of the kernel c = u - i v (as ``lpsd_relvar``'s ``dots``), one fused pass."""
    uu = 0.0
    vv = 0.0
    uv = 0.0
    vu = 0.0
    ud = u[d:]  # views indexed from 0: vector loads (u[n + d] would gather element-wise)
    vd = v[d:]
    for n in range(u.size - d):
        u1 = ud[n]
        v1 = vd[n]
        u0 = u[n]
        v0 = v[n]
        uu += u1 * u0
        vv += v1 * v0
        uv += u1 * v0
        vu += v1 * u0
    return (uu + vv) ** 2 + (uv - vu) ** 2, (uu - vv) ** 2 + (uv + vu) ** 2


def _relvar(u, v, starts):  # pragma: no cover - compiled
    """:func:`ltpda_py.dsp._uncertainty.lpsd_relvar` compiled: the same terms in the same order
    (lag q = 0 first, then every offset of each lag q in increasing order; one call site of
    ``_lag_dots``, which keeps the compiled code small)."""
    length = u.size
    k = starts.size
    smin = smax = 0
    if k > 1:
        smin = starts[1] - starts[0]
        smax = smin
        for i in range(1, k - 1):
            st = starts[i + 1] - starts[i]
            smin = min(smin, st)
            smax = max(smax, st)
    total = 0.0
    a0 = 0.0
    for q in range(k):
        lo = q * smin
        hi = q * smax
        if lo >= length:  # q = 0 never: length >= 1
            break
        equal = lo == hi  # equally spaced starts (and q = 0): K - q pairs at one offset
        noff = 1 if equal else min(hi, length - 1) - lo + 1
        counts = np.zeros(0 if equal else noff, dtype=np.int64)
        if not equal:
            for i in range(k - q):
                dd = starts[i + q] - starts[i]
                if dd < length:
                    counts[dd - lo] += 1
        for off in range(noff):
            if equal:
                weight = k if q == 0 else 2 * (k - q)
            else:
                weight = 2 * counts[off]
                if weight == 0:
                    continue
            a2, b2 = _lag_dots(u, v, lo + off)
            if q == 0:
                a0 = math.sqrt(a2)
            total += weight * (a2 + b2)
    return total / (a0 * a0 * k * k)


if HAVE_NUMBA:
    _lag_dots = numba.njit(cache=True, boundscheck=False, fastmath={"reassoc", "contract"})(_lag_dots)
    _relvar = numba.njit(cache=True, nogil=True, boundscheck=False)(_relvar)


def relvar(cols: np.ndarray, starts: np.ndarray) -> float:
    """Relative variance of one LPSD frequency, as :func:`ltpda_py.dsp._uncertainty.lpsd_relvar`.

    Parameters
    ----------
    cols : numpy.ndarray
        (2, L) kernel rows (``X = cols[0] . x - i cols[1] . x``).
    starts : numpy.ndarray
        Increasing segment starts (int64).

    Returns
    -------
    float
        :math:`\\operatorname{Var}\\hat S / S^2` for Gaussian noise flat over the bin.
    """
    return float(_relvar(_ro(cols[0]), _ro(cols[1]), _ro(starts, np.int64)))


# --------------------------------------------------------------------------- kernel rows


def _rows(w, theta, blk, demean, out):  # pragma: no cover - compiled
    """``out[0] = w cos(theta n)``, ``out[1] = w sin(theta n)``, minus their means if ``demean``.

    The phases as :func:`ltpda_py.dsp._lpsd_kernel._phase_cos_sin`: directly up to ``4 blk``
    samples, above by angle addition on blocks of ``blk`` (one pass, no temporaries)."""
    length = w.size
    if length <= 4 * blk:
        for n in range(length):
            ph = theta * n
            out[0, n] = w[n] * math.cos(ph)
            out[1, n] = w[n] * math.sin(ph)
    else:
        cf = np.empty(blk)
        sf = np.empty(blk)
        for i in range(blk):
            cf[i] = math.cos(theta * i)
            sf[i] = math.sin(theta * i)
        tb = theta * blk
        for b in range(-(-length // blk)):
            cc = math.cos(tb * b)
            sc = math.sin(tb * b)
            n0 = b * blk
            cnt = min(blk, length - n0)
            wb = w[n0 : n0 + cnt]  # views indexed from 0: vectorised
            ob = out[0, n0 : n0 + cnt]
            pb = out[1, n0 : n0 + cnt]
            for i in range(cnt):
                ob[i] = wb[i] * (cc * cf[i] - sc * sf[i])
                pb[i] = wb[i] * (sc * cf[i] + cc * sf[i])
    if demean:
        for c in range(2):
            row = out[c]
            acc = 0.0
            for n in range(length):
                acc += row[n]
            mu = acc / length
            for n in range(length):
                row[n] -= mu


if HAVE_NUMBA:
    _rows = numba.njit(cache=True, nogil=True, boundscheck=False)(_rows)


def kernel_rows(w: np.ndarray, m: float, demean: bool, out: np.ndarray, blk: int) -> None:
    """Windowed cosine and sine rows of bin ``m`` (``theta = 2 pi m / L``) into ``out`` (2, L),
    minus their means if ``demean`` (detrending of order 0)."""
    _rows(_ro(w), float(2.0 * np.pi * m / w.size), int(blk), bool(demean), out)
