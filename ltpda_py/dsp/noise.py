"""Seeded noise generators: each is a recorded history leaf with its seed in the parameters.

If ``seed`` is None a seed is drawn from OS entropy and recorded, so the result still
replays exactly. Random numbers come from :class:`numpy.random.Generator` (PCG64).
"""

from __future__ import annotations

from typing import Any

import astropy.units as u
import numpy as np

from ..core.errors import ShapeError, UnitError
from ..core.normalize import finite_float, name_arg, positive_float, seed_arg, units_arg
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import conversion_factor, parse_unit, unit_div, unit_pow, unit_str
from . import _noise
from ._args import in_unit, real_values, refuse_quantity
from .waveform import _series, time_axis

__all__ = ["white", "colored", "coloured", "psd_model"]


@operation("noise.white", 1, normalize={"fs": positive_float("fs"), "nsecs": positive_float("nsecs"),
                                        "t0": finite_float("t0"), "units": units_arg, "seed": seed_arg,
                                        "name": name_arg})
def white(
    fs: float,
    nsecs: float,
    sigma: float = 1.0,
    units: str = "",
    seed: int | None = None,
    distribution: str = "normal",
    mean: float = 0.0,
    t0: float = 0.0,
    name: str = "white_noise",
    description: str = "",
) -> TimeSeries:
    """White noise of standard deviation ``sigma`` (one-sided PSD ``2 sigma² / fs``).

    Parameters
    ----------
    fs : float
        Sampling frequency in Hz.
    nsecs : float
        Length in s.
    sigma : float
        Standard deviation in ``units``.
    seed : int or None
        Seed of the generator (None: drawn and recorded).
    distribution : {"normal", "uniform"}
        Normal, or uniform on ``[-sqrt(3) sigma, sqrt(3) sigma]`` (same variance).
    mean : float
        Mean in ``units``.
    """
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ShapeError(f"sigma: expected a finite standard deviation >= 0, got {sigma!r}")
    t = time_axis(fs, nsecs, t0)
    rng = np.random.Generator(np.random.PCG64(seed))
    if distribution == "normal":
        y = rng.standard_normal(t.size) * sigma
    elif distribution == "uniform":
        y = rng.uniform(-np.sqrt(3.0), np.sqrt(3.0), t.size) * sigma
    else:
        raise ShapeError(f"distribution: expected 'normal' or 'uniform', got {distribution!r}")
    if mean:
        y += mean
    return _series(y, fs, t0, units, name, description)


# ------------------------------------------------------------------------------ coloured
_MODEL_KINDS = ("powerlaw", "table", "sum")


def _num(value: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
    refuse_quantity(value, where, "a number")
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ShapeError(f"{where}: expected a number, got {value!r}")
    x = float(value)
    if not np.isfinite(x) or (positive and x <= 0) or (nonneg and x < 0):
        want = "> 0" if positive else ">= 0" if nonneg else "finite"
        raise ShapeError(f"{where}: expected a finite number {want}, got {value!r}")
    return x


def _check_model(model: Any, where: str = "psd") -> None:
    if not isinstance(model, dict) or "kind" not in model:
        raise ShapeError(f"{where}: expected a FrequencySeries or a model dict with a 'kind' "
                         f"({', '.join(_MODEL_KINDS)}), got {model!r}")
    kind = model["kind"]
    allowed = {"powerlaw": {"kind", "level", "exponent", "f0", "fmin", "fmax"},
               "table": {"kind", "f", "psd"}, "sum": {"kind", "terms"}}
    if not isinstance(kind, str) or kind not in allowed:
        raise ShapeError(f"{where}: unknown model kind {kind!r}; known kinds: {', '.join(_MODEL_KINDS)}")
    extra = sorted(set(model) - allowed[kind])
    if extra:
        raise ShapeError(f"{where}: unknown keys {extra} for a {kind!r} model; allowed: {sorted(allowed[kind])}")
    if kind == "powerlaw":
        if "level" not in model:
            raise ShapeError(f"{where}: a powerlaw model needs 'level' (PSD at f0, units²/Hz)")
        _num(model["level"], f"{where}['level']", nonneg=True)
        _num(model.get("exponent", 0.0), f"{where}['exponent']")
        _num(model.get("f0", 1.0), f"{where}['f0']", positive=True)
        for key in ("fmin", "fmax"):
            if model.get(key) is not None:
                _num(model[key], f"{where}[{key!r}]", positive=True)
    elif kind == "table":
        f = real_values(model.get("f"), f"{where}['f']", "a list of frequencies in Hz")
        p = real_values(model.get("psd"), f"{where}['psd']", "a list of PSD values in units²/Hz")
        if f.ndim != 1 or f.shape != p.shape or f.size < 2:
            raise ShapeError(f"{where}: a table model needs 'f' and 'psd' lists of equal length >= 2")
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(p))) or np.any(f <= 0) or np.any(np.diff(f) <= 0):
            raise ShapeError(f"{where}['f']: frequencies must be finite, > 0 and strictly increasing")
        if np.any(p < 0):
            raise ShapeError(f"{where}['psd']: PSD values must be >= 0")
    else:
        terms = model.get("terms")
        if not isinstance(terms, (list, tuple)) or not terms:
            raise ShapeError(f"{where}: a sum model needs a non-empty list of 'terms'")
        for i, term in enumerate(terms):
            _check_model(term, f"{where}['terms'][{i}]")


