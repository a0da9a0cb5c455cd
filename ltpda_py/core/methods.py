"""Method attachment: how layers above ``core`` give analysis objects their methods.

``core`` is the ground floor and imports nothing from ``dsp``, ``ssm``, ``io`` or above. An
operation that lives higher up (``psd``, ``filter``, ``to_script``...) is exposed as a method by
the layer that owns it, at that layer's import time, with :func:`attach` (the accessor /
registration pattern of xarray and GWpy). The method is a thin forwarder: ``ts.psd(...)`` is
exactly ``ltpda_py.dsp.spectral.psd(ts, ...)``, so it records the same history node.

>>> from ltpda_py.core.methods import attach, attached
>>> "psd" in attached()["TimeSeries"]          # dsp attached it when ltpda_py was imported
True
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any

__all__ = ["attach", "attached"]

_ATTACHED: dict[str, dict[str, str]] = {}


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
