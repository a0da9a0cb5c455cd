"""Least-squares fitting of series: :func:`linfit`, :func:`polyfit`, :func:`lscov`, and
:func:`evaluate` (alias ``eval``) to rebuild the model curve from a
:class:`~ltpda_py.ParameterEstimate`.

Weights come from the data's uncertainties: with ``dy`` the fit is weighted by ``1/dy²``
and the covariance is ``(Aᵀ W A)⁻¹`` (uncertainties taken as absolute); without ``dy`` the
covariance is scaled by ``χ²/ν`` (the convention of MATLAB's ``lscov`` in LTPDA and of
``numpy.polyfit(..., cov=True)``). Numerics: :mod:`ltpda_py.dsp._lsq` (QR, never the normal
equations).

The x axis of a series is its time ``t`` in s (TimeSeries), frequency ``f`` in Hz
(FrequencySeries) or ``x`` in its ``xunits`` (XYData). Parameter units follow: a polynomial
coefficient ``c<k>`` is in [y]/[x]^k, an ``lscov`` coefficient in [y]/[regressor].
"""

from __future__ import annotations

from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import frozen
from ..core.epoch import epoch_ns, same_epoch
from ..core.errors import ShapeError, UnitError
from ..core.estimate import ParameterEstimate, make_estimate
from ..core.registry import operation
from ..core.series import FrequencySeries, Series, TimeSeries, XYData
from ..core.units import parse_unit, unit_div, unit_pow, unit_str
from . import _lsq

__all__ = ["linfit", "polyfit", "lscov", "evaluate"]  # plus the alias `eval` (not star-exported)


def _axis(data: Any, argument: str) -> tuple[np.ndarray, u.UnitBase, str]:
    if isinstance(data, TimeSeries):
        return data.t, u.s, "t"
    if isinstance(data, FrequencySeries):
        return np.asarray(data.f), u.Hz, "f"
    if isinstance(data, XYData):
        return np.asarray(data.x), data.xunits, "x"
    raise TypeError(f"{argument}: expected a TimeSeries, FrequencySeries or XYData, got {type(data).__name__}")


def _data(data: Any, argument: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, u.UnitBase, str]:
    x, xunits, axis = _axis(data, argument)
    if data.y.dtype.kind == "c":
        raise ShapeError(f"{argument}: series {data.name!r} is complex; fits need real data")
    if not np.all(np.isfinite(data.y)):
        raise ShapeError(f"{argument}: series {data.name!r} contains NaN or inf")
    if data.dy is not None and np.any(data.dy <= 0):
        raise ShapeError(f"{argument}: series {data.name!r} has uncertainties dy <= 0; weights 1/dy² need dy > 0")
    return x, data.y, data.dy, xunits, axis


def _run(fn: Any, *args: Any) -> Any:
    try:
        return fn(*args)
    except ValueError as exc:
        raise ShapeError(str(exc)) from None


def _estimate(fit: Any, names: list[str], units: list[u.UnitBase], model: dict[str, Any], name: str,
              description: str) -> ParameterEstimate:
    return make_estimate(fit.values, fit.covariance, names, units, chi2=fit.chi2, dof=fit.dof, model=model,
                         name=name, description=description)


def _poly_model(order: int, xunits: u.UnitBase, yunits: u.UnitBase, axis: str, weighted: bool) -> dict[str, Any]:
    return {"kind": "poly", "order": order, "xunits": unit_str(xunits), "yunits": unit_str(yunits), "axis": axis,
            "weighted": weighted}


@operation("dsp.linfit", 1)
def linfit(data: Series) -> ParameterEstimate:
    """Straight-line fit ``y = slope x + intercept`` (LTPDA ``ao/linfit``).

    Parameters
    ----------
    data : TimeSeries, FrequencySeries or XYData
        Real, finite data; weighted by ``1/dy²`` if it has ``dy``.

    Returns
    -------
    ParameterEstimate
        ``linfit(<name>)``: parameters ``slope`` [y]/[x] and ``intercept`` [y], covariance,
        χ², dof = n - 2, ``model = {"kind": "poly", "order": 1, ...}``.
    """
    x, y, dy, xunits, axis = _data(data, "data")
    fit = _run(_lsq.linfit, x, y, dy)
    units = [unit_div(data.units, xunits), data.units]
    return _estimate(fit, ["slope", "intercept"], units, _poly_model(1, xunits, data.units, axis, dy is not None),
                     f"linfit({data.name})", "")


