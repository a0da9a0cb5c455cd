"""Argument checks and helpers shared by the state-space operations (object layer).

The numerical kernels (``_discretize``, ``_simulate``...) raise plain ``ValueError`` about
matrices; the operations raise :class:`~ltpda_py.ShapeError`, :class:`~ltpda_py.UnitError` or
``KeyError`` naming the model, the port and what was expected. Everything here is private.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import astropy.units as u
import numpy as np

from ..core.errors import LtpdaError, ShapeError, UnitError
from ..core.normalize import positive_float
from ..core.units import conversion_factor, parse_unit, unit_str
from .model import StateSpaceModel, str_list

__all__ = [
    "check_model",
    "check_models",
    "common_dt",
    "kernel_errors",
    "label",
    "link_gain",
    "method_arg",
    "pair_keys",
    "port_list",
    "unique_state_names",
    "ustr",
]


def ustr(unit: u.UnitBase) -> str:
    """Unit text for messages (``1`` when dimensionless)."""
    return unit_str(unit) or "1"


def label(model: StateSpaceModel, index: int | str | None = None) -> str:
    """``model 'name' (models[i])`` for messages; ``index`` is a list index or an argument name."""
    where = None if index is None else (f"models[{index}]" if isinstance(index, int) else index)
    if model.name:
        return f"model {model.name!r}" + (f" ({where})" if where else "")
    return where or "the model"


def check_model(model: Any, argument: str = "model") -> StateSpaceModel:
    """``model`` if it is a StateSpaceModel, else a TypeError naming ``argument``."""
    if not isinstance(model, StateSpaceModel):
        raise TypeError(f"{argument}: expected a StateSpaceModel, got {type(model).__name__}")
    return model


def check_models(models: Any, argument: str = "models") -> list[StateSpaceModel]:
    """A non-empty list of StateSpaceModels from a list, tuple or Collection."""
    if getattr(models, "_members", None) is not None:  # a Collection
        models = list(models.values())
    if isinstance(models, StateSpaceModel) or not isinstance(models, (list, tuple)):
        raise TypeError(
            f"{argument}: expected a list of StateSpaceModels, got {type(models).__name__}"
        )
    if not models:
        raise ShapeError(f"{argument}: expected at least one StateSpaceModel, got an empty list")
    for i, m in enumerate(models):
        check_model(m, f"{argument}[{i}]")
    return list(models)


def common_dt(
    models: Sequence[StateSpaceModel], argument: str = "models", names: Sequence[str] | None = None
) -> float | None:
    """The time base shared by ``models``.

    Every block must have the same ``dt`` (all None = continuous), except that a block with
    no states and ``dt=None`` (a static gain, the same in continuous and discrete time) may
    join a discrete interconnection.

    Raises
    ------
    ShapeError
        Naming two blocks whose time bases differ.
    """
    where: Sequence[int | str] = names if names is not None else range(len(models))
    ref: tuple[int, float | None] | None = None
    for i, m in enumerate(models):
        if m.dt is None and m.n_states == 0:
            continue
        if ref is None:
            ref = (i, m.dt)
            continue
        j, dt = ref
        same = (dt is None and m.dt is None) or (
            dt is not None and m.dt is not None and np.isclose(dt, m.dt, rtol=1e-12, atol=0)
        )
        if not same:

            def kind(x: float | None) -> str:
                return "continuous" if x is None else f"discrete with dt = {x!r} s"

            raise ShapeError(
                f"{argument}: {label(models[j], where[j])} is {kind(dt)} but "
                f"{label(m, where[i])} is {kind(m.dt)}; "
                "all blocks must share one time base (discretize() them with the same dt)"
            )
    return None if ref is None else ref[1]


def link_gain(
    src: StateSpaceModel,
    out: int,
    dst: StateSpaceModel,
    inp: int,
    where: str,
    src_index: int | str | None = None,
    dst_index: int | str | None = None,
) -> float:
    """Factor converting output ``out`` of ``src`` to the unit of input ``inp`` of ``dst``.

    Raises
    ------
    UnitError
        Naming both ports and both models when the units are not convertible.
    """
    su, du = src.output_units[out], dst.input_units[inp]
    if su is du or su == du:
        return 1.0
    try:
        return conversion_factor(su, du)
    except UnitError:
        raise UnitError(
            f"{where}: output {src.outputs[out]!r} of {label(src, src_index)} is in "
            f"[{ustr(su)}] but "
            f"input {dst.inputs[inp]!r} of {label(dst, dst_index)} is in [{ustr(du)}]; "
            "these units are not convertible, so the ports cannot be connected"
        ) from None


def port_list(value: Any, argument: str) -> list[str] | None:
    """None, or a list of distinct port names (a single string is one name)."""
    if value is None:
        return None
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise TypeError(f"{argument}: expected a list of port names, got {value!r}")
    dup = sorted({v for v in value if list(value).count(v) > 1})
    if dup:
        raise ShapeError(f"{argument}: port names listed more than once: {dup}")
    return list(value)


def port_indices(model: StateSpaceModel, names: list[str] | None, kind: str) -> list[int]:
    """Indices of the named inputs/outputs (all when None); KeyError lists the model's ports."""
    if names is None:
        return list(range(len(model.inputs if kind == "input" else model.outputs)))
    find = model.input_index if kind == "input" else model.output_index
    return [find(nm) for nm in names]


