"""The operation registry.

Every public operation is registered with :func:`operation` under a stable dotted name and
a version. The wrapper it returns

1. binds the call to the operation's signature (unknown keywords are an error) and fills in
   the defaults, so later changes of a default cannot change a replay;
2. normalises declared arguments (units to canonical strings, seeds drawn and recorded...);
3. encodes the parameters canonically (arrays become frozen, content-addressed blobs; analysis
   objects become node inputs);
4. runs the implementation with recording switched off, so nested calls record nothing
   (one user-level call = one node, as in LTPDA);
5. attaches the new node to the result(s).

Replay (:mod:`ltpda_py.core.replay`) looks operations up here by name and version.
"""

from __future__ import annotations

import functools
import inspect
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

from .canonical import ArgumentLayout, Encoder
from .errors import UnknownOperationError
from .history import History, Node

__all__ = ["operation", "lookup", "registered", "OpSpec", "recording"]

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class OpSpec:
    """A registered operation."""

    name: str
    version: int
    impl: Callable[..., Any]
    wrapper: Callable[..., Any]
    signature: inspect.Signature
    public_path: str
    multi_output: bool = False
    normalize: Mapping[str, Callable[[Any], Any]] = field(default_factory=dict)
    #: Optional estimate of the number of output elements from the call arguments (a dict);
    #: replay refuses a node whose estimate exceeds its limit (:mod:`ltpda_py.core.replay`).
    size: Callable[[Mapping[str, Any]], float] | None = None


_REGISTRY: dict[str, dict[int, OpSpec]] = {}
_local = threading.local()


def recording() -> bool:
    """True when a call made now would be recorded (i.e. not nested in another operation)."""
    return not getattr(_local, "depth", 0)


def _is_ao(value: Any) -> bool:
    return getattr(type(value), "_ltpda_ao", False)


def operation(
    name: str,
    version: int = 1,
    *,
    multi_output: bool = False,
    normalize: Mapping[str, Callable[[Any], Any]] | None = None,
    public_path: str | None = None,
    size: Callable[[Mapping[str, Any]], float] | None = None,
    direct: Callable[[tuple[Any, ...]], tuple[str, tuple[tuple[Node, Any], ...], Any] | None] | None = None,
) -> Callable[[F], F]:
    """Register a function as a history-recording operation.

    Parameters
    ----------
    name
        Stable dotted name, e.g. ``"dsp.psd"``. Never reuse a name for different behaviour.
    version
        Bump when the numerical behaviour changes.
    multi_output
        The operation returns a :class:`~ltpda_py.Collection` (or tuple) whose members are
        its outputs; each member's history is the one node plus a selector (member name or
        index).
    normalize
        Argument name -> function applied to the bound value before it is recorded and
        passed on (e.g. unit strings to canonical form, ``seed=None`` to a drawn seed).
    public_path
        How exported scripts call the operation (default: ``lp.<module path>.<name>``).
    size
        Optional function of the bound arguments (a dict) estimating the number of output
        elements; replay checks it against its limit before running a node. Without it replay
        uses a generic rule (``fs * nsecs``, ``fs * total``...).
    direct
        Optional shortcut for the commonest calls (all arguments positional, not nested, no
        result store): ``direct(args)`` returns ``(params_json, inputs, result)`` exactly as the
        general path would record and compute them (``result`` new, without history), or None
        to take the general path. It must not call other operations. Tests check it against
        the general path (tests/core/test_fastpath.py).
    """

    def decorate(func: F) -> F:
        sig = inspect.signature(func)
        for p in sig.parameters.values():
            if p.kind is inspect.Parameter.VAR_KEYWORD:
                raise TypeError(f"operation {name}: **kwargs are not allowed (they hide typos)")
        norm = dict(normalize or {})
        norm_items = tuple(norm.items())
        label = name
        simple = all(p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) for p in sig.parameters.values())
        wheres = {p: f"{name}({p}=...)" for p in sig.parameters}
        binder = _fast_binder(sig) if simple else None
        layout = ArgumentLayout(tuple(sig.parameters), wheres)

        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if direct is not None and not kwargs and _STORE is None and not getattr(_local, "depth", 0):
                made = direct(args)
                if made is not None:
                    params_json, inputs, result = made
                    object.__setattr__(result, "_history", History(Node(label, version, params_json, inputs)))
                    return result
            if getattr(_local, "depth", 0):
                if not norm_items:
                    return func(*args, **kwargs)
                nested = sig.bind(*args, **kwargs)  # nested calls are validated too
                nested.apply_defaults()
                for key, fn in norm_items:
                    nested.arguments[key] = fn(nested.arguments[key])
                return func(*nested.args, **nested.kwargs)
            arguments = binder(args, kwargs) if binder is not None else None
            if arguments is None:
                try:
                    bound = sig.bind(*args, **kwargs)
                except TypeError as exc:
                    raise TypeError(f"{label}(): {exc}") from None
                bound.apply_defaults()
                arguments = bound.arguments
            for key, fn in norm_items:
                arguments[key] = fn(arguments[key])
            enc = Encoder(_is_ao)
            params_json = enc.encode_arguments(arguments, layout)
            store = _STORE
            if store is not None:  # a result store (the cache of ltpda_py.exec): known results are read
                node = Node(label, version, params_json, tuple(enc._keys), enc.blobs)
                hit = store.lookup(node.id)
                if hit is not None:
                    return hit
                start = time.perf_counter()
            _local.depth = 1
            try:
                result = func(**arguments) if simple else func(*bound.args, **bound.kwargs)
            finally:
                _local.depth = 0
            if store is not None:
                out = _attach(result, node, multi_output, label)
                store.offer(out, time.perf_counter() - start)
                return out
            node = Node(label, version, params_json, tuple(enc._keys), enc.blobs)
            if not multi_output and getattr(result, "_history", True) is None and _is_ao(result):
                object.__setattr__(result, "_history", History(node))  # made in this call: nobody holds it
                return result
            return _attach(result, node, multi_output, label)

        path = public_path or _default_path(func)
        spec = OpSpec(name, version, func, wrapper, sig, path, multi_output, norm, size)
        versions = _REGISTRY.setdefault(name, {})
        if version in versions and (versions[version].impl.__qualname__, versions[version].impl.__module__) != (
                func.__qualname__, func.__module__):
            raise RuntimeError(f"operation {name} v{version} registered twice")
        versions[version] = spec
        wrapper.__ltpda_op__ = spec  # type: ignore[attr-defined]
        return wrapper  # type: ignore[return-value]

    return decorate


