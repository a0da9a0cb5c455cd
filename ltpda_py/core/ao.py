"""The analysis-object base class.

Analysis objects (AOs) are frozen: their arrays are read-only, attribute assignment raises,
and every change returns a new object made through one path, :meth:`AnalysisObject._replace`,
to which the operation registry attaches the new history node.

Calling an AO class (``lp.TimeSeries(y, fs=1.0)``) goes through the class's registered
literal-data constructor, so user-made objects are history leaves like any other. Foreign
inputs (astropy Quantities, GWpy series) are first made canonical by
:func:`ltpda_py.core.interop.prepare`. Arrays are owned: see :mod:`ltpda_py.core.buffers`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import astropy.units as u
import numpy as np

from .buffers import own
from .errors import NotAnArrayError, ShapeError, UnitError
from .exact import check_listed_integers, to_float64
from .history import History
from .interop import PLAIN_TYPES, prepare
from .units import unit_str

__all__ = ["AO_TYPES", "AnalysisObject", "as_data", "as_uncertainty", "frozen"]

#: Every analysis-object class by name (filled as classes are defined; used by storage).
AO_TYPES: dict[str, type] = {}


class _AOMeta(type):
    """Route ``Class(...)`` through the class's registered constructor operation."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        ctor = cls.__dict__.get("_constructor")
        if ctor is None:
            raise TypeError(f"{cls.__name__} cannot be constructed directly")
        args, kwargs = prepare(cls, args, kwargs)  # Quantities, GWpy series -> canonical values
        return ctor(*args, **kwargs)


#: Attributes of an array that an analysis object does not have (see ``__getattr__``).
_ARRAY_ATTRIBUTES = frozenset({"shape", "ndim", "dtype", "size"})


class AnalysisObject(metaclass=_AOMeta):
    """Base of every analysis object: ``name``, ``description``, ``history``.

    Subclasses list their data slots in ``_fields``.
    """

    __slots__ = ("__weakref__", "_description", "_history", "_name")  # weak refs: core/elision.py
    _ltpda_ao: ClassVar[bool] = True
    _fields: ClassVar[tuple[str, ...]] = ()

    def __getattr__(self, name: str) -> Any:
        """Called only for attributes an object does not have: the array attributes get an
        error that says what to do (xarray asks a TimeSeries for ``.shape`` when ``da + ts``
        hands it the result of ``ndarray + ts``)."""
        if name in _ARRAY_ATTRIBUTES:
            label = getattr(self, "_name", "")
            raise NotAnArrayError(
                f"{type(self).__name__} {label!r} has no .{name}: an analysis object is not an array "
                "(its data are .y, or .value for a Constant); to combine it with an xarray DataArray, "
                "convert that with lp.TimeSeries.from_xarray(da) (or FrequencySeries.from_xarray) first",
                name=name, obj=self)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}", name=name, obj=self)

    # --- construction -------------------------------------------------------------------
    @classmethod
    def _make(cls, **fields: Any) -> Any:
        """Build an instance from validated fields (no history; internal)."""
        obj = object.__new__(cls)
        sset = object.__setattr__
        sset(obj, "_name", fields.pop("name", "") or "")
        sset(obj, "_description", fields.pop("description", "") or "")
        sset(obj, "_history", None)
        for key in cls._fields:
            value = fields.pop(key, None)
            if isinstance(value, np.ndarray):
                value = own(value, exclusive=True)
            sset(obj, "_" + key, value)
        if fields:
            raise TypeError(f"{cls.__name__}: unknown fields {sorted(fields)}")
        return obj

    _slot_names: ClassVar[tuple[str, ...]] = ("_name", "_description")
    _slot_set: ClassVar[frozenset[str]] = frozenset(_slot_names)

    def _replace(self, **changes: Any) -> Any:
        """A new object equal to this one except for ``changes`` (no history yet)."""
        cls = type(self)
        obj = object.__new__(cls)
        sset = object.__setattr__
        for key in cls._slot_names:
            sset(obj, key, getattr(self, key))
        sset(obj, "_history", None)
        for key, value in changes.items():
            slot = "_" + key
            if slot not in cls._slot_set:
                raise TypeError(f"{cls.__name__}: unknown field {key!r}")
            if key in ("name", "description"):
                value = value or ""
            elif isinstance(value, np.ndarray):
                value = own(value, exclusive=True)
            sset(obj, slot, value)
        return obj

    def _with_history(self, history: History) -> Any:
        """Shallow copy carrying ``history`` (arrays are shared; they are read-only)."""
        cls = type(self)
        obj = object.__new__(cls)
        sset = object.__setattr__
        for key in cls._slot_names:
            sset(obj, key, getattr(self, key))
        sset(obj, "_history", history)
        return obj

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._slot_names = ("_name", "_description") + tuple("_" + f for f in cls._fields)
        cls._slot_set = frozenset(cls._slot_names)
        AO_TYPES[cls.__name__] = cls

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> Any:
        """Rebuild an instance from what :meth:`_data_arrays` and :meth:`_meta` gave (storage)."""
        raise NotImplementedError(f"{cls.__name__} cannot be loaded from a file")

    # --- immutability -------------------------------------------------------------------
    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(
            f"{type(self).__name__} is immutable: use with_name(), with_description(), to(), "
            "or an operation, each of which returns a new object"
        )

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __copy__(self) -> Any:
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> Any:
        return self

    def __reduce__(self) -> Any:
        raise TypeError("analysis objects are not pickled; save them with lp.save() to keep their history")

    # --- common attributes --------------------------------------------------------------
    @property
    def name(self) -> str:
        """Object name (used as the key in collections and files)."""
        return self._name

    @property
    def description(self) -> str:
        """Free-text description."""
        return self._description

    @property
    def history(self) -> History:
        """The processing history (node and output selector)."""
        return self._history

    def _data_arrays(self) -> dict[str, np.ndarray]:
        """Arrays that make up the object's data (for storage and comparison)."""
        return {}

    def _meta(self) -> dict[str, Any]:
        """Scalar metadata stored beside the data (JSON-safe values only)."""
        return {}

    # --- operations shared by all AOs (thin; implementations in ops.py) -----------------
    def with_name(self, name: str) -> Any:
        """Return a copy named ``name`` (recorded)."""
        from .ops import with_name

        return with_name(self, name)

    def with_description(self, description: str) -> Any:
        """Return a copy with a new description (recorded)."""
        from .ops import with_description

        return with_description(self, description)

    def __repr__(self) -> str:
        units = getattr(self, "_units", None)
        ustr = f" [{unit_str(units) or '1'}]" if isinstance(units, u.UnitBase) else ""
        hist = self._history
        htxt = f" | {hist.node.op} {hist.node.id[:12]}, {len(hist)} node(s)" if hist is not None else ""
        return f"<{type(self).__name__} {self._name!r}{ustr} {self._summary()}{htxt}>"

    def _summary(self) -> str:
        return ""

    __hash__ = object.__hash__