def method_arg(allowed: tuple[str, ...]):
    """Normaliser: a method name (case-insensitive) from ``allowed``."""

    def check(value: Any) -> str:
        if not isinstance(value, str) or value.lower() not in allowed:
            raise ShapeError(f"method: expected one of {list(allowed)}, got {value!r}")
        return value.lower()

    return check


@contextmanager
def kernel_errors(where: str) -> Iterator[None]:
    """Re-raise a numerical kernel's ``ValueError`` as a ShapeError prefixed by ``where``."""
    try:
        yield
    except LtpdaError:
        raise
    except ValueError as exc:
        raise ShapeError(f"{where}: {exc}") from None


def unique_state_names(models: Sequence[StateSpaceModel]) -> list[str]:
    """Stacked state names of ``models``, made unique deterministically.

    Three rules, each tried only when the one before leaves duplicates:

    1. a name occurring in several blocks becomes ``<block name>.<state>`` (``block<i>``
       for an unnamed block ``i``);
    2. the same with ``block<i>`` for every block (blocks with equal names);
    3. every state of a block involved in a collision becomes ``block<i>.<state>``, and the
       set of such blocks grows until no name collides. A generated name can otherwise
       equal a name that an earlier composition already prefixed (``block1.x1`` of a
       cascade and ``x1`` of block 1); with every block prefixed the names are unique,
       because ``block<i>.`` fixes ``i`` and a block's own names are unique.

    Rules 1 and 2 are the naming of earlier versions, so compositions that were valid then
    keep their state names.
    """
    counts: dict[str, int] = {}
    for m in models:
        for s in m.states:
            counts[s] = counts.get(s, 0) + 1
    for rule in ("name", "index"):
        out: list[str] = []
        for i, m in enumerate(models):
            prefix = (m.name if rule == "name" else "") or f"block{i}"
            out.extend(f"{prefix}.{s}" if counts[s] > 1 else s for s in m.states)
        if len(set(out)) == len(out):
            return out
    prefixed: set[int] = set()
    while True:
        owner: dict[str, int] = {}
        clash: set[int] = set()
        for i, m in enumerate(models):
            for s in m.states:
                nm = f"block{i}.{s}" if (i in prefixed or counts[s] > 1) else s
                if nm in owner:
                    clash.update((owner[nm], i))
                owner[nm] = i
        if not clash:
            return list(owner)
        # a clash among prefixed blocks cannot happen (see above); prefix all if it did
        prefixed = prefixed | clash if not clash <= prefixed else set(range(len(models)))


