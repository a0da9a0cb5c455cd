"""LPSD frequency plan and segment placement (Tröbs & Heinzel 2006; LTPDA ``ltf_plan``).

The plans themselves are described in :mod:`ltpda_py.dsp._lpsd`. This module answers two
questions for the estimator: which frequencies, resolutions, segment lengths and numbers of
averages (:func:`lpsd_frequencies`), and where each frequency's segments start
(:func:`_segment_starts`, LTPDA's running ``start += shift``).
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np

from ._welch import check_choice, check_fs

__all__ = ["LpsdPlan", "lpsd_frequencies"]

Grid = Literal["ltpda", "paper"]


class LpsdPlan(NamedTuple):
    """Frequency plan of LPSD.

    Attributes
    ----------
    f : numpy.ndarray
        Frequencies [Hz].
    r : numpy.ndarray
        Resolution bandwidth :math:`f_s/L` [Hz].
    m : numpy.ndarray
        DFT bin :math:`f/r` (non-integer in general).
    L : numpy.ndarray
        Segment lengths [samples] (int64).
    K : numpy.ndarray
        Number of segments averaged (int64).
    """

    f: np.ndarray
    r: np.ndarray
    m: np.ndarray
    L: np.ndarray
    K: np.ndarray


# --------------------------------------------------------------------------- plan


def _round_half_up(v: np.ndarray | float) -> np.ndarray | float:
    """Round to nearest, halves up (C ``round`` for positive values, as LTPDA).

    A finite float scalar gives a float (the same floor, difference and comparison as for
    arrays: exact operations, so the same result), anything else an array."""
    if isinstance(v, float) and math.isfinite(v):
        fl = math.floor(v)
        return fl + 1.0 if v - fl >= 0.5 else float(fl)
    v = np.asarray(v, dtype=np.float64)
    fl = np.floor(v)
    return np.where(v - fl >= 0.5, fl + 1.0, fl)


def _check_int(value: object, name: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < lo:
        raise ValueError(f"{name} must be an int >= {lo}, got {value!r}")
    return int(value)


def _check_olap(olap: float) -> float:
    ov = float(olap)
    if not np.isfinite(ov) or not 0.0 <= ov < 1.0:
        raise ValueError(f"olap must be a fraction in [0, 1), got {olap!r}")
    return ov


def _plan_ltpda(
    n: int, fs: float, olap: float, bmin: float, lmin: int, jdes: int, kdes: int
) -> LpsdPlan:
    xov = 1.0 - olap
    fmin = fs / n * bmin
    fmax = fs / 2.0
    fresmin = fs / n
    freslim = fresmin * (1.0 + xov * (kdes - 1))
    logfact = (n / 2.0) ** (1.0 / jdes) - 1.0
    out: list[tuple[float, float, float, int, int]] = []
    fi = fmin
    while fi < fmax:
        fres = fi * logfact
        if fres <= freslim:
            fres = np.sqrt(fres * freslim)
        fres = max(fres, fresmin)
        fbin = fi / fres
        if fbin < bmin:
            fbin = bmin
            fres = fi / fbin
        dftlen = int(_round_half_up(fs / fres))
        dftlen = max(min(dftlen, n), lmin)
        nseg = int(_round_half_up((n - dftlen) / (xov * dftlen) + 1.0))
        if nseg == 1:
            dftlen = n
        fres = fs / dftlen
        out.append((fi, fres, fi / fres, dftlen, nseg))
        fi = fi + fres
    f, r, m, L, K = (np.array(c) for c in zip(*out))
    return LpsdPlan(f, r, m, L.astype(np.int64), K.astype(np.int64))


def _plan_paper(
    n: int,
    fs: float,
    olap: float,
    jdes: int,
    kdes: int,
    kmin: int,
    fmin: float | None,
    fmax: float | None,
) -> LpsdPlan:
    fmin = fs / n if fmin is None else float(fmin)
    fmax = fs / 2.0 if fmax is None else float(fmax)
    if not (np.isfinite(fmin) and np.isfinite(fmax) and 0 < fmin < fmax <= fs / 2):
        raise ValueError(f"need 0 < fmin < fmax <= fs/2, got fmin={fmin}, fmax={fmax}")
    j = np.arange(jdes)
    g = np.log(fmax) - np.log(fmin)  # (12)
    f = fmin * np.exp(j * g / (jdes - 1))  # (13)
    rp = f * (np.exp(g / (jdes - 1)) - 1.0)  # (15)
    ravg = (fs / n) * (1.0 + (1.0 - olap) * (kdes - 1))  # (16)
    rmin = (fs / n) * (1.0 + (1.0 - olap) * (kmin - 1))  # (17)
    rpp = np.where(rp >= ravg, rp, np.sqrt(ravg * rp))  # (18)
    rpp = np.where((rp < ravg) & (np.sqrt(ravg * rp) <= rmin), rmin, rpp)
    L = np.minimum(np.rint(fs / rpp).astype(np.int64), n)  # (19)
    L = np.maximum(L, 1)
    r = fs / L  # (20)
    d = np.maximum(np.rint((1.0 - olap) * L).astype(np.int64), 1)
    K = (n - L) // d + 1
    return LpsdPlan(f, r, f / r, L, K)


def lpsd_frequencies(
    n: int,
    fs: float,
    olap: float,
    *,
    Kdes: int = 100,
    Jdes: int = 1000,
    Lmin: int = 0,
    bmin: float = 1.0,
    grid: Grid = "ltpda",
    Kmin: int = 1,
    fmin: float | None = None,
    fmax: float | None = None,
) -> LpsdPlan:
    """Frequency plan of LPSD for ``n`` samples at ``fs`` [Hz].

    Parameters
    ----------
    n : int
        Number of data samples.
    fs : float
        Sampling frequency [Hz].
    olap : float
        Segment overlap :math:`\\xi` as a fraction in [0, 1) (usually the
        window's recommended overlap).
    Kdes : int, default 100
        Desired number of averages.
    Jdes : int, default 1000
        Desired number of frequencies. With ``grid="paper"`` exactly ``Jdes``
        frequencies are produced; LTPDA's plan yields fewer, because the
        resolution is widened at low frequency to reach ``Kdes`` averages.
    Lmin : int, default 0
        Minimum segment length (``grid="ltpda"``).
    bmin : float, default 1
        Minimum bin number; the first frequency is ``bmin * fs / n`` (``"ltpda"``).
    grid : {"ltpda", "paper"}
        Plan, see the module documentation.
    Kmin : int, default 1
        Minimum number of averages (``"paper"``).
    fmin, fmax : float, optional
        Frequency range for ``"paper"`` [Hz]; default ``fs/n`` and ``fs/2``.

    Returns
    -------
    LpsdPlan
        ``(f, r, m, L, K)``.
    """
    n = _check_int(n, "n", 2)
    fs = check_fs(fs)
    olap = _check_olap(olap)
    kdes = _check_int(Kdes, "Kdes", 1)
    jdes = _check_int(Jdes, "Jdes", 2)
    check_choice(grid, "grid", ("ltpda", "paper"))
    if grid == "ltpda":
        lmin = _check_int(Lmin, "Lmin", 0)
        if lmin > n:
            raise ValueError(f"Lmin ({lmin}) is longer than the data ({n} samples)")
        b = float(bmin)
        if not np.isfinite(b) or not 0 < b < n / 2:
            raise ValueError(f"bmin must be in (0, n/2), got {bmin!r}")
        return _plan_ltpda(n, fs, olap, b, lmin, jdes, kdes)
    kmin = _check_int(Kmin, "Kmin", 1)
    return _plan_paper(n, fs, olap, jdes, kdes, kmin, fmin, fmax)


def _segment_starts(n: int, length: int, olap: float, grid: str, v1_starts: bool = False) -> np.ndarray:
    """Start indices of the segments of one frequency (int64, increasing).

    ``v1_starts`` (``grid="ltpda"`` only): the starts of version 1 of the LPSD operations,
    ``round((k + 1) shift - shift)`` from a cumulative sum; kept to replay files made with it.
    They differ from LTPDA's running sum in the last bit, which moves a start that falls on
    half a sample by one sample."""
    if grid == "paper":
        d = max(int(np.rint((1.0 - olap) * length)), 1)
        return np.arange((n - length) // d + 1, dtype=np.int64) * d
    # LTPDA ltpda_dft.c: the overlap is passed in percent and divided by 100 there.
    ovfact = 1.0 / (1.0 - (olap * 100.0) / 100.0)
    navg = int(_round_half_up((n - length) * ovfact / length + 1.0))
    shift = 1.0 if navg == 1 else (n - length) / (navg - 1)
    if shift < 1.0:
        # more segments asked than there are distinct starts (segments of a sample or two, at
        # the top of a coarse grid): LTPDA's loop would read beyond the data with a shift of 1;
        # here every start is used once, shift 1 (only these plans change: they used to fail)
        shift, navg = 1.0, n - length + 1
    if v1_starts:
        acc = np.cumsum(np.full(navg, shift)) - shift
        acc[0] = 0.0
        return _round_half_up(acc).astype(np.int64)
    # LTPDA ltpda_dft.c: start = 0; for each segment { istart = round(start); start += shift; }
    # The running sum is accumulated sequentially (np.add.accumulate), exactly as the C loop:
    # start_k is the sum of k shifts, not (k + 1) shifts minus one shift, which differs in the
    # last bit and moves a start that falls on half a sample by one sample.
    acc = np.zeros(navg)
    if navg > 1:
        np.cumsum(np.full(navg - 1, shift), out=acc[1:])
    return _round_half_up(acc).astype(np.int64)