def frozen(arr: np.ndarray) -> np.ndarray:
    """``arr``, which the caller has just made, made unwritable for good (no copy).

    An array that owns its memory is locked in place (:func:`~ltpda_py.core.buffers.own` with
    ``exclusive=True``); a view of memory that is not locked is copied once.
    """
    return own(arr, exclusive=True)


def _refuse_foreign(value: Any, argument: str) -> None:
    """Refuse array-likes whose conversion by ``np.asarray`` would silently lose information."""
    if type(value) in PLAIN_TYPES:
        return
    if isinstance(value, u.Quantity):
        raise UnitError(f"{argument}: got an astropy Quantity in [{value.unit}] where plain numbers are expected; "
                        "pass it to a constructor argument that takes units, or convert it with .to_value(unit)")
    if isinstance(value, np.ma.MaskedArray):
        raise ShapeError(f"{argument}: masked arrays are not accepted (np.asarray would drop the mask); "
                         "use .filled(value) or .compressed() first")


def as_data(value: Any, argument: str, *, ndim: int | None = 1, finite: bool = False) -> np.ndarray:
    """Validate numeric data: returns a float64 or complex128 array nobody can write.

    The array is copied at most once: a caller's array is copied into an immutable buffer
    (arrays the registry already froze are kept), a fresh one is locked in place.

    Raises
    ------
    ShapeError
        If the data are not numeric, not ``ndim``-dimensional or (with ``finite``) not finite.
    UnitError
        If the data are an astropy Quantity (its unit would be lost here).
    """
    _refuse_foreign(value, argument)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{argument}: expected numeric array data ({exc})") from None
    if arr.dtype.kind not in "biufc":
        raise ShapeError(f"{argument}: expected numeric data, got dtype {arr.dtype}")
    if ndim is not None and arr.ndim != ndim:
        raise ShapeError(f"{argument}: expected a {ndim}-D array, got shape {arr.shape}")
    check_listed_integers(value, arr, argument)
    fresh = arr is not value and arr.base is None
    converted = to_float64(arr, argument)  # exactly, or refused (integers beyond 2**53, longdouble)
    if converted is not arr:
        arr, fresh = converted, True
    if finite and not np.all(np.isfinite(arr)):
        raise ShapeError(f"{argument}: data must be finite (found NaN or inf)")
    return own(arr, exclusive=fresh)


def as_uncertainty(dy: Any, y: np.ndarray, argument: str = "dy") -> np.ndarray | None:
    """Validate an optional standard uncertainty: None, a scalar, or an array shaped like y.

    Raises
    ------
    ShapeError
        Naming ``argument``, if ``dy`` is not real numeric data of the right shape, or is
        negative or not finite.
    """
    if dy is None:
        return None
    _refuse_foreign(dy, argument)
    if isinstance(dy, (str, bytes, bool, np.bool_)) or (isinstance(dy, np.ndarray) and dy.dtype.kind not in "iuf"):
        raise ShapeError(f"{argument}: expected None, a real number or a real array shaped like y {y.shape}, "
                         f"got {type(dy).__name__}" + (f" of dtype {dy.dtype}" if isinstance(dy, np.ndarray) else ""))
    try:
        raw = np.asarray(dy)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{argument}: expected a real number or a real array shaped like y ({exc})") from None
    if raw.dtype.kind not in "iuf":
        raise ShapeError(f"{argument}: expected real numbers (standard uncertainties), got dtype {raw.dtype}")
    arr = raw.astype(np.float64, copy=False)
    fresh = (arr is not dy and arr.base is None) or arr is not raw
    if arr.ndim == 0:
        arr = np.full(y.shape, float(arr))
        fresh = True
    if arr.shape != y.shape:
        raise ShapeError(f"{argument}: expected shape {y.shape} like the data, got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ShapeError(f"{argument}: uncertainties must be finite and non-negative")
    return own(arr, exclusive=fresh)