_MISSING = object()

#: The result store consulted by every recorded call (None: none). See :func:`set_result_store`.
_STORE: Any = None


def set_result_store(store: Any) -> Any:
    """Use ``store`` for every recorded call from now on (None: stop); returns the previous one.

    A store has ``lookup(node_id) -> object | None`` (a verified earlier result of exactly
    that computation) and ``offer(result, seconds)`` (may keep a result that took ``seconds``
    to compute). Node ids are content hashes of the whole computation, so a hit is the same
    result the call would make; :class:`ltpda_py.exec.ResultCache` is the implementation.
    """
    global _STORE
    previous, _STORE = _STORE, store
    return previous



def _fast_binder(sig: inspect.Signature) -> Callable[[tuple, dict], dict | None]:
    """A binder for signatures without ``*args``/``**kwargs``: returns the full argument dict
    in signature order, or None when the call is irregular (then ``Signature.bind`` runs and
    raises its usual, precise error)."""
    params = list(sig.parameters.values())
    names = [p.name for p in params]
    n_pos = sum(p.kind is p.POSITIONAL_OR_KEYWORD for p in params)
    defaults = [p.default if p.default is not p.empty else _MISSING for p in params]
    nameset = frozenset(names)
    n_all = len(names) if n_pos == len(names) else -1  # -1: keyword-only parameters exist

    def bind(args: tuple, kwargs: dict) -> dict | None:
        if not kwargs and len(args) == n_all:  # every parameter given by position
            return dict(zip(names, args))
        if len(args) > n_pos:
            return None
        out = {}
        used = 0
        for i, name in enumerate(names):
            if i < len(args):
                if name in kwargs:
                    return None
                out[name] = args[i]
            elif name in kwargs:
                out[name] = kwargs[name]
                used += 1
            else:
                value = defaults[i]
                if value is _MISSING:
                    return None
                out[name] = value
        if used != len(kwargs) or not nameset.issuperset(kwargs):
            return None
        return out

    return bind


def _default_path(func: Callable[..., Any]) -> str:
    module = func.__module__
    if module.startswith("ltpda_py"):
        module = "lp" + module[len("ltpda_py") :]
    return f"{module}.{func.__name__}"


def _attach(result: Any, node: Node, multi_output: bool, label: str) -> Any:
    if multi_output:
        if isinstance(result, tuple):
            return tuple(_with(r, History(node, i), label) for i, r in enumerate(result))
        if not hasattr(result, "_with_members"):
            return _with(result, History(node, None), label)
        members = {key: _with(obj, History(node, key), label) for key, obj in result.items()}
        return result._with_members(members)._with_history(History(node, None))
    return _with(result, History(node, None), label)


def _with(obj: Any, hist: History, label: str) -> Any:
    if not _is_ao(obj):
        raise TypeError(f"operation {label} returned {type(obj).__name__}, not an analysis object")
    if obj._history is None:  # made inside this call: nobody else holds it yet
        object.__setattr__(obj, "_history", hist)
        return obj
    return obj._with_history(hist)


def run_unrecorded(spec: OpSpec, node: Node, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    """Run an operation's implementation without recording and attach the given ``node``.

    Used by replay: the parameters come from ``node`` and are already canonical.
    """
    _local.depth = getattr(_local, "depth", 0) + 1
    try:
        result = spec.impl(*args, **kwargs)
    finally:
        _local.depth -= 1
    return _attach(result, node, spec.multi_output, spec.name)


def lookup(name: str, version: int) -> OpSpec:
    """The registered operation ``name`` at ``version``.

    Raises
    ------
    UnknownOperationError
        If this installation lacks the operation or that version of it.
    """
    versions = _REGISTRY.get(name)
    if not versions:
        raise UnknownOperationError(
            f"operation {name!r} is not known to this installation of ltpda_py "
            "(was it made by a newer version or a plug-in that is not installed?)"
        )
    spec = versions.get(version)
    if spec is None:
        raise UnknownOperationError(
            f"operation {name!r} version {version} is not known to this installation "
            f"(available: {sorted(versions)})"
        )
    return spec


def registered() -> dict[str, list[int]]:
    """Names and versions of every registered operation."""
    return {name: sorted(v) for name, v in sorted(_REGISTRY.items())}
