"""The LPF acceleration-noise requirement and the SNR of an injected signal against it.

Requirement (PHYSICS.md): ``S^{1/2}(f) = 3e-14 [1 + (f / 3 mHz)²] m s⁻² Hz^{-1/2}``, 1–30 mHz.

SNR (matched filter, one-sided noise PSD ``S(f)``): ``SNR² = 4 ∫_{f1}^{f2} |X(f)|² / S(f) df``
with ``X(f)`` the Fourier transform of the signal, evaluated on the DFT grid
(``X_k = dt · DFT(x)_k``, ``df = 1/T``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.constant import Constant
from ..core.errors import ShapeError, UnitError
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import conversion_factor, parse_unit

__all__ = ["requirement_asd", "snr", "requirement_curve"]

_ACC = "m s-2"


def _number(value: Any, argument: str, *, positive: bool = True) -> float:
    """A finite real number (> 0, or >= 0 with ``positive=False``) as a float; ShapeError naming
    ``argument`` otherwise. The recorded parameter is left as given."""
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating))
            or not math.isfinite(float(value)) or not (float(value) > 0 if positive else float(value) >= 0)):
        raise ShapeError(f"{argument}: expected a finite number {'>' if positive else '>='} 0, got {value!r}")
    return float(value)


def requirement_curve(f: np.ndarray, level: float = 3e-14, f_knee: float = 3e-3) -> np.ndarray:
    """Requirement ASD in m s⁻² Hz^-1/2 at frequencies ``f`` (Hz) (plain array).

    Raises
    ------
    ShapeError
        ``level`` (m s⁻² Hz^-1/2) or ``f_knee`` (Hz) not a finite number > 0.
    """
    level = _number(level, "level")
    f_knee = _number(f_knee, "f_knee")
    return level * (1.0 + (np.asarray(f, dtype=float) / f_knee) ** 2)


@operation("lpf.requirement_asd", 1, public_path="lp.lpf.requirement_asd")
def requirement_asd(f: np.ndarray | list[float] | None = None, fmin: float = 1e-3, fmax: float = 3e-2,
                    n: int = 200, level: float = 3e-14, f_knee: float = 3e-3,
                    name: str = "LPF requirement") -> FrequencySeries:
    """The LPF requirement as a FrequencySeries (m s⁻² Hz^-1/2).

    Frequencies ``f`` (Hz) or ``n`` log-spaced points from ``fmin`` to ``fmax``
    (``0 < fmin < fmax`` Hz, an int ``n >= 2``); ``level`` (m s⁻² Hz^-1/2) and ``f_knee`` (Hz)
    are finite numbers > 0.
    """
    level, f_knee = _number(level, "level"), _number(f_knee, "f_knee")
    if f is None:
        lo, hi = _number(fmin, "fmin"), _number(fmax, "fmax")
        if not lo < hi:
            raise ShapeError(f"fmin, fmax: expected 0 < fmin < fmax, got {fmin!r}, {fmax!r}")
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ShapeError(f"n: expected an int >= 2 (number of frequencies), got {n!r}")
        freq = np.geomspace(lo, hi, int(n))
    else:
        try:
            freq = np.asarray(f, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(f"f: expected an array of frequencies in Hz, got {type(f).__name__}") from None
    if freq.ndim != 1 or not np.all(np.isfinite(freq)) or np.any(freq < 0):
        raise ShapeError("f: expected finite frequencies >= 0 Hz")
    y = requirement_curve(freq, level, f_knee)
    return FrequencySeries._make(f=freq, y=y, dy=None, units=parse_unit("m s-2 Hz(-1/2)"), enbw=None,
                                 navs=None, fs=None, name=name, description="S^1/2 = L [1 + (f/f_knee)^2]")


@operation("lpf.snr", 1, public_path="lp.lpf.snr")
def snr(signal: TimeSeries, fmin: float = 1e-3, fmax: float = 3e-2, level: float = 3e-14,
        f_knee: float = 3e-3, name: str | None = None) -> Constant:
    """Optimal (matched-filter) SNR of a deterministic acceleration signal in [fmin, fmax].

    Parameters
    ----------
    signal : TimeSeries
        Acceleration, units convertible to m s⁻².
    fmin, fmax : float
        Band in Hz, ``0 <= fmin < fmax``.
    level, f_knee : float
        Requirement parameters (m s⁻² Hz^-1/2, Hz), finite and > 0.

    Returns
    -------
    Constant
        Dimensionless SNR.
    """
    if not isinstance(signal, TimeSeries):
        raise TypeError(f"signal: expected a TimeSeries, got {type(signal).__name__}")
    try:
        factor = conversion_factor(signal.units, parse_unit(_ACC))
    except UnitError:
        raise UnitError(f"signal: expected an acceleration (m s-2), got [{signal.units}]") from None
    lo, hi = _number(fmin, "fmin", positive=False), _number(fmax, "fmax")
    if not lo < hi:
        raise ShapeError(f"fmin, fmax: expected 0 <= fmin < fmax, got {fmin!r}, {fmax!r}")
    level, f_knee = _number(level, "level"), _number(f_knee, "f_knee")
    x = np.asarray(signal.y, dtype=float) * factor
    if not np.all(np.isfinite(x)):
        raise ShapeError("signal: data must be finite")
    dt = 1.0 / signal.fs
    X = np.fft.rfft(x) * dt
    f = np.fft.rfftfreq(x.size, dt)
    band = (f >= lo) & (f <= hi)
    if not np.any(band):
        raise ShapeError(f"fmin, fmax: no DFT frequency of the {x.size * dt:g} s signal lies in the band")
    S = requirement_curve(f[band], level, f_knee) ** 2
    value = np.sqrt(4.0 * np.sum(np.abs(X[band]) ** 2 / S) / (x.size * dt))
    out = np.array(value)
    out.setflags(write=False)
    return Constant._make(value=out, dy=None, units=parse_unit(""), name=name or f"SNR({signal.name})",
                          description=f"matched-filter SNR in [{fmin}, {fmax}] Hz against the LPF requirement")
