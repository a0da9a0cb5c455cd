"""The :class:`Collection` analysis object: an ordered, named group of AOs."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from .ao import AnalysisObject
from .errors import ShapeError
from .normalize import name_arg
from .registry import operation

__all__ = ["Collection"]


class Collection(AnalysisObject):
    """An ordered, named group of analysis objects.

    Members are keyed by their names, which must be unique and non-empty. A collection made
    by an operation with several outputs (``simulate``, ``bode``...) holds those outputs, each
    of whose history is that operation's node plus the member name as selector; a collection
    made by a user keeps each member's own history.

    Examples
    --------
    >>> import ltpda_py as lp
    >>> a = lp.Constant(1.0, units="m", name="a"); b = lp.Constant(2.0, units="s", name="b")
    >>> c = lp.Collection([a, b], name="ab")
    >>> c.names
    ('a', 'b')
    """

    __slots__ = ("_members",)
    _fields = ("members",)

    @property
    def names(self) -> tuple[str, ...]:
        """Member names in order."""
        return tuple(self._members)

    def __getitem__(self, key: str | int) -> Any:
        if isinstance(key, int):
            try:
                return list(self._members.values())[key]
            except IndexError:
                raise IndexError(f"collection {self._name!r} has {len(self)} members, no index {key}") from None
        try:
            return self._members[key]
        except KeyError:
            raise KeyError(f"collection {self._name!r} has no member {key!r}; members: {list(self._members)}") from None

    def __contains__(self, key: object) -> bool:
        return key in self._members

    def __iter__(self) -> Iterator[Any]:
        return iter(self._members.values())

    def __len__(self) -> int:
        return len(self._members)

    def items(self) -> Any:
        """``(name, object)`` pairs."""
        return self._members.items()

    def keys(self) -> Any:
        """Member names."""
        return self._members.keys()

    def values(self) -> Any:
        """Member objects."""
        return self._members.values()

    def _with_members(self, members: Mapping[str, Any]) -> Collection:
        return self._replace(members=dict(members))

    def _summary(self) -> str:
        return f"members={list(self._members)}"

    def _ipython_key_completions_(self) -> list[str]:
        return list(self._members)


def make_collection(objects: Mapping[str, Any] | list[Any], name: str = "", description: str = "") -> Collection:
    """Validate members and build a collection (internal; no history)."""
    if isinstance(objects, Mapping):
        pairs = list(objects.items())
    else:
        pairs = []
        for i, obj in enumerate(objects):
            if not getattr(type(obj), "_ltpda_ao", False):
                raise ShapeError(f"objects[{i}]: expected an analysis object, got {type(obj).__name__}")
            pairs.append((obj.name, obj))
    members: dict[str, Any] = {}
    for key, obj in pairs:
        if not getattr(type(obj), "_ltpda_ao", False):
            raise ShapeError(f"objects[{key!r}]: expected an analysis object, got {type(obj).__name__}")
        if not key:
            raise ShapeError("objects: every member needs a non-empty name (use with_name())")
        if key in members:
            raise ShapeError(f"objects: duplicate member name {key!r}")
        if key != obj.name:
            obj = obj._replace(name=key)  # internal use by operations, which attach histories
        members[key] = obj
    return Collection._make(members=members, name=name, description=description)


@operation("Collection", 1, public_path="lp.Collection", normalize={"name": name_arg})
def _collection(objects: Any, name: str = "", description: str = "") -> Collection:
    if isinstance(objects, Mapping):
        for key, obj in objects.items():
            if getattr(obj, "name", key) != key:
                raise ShapeError(f"objects[{key!r}]: key differs from the member's name {obj.name!r}; "
                                 "rename it with with_name() first")
    elif not isinstance(objects, (list, tuple)):
        raise ShapeError(f"objects: expected a list of analysis objects, got {type(objects).__name__}")
    return make_collection(list(objects.values()) if isinstance(objects, Mapping) else list(objects),
                           name, description)


Collection._constructor = _collection