def psd_model(model: dict[str, Any], f: np.ndarray) -> np.ndarray:
    """Evaluate a parametric one-sided PSD model (units²/Hz) at frequencies ``f`` > 0 Hz.

    Models are plain data (so that they can be recorded):

    ``{"kind": "powerlaw", "level": S0, "exponent": a, "f0": 1.0, "fmin": None, "fmax": None}``
        ``S0 (f / f0)^a`` between ``fmin`` and ``fmax`` (0 outside, when given).
    ``{"kind": "table", "f": [...], "psd": [...]}``
        Log-log interpolation of the table (linear where a value is 0), held constant
        outside its range.
    ``{"kind": "sum", "terms": [model, ...]}``
        Sum of models.
    """
    _check_model(model)
    f = np.asarray(f, dtype=float)
    kind = model["kind"]
    if kind == "powerlaw":
        level = float(model["level"])
        s = level * (f / float(model.get("f0", 1.0))) ** float(model.get("exponent", 0.0))
        if model.get("fmin") is not None:
            s = np.where(f >= float(model["fmin"]), s, 0.0)
        if model.get("fmax") is not None:
            s = np.where(f <= float(model["fmax"]), s, 0.0)
        return s
    if kind == "table":
        return _noise._target_values((np.asarray(model["f"], float), np.asarray(model["psd"], float)), f)
    return np.sum([psd_model(t, f) for t in model["terms"]], axis=0)


#: Keys of a model that hold frequencies (an astropy Quantity there is converted to Hz).
_FREQ_KEYS = {"powerlaw": ("f0", "fmin", "fmax"), "table": ("f",)}


def _model_hz(model: Any, where: str = "psd") -> Any:
    """``model`` with the Quantities of its frequency keys converted to Hz (other values as given)."""
    if not isinstance(model, dict):
        return model
    out = dict(model)
    kind = model.get("kind")
    for key in _FREQ_KEYS.get(kind, ()) if isinstance(kind, str) else ():
        if key in out:
            out[key] = in_unit(out[key], u.Hz, f"{where}[{key!r}]")
    if model.get("kind") == "sum" and isinstance(model.get("terms"), (list, tuple)):
        out["terms"] = [_model_hz(t, f"{where}['terms'][{i}]") for i, t in enumerate(model["terms"])]
    return out


