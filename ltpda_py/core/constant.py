"""The :class:`Constant` analysis object: a value (scalar or array) with units."""

from __future__ import annotations

from typing import Any

import astropy.units as u
import numpy as np

from .ao import AnalysisObject, as_data, as_uncertainty
from .normalize import name_arg, units_arg
from .registry import operation
from .units import parse_unit

__all__ = ["Constant"]


class Constant(AnalysisObject):
    """A constant value with units and optional uncertainty (LTPDA ``cdata``).

    Parameters
    ----------
    value : float, complex or array_like
        The value; arrays of any shape are allowed.
    units : str or astropy unit
        Units of the value.
    dy : float or array_like, optional
        Standard uncertainty.
    """

    __slots__ = ("_dy", "_units", "_value")
    _fields = ("value", "dy", "units")

    @property
    def value(self) -> np.ndarray:
        """The value (read-only array; 0-D for a scalar)."""
        return self._value

    y = value

    @property
    def dy(self) -> np.ndarray | None:
        """Standard uncertainty or None."""
        return self._dy

    @property
    def units(self) -> u.UnitBase:
        """Units of the value."""
        return self._units

    def __float__(self) -> float:
        """The scalar value in the Constant's own units (see :attr:`units`); a complex value
        raises TypeError, as ``float(complex)`` does (its imaginary part would be lost)."""
        if self._value.size != 1:
            raise TypeError(f"Constant {self._name!r} of shape {self._value.shape} is not a scalar")
        if self._value.dtype.kind == "c":
            raise TypeError(f"Constant {self._name!r} is complex ({self._value.reshape(()).item()!r}); float() would "
                            "drop its imaginary part: use complex(c) or c.value")
        return float(self._value.reshape(()))

    def __complex__(self) -> complex:
        """The scalar value (real or complex) in the Constant's own units."""
        if self._value.size != 1:
            raise TypeError(f"Constant {self._name!r} of shape {self._value.shape} is not a scalar")
        return complex(self._value.reshape(()).item())

    def _data_arrays(self) -> dict[str, np.ndarray]:
        out = {"value": self._value}
        if self._dy is not None:
            out["dy"] = self._dy
        return out

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> Constant:
        return cls._make(value=arrays["value"], dy=arrays.get("dy"), units=parse_unit(units), name=name,
                         description=description)

    def _summary(self) -> str:
        if self._value.size != 1:
            return f"shape={self._value.shape}"
        v = self._value.reshape(()).item()
        text = f"{v:.6g}" if not isinstance(v, complex) else f"{v.real:.6g}{v.imag:+.6g}j"
        if self._dy is not None:
            text += f" ± {float(np.asarray(self._dy).reshape(())):.3g}"
        return f"value={text}"

    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Any:
        from .arithmetic import array_ufunc

        return array_ufunc(ufunc, method, inputs, kwargs)

    # numpy functions (NEP 18) and conversion: see core/methods.py -----------------------
    def __array_function__(self, func: Any, types: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
        from .methods import array_function

        return array_function(self, func, args, kwargs)

    def __array__(self, dtype: Any = None, copy: Any = None) -> Any:
        from .methods import refuse_array

        raise refuse_array(self)

    from .operators import ARITHMETIC_DUNDERS as _dunders

    locals().update(_dunders)
    del _dunders

    def to(self, units: str | u.UnitBase) -> Any:
        """Convert to ``units`` (recorded)."""
        from .ops import to

        return to(self, units)

    def to_xarray(self) -> Any:
        """An :class:`xarray.DataArray` of the value, with the CF unit attributes, ``long_name``
        and the description (when set); ``dy`` (when set) is a coordinate of the value's shape
        in the same units."""
        import xarray as xr

        from .cf_units import unit_attrs

        value = np.array(self._value)
        dims = tuple(f"dim_{i}" for i in range(value.ndim))
        units = unit_attrs(self._units)
        attrs: dict[str, Any] = {**units, "long_name": self._description or self._name}
        if self._description:
            attrs["description"] = self._description
        coords: dict[str, Any] = {}
        if self._dy is not None:
            dy = np.array(np.broadcast_to(self._dy, value.shape))
            coords["dy"] = (dims, dy, {**units, "long_name": "standard uncertainty"})
        return xr.DataArray(value, dims=dims, coords=coords, name=self._name or None, attrs=attrs)


@operation("Constant", 1, public_path="lp.Constant", normalize={"units": units_arg, "name": name_arg})
def _constant(value: Any, units: str = "", dy: Any = None, name: str = "", description: str = "") -> Constant:
    data = as_data(value, "value", ndim=None)
    return Constant._make(value=data, dy=as_uncertainty(dy, data), units=parse_unit(units), name=name,
                          description=description)


Constant._constructor = _constant
