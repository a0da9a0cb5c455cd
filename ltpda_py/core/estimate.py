"""The :class:`ParameterEstimate` analysis object: fitted values with covariance and χ²."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

import astropy.units as u
import numpy as np

from .ao import AnalysisObject
from .errors import ShapeError
from .exact import exact_scalar
from .normalize import name_arg
from .registry import operation
from .units import parse_unit, unit_str

__all__ = ["ParameterEstimate", "make_estimate"]


class ParameterEstimate(AnalysisObject):
    """Estimated parameters: values, covariance, names, units, χ² and degrees of freedom.

    ``model`` describes how the parameters map to a curve (JSON-safe dict, e.g.
    ``{"kind": "poly", "order": 2}``); fitting operations use it to rebuild the model curve.
    It holds strings, integers, finite floats, booleans, None, lists and dicts with string
    keys (tuples become lists, as in the file); anything else is refused at construction, and
    :attr:`model` returns a deep copy, so the object cannot be changed through it.
    """

    __slots__ = ("_chi2", "_cov", "_dof", "_model", "_names", "_units", "_values")
    _fields = ("values", "cov", "names", "units", "chi2", "dof", "model")

    values = property(lambda self: self._values, doc="Parameter values (1-D).")
    cov = property(lambda self: self._cov, doc="Covariance matrix (units: product of parameter units).")
    names = property(lambda self: self._names, doc="Parameter names.")
    units = property(lambda self: self._units, doc="Units of each parameter.")
    chi2 = property(lambda self: self._chi2, doc="χ² of the fit (None if not computed).")
    dof = property(lambda self: self._dof, doc="Degrees of freedom of the fit.")
    model = property(lambda self: copy.deepcopy(self._model), doc="Model description (a deep copy).")

    @property
    def errors(self) -> np.ndarray:
        """Standard uncertainties: sqrt of the covariance diagonal."""
        return np.sqrt(np.diag(self._cov))

    @property
    def reduced_chi2(self) -> float | None:
        """χ² / dof."""
        if self._chi2 is None or not self._dof:
            return None
        return self._chi2 / self._dof

    def __getitem__(self, name: str) -> tuple[float, float]:
        try:
            i = self._names.index(name)
        except ValueError:
            raise KeyError(f"no parameter {name!r}; parameters: {list(self._names)}") from None
        return float(self._values[i]), float(np.sqrt(self._cov[i, i]))

    def _summary(self) -> str:
        return ", ".join(f"{n}={v:.4g}±{e:.2g} {unit_str(pu)}".rstrip()
                         for n, v, e, pu in zip(self._names, self._values, self.errors, self._units))

    def _data_arrays(self) -> dict[str, np.ndarray]:
        return {"values": self._values, "cov": self._cov}

    def _meta(self) -> dict[str, Any]:
        return {"names": list(self._names), "param_units": [unit_str(x) for x in self._units],
                "chi2": self._chi2, "dof": self._dof, "model": dict(self._model)}

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> ParameterEstimate:
        return cls._make(values=arrays["values"], cov=arrays["cov"], names=tuple(meta["names"]),
                         units=tuple(parse_unit(x) for x in meta["param_units"]), chi2=meta["chi2"],
                         dof=meta["dof"], model=dict(meta["model"]), name=name, description=description)


def make_estimate(values: Any, cov: Any, names: Sequence[str], units: Sequence[Any] | None = None,
                  chi2: float | None = None, dof: int | None = None, model: dict[str, Any] | None = None,
                  name: str = "", description: str = "") -> ParameterEstimate:
    """Validate and build a ParameterEstimate (internal: no history)."""
    vals = _real_array(values, "values").reshape(-1)
    c = _real_array(cov, "cov")
    k = vals.size
    if c.shape != (k, k):
        raise ShapeError(f"cov: expected shape ({k}, {k}), got {c.shape}")
    names = tuple(names)
    if len(names) != k or len(set(names)) != k:
        raise ShapeError(f"names: expected {k} unique names, got {list(names)}")
    us: tuple[u.UnitBase, ...] = tuple(parse_unit(x) for x in (units or [None] * k))
    if len(us) != k:
        raise ShapeError(f"units: expected {k} units, got {len(us)}")
    vals.setflags(write=False)
    c.setflags(write=False)
    return ParameterEstimate._make(values=vals, cov=c, names=names, units=us, chi2=_chi2_arg(chi2),
                                   dof=_dof_arg(dof), model=_model_arg(model), name=name, description=description)


def _real_array(value: Any, argument: str) -> np.ndarray:
    """A copy of ``value`` as float64; complex input (whose imaginary part would be dropped) is
    refused naming ``argument``."""
    arr = np.asarray(value)
    if arr.dtype.kind == "c" or (arr.dtype == object and any(isinstance(x, complex) for x in arr.ravel())):
        raise ShapeError(f"{argument}: complex values; an estimate holds real numbers")
    try:
        return np.array(arr, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{argument}: expected real numbers ({exc})") from None


def _chi2_arg(chi2: Any) -> float | None:
    if chi2 is None:
        return None
    if isinstance(chi2, (bool, np.bool_)) or not isinstance(chi2, (int, float, np.integer, np.floating)):
        raise ShapeError(f"chi2: expected a finite number >= 0 or None, got {chi2!r}")
    x = float(exact_scalar(chi2, "chi2"))
    if not (math.isfinite(x) and x >= 0):
        raise ShapeError(f"chi2: expected a finite number >= 0 or None, got {chi2!r}")
    return x


def _dof_arg(dof: Any) -> int | None:
    if dof is None:
        return None
    ok = not isinstance(dof, (bool, np.bool_)) and isinstance(dof, (int, float, np.integer, np.floating))
    if ok and isinstance(dof, (float, np.floating)):
        ok = math.isfinite(dof) and float(dof) == math.floor(dof)
    if not ok or dof < 0:
        raise ShapeError(f"dof: expected a whole number >= 0 of degrees of freedom or None, got {dof!r}")
    return int(dof)


def _model_arg(model: Any, where: str = "model") -> Any:
    """A deep, JSON-safe copy of ``model`` (see :class:`ParameterEstimate`), or ShapeError naming
    the first value a file cannot hold exactly (``model['grid'][2]``)."""
    if where == "model":
        if model is None:
            return {}
        if not isinstance(model, Mapping):
            raise ShapeError(f"model: expected a dict, got {type(model).__name__}")
    if isinstance(model, np.generic):
        model = exact_scalar(model, where)
    if model is None or isinstance(model, (str, bool)):
        return model
    if isinstance(model, int):
        return int(model)
    if isinstance(model, float):
        if not math.isfinite(model):
            raise ShapeError(f"{where}: {model!r} is not finite; a model description holds finite numbers "
                             "(use None for 'unknown')")
        return float(model)
    if isinstance(model, Mapping):
        out = {}
        for key, value in model.items():
            if not isinstance(key, str):
                raise ShapeError(f"{where}: key {key!r} is not a string")
            out[key] = _model_arg(value, f"{where}[{key!r}]")
        return out
    if isinstance(model, (list, tuple)):
        return [_model_arg(value, f"{where}[{i}]") for i, value in enumerate(model)]
    raise ShapeError(f"{where}: a {type(model).__name__} cannot be stored in a model description; use "
                     "strings, integers, finite floats, booleans, None, lists and dicts")


@operation("ParameterEstimate", 1, public_path="lp.ParameterEstimate", normalize={"name": name_arg})
def _estimate(values: Any, cov: Any, names: Any, units: Any = None, chi2: float | None = None,
              dof: int | None = None, model: Any = None, name: str = "", description: str = "") -> ParameterEstimate:
    return make_estimate(values, cov, names, units, chi2, dof, model, name, description)


ParameterEstimate._constructor = _estimate