def _model_arg(value: Any) -> Any:
    """Model dicts: frequencies given as Quantities to Hz, tuples to lists and numbers to floats,
    so equal models record alike."""
    if isinstance(value, FrequencySeries):
        return value
    value = _model_hz(value)
    _check_model(value)

    def canon(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: canon(x) for k, x in v.items()}
        if isinstance(v, (list, tuple, np.ndarray)):
            return [canon(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool):
            return float(v)
        return v

    return canon(value)


def _pad_arg(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ShapeError(f"pad: expected an int >= 1, got {value!r}")
    return int(value)


@operation("noise.colored", 1, normalize={"fs": positive_float("fs"), "nsecs": positive_float("nsecs"),
                                          "t0": finite_float("t0"), "units": units_arg, "seed": seed_arg,
                                          "psd": _model_arg, "pad": _pad_arg, "name": name_arg})
def colored(
    fs: float,
    nsecs: float,
    psd: Any,
    units: str = "",
    seed: int | None = None,
    pad: int = 2,
    t0: float = 0.0,
    name: str = "colored_noise",
    description: str = "",
) -> TimeSeries:
    """Gaussian coloured noise with a target one-sided PSD (LTPDA ``noisegen1D``-style).

    Synthesised in the frequency domain (:mod:`ltpda_py.dsp._noise`): independent Gaussian
    Fourier coefficients with variance set by the target, inverse FFT of ``pad * n`` samples,
    first ``n`` kept (so the record is not circular). Zero mean (no DC power).

    Parameters
    ----------
    fs : float
        Sampling frequency in Hz.
    nsecs : float
        Length in s (``fs * nsecs`` whole samples).
    psd : FrequencySeries or dict
        Target one-sided PSD. A FrequencySeries (real, >= 0; its units must convert to
        (``units``)²/Hz) is interpolated log-log at the synthesis frequencies (held constant
        beyond its range; a 0 Hz point is ignored). Or a model given as data, see
        :func:`psd_model`: ``{"kind": "powerlaw", "level": S0, "exponent": a}`` is
        ``S0 (f / 1 Hz)^a`` in (``units``)²/Hz. The frequencies of a model (``f0``,
        ``fmin``, ``fmax``, a table's ``f``) may be astropy Quantities, converted to Hz; the
        PSD values (``level``, a table's ``psd``) are plain numbers in (``units``)²/Hz (a
        Quantity there is refused).
    units : str
        Units of the output.
    seed : int or None
        Seed of the PCG64 generator (None: drawn and recorded).
    pad : int
        Synthesis length factor (1: exactly periodic record).

    Returns
    -------
    TimeSeries
        ``fs * nsecs`` samples in ``units``.

    Examples
    --------
    >>> import ltpda_py as lp
    >>> n = lp.noise.colored(fs=10.0, nsecs=100.0, units="m", seed=1,
    ...                      psd={"kind": "powerlaw", "level": 1e-6, "exponent": -2.0})
    >>> len(n), n.units
    (1000, Unit("m"))
    """
    t = time_axis(fs, nsecs, t0)
    n = t.size
    if n < 2:
        raise ShapeError("nsecs: coloured noise needs at least 2 samples")
    out_units = parse_unit(units)
    target_units = unit_div(unit_pow(out_units, 2), u.Hz)
    if isinstance(psd, FrequencySeries):
        if psd.y.dtype.kind == "c":
            raise ShapeError(f"psd: the target PSD {psd.name!r} must be real, got complex values")
        try:
            factor = conversion_factor(psd.units, target_units)
        except UnitError:
            raise UnitError(f"psd: target PSD {psd.name!r} is in [{unit_str(psd.units) or '1'}], expected "
                            f"[{unit_str(target_units) or '1'}] (units² / Hz of the output units "
                            f"[{unit_str(out_units) or '1'}])") from None
        keep = psd.f > 0
        fv, sv = psd.f[keep], psd.y[keep] * factor
        if fv.size == 0:
            raise ShapeError(f"psd: target PSD {psd.name!r} has no frequency > 0 Hz")
        if fv.size == 1:  # a single level: white
            target: Any = lambda f, s=float(sv[0]): np.full(f.shape, s)  # noqa: E731
        else:
            target = (fv, sv)
    else:
        target = lambda f: psd_model(psd, f)  # noqa: E731
    rng = np.random.Generator(np.random.PCG64(seed))
    try:
        y = _noise.coloured_noise(n, fs, target, rng=rng, pad=pad)
    except ValueError as exc:
        raise ShapeError(f"psd: {exc}") from None
    return _series(y.copy(), fs, t0, units, name, description)


coloured = colored