def _order_arg(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value <= 20:
        raise ShapeError(f"order: expected a polynomial degree 0..20, got {value!r}")
    return int(value)


@operation("dsp.polyfit", 1, normalize={"order": _order_arg})
def polyfit(data: Series, order: int = 1) -> ParameterEstimate:
    """Least-squares polynomial ``y = Σ_k c_k x^k`` (LTPDA ``ao/polyfit``).

    Parameters
    ----------
    data : TimeSeries, FrequencySeries or XYData
        Real, finite data; weighted by ``1/dy²`` if it has ``dy``.
    order : int
        Degree 0-20.

    Returns
    -------
    ParameterEstimate
        ``polyfit(<name>)``: parameters ``c<order>, ..., c1, c0`` — highest power first, the
        order of :func:`numpy.polyfit` — with ``c<k>`` in [y]/[x]^k.
    """
    x, y, dy, xunits, axis = _data(data, "data")
    fit = _run(_lsq.polyfit, x, y, order, dy)
    names = [f"c{k}" for k in range(order, -1, -1)]
    units = [unit_div(data.units, unit_pow(xunits, k)) for k in range(order, -1, -1)]
    return _estimate(fit, names, units, _poly_model(order, xunits, data.units, axis, dy is not None),
                     f"polyfit({data.name})", "")


def start_gap(a: TimeSeries, b: TimeSeries) -> float:
    """Seconds from the first sample of ``b`` to that of ``a`` on the absolute time line.

    The start of a series is ``epoch + t0``. A series without an epoch is on a relative time
    axis and takes its partner's epoch (as in arithmetic), so then only the ``t0`` differ.
    """
    gap = float(a.t0) - float(b.t0)
    if a.epoch is not None and b.epoch is not None and not same_epoch(a.epoch, b.epoch):
        gap += (epoch_ns(a.epoch) - epoch_ns(b.epoch)) / 10**9
    return gap


def start_text(ts: TimeSeries) -> str:
    """The start of ``ts`` for messages: ``t0 = 1.5 s`` or ``t0 = 1.5 s after <epoch>``."""
    return f"t0 = {ts.t0!r} s" + ("" if ts.epoch is None else f" after {ts.epoch}")


def _same_axis(ref: Series, other: Any, argument: str) -> None:
    if type(other) is not type(ref):
        raise TypeError(f"{argument}: expected a {type(ref).__name__} like y, got {type(other).__name__}")
    if len(other) != len(ref):
        raise ShapeError(f"{argument}: {other.name!r} has {len(other)} samples, y {ref.name!r} has {len(ref)}")
    if isinstance(ref, TimeSeries):
        if other.fs != ref.fs or abs(start_gap(other, ref)) * ref.fs > 1e-6:
            raise ShapeError(f"{argument}: {other.name!r} (fs={other.fs} Hz, {start_text(other)}) is not on the "
                             f"time grid of y {ref.name!r} (fs={ref.fs} Hz, {start_text(ref)}): the samples are not "
                             "simultaneous")
    else:
        x0, _, _ = _axis(ref, "y")
        x1, xu, _ = _axis(other, argument)
        if not np.array_equal(x0, x1) or (isinstance(ref, XYData) and xu != ref.xunits):
            raise ShapeError(f"{argument}: {other.name!r} is not on the x axis of y {ref.name!r}")


def _names_arg(value: Any) -> Any:
    if value is None:
        return None
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise ShapeError(f"names: expected a list of parameter names, got {value!r}")
    return [str(v) for v in value]


@operation("dsp.lscov", 1, normalize={"names": _names_arg})
def lscov(y: Series, regressors: list[Series], constant: bool = False,
          names: list[str] | None = None) -> ParameterEstimate:
    """Weighted linear least squares ``y ≈ Σ_i p_i r_i (+ p_const)`` on several regressors
    (LTPDA ``ao/lscov``).

    Parameters
    ----------
    y : TimeSeries, FrequencySeries or XYData
        Real, finite data; weighted by ``1/dy²`` if it has ``dy``.
    regressors : list of series
        Series of the same kind on the same axis as ``y`` (same grid), real and finite.
    constant : bool
        Add a constant term ``const`` (units of y).
    names : list of str, optional
        Parameter names (default: the regressors' names, then ``const``; ``p<i>`` where a
        name is empty or repeated).

    Returns
    -------
    ParameterEstimate
        ``lscov(<name>)``: ``p_i`` in [y]/[r_i], covariance, χ², dof = n - k,
        ``model = {"kind": "lscov", ...}`` (rebuild with :func:`evaluate` and the regressors).
    """
    _, yv, dy, _, _ = _data(y, "y")
    if not isinstance(regressors, (list, tuple)) or not regressors:
        raise ShapeError("regressors: expected a non-empty list of series")
    cols = []
    for i, r in enumerate(regressors):
        _same_axis(y, r, f"regressors[{i}]")
        if r.y.dtype.kind == "c" or not np.all(np.isfinite(r.y)):
            raise ShapeError(f"regressors[{i}]: {r.name!r} must be real and finite")
        cols.append(r.y)
    if constant:
        cols.append(np.ones(len(y)))
    a = np.column_stack(cols)
    fit = _run(_lsq.lscov, a, yv, dy)
    k = a.shape[1]
    if names is None:
        raw = [r.name for r in regressors] + (["const"] if constant else [])
        names = [nm if nm and raw.count(nm) == 1 else f"p{i}" for i, nm in enumerate(raw)]
        if len(set(names)) != len(names):
            names = [f"p{i}" for i in range(k)]
    elif len(names) != k:
        raise ShapeError(f"names: expected {k} names (one per regressor{' and const' if constant else ''}), "
                         f"got {len(names)}")
    units = [unit_div(y.units, r.units) for r in regressors] + ([y.units] if constant else [])
    model = {"kind": "lscov", "n_regressors": len(regressors), "constant": bool(constant),
             "regressor_units": [unit_str(r.units) for r in regressors], "yunits": unit_str(y.units),
             "weighted": dy is not None}
    return _estimate(fit, list(names), units, model, f"lscov({y.name})", "")


@operation("dsp.eval", 1)
def evaluate(estimate: ParameterEstimate, x: Any = None, like: Series | None = None,
             regressors: list[Series] | None = None, name: str | None = None) -> Series:
    """The model curve of a fit, with its standard uncertainty ``dy`` from the covariance.

    Parameters
    ----------
    estimate : ParameterEstimate
        From :func:`linfit` / :func:`polyfit` (``model["kind"] == "poly"``) or :func:`lscov`.
    x : array_like, optional
        Abscissae (in the model's x units) for a polynomial model; gives an XYData.
    like : TimeSeries, FrequencySeries or XYData, optional
        Evaluate a polynomial model on this series' axis (its x units must be the model's);
        gives a series of the same kind on the same grid.
    regressors : list of series, optional
        For an lscov model: the regressors (same number and units as fitted); the result is
        on their axis.
    name : str, optional
        Result name (default ``eval(<estimate name>)``).

    Returns
    -------
    Series
        ``Σ p_j J_j`` in the fitted y units, ``dy = sqrt(diag(J C Jᵀ))``.
    """
    if not isinstance(estimate, ParameterEstimate):
        raise TypeError(f"estimate: expected a ParameterEstimate, got {type(estimate).__name__}")
    model = estimate.model
    kind = model.get("kind")
    out_name = name if name is not None else f"eval({estimate.name})"
    yunits = parse_unit(model.get("yunits", ""))
    if kind == "poly":
        if regressors is not None:
            raise ShapeError("regressors: only used with an lscov model; give x or like for a polynomial")
        if (x is None) == (like is None):
            raise ShapeError("evaluate: give exactly one of x (array) and like (series) for a polynomial model")
        xunits = parse_unit(model.get("xunits", ""))
        if like is not None:
            xv, lu, _ = _axis(like, "like")
            if lu != xunits:
                raise UnitError(f"like: its x axis is in [{unit_str(lu) or '1'}], the model's in "
                                f"[{unit_str(xunits) or '1'}]")
        else:
            try:
                xv = np.array(x, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError):
                raise ShapeError(f"x: expected an array of abscissae, got {type(x).__name__}") from None
            if not np.all(np.isfinite(xv)):
                raise ShapeError("x: abscissae must be finite")
        order = int(model["order"])
        jac = np.vander(xv, order + 1)
    elif kind == "lscov":
        if x is not None or like is not None:
            raise ShapeError("x, like: an lscov model is evaluated on its regressors (give regressors=[...])")
        n_reg = int(model["n_regressors"])
        if not isinstance(regressors, (list, tuple)) or len(regressors) != n_reg:
            raise ShapeError(f"regressors: expected the {n_reg} regressors of the fit")
        for i, (r, ru) in enumerate(zip(regressors, model["regressor_units"])):
            if not isinstance(r, Series):
                raise TypeError(f"regressors[{i}]: expected a series, got {type(r).__name__}")
            if i:
                _same_axis(regressors[0], r, f"regressors[{i}]")
            if r.units != parse_unit(ru):
                raise UnitError(f"regressors[{i}]: {r.name!r} is in [{unit_str(r.units) or '1'}], the fit used "
                                f"[{ru or '1'}]")
        like = regressors[0]
        cols = [r.y for r in regressors] + ([np.ones(len(like))] if model.get("constant") else [])
        jac = np.column_stack(cols)
    else:
        raise ShapeError(f"estimate: cannot evaluate a model of kind {kind!r} (poly or lscov expected)")
    values, cov = estimate.values, estimate.cov
    if jac.shape[1] != values.size:
        raise ShapeError(f"estimate: model expects {jac.shape[1]} parameters, the estimate has {values.size}")
    yv = jac @ values
    dyv = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", jac, cov, jac), 0.0))
    yv, dyv = frozen(np.ascontiguousarray(yv)), frozen(np.ascontiguousarray(dyv))
    if like is None:
        return XYData._make(x=frozen(xv.copy()), y=yv, dy=dyv, xunits=xunits, units=yunits, name=out_name,
                            description="")
    extra = {"enbw": None, "navs": None} if isinstance(like, FrequencySeries) else {}
    return like._replace(y=yv, dy=dyv, units=yunits, name=out_name, **extra)


eval = evaluate  # LTPDA-style name (shadows the builtin in this module only)
