"""Vector fitting of sampled frequency responses to state-space models (LTPDA ``sDomainFit`` /
``zDomainFit``).

:func:`fit` takes one complex :class:`~ltpda_py.FrequencySeries` (one transfer function) or
several (a Collection: the responses of several outputs to one input, fitted with *common
poles*) and returns a continuous (``dt=None``) or discrete :class:`~ltpda_py.StateSpaceModel`
with one input and one output per response. This is the route from sampled ESATAN transfer
functions to a state-space model (PHYSICS.md). The numerics — relaxed vector fitting with
pole relocation, stability enforcement by pole flipping, and an automatic order search — are
in :func:`ltpda_py.ssm._vectfit.vector_fit`.

The RMS relative error of the fit,
:math:`\\sqrt{\\operatorname{mean}_{r,k} |H_{fit} - H|^2 / |H|^2}`, is reported in three
places: ``model.params["rms_error"]``, the property ``model.rms_error``, and the model's
description.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.collection import Collection
from ..core.errors import ShapeError
from ..core.normalize import name_arg, positive_float, units_arg
from ..core.registry import operation
from ..core.series import FrequencySeries
from ..core.units import parse_unit, unit_mul
from . import _vectfit
from ._validate import kernel_errors
from .model import StateSpaceModel, make_ssm

__all__ = ["fit"]


def _dt_arg(value: Any) -> float | None:
    return None if value is None else positive_float("dt")(value)


def _responses(responses: Any) -> list[tuple[str, FrequencySeries]]:
    if isinstance(responses, FrequencySeries):
        return [(responses.name or "y", responses)]
    if isinstance(responses, Collection):
        pairs = list(responses.items())
    elif isinstance(responses, (list, tuple)):
        pairs = [(getattr(r, "name", ""), r) for r in responses]
    else:
        raise TypeError(
            "responses: expected a FrequencySeries, a Collection of them or a list of them, "
            f"got {type(responses).__name__}"
        )
    if not pairs:
        raise ShapeError("responses: expected at least one FrequencySeries")
    seen = set()
    for k, (key, r) in enumerate(pairs):
        if not isinstance(r, FrequencySeries):
            raise TypeError(f"responses[{k}]: expected a FrequencySeries, got {type(r).__name__}")
        if not key:
            raise ShapeError(
                f"responses[{k}]: every response needs a name (it becomes the output port name)"
            )
        if key in seen:
            raise ShapeError(
                f"responses: two responses are named {key!r} (output names must be unique)"
            )
        seen.add(key)
    return pairs


def _check_dt(pairs: list[tuple[str, FrequencySeries]], dt: float | None) -> None:
    """ShapeError when ``dt`` disagrees with the sampling ``1/fs`` a response records."""
    if dt is None:
        return
    for key, r in pairs:
        if r.fs is not None and not np.isclose(dt * r.fs, 1.0, rtol=1e-9, atol=0):
            raise ShapeError(
                f"dt: {dt!r} s disagrees with responses[{key!r}], sampled at fs = {r.fs!r} Hz "
                f"(dt = {1.0 / r.fs!r} s); a z-domain fit needs the responses' own sample time"
            )


@operation(
    "ssm.fit",
    1,
    public_path="lp.ssm.fit",
    normalize={
        "dt": _dt_arg,
        "rms_target": positive_float("rms_target"),
        "input_units": units_arg,
        "name": name_arg,
    },
)
def fit(
    responses: Any,
    order: int | None = None,
    rms_target: float = 1e-3,
    dt: float | None = None,
    input_name: str = "u",
    input_units: str = "",
    weight: str = "relative",
    max_order: int = 40,
    n_iter: int = 30,
    name: str = "",
    description: str = "",
) -> StateSpaceModel:
    """Fit sampled frequency responses with a rational state-space model (vector fitting).

    Parameters
    ----------
    responses : FrequencySeries or Collection (or list) of FrequencySeries
        Samples :math:`H_r(f_k)` (complex) of the responses of one or more outputs to one
        input, on a common frequency grid ``f`` in Hz. Each series' name becomes an output
        port name (a single unnamed series gives ``"y"``; ``"<output>/<input_name>"``, as
        :func:`~ltpda_py.ssm.frequency_response` names them, gives ``"<output>"``); its unit
        is the response unit ``unit(output) / unit(input)``.
    order : int, optional
        Number of poles. Omitted: orders 2, 4, ... up to ``max_order`` are tried until the RMS
        relative error is at most ``rms_target`` (the best order tried is returned if none
        reaches it; the description says so).
    rms_target : float
        Target RMS relative error of the automatic order search.
    dt : float, optional
        Fit a discrete model with this sample time in s (``zDomainFit``; needs
        ``0 <= f <= 1/(2 dt)``, and ``dt = 1/fs`` for responses that record a sampling
        frequency ``fs``); default a continuous model (``sDomainFit``).
    input_name, input_units : str
        Name and unit of the model's single input. Output units are the response units
        times ``input_units``.
    weight : {"relative", "uniform"}
        Least-squares weight :math:`1/|H|` (relative error) or 1.
    max_order : int
        Highest order of the automatic search.
    n_iter : int
        Maximum pole-relocation iterations per order.
    name, description : str
        Of the model (default name ``"fit"``; default description states order and error).

    Returns
    -------
    StateSpaceModel
        One input, one output per response, ``order`` states ``x1..xN`` (real modal form:
        complex pole pairs as 2×2 blocks) in ``unit(input) s`` (continuous) or
        ``unit(input)`` (discrete). ``params``: ``rms_error``, ``order``, ``iterations``;
        ``model.rms_error`` is the RMS relative error.

    Raises
    ------
    ShapeError
        Responses on different frequency grids, NaN/inf samples, too few samples for the
        order, a discrete fit above the Nyquist frequency, a ``dt`` that disagrees with the
        responses' ``1/fs``, bad options.
    """
    pairs = _responses(responses)
    f = pairs[0][1].f
    for key, r in pairs[1:]:
        if r.f.shape != f.shape or not np.array_equal(r.f, f):
            raise ShapeError(
                f"responses[{key!r}]: frequencies differ from those of responses[{pairs[0][0]!r}]; "
                "all responses must share one frequency grid"
            )
    for key, r in pairs:
        if not np.all(np.isfinite(r.y)):
            raise ShapeError(f"responses[{key!r}]: samples must be finite (found NaN or inf)")
    if not isinstance(input_name, str) or not input_name.strip():
        raise ShapeError(f"input_name: expected a non-empty port name, got {input_name!r}")
    if order is not None and (isinstance(order, bool) or not isinstance(order, (int, np.integer))):
        raise ShapeError(f"order: expected an integer or None, got {order!r}")
    for arg, value in (("max_order", max_order), ("n_iter", n_iter)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ShapeError(f"{arg}: expected a positive integer, got {value!r}")
    H = np.vstack([np.asarray(r.y, dtype=complex) for _, r in pairs])
    with kernel_errors("fit"):
        res = _vectfit.vector_fit(
            H,
            f,
            order,
            dt=dt,
            weight=weight,
            n_iter=int(n_iter),
            rms_target=rms_target,
            max_order=int(max_order),
        )
    _check_dt(pairs, dt)  # after the kernel's own checks (a dt above Nyquist is reported as such)
    suffix = f"/{input_name}"
    out_names = [
        k[: -len(suffix)] if k.endswith(suffix) and len(k) > len(suffix) else k for k, _ in pairs
    ]
    if len(set(out_names)) != len(out_names):
        out_names = [k for k, _ in pairs]
    uin = parse_unit(input_units)
    out_units = [unit_mul(r.units, uin) for _, r in pairs]
    state_unit = uin if dt is not None else unit_mul(uin, parse_unit("s"))
    kind = "discrete (z-domain)" if dt is not None else "continuous (s-domain)"
    note = ""
    if order is None and res.rms_error > rms_target:
        note = f"; target {rms_target:g} not reached up to order {res.order}"
    text = (
        f"{kind} vector fit of order {res.order} to {', '.join(k for k, _ in pairs)}: "
        f"RMS relative error {res.rms_error:.3g}{note}"
    )
    return make_ssm(
        res.A,
        res.B,
        res.C,
        res.D,
        dt,
        inputs=[input_name],
        outputs=out_names,
        states=[f"x{k + 1}" for k in range(res.order)],
        input_units=[uin],
        output_units=out_units,
        state_units=state_unit,
        output_descriptions=[r.description for _, r in pairs],
        params={
            "rms_error": res.rms_error,
            "order": float(res.order),
            "iterations": float(res.iterations),
        },
        name=name or "fit",
        description=description or text,
    )