def merged_params(models: Sequence[StateSpaceModel]) -> dict[str, float]:
    """Union of the blocks' params; a key with different values becomes ``<block>.<key>``."""
    values: dict[str, set[float]] = {}
    for m in models:
        for k, v in m.params.items():
            values.setdefault(k, set()).add(v)
    out: dict[str, float] = {}
    for i, m in enumerate(models):
        for k, v in m.params.items():
            key = k if len(values[k]) == 1 else f"{m.name or f'block{i}'}.{k}"
            out.setdefault(key, v)
    return out


def as_names(value: Any) -> Any:
    """Normaliser: a name, a tuple or a 1-D numpy array of names becomes a list (equivalent
    calls record the same)."""
    value = str_list(value)
    if isinstance(value, str):
        return [value]
    return list(value) if isinstance(value, tuple) else value


def optional_positive(argument: str):
    """Normaliser: None, or a finite float > 0 (ints become floats)."""
    check = positive_float(argument)

    def norm(value: Any) -> float | None:
        return None if value is None else check(value)

    return norm


def float_array(argument: str, ndim: int = 1, unit: str | None = None):
    """Normaliser: array-likes to a finite float64 array (None passes).

    With ``unit``, an astropy Quantity is converted to ``unit`` (``"Hz"``, ``"s"``), and a
    Quantity not convertible to it is a UnitError; without, a Quantity is a UnitError (its
    unit would be lost)."""

    def check(value: Any) -> Any:
        if value is None or isinstance(value, Mapping) or getattr(type(value), "_ltpda_ao", False):
            return value
        if isinstance(value, u.Quantity):
            value = quantity_value(value, argument, unit)
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):
            raise ShapeError(f"{argument}: expected numeric array data") from None
        if arr.dtype.kind not in "biuf":
            raise ShapeError(f"{argument}: expected real numbers, got dtype {arr.dtype}")
        arr = np.asarray(arr, dtype=np.float64)
        if arr.ndim == 0 and ndim == 1:
            arr = arr.reshape(1)
        if arr.ndim != ndim:
            raise ShapeError(f"{argument}: expected a {ndim}-D array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ShapeError(f"{argument}: values must be finite (found NaN or inf)")
        return arr

    return check


def quantity_value(q: u.Quantity, argument: str, unit: Any) -> np.ndarray:
    """Plain values of the Quantity ``q`` in ``unit``; UnitError naming ``argument`` when the
    units do not convert (or when ``unit`` is None: no unit to convert to)."""
    if unit is None:
        raise UnitError(f"{argument}: got an astropy Quantity in [{ustr(q.unit)}] where plain numbers are expected; "
                        "give plain values")
    target = parse_unit(unit, argument)
    try:
        factor = conversion_factor(parse_unit(q.unit, argument), target)
    except UnitError:
        raise UnitError(f"{argument}: a Quantity in [{ustr(q.unit)}] cannot be converted to [{ustr(target)}]") from None
    values = q.value
    return values if factor == 1.0 else values * factor


def pair_keys(model: StateSpaceModel, oi: Sequence[int], ii: Sequence[int]) -> list[str]:
    """Member names ``"<output>/<input>"`` for the (output, input) index pairs, outputs outer.

    Raises
    ------
    ShapeError
        Two pairs give the same name (port names containing ``'/'``), naming both pairs.
    """
    keys: dict[str, tuple[str, str]] = {}
    for i in oi:
        for j in ii:
            pair = (model.outputs[i], model.inputs[j])
            key = f"{pair[0]}/{pair[1]}"
            if key in keys:
                raise ShapeError(
                    f"model: in {label(model)} the pairs (output {keys[key][0]!r}, input {keys[key][1]!r}) and "
                    f"(output {pair[0]!r}, input {pair[1]!r}) both give the member name {key!r} "
                    "(port names containing '/'); rename a port, or select the ports (inputs=, outputs=) "
                    "so the names are distinct"
                )
            keys[key] = pair
    return list(keys)
