"""The gate a compiled-kernel call site asks before it calls its kernel (layer-neutral hook).

A library function that has a compiled kernel *and* a declared same-bits alternative (the
array code the kernel replaced) asks :func:`use_compiled` which of the two to run.  By
default the answer is always True (call the kernel; numba compiles it at its first call).
A higher layer may install a *policy* for a block (:func:`gated`): ``ltpda_py.exec.precompile``
does so in ``ltpda run`` and ``ltpda replay`` to defer the compilation of a kernel that is not
in numba's cache yet (its *deferred compilation*).  The gate lives in ``core`` so that
``lpf`` (below ``exec``) can ask it without importing upwards.

A policy may answer False only for a kernel whose alternative gives the same bits: the
result never depends on the answer, only the run time does.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["gated", "use_compiled"]

Policy = Callable[[str], bool]
_policy: list[Policy] = []  # a stack: the innermost gated() block decides
_lock = threading.Lock()


def use_compiled(name: str) -> bool:
    """Whether the call site of kernel ``name`` (``"module:function"``) calls its kernel now.

    Parameters
    ----------
    name : str
        ``module:function`` of the compiled kernel, e.g.
        ``"ltpda_py.lpf._split_kernel:_split_shadow"``.

    Returns
    -------
    bool
        True (call the kernel) unless the installed policy says to take the same-bits
        alternative this time.  Thread-safe; cheap when no policy is installed.
    """
    try:
        policy = _policy[-1]
    except IndexError:  # no policy installed (or its block just ended in another thread)
        return True
    return policy(name)


@contextmanager
def gated(policy: Policy) -> Iterator[None]:
    """Install ``policy`` (``name -> bool``) as the answer of :func:`use_compiled` in the block.

    Blocks nest (the innermost decides); the policy is removed on exit, also on an error.
    The installation is process-wide (worker threads of the block see it too).
    """
    with _lock:
        _policy.append(policy)
    try:
        yield
    finally:
        with _lock:
            _policy.remove(policy)
