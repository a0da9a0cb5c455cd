"""LTPDA ``ao``, ``pest`` and ``collection`` objects to ours (no history; the import adds it).

Each converter returns ``(object, info)``: the analysis object and a JSON-safe dict of what the
file said about it beyond the data (LTPDA class, UUID, procinfo, plotinfo, the raw time-axis
fields, the LTPDA history tree...), which becomes provenance of the import node.

Data mapping (``ao``):

=========  ==================  =====================================================
LTPDA      ours                notes
=========  ==================  =====================================================
tsdata     TimeSeries          ``epoch`` = ``t0`` (ISO UTC, ms), ``t0`` = ``toffset``/1000 s
                               (+ ``x[0]`` when x is stored; it must be evenly sampled)
fsdata     FrequencySeries     x must be in Hz; ``enbw``, ``navs``, ``fs`` (NaN -> None)
xydata     XYData              x and y units; ``dx`` is refused (XYData has none)
cdata      Constant            a 1x1 value becomes a scalar, other shapes are kept
=========  ==================  =====================================================

Values are taken bit for bit (a column or row vector becomes 1-D); ``dy`` is kept.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.ao import as_data, as_uncertainty
from ..core.collection import make_collection
from ..core.constant import Constant
from ..core.errors import FileFormatError, ShapeError, UnitError
from ..core.estimate import make_estimate
from ..core.normalize import name_arg
from ..core.series import FrequencySeries, TimeSeries, XYData
from ..core.series import _check_axis as check_axis
from ..core.series import _opt_meta as opt_meta
from ..core.units import DIMENSIONLESS, unit_str
from . import _mat
from ._history import history_tree, plist_dict, utc_iso, value_json
from ._units import ltpda_unit

__all__ = ["ao_object", "pest_object", "common_info"]


def common_info(obj: Any, where: str) -> dict[str, Any]:
    """What every LTPDA user object carries: class, UUID, name, procinfo, plotinfo, history."""
    p = _mat.props(obj)
    info: dict[str, Any] = {"class": _mat.classname(obj), "uuid": _txt(p.get("UUID")),
                            "name": _name(_txt(p.get("name")), f"{where} name"),
                            "description": _txt(p.get("description")), "mdlfile": _txt(p.get("mdlfile"))}
    if not _mat.is_empty(p.get("procinfo")):
        info["procinfo"] = plist_dict(p.get("procinfo"))
    if not _mat.is_empty(p.get("plotinfo")):
        info["plotinfo"] = value_json(p.get("plotinfo"))
    if not _mat.is_empty(p.get("timespan")):
        info["timespan"] = value_json(p.get("timespan"))
    try:
        info["history"] = history_tree(p.get("hist"), p.get("historyArray"))
    except (TypeError, KeyError, ValueError, OverflowError, FileFormatError) as exc:
        raise FileFormatError(f"{where}: LTPDA history cannot be read ({exc})") from None
    return info


def _name(value: str, where: str) -> str:
    """A name our objects and files can hold (no NUL, valid Unicode), else refused naming ``where``."""
    try:
        return name_arg(value)
    except ShapeError as exc:
        raise ShapeError(f"{where}: {exc}") from None


def _scalar(value: Any, where: str, default: float | None = None) -> float | None:
    """A numeric scalar field (``default`` when empty), else FileFormatError naming ``where``."""
    if _mat.is_empty(value):
        return default
    try:
        return _mat.number(value)
    except TypeError as exc:
        raise FileFormatError(f"{where}: {exc}") from None


def _real(value: Any, where: str) -> np.ndarray:
    """Real numbers as float64; complex values (whose imaginary parts float64 would drop) and
    non-numeric data are refused, naming ``where``."""
    arr = np.asarray(value)
    if arr.dtype.kind == "c":
        raise ShapeError(f"{where}: complex values; the imaginary parts would be dropped (expected real numbers)")
    if arr.dtype.kind not in "biuf":
        raise FileFormatError(f"{where}: expected real numbers, got {arr.dtype} of shape {arr.shape}")
    return arr.astype(np.float64)


def _txt(value: Any) -> str:
    try:
        return _mat.text(value)
    except TypeError:
        return ""


def _vector(value: Any, where: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 2 or min(arr.shape) > 1:
        if arr.ndim == 2 and arr.size == 0:
            return as_data(np.zeros(0), where)
        raise ShapeError(f"{where}: expected a vector, got shape {arr.shape}")
    return as_data(arr.reshape(-1), where)


def _axis(dp: dict[str, Any], axis: str, where: str) -> tuple[Any, Any, Any]:
    """(values, uncertainties, unit props) of axis ``"x"`` or ``"y"``, in either LTPDA layout."""
    if f"{axis}axis" in dp:  # LTPDA 3.x: ltpda_vector objects
        vec = dp[f"{axis}axis"]
        if _mat.is_empty(vec) or not _mat.opaque(vec):
            return np.zeros((0, 0)), np.zeros((0, 0)), None
        vp = _mat.props(vec)
        return vp.get("data"), vp.get("ddata"), _mat.props(vp.get("units")) if _mat.opaque(vp.get("units")) else None
    uobj = dp.get(f"{axis}units")
    return dp.get(axis), dp.get(f"d{axis}"), _mat.props(uobj) if _mat.opaque(uobj) else None


def _unit(props: Any, where: str) -> Any:
    return ltpda_unit(props, where)


def _dy(value: Any, y: np.ndarray, where: str, stored: tuple[int, ...] | None = None) -> np.ndarray | None:
    """Uncertainties of ``y``: a scalar, the shape ``stored`` of the file's values (``y`` itself
    may be that array made 1-D or 0-d), or, for vector values, a vector of their length; any
    other shape is refused (reshaping it would pair values with the wrong uncertainties)."""
    if _mat.is_empty(value):
        return None
    arr = _real(value, where)
    if arr.size == 1:
        return as_uncertainty(float(arr.ravel()[0]), y, where)
    stored = y.shape if stored is None else stored
    vectors = arr.ndim <= 2 and min(arr.shape) == 1 and len(stored) <= 2 and min(stored, default=1) == 1
    if arr.shape != stored and not (vectors and arr.size == y.size):
        raise ShapeError(f"{where}: shape {arr.shape} does not match the values' shape {stored}")
    return as_uncertainty(arr.reshape(y.shape), y, where)


def _nan_none(value: Any, where: str) -> float | None:
    x = _scalar(value, where)
    return None if x is None or not np.isfinite(x) else x


def _meta(value: Any, n: int, where: str, kind: type) -> Any:
    """fsdata ``enbw`` / ``navs``: empty or NaN -> None, else a scalar or one value per
    frequency, validated as ``FrequencySeries`` does (a fractional ``navs`` is refused)."""
    if _mat.is_empty(value):
        return None
    arr = _real(value, where)
    if arr.size == 1:
        return None if not np.isfinite(arr.ravel()[0]) else opt_meta(arr.ravel()[0], n, where, kind)
    return opt_meta(arr.reshape(-1) if min(arr.shape) == 1 else arr, n, where, kind)


def ao_object(obj: Any, where: str) -> tuple[Any, dict[str, Any]]:
    """Convert an LTPDA ``ao``; ``where`` names the file and variable for errors."""
    p = _mat.props(obj)
    info = common_info(obj, where)
    name, desc = info["name"], info["description"]
    data = p.get("data")
    dcls = _mat.classname(data)
    info["data_class"] = dcls
    if not _mat.opaque(data):
        raise FileFormatError(f"{where}: ao {name!r} holds no data object")
    dp = _mat.props(data)
    y_raw, dy_raw, yu = _axis(dp, "y", where)
    x_raw, dx_raw, xu = _axis(dp, "x", where)
    w = f"{where}: ao {name!r} ({dcls})"
    units = _unit(yu, f"{w} yunits")
    if dcls == "cdata":
        arr = np.asarray(y_raw)
        val = as_data(arr.reshape(()) if arr.size == 1 else arr, f"{w} y", ndim=None)
        return Constant._make(value=val, dy=_dy(dy_raw, val, f"{w} dy", arr.shape), units=units, name=name,
                              description=desc), info
    y = _vector(y_raw, f"{w} y")
    dy = _dy(dy_raw, y, f"{w} dy", np.shape(y_raw))
    if not _mat.is_empty(dx_raw):
        raise ShapeError(f"{w}: x uncertainties (dx) are stored; our objects have no dx, refusing to drop them")
    xunits = _unit(xu, f"{w} xunits")
    if dcls == "tsdata":
        return _tsdata(dp, y, dy, x_raw, xunits, units, name, desc, info, w)
    if dcls == "fsdata":
        if xunits not in (DIMENSIONLESS,) and xunits.to_string() != "Hz":
            raise UnitError(f"{w}: frequencies in [{unit_str(xunits)}], expected Hz")
        f = _vector(x_raw, f"{w} x")
        if f.shape != y.shape:
            raise ShapeError(f"{w}: {f.size} frequencies but {y.size} values")
        check_axis(f, f"{w} x", nonneg=True)
        info["raw"] = {"t0": value_json(dp.get("t0")), "fs": value_json(dp.get("fs")),
                       "enbw": value_json(dp.get("enbw")), "navs": value_json(dp.get("navs"))}
        fs = _nan_none(dp.get("fs"), f"{w} fs")
        if fs is not None and not fs > 0:
            raise ShapeError(f"{w} fs: expected a sampling frequency > 0 Hz (or NaN: unknown), got {fs!r}")
        enbw = _meta(dp.get("enbw"), f.size, f"{w} enbw", float)
        navs = _meta(dp.get("navs"), f.size, f"{w} navs", int)
        return FrequencySeries._make(f=f, y=y, dy=dy, units=units, enbw=enbw, navs=navs, fs=fs,
                                     name=name, description=desc), info
    if dcls == "xydata":
        x = _vector(x_raw, f"{w} x")
        if x.shape != y.shape:
            raise ShapeError(f"{w}: {x.size} x values but {y.size} y values")
        return XYData._make(x=x, y=y, dy=dy, xunits=xunits, units=units, name=name, description=desc), info
    raise FileFormatError(f"{where}: ao {name!r} holds LTPDA data class {dcls!r}; supported: tsdata, fsdata, "
                          "xydata, cdata")


def _tsdata(dp: dict[str, Any], y: np.ndarray, dy: Any, x_raw: Any, xunits: Any, units: Any, name: str, desc: str,
            info: dict[str, Any], w: str) -> tuple[TimeSeries, dict[str, Any]]:
    if xunits not in (DIMENSIONLESS,) and xunits.to_string() != "s":
        raise UnitError(f"{w}: time axis in [{unit_str(xunits)}], expected s")
    t0_obj = dp.get("t0")
    if not (_mat.opaque(t0_obj) and _mat.classname(t0_obj) == "time"):
        got = "nothing" if _mat.is_empty(t0_obj) else (_mat.classname(t0_obj) or type(t0_obj).__name__)
        raise FileFormatError(f"{w} t0: expected an LTPDA time object (the epoch), got {got}")
    t0_ms = _scalar(_mat.props(t0_obj).get("utc_epoch_milli"), f"{w} t0.utc_epoch_milli")
    epoch = utc_iso(t0_ms, f"{w} t0")
    toffset_ms = _scalar(dp.get("toffset"), f"{w} toffset", 0.0)
    if not np.isfinite(toffset_ms):
        raise FileFormatError(f"{w} toffset: expected a finite offset in ms, got {toffset_ms!r}")
    fs = _nan_none(dp.get("fs"), f"{w} fs")
    nsecs = _nan_none(dp.get("nsecs"), f"{w} nsecs")
    info["raw"] = {"t0_utc_epoch_milli": t0_ms, "t0_utc": epoch, "toffset_ms": toffset_ms, "fs": fs,
                   "nsecs": nsecs, "x_stored": not _mat.is_empty(x_raw)}
    n = y.size
    start = toffset_ms / 1000.0
    if not _mat.is_empty(x_raw):
        x = _vector(x_raw, f"{w} x")
        if x.size != n:
            raise ShapeError(f"{w}: {x.size} times but {n} values")
        if not np.all(np.isfinite(x)) or (n > 1 and not np.all(x[1:] > x[:-1])):
            raise ShapeError(f"{w}: the stored time axis is not finite and strictly increasing")
        if n > 1:
            step = 1.0 / fs if fs else (x[-1] - x[0]) / (n - 1)
            grid = x[0] + np.arange(n) * step
            tol = max(1e-9 * step, 16 * np.finfo(float).eps * float(np.max(np.abs(x))))
            dev = float(np.max(np.abs(x - grid)))
            if not dev <= tol:
                raise ShapeError(f"{w}: the stored time axis is not evenly sampled (deviation {dev:.3g} s from a "
                                 f"grid of step {step:.6g} s); TimeSeries needs even sampling")
            fs = fs or 1.0 / step
        start = start + float(x[0])
    if fs is None or not (fs > 0 and np.isfinite(fs)):
        raise FileFormatError(f"{w}: no valid sampling frequency (fs = {dp.get('fs')!r})")
    if nsecs is not None and abs(nsecs * fs - n) > 1.0:
        raise FileFormatError(f"{w}: nsecs {nsecs} s at fs {fs} Hz does not match the {n} samples stored")
    if not np.isfinite(start):
        raise FileFormatError(f"{w}: the start time toffset + x[0] = {start!r} s is not finite")
    return TimeSeries._make(y=y, dy=dy, fs=float(fs), t0=start, units=units, epoch=epoch, name=name,
                            description=desc), info


def pest_object(obj: Any, where: str) -> tuple[Any, dict[str, Any]]:
    """Convert an LTPDA ``pest`` (LTPDA's ``chi2`` is reduced: ours is ``chi2 * dof``)."""
    p = _mat.props(obj)
    info = common_info(obj, where)
    name = info["name"]
    w = f"{where}: pest {name!r}"
    vals = _real(p.get("y"), f"{w} y").reshape(-1)
    k = vals.size
    names = _mat.texts(p.get("names")) or [f"p{i + 1}" for i in range(k)]
    if len(names) != k:
        raise ShapeError(f"{w}: {len(names)} names for {k} values")
    uobjs = _mat.objects(p.get("yunits"))
    if len(uobjs) not in (0, 1, k):
        raise ShapeError(f"{w}: {len(uobjs)} units for {k} parameters")
    units = [ltpda_unit(_mat.props(uo), f"{w} yunits[{i}]") for i, uo in enumerate(uobjs)]
    if len(units) == 1 and k != 1:
        units = units * k
    units = units or [DIMENSIONLESS] * k
    dy = _real(p.get("dy"), f"{w} dy").reshape(-1) if not _mat.is_empty(p.get("dy")) else None
    if not _mat.is_empty(p.get("cov")):
        cov = _real(p.get("cov"), f"{w} cov")
        if cov.shape != (k, k):
            raise ShapeError(f"{w} cov: shape {cov.shape} for {k} parameters, expected {(k, k)}")
        if dy is not None and dy.size == k and not np.allclose(np.sqrt(np.diag(cov)), dy, rtol=1e-9, atol=0):
            raise ShapeError(f"{w}: dy disagrees with sqrt(diag(cov))")
    elif dy is not None:
        if dy.size != k:
            raise ShapeError(f"{w}: {dy.size} uncertainties for {k} values")
        cov = np.diag(dy**2)
    else:
        cov = np.full((k, k), np.nan)  # unknown, not zero
    chi2_red = _nan_none(p.get("chi2"), f"{w} chi2")
    dof = _nan_none(p.get("dof"), f"{w} dof")
    if dof is not None and not (dof >= 0 and dof == int(dof)):
        raise ShapeError(f"{w} dof: expected a whole number >= 0 of degrees of freedom, got {dof!r}")
    chi2 = chi2_red * dof if (chi2_red is not None and dof is not None) else None
    info["raw"] = {"chi2_reduced": chi2_red, "dof": dof}
    for extra in ("pdf", "chain", "corr", "models"):
        if not _mat.is_empty(p.get(extra)):
            info.setdefault("not_imported", {})[extra] = value_json(p.get(extra))
    est = make_estimate(vals, cov, names, units, chi2=chi2, dof=None if dof is None else int(dof),
                        model={"kind": "ltpda_pest"}, name=name, description=info["description"])
    return est, info


def collection_object(obj: Any, where: str, convert: Any) -> tuple[Any, dict[str, Any]]:
    """Convert an LTPDA ``collection``; ``convert(obj, where)`` maps each member."""
    p = _mat.props(obj)
    info = common_info(obj, where)
    members = _mat.objects(p.get("objs"))
    names = _mat.texts(p.get("names")) if not _mat.is_empty(p.get("names")) else []
    out: dict[str, Any] = {}
    minfo = []
    for i, member in enumerate(members):
        conv, mi = convert(member, f"{where}.objs{{{i + 1}}}")
        key = names[i] if i < len(names) and names[i] else conv.name
        if not key or key in out:
            key = f"{key or 'obj'}[{i + 1}]"
        while key in out:  # a member may be named like another's disambiguated key
            key = f"{key}[{i + 1}]"
        out[key] = conv
        minfo.append({"key": key, **mi})
    info["members"] = minfo
    return make_collection(out, name=info["name"], description=info["description"]), info
