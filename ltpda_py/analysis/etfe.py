"""Empirical transfer-function estimate with the error set by a measured noise PSD (the data
of LTPDA's frequency-domain system-identification likelihood, ``MCMC``/``ssm/loglikelihood``).

LTPDA's MCMC fits a model ``H(f; p)`` to an injection experiment through
:math:`-\\tfrac12\\sum_k |Y_k - H(f_k) U_k|^2 / S_n(f_k)`: the DFTs of the output ``Y`` and the
input ``U``, and the PSD ``S_n`` of the measured noise (Welch, ``Navs`` averages) interpolated
at the DFT frequencies. The same likelihood is that of the ratio
:math:`\\hat H_k = Y_k/U_k` with a complex Gaussian error of standard uncertainty

.. math::

    dy_k = \\sqrt{T S_n(f_k)/2}\\,/\\,|U_k| ,

because for stationary noise of one-sided PSD :math:`S_n` the DFT
:math:`N_k = \\Delta t\\sum_n n_n e^{-2\\pi i k n/N}` (:func:`ltpda_py.dsp.fourier.fft`) has
:math:`E|N_k|^2 = T S_n(f_k)/2` (``T = N Δt``), split equally between real and imaginary parts,
and bins are independent for white noise (for coloured noise to the extent the PSD is smooth
over a bin). So a complex :func:`~ltpda_py.analysis.fdfit.fdfit` of :func:`etfe`'s result is
LTPDA's fit, and :func:`~ltpda_py.analysis.mcmc.mcmc` samples LTPDA's likelihood.

**Assumes** ``Y = H U + N`` with the system at rest at both ends of the record (then the DFT
ratio is exactly the frequency response; an injection that is zero-padded for longer than the
system's decay time, as LTPDA's test data are), and no window (a window does not commute with
the system's response, so it would bias ``H``; LTPDA applied its default window to both
series).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.ao import frozen
from ..core.errors import ShapeError, UnitError
from ..core.normalize import name_arg, positive_float
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import DIMENSIONLESS, conversion_factor, parse_unit, unit_div, unit_mul, unit_str

__all__ = ["etfe"]


def _fopt(argument: str):
    def check(value: Any) -> float | None:
        return None if value is None else positive_float(argument)(value)

    return check


def _unit_opt(argument: str):
    def check(value: Any) -> str | None:
        return None if value is None else unit_str(parse_unit(value, argument))

    return check


def _as_unit(have: Any, given: str | None, argument: str, what: str) -> tuple[Any, float]:
    """The unit a series is read in, and the factor to it: ``given`` for a dimensionless series
    (LTPDA's data often carry none), else its own unit converted to ``given`` (exact or refused)."""
    if given is None:
        return have, 1.0
    want = parse_unit(given, argument)
    if have == DIMENSIONLESS:
        return want, 1.0
    try:
        return want, conversion_factor(have, want)
    except UnitError:
        raise UnitError(f"{argument}: {what} is in [{unit_str(have)}], not convertible to [{given}]") from None


@operation("analysis.etfe", 1, public_path="lp.analysis.estimators.etfe",
           normalize={"fmin": _fopt("fmin"), "fmax": _fopt("fmax"), "input_units": _unit_opt("input_units"),
                      "noise_units": _unit_opt("noise_units"), "name": name_arg})
def etfe(input: TimeSeries, output: TimeSeries, noise_psd: FrequencySeries, fmin: float | None = None,
         fmax: float | None = None, input_units: str | None = None, noise_units: str | None = None,
         name: str = "") -> FrequencySeries:
    """Transfer function ``H = fft(output)/fft(input)`` with ``dy = sqrt(T S_n/2)/|fft(input)|``.

    Parameters
    ----------
    input, output : TimeSeries
        Injection and response on the same time grid (fs, length, t0, epoch), real, finite.
    noise_psd : FrequencySeries
        One-sided PSD of the output noise (e.g. :func:`ltpda_py.dsp.spectral.psd` of a noise
        record), interpolated linearly at the DFT frequencies (LTPDA's default); frequencies
        outside its range are not extrapolated: the band is cut to it.
    fmin, fmax : float, optional
        Band in Hz; 0 Hz and the Nyquist frequency (real DFT bins) are never used.
    input_units : str, optional
        Unit of the input: a dimensionless input is read in it, an input with a unit is
        converted to it.
    noise_units : str, optional
        Unit of the noise *time series* the PSD was made from (its PSD is then in
        ``noise_units²/Hz``); default: the PSD's own unit. It must be the output's unit²/Hz.
    name : str
        Result name (default ``etfe(<output>/<input>)``).

    Returns
    -------
    FrequencySeries
        Complex estimate in [output]/[input] on the DFT bins of the band (``f = k/T``), with
        ``dy`` the standard uncertainty of the complex value; ``fs`` kept, ``navs`` None.

    Raises
    ------
    ShapeError
        Series on different grids, a non-finite value, an empty band, an input DFT that is zero
        in the band, or a noise PSD that is not positive there.
    UnitError
        A noise PSD not in [output]²/Hz, or units that do not convert.
    """
    for arg, s in (("input", input), ("output", output)):
        if not isinstance(s, TimeSeries):
            raise TypeError(f"{arg}: expected a TimeSeries, got {type(s).__name__}")
        if s.y.dtype.kind == "c" or not np.all(np.isfinite(s.y)):
            raise ShapeError(f"{arg}: series {s.name!r} must be real and finite")
    if not isinstance(noise_psd, FrequencySeries):
        raise TypeError(f"noise_psd: expected a FrequencySeries, got {type(noise_psd).__name__}")
    if (input.fs, len(input), input.t0, input.epoch) != (output.fs, len(output), output.t0, output.epoch):
        raise ShapeError(f"output: {output.name!r} is not on the time grid of input {input.name!r} (fs, length, "
                         f"t0 and epoch must agree: {(output.fs, len(output), output.t0, output.epoch)} vs "
                         f"{(input.fs, len(input), input.t0, input.epoch)})")
    in_unit, in_factor = _as_unit(input.units, input_units, "input_units", f"input {input.name!r}")
    hz = parse_unit("Hz")
    psd_unit, psd_factor = noise_psd.units, 1.0
    if noise_units is not None:
        nu = parse_unit(noise_units, "noise_units")
        psd_unit = unit_div(unit_mul(nu, nu), hz)
        if noise_psd.units != unit_div(DIMENSIONLESS, hz):
            try:
                psd_factor = conversion_factor(noise_psd.units, psd_unit)
            except UnitError:
                raise UnitError(f"noise_units: noise PSD {noise_psd.name!r} is in [{unit_str(noise_psd.units)}], "
                                f"not [{unit_str(psd_unit)}]") from None
    want = unit_div(unit_mul(output.units, output.units), hz)
    try:
        psd_factor *= conversion_factor(psd_unit, want)
    except UnitError:
        raise UnitError(f"noise_psd: {noise_psd.name!r} is in [{unit_str(psd_unit)}]; the noise PSD of output "
                        f"{output.name!r} must be in [{unit_str(want)}] (give noise_units for a dimensionless "
                        "noise record)") from None
    n, dt = len(input), 1.0 / input.fs
    f = np.fft.rfftfreq(n, dt)
    fp, sp = np.asarray(noise_psd.f, dtype=np.float64), np.asarray(noise_psd.y)
    if sp.dtype.kind == "c" or not np.all(np.isfinite(sp)):
        raise ShapeError(f"noise_psd: {noise_psd.name!r} must be real and finite")
    keep = (f > 0) & (f < input.fs / 2) & (f >= fp[0]) & (f <= fp[-1])
    if fmin is not None:
        keep &= f >= fmin
    if fmax is not None:
        keep &= f <= fmax
    if not np.any(keep):
        raise ShapeError(f"fmin/fmax: no DFT bin (spacing {1 / (n * dt):.3g} Hz) lies in the band and in the noise "
                         f"PSD's range [{fp[0]:.3g}, {fp[-1]:.3g}] Hz")
    u_k = np.fft.rfft(np.asarray(input.y, dtype=np.float64))[keep] * (dt * in_factor)
    y_k = np.fft.rfft(np.asarray(output.y, dtype=np.float64))[keep] * dt
    if np.any(u_k == 0):
        bad = f[keep][u_k == 0][0]
        raise ShapeError(f"input: the DFT of {input.name!r} is zero at {bad:.6g} Hz; choose a band the "
                         "injection excites")
    s_k = np.interp(f[keep], fp, sp) * psd_factor
    if np.any(s_k <= 0):
        raise ShapeError(f"noise_psd: {noise_psd.name!r} is not positive in the band")
    t_rec = n * dt
    h = y_k / u_k
    dy = np.sqrt(t_rec * s_k / 2.0) / np.abs(u_k)
    return FrequencySeries._make(f=frozen(np.ascontiguousarray(f[keep])), y=frozen(np.ascontiguousarray(h)),
                                 dy=frozen(np.ascontiguousarray(dy)), units=unit_div(output.units, in_unit),
                                 enbw=None, navs=None, fs=float(input.fs),
                                 name=name or f"etfe({output.name}/{input.name})",
                                 description=f"fft ratio, dy from the noise PSD {noise_psd.name!r} (T = {t_rec:g} s)")
