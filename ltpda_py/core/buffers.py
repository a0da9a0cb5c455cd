"""Buffer ownership: the arrays of an analysis object can never be written again.

A read-only flag alone is not enough: numpy lets whoever holds an array that owns its memory
switch the flag back on (``np.asarray(ts.y).setflags(write=True)``), a read-only *view* of a
caller's array changes when the caller writes to the array, and a memory-mapped file changes
when the file is rewritten. Each of those would change an object under an unchanged history
id. The rules, applied wherever an array enters an object or a history node:

1. An array that is already *locked* is kept as it is (no copy). Locked means read-only and
   backed by memory that no one can make writable again: an immutable :class:`bytes` object
   (``np.frombuffer``), or an owner array that this module took over (step 2).
2. An array that the library has just made and hands over (``_make``/``_replace`` of an
   operation's fresh result: it owns its memory and nobody else holds it) is locked *in place*:
   its owner is flagged read-only and registered here, and the object keeps a read-only view
   of it. ``setflags(write=True)`` on that view raises, because its base is read-only. This
   costs no copy, so operations on large series pay nothing.
3. Anything else (a caller's array or view, a memory map, an array subclass, a read-only array
   the caller could unlock) is copied once into an immutable :class:`bytes` buffer.

Only deliberate introspection (``arr.base.setflags(write=True)`` on an owner from step 2) could
still unlock memory; nothing a user does by accident can.
"""

from __future__ import annotations

import weakref

import numpy as np

__all__ = ["is_locked", "locked_copy", "own"]

_OWNERS: dict[int, weakref.ref] = {}
_PRUNE_AT = [4096]


def _registered(arr: np.ndarray) -> bool:
    ref = _OWNERS.get(id(arr))
    return ref is not None and ref() is arr


def is_locked(arr: np.ndarray) -> bool:
    """True if no one can make ``arr``'s memory writable again (rules 1 and 2 above)."""
    if arr.flags.writeable:
        return False
    base = arr.base
    while isinstance(base, np.ndarray):
        if _registered(base):
            return True
        if base.flags.writeable:
            return False
        if base.base is None:
            return False  # an owner this module did not take over: its holder can unlock it
        base = base.base
    return isinstance(base, bytes)


def locked_copy(arr: np.ndarray) -> np.ndarray:
    """One copy of ``arr`` (C order, plain ndarray, same dtype) in an immutable bytes buffer."""
    if arr.dtype.hasobject:
        raise TypeError("object arrays cannot be stored in an analysis object")
    out = np.frombuffer(arr.tobytes(), dtype=arr.dtype)
    return out.reshape(arr.shape)


def _lock_in_place(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    key = id(arr)
    ref = _OWNERS.get(key)
    if ref is None or ref() is not arr:
        _OWNERS[key] = weakref.ref(arr)  # dead entries are pruned in bulk (cheaper than callbacks)
        if len(_OWNERS) > _PRUNE_AT[0]:
            for k in [k for k, r in _OWNERS.items() if r() is None]:
                del _OWNERS[k]
            _PRUNE_AT[0] = max(4096, 2 * len(_OWNERS))
    return arr.view()


def own(arr: np.ndarray, *, exclusive: bool = False) -> np.ndarray:
    """An array with ``arr``'s content that nobody can write (see the module docstring).

    Parameters
    ----------
    arr : numpy.ndarray
        The array entering an object or a history node.
    exclusive : bool
        The caller made ``arr`` and hands it over (nobody else holds it): lock it in place
        instead of copying. Ignored unless ``arr`` is a plain ndarray that owns its memory.
    """
    if arr.base is None and type(arr) is np.ndarray:
        if exclusive and not arr.dtype.hasobject:
            return _lock_in_place(arr)
        if _registered(arr):
            return arr.view()  # an owner taken over earlier, reached through .base
        return locked_copy(arr)
    if is_locked(arr):
        return arr
    return locked_copy(arr)
