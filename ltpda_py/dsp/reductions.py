"""Reductions and element-wise complex parts of series, as recorded operations with units and errors.

Reductions (:class:`~ltpda_py.Constant` results): :func:`sum`, :func:`max`, :func:`min`,
:func:`median`, :func:`var`; the running :func:`cumsum` (a series). Element-wise:
:func:`phase`, :func:`unwrap`, :func:`real`, :func:`imag`, :func:`conj`. Each works on any
series (TimeSeries, FrequencySeries, XYData) and names the LTPDA method it corresponds to.

Uncertainties, for uncorrelated Gaussian samples:

==========  ==============================================================================
sum         ``sqrt(Σ dy_i²)``; without ``dy``: None
cumsum      ``sqrt(cumsum(dy²))``
max, min    ``dy`` of the extreme sample (None without ``dy``)
median      ``sqrt(π/2) σ_mean``: ``σ_mean = sqrt(Σ dy_i²)/n``, or ``s/sqrt(n)`` without ``dy``
            (the asymptotic efficiency of the median of Gaussian samples)
var         ``s² sqrt(2/(n-1))`` (standard error of a Gaussian sample variance, ddof 1)
phase       ``dy / |y|`` (``dy`` the radius of the error circle of a complex sample)
real, imag  ``dy`` unchanged; ``conj`` is numpy's ``conjugate`` (core ufunc)
==========  ==============================================================================

Data must be finite; an empty series is refused with one clear error.
"""

from __future__ import annotations

from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import frozen
from ..core.arithmetic import apply_ufunc
from ..core.constant import Constant
from ..core.errors import ShapeError, UnitError
from ..core.registry import operation
from ..core.series import Series
from ..core.units import conversion_factor, unit_pow

__all__ = ["sum", "cumsum", "max", "min", "median", "var", "phase", "unwrap", "real", "imag", "conj"]

_RAD = u.rad


def _series(s: Any, *, real: bool = False, argument: str = "s") -> Series:
    if not isinstance(s, Series):
        raise TypeError(f"{argument}: expected a series (TimeSeries, FrequencySeries or XYData), "
                        f"got {type(s).__name__}")
    if len(s) == 0:
        raise ShapeError(f"{argument}: series {s.name!r} is empty (0 samples)")
    if not np.all(np.isfinite(s.y)):
        raise ShapeError(f"{argument}: series {s.name!r} contains NaN or inf")
    if real and s.y.dtype.kind == "c":
        raise ShapeError(f"{argument}: series {s.name!r} is complex; this operation needs real data "
                         "(take real(), imag() or abs() first)")
    return s


def _constant(value: Any, dy: Any, units: u.UnitBase, name: str) -> Constant:
    val = np.array(value)
    val = val.astype(np.complex128 if val.dtype.kind == "c" else np.float64)
    d = None if dy is None else frozen(np.array(dy, dtype=np.float64))
    return Constant._make(value=frozen(val), dy=d, units=units, name=name, description="")


def _fresh(y: np.ndarray) -> np.ndarray:
    return frozen(np.ascontiguousarray(y))


@operation("dsp.sum", 1)
def sum(s: Series) -> Constant:
    """Sum of the samples (LTPDA ``ao/sum``): ``Σ y_i`` in the series' units, ``dy = sqrt(Σ dy_i²)``."""
    s = _series(s)
    dy = None if s.dy is None else float(np.sqrt(np.sum(s.dy**2)))
    return _constant(np.sum(s.y), dy, s.units, f"sum({s.name})")


@operation("dsp.cumsum", 1)
def cumsum(s: Series) -> Series:
    """Running sum of the samples (LTPDA ``ao/cumsum``), same axis and units.

    Not an integral: multiply by ``1/fs`` (or use :func:`ltpda_py.dsp.timeops.integrate`)
    for one. ``dy`` is ``sqrt(cumsum(dy²))``.
    """
    s = _series(s)
    dy = None if s.dy is None else _fresh(np.sqrt(np.cumsum(s.dy**2)))
    return s._replace(y=_fresh(np.cumsum(s.y)), dy=dy, name=f"cumsum({s.name})")


def _extreme(s: Series, which: str) -> Constant:
    s = _series(s, real=True)
    k = int(np.argmax(s.y) if which == "max" else np.argmin(s.y))
    dy = None if s.dy is None else float(s.dy[k])
    return _constant(s.y[k], dy, s.units, f"{which}({s.name})")


