"""The :class:`ParameterEstimate` analysis object: fitted values with covariance and χ²."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import astropy.units as u
import numpy as np

from .ao import AnalysisObject
from .errors import ShapeError
from .normalize import name_arg
from .registry import operation
from .units import parse_unit, unit_str

__all__ = ["ParameterEstimate", "make_estimate"]


class ParameterEstimate(AnalysisObject):
    """Estimated parameters: values, covariance, names, units, χ² and degrees of freedom.

    ``model`` describes how the parameters map to a curve (JSON-safe dict, e.g.
    ``{"kind": "poly", "order": 2}``); fitting operations use it to rebuild the model curve.
    """

    __slots__ = ("_chi2", "_cov", "_dof", "_model", "_names", "_units", "_values")
    _fields = ("values", "cov", "names", "units", "chi2", "dof", "model")

    values = property(lambda self: self._values, doc="Parameter values (1-D).")
    cov = property(lambda self: self._cov, doc="Covariance matrix (units: product of parameter units).")
    names = property(lambda self: self._names, doc="Parameter names.")
    units = property(lambda self: self._units, doc="Units of each parameter.")
    chi2 = property(lambda self: self._chi2, doc="χ² of the fit (None if not computed).")
    dof = property(lambda self: self._dof, doc="Degrees of freedom of the fit.")
    model = property(lambda self: dict(self._model), doc="Model description.")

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
        return ", ".join(f"{n}={v:.4g}±{e:.2g}" for n, v, e in zip(self._names, self._values, self.errors))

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
    vals = np.array(values, dtype=np.float64).reshape(-1)
    c = np.array(cov, dtype=np.float64)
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
    return ParameterEstimate._make(values=vals, cov=c, names=names, units=us,
                                   chi2=None if chi2 is None else float(chi2), dof=None if dof is None else int(dof),
                                   model=dict(model or {}), name=name, description=description)


@operation("ParameterEstimate", 1, public_path="lp.ParameterEstimate", normalize={"name": name_arg})
def _estimate(values: Any, cov: Any, names: Any, units: Any = None, chi2: float | None = None,
              dof: int | None = None, model: Any = None, name: str = "", description: str = "") -> ParameterEstimate:
    return make_estimate(values, cov, names, units, chi2, dof, model, name, description)


ParameterEstimate._constructor = _estimate
