"""Method attachment: how layers above ``core`` give analysis objects their methods.

``core`` is the ground floor and imports nothing from ``dsp``, ``ssm``, ``io`` or above. An
operation that lives higher up (``psd``, ``filter``, ``to_script``...) is exposed as a method by
the layer that owns it, at that layer's import time, with :func:`attach` (the accessor /
registration pattern of xarray and GWpy). The method is a thin forwarder: ``ts.psd(...)`` is
exactly ``ltpda_py.dsp.spectral.psd(ts, ...)``, so it records the same history node.

>>> from ltpda_py.core.methods import attach, attached
>>> "psd" in attached()["TimeSeries"]          # dsp attached it when ltpda_py was imported
True

The same holds for numpy's functions (NEP 18, ``__array_function__``): ``np.mean(ts)`` is
looked up in a table that ``core`` owns and the higher layers fill with :func:`implements`
(``dsp`` maps ``np.mean`` to its recorded mean, for instance). A numpy function that is not
in the table raises one clear :class:`~ltpda_py.core.errors.UnsupportedError` that says to use
``.y`` for raw numbers or which recorded operation to call. ``np.asarray(ts)`` is refused the
same way (:func:`refuse_array`): it would drop the units, the axis and the history.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any

__all__ = ["attach", "attached", "implements", "numpy_functions", "array_function", "refuse_array"]

_ATTACHED: dict[str, dict[str, str]] = {}
#: class -> numpy function -> (operation, numpy-semantics defaults, keywords passed on)
_NUMPY: dict[type, dict[Any, tuple[Callable[..., Any], dict[str, Any], tuple[str, ...]]]] = {}


def attach(cls: type, name: str, func: Callable[..., Any], *, owner: str | None = None) -> None:
    """Attach ``func`` to ``cls`` as method ``name``: ``obj.name(*a, **k) == func(obj, *a, **k)``.

    Parameters
    ----------
    cls : type
        The analysis-object (or History) class that receives the method.
    name : str
        Method name; must not shadow an attribute that ``cls`` defines itself.
    func : callable
        The operation; its first parameter receives the object.
    owner : str, optional
        Dotted path of the function, for the method's docstring (default: ``func``'s module).

    Raises
    ------
    TypeError
        If ``cls`` already has a different attribute called ``name`` of its own.
    """
    existing = cls.__dict__.get(name)
    if existing is not None and getattr(existing, "__wrapped__", None) is not func:
        raise TypeError(f"{cls.__name__}.{name} already exists; refusing to overwrite it")

    @functools.wraps(func)
    def method(self: Any, *args: Any, **kwargs: Any) -> Any:
        return func(self, *args, **kwargs)

    path = owner or f"{func.__module__}.{func.__name__}"
    method.__doc__ = (f"Method form of :func:`{path}`: ``obj.{name}(...)`` is ``{path}(obj, ...)``.\n\n"
                      + inspect.cleandoc(func.__doc__ or ""))
    method.__qualname__ = f"{cls.__name__}.{name}"
    setattr(cls, name, method)
    _ATTACHED.setdefault(cls.__name__, {})[name] = path


def attached() -> dict[str, dict[str, str]]:
    """Which methods were attached to which class, and from where (class → method → path)."""
    return {k: dict(v) for k, v in _ATTACHED.items()}


def implements(np_func: Any, op: Callable[..., Any], *, cls: type, defaults: dict[str, Any] | None = None,
               keywords: tuple[str, ...] = ()) -> None:
    """Make ``np_func(obj)`` call the recorded operation ``op(obj, ...)`` for objects of ``cls``.

    Parameters
    ----------
    np_func : callable
        The numpy function (``np.mean``).
    op : callable
        The registered operation; it receives the object and the keywords.
    cls : type
        Analysis-object class (subclasses included).
    defaults : dict, optional
        Keyword values that give ``op`` numpy's meaning (``np.std`` has ``ddof=0`` where the
        recorded ``std`` defaults to 1); recorded like any parameter.
    keywords : tuple of str
        numpy keywords the user may pass on (``("ddof",)``); any other argument is refused.
    """
    _NUMPY.setdefault(cls, {})[np_func] = (op, dict(defaults or {}), tuple(keywords))


def numpy_functions(cls: type) -> dict[str, str]:
    """numpy functions that ``cls`` implements, by name, with the operation each calls."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        for func, (op, _, _) in _NUMPY.get(klass, {}).items():
            out[_np_name(func)] = f"{op.__module__}.{op.__name__}"
    return out


def _np_name(func: Any) -> str:
    module = getattr(func, "__module__", "numpy") or "numpy"
    module = "np" + module[len("numpy"):] if module.startswith("numpy") else module
    module = module.replace("._core.fromnumeric", "").replace("._core", "").replace("._pocketfft", "")
    return f"{module}.{getattr(func, '__name__', func)}"


def _unsupported(obj: Any, what: str) -> Exception:
    from .errors import UnsupportedError

    cls = type(obj)
    table = numpy_functions(cls)
    units = getattr(obj, "units", None)
    ustr = f" (in [{units.to_string() or 1}], without history)" if units is not None else ""
    hint = f"; numpy functions that work and are recorded: {', '.join(sorted(table))}" if table else ""
    methods = sorted(attached().get(cls.__name__, {}))
    mhint = f"; recorded methods: {', '.join(methods)}" if methods else ""
    return UnsupportedError(f"{what} is not supported on a {cls.__name__}: use .y for the raw numpy values{ustr}, "
                            f"or a recorded operation{hint}{mhint}")


def array_function(obj: Any, func: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    """Implementation of ``__array_function__``: the table entry for ``func``, or a clear refusal."""
    entry = None
    for klass in type(obj).__mro__:
        entry = _NUMPY.get(klass, {}).get(func)
        if entry is not None:
            break
    name = _np_name(func)
    if entry is None:
        raise _unsupported(obj, name)
    op, defaults, keywords = entry
    if len(args) != 1 or args[0] is not obj:
        raise _unsupported(obj, f"{name} with more than the object as positional arguments")
    bad = sorted(set(kwargs) - set(keywords))
    if bad:
        from .errors import UnsupportedError

        allowed = f" (accepted: {', '.join(keywords)})" if keywords else ""
        raise UnsupportedError(f"{name}(obj, {', '.join(bad)}=...): numpy arguments {bad} are not supported"
                               f"{allowed}; call {op.__module__}.{op.__name__} for the recorded operation")
    return op(obj, **{**defaults, **kwargs})


def refuse_array(obj: Any) -> Exception:
    """The error for ``np.asarray(obj)``: an object is not silently turned into bare numbers."""
    return _unsupported(obj, "np.asarray / np.array (it would drop the units, the axis and the history)")