@operation("dsp.max", 1)
def max(s: Series) -> Constant:
    """Largest sample (LTPDA ``ao/max``), with the ``dy`` of that sample. Real data only."""
    return _extreme(s, "max")


@operation("dsp.min", 1)
def min(s: Series) -> Constant:
    """Smallest sample (LTPDA ``ao/min``), with the ``dy`` of that sample. Real data only."""
    return _extreme(s, "min")


@operation("dsp.median", 1)
def median(s: Series) -> Constant:
    """Median of the samples (LTPDA ``ao/median``). Real data only.

    ``dy`` is the asymptotic standard error of the median of Gaussian samples,
    ``sqrt(π/2)`` times that of the mean: ``sqrt(π/2) sqrt(Σ dy_i²)/n`` with ``dy``, else
    ``sqrt(π/2) s/sqrt(n)`` (``s``: sample standard deviation); None for one sample.
    """
    s = _series(s, real=True)
    n = len(s)
    if s.dy is not None:
        dy = float(np.sqrt(np.pi / 2.0) * np.sqrt(np.sum(s.dy**2)) / n)
    elif n > 1:
        dy = float(np.sqrt(np.pi / 2.0) * np.std(s.y, ddof=1) / np.sqrt(n))
    else:
        dy = None
    return _constant(np.median(s.y), dy, s.units, f"median({s.name})")


@operation("dsp.var", 1)
def var(s: Series) -> Constant:
    """Sample variance with ddof 1 (LTPDA ``ao/var``, MATLAB's ``var``), in units squared.

    ``dy = s² sqrt(2/(n-1))``, the standard error of the variance of Gaussian samples.
    Complex data: the variance of ``|y - mean|``, as numpy.
    """
    s = _series(s)
    n = len(s)
    if n < 2:
        raise ShapeError(f"s: the variance needs at least 2 samples, got {n}")
    v = float(np.var(s.y, ddof=1))
    return _constant(v, v * np.sqrt(2.0 / (n - 1)), unit_pow(s.units, 2), f"var({s.name})")


# ----------------------------------------------------------------------------- element-wise
@operation("dsp.phase", 1)
def phase(s: Series) -> Series:
    """Phase angle of each sample in rad (LTPDA ``ao/phase``; ``numpy.angle``), in (-π, π].

    ``dy`` becomes ``dy / |y|`` (the angle subtended by an error circle of radius ``dy``);
    samples with ``y = 0`` have no defined phase and are refused when ``dy`` is given.
    """
    s = _series(s)
    y = np.angle(s.y)
    dy = None
    if s.dy is not None:
        mag = np.abs(s.y)
        if np.any(mag == 0):
            raise ShapeError(f"s: series {s.name!r} has zero samples; their phase uncertainty is undefined")
        dy = _fresh(s.dy / mag)
    return s._replace(y=_fresh(y), dy=dy, units=_RAD, name=f"phase({s.name})")


@operation("dsp.unwrap", 1)
def unwrap(s: Series) -> Series:
    """Unwrap a phase series (LTPDA ``ao/unwrap``; ``numpy.unwrap``) in its own angular units.

    The series must be real and in angle units (rad, deg...): jumps larger than half a turn
    are replaced by their ``2π`` complement. ``dy`` is kept.
    """
    s = _series(s, real=True)
    try:
        turn = 2.0 * np.pi / conversion_factor(s.units, _RAD)
    except (UnitError, u.UnitsError, ValueError):
        raise UnitError(f"s: unwrap needs a phase in angle units (rad, deg), got [{s.units}]") from None
    y = np.unwrap(s.y, period=turn)
    return s._replace(y=_fresh(y), name=f"unwrap({s.name})")


@operation("dsp.real", 1)
def real(s: Series) -> Series:
    """Real part of each sample (LTPDA ``ao/real``), same units; ``dy`` kept."""
    s = _series(s)
    return s._replace(y=_fresh(np.real(s.y).astype(np.float64)), name=f"real({s.name})")


@operation("dsp.imag", 1)
def imag(s: Series) -> Series:
    """Imaginary part of each sample (LTPDA ``ao/imag``), same units; ``dy`` kept."""
    s = _series(s)
    return s._replace(y=_fresh(np.imag(s.y).astype(np.float64)), name=f"imag({s.name})")


def conj(s: Series) -> Series:
    """Complex conjugate (LTPDA ``ao/conj``): numpy's ``conjugate`` ufunc, recorded as ``core.ufunc``."""
    _series(s)
    return apply_ufunc("conjugate", s)


