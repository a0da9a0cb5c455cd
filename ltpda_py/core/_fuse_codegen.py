"""Chain-specialised kernels of fused arithmetic chains (generated source, compiled by numba).

The general kernel (:mod:`ltpda_py.core._fuse_kernel`) interprets a chain's steps block by
block: every step is one more pass over a block in the first-level cache, so a 4-step chain
costs about 0.35 ns per value, twice a single numpy pass (measured on Zen 5, 1e6 values).  A
loop written for one chain *shape* (its operations, operand kinds and which array each step
reads) keeps the value in a register through all the steps and costs one pass over the data:
0.17 ns per value, the speed of ``y * 2.0``.  This module writes that loop for a shape, has
numba compile it and hands it to :mod:`ltpda_py.core.fusion`, which prefers it to the general
kernel once it is ready.

* **When.** A shape's kernel is built the :data:`AFTER`-th time the shape is fused (a chain
  run once does not pay a compilation): by default in a child process (``python -c``, about
  0.5 s on the other core) that compiles the generated module into numba's cache, while the
  general kernel computes the chains; the first chain of that shape after the child is done
  loads the kernel (milliseconds) and uses it.  One child at a time (:data:`MAX_CHILDREN`):
  a shape due while another compiles is started by a later chain of it.  Not in a thread of
  the process: numba's compiler replaces the process's warning filters while it runs
  (``warnings.catch_warnings`` is not thread-safe), so a compilation beside the user's code
  could swallow the user's warnings.  ``LTPDA_FUSION_BUILD`` (read at import): ``child`` (default), ``here`` (compile
  in the thread that runs the chain, a one-time pause; the test suite uses it so that no test
  leaves a process behind) or ``off`` (general kernel only).
* **Same bits.** The generated loop does the same IEEE ``+ − × ÷`` of float64 values in the
  same order as numpy's operator-by-operator evaluation (no fast-math, so no contraction into
  fused multiply-adds); like the general kernel it reports a value that is not finite by
  returning False, and the chain is then evaluated by numpy with numpy's warnings
  (``tests/core/test_fusion.py`` checks random chains of both kernels against numpy).
* **Cached.** The generated source is a file ``chain_<digest>.py`` in
  ``$LTPDA_FUSION_CACHE`` (default ``$XDG_CACHE_HOME/ltpda_py/fused``, that is
  ``~/.cache/ltpda_py/fused``), written once (atomically) and never rewritten, so numba's
  on-disk cache of it (``__pycache__`` beside it, or ``NUMBA_CACHE_DIR``) stays valid and a
  later process loads the kernel instead of compiling it (a few milliseconds).
  ``LTPDA_FUSION_CACHE=off``, or a folder that cannot be written, compiles in memory in the
  thread that runs the chain, for the process only.  The source contains nothing but the
  step codes (small integers): the constants are arguments.  ``ltpda cache`` shows and
  clears the folder.
* **Failures.** A shape whose kernel cannot be built is not tried again in the process; the
  general kernel keeps computing it, and the failure is logged as a warning.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["AFTER", "BUILD", "SYNC", "cache_dir", "kernel_for", "source", "wait"]

_BUILDS = ("child", "here", "off")


def _build_mode() -> str:
    text = os.environ.get("LTPDA_FUSION_BUILD", "").strip().lower() or "child"
    if text not in _BUILDS:
        raise ValueError(f"LTPDA_FUSION_BUILD must be one of {', '.join(_BUILDS)}, got {text!r}")
    return text


#: Fusions of a shape after which its kernel is built (the first ones use the general kernel).
AFTER = 2
#: Where kernels are compiled (``LTPDA_FUSION_BUILD``, read at import): ``"child"`` (default)
#: a child process, ``"here"`` the thread that runs the chain, ``"off"`` none are built.
BUILD = _build_mode()
#: Compile in the calling thread instead of a child process.
SYNC = BUILD == "here"
#: Step kinds and operation codes, as in :mod:`._fuse_kernel`.
_RIGHT, _LEFT, _ARRAY = 0, 1, 2
_SYMBOL = {0: "+", 1: "-", 2: "*", 3: "/"}
_OFF = ("0", "off", "none", "false", "no")
_FORMAT = 1  # version of the generated source (part of the file name)

_lock = threading.RLock()
_ready: dict[tuple, Callable[..., bool]] = {}
_seen: dict[tuple, int] = {}
_failed: set[tuple] = set()
_running: dict[tuple, tuple[subprocess.Popen, Any]] = {}
_waiting: set[tuple] = set()  # shapes due for a child while MAX_CHILDREN were running
#: Child processes compiling at the same time (each is a Python with numba, about 150 MB).
MAX_CHILDREN = 1


def cache_dir() -> Path | None:
    """The folder of the generated sources, or None (``LTPDA_FUSION_CACHE=off``)."""
    text = os.environ.get("LTPDA_FUSION_CACHE", "").strip()
    if text.lower() in _OFF:
        return None
    if text:
        return Path(text)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ltpda_py" / "fused"


def _check_key(key: tuple) -> None:
    if not key or not all(type(s) is tuple and len(s) == 3 and all(type(v) is int for v in s)
                          and s[0] in _SYMBOL and s[1] in (_RIGHT, _LEFT, _ARRAY) and 0 <= s[2] < 4
                          for s in key):
        raise ValueError(f"key must be a tuple of (code, kind, array) steps of small integers, got {key!r}")


def source(key: tuple[tuple[int, int, int], ...]) -> str:
    """The Python source of the kernel of one chain shape.

    Parameters
    ----------
    key : tuple of (code, kind, array)
        Per step: the operation code (0 ``+``, 1 ``-``, 2 ``*``, 3 ``/``), the kind (0
        ``value op c[k]``, 1 ``c[k] op value``, 2 ``value op a<array>[i]``) and, for kind 2,
        the operand array (0-3).

    Returns
    -------
    str
        A module defining ``chain(src, a0, a1, a2, a3, c, out) -> bool``: ``out`` (float64,
        C-contiguous, the length of ``src``) gets the chain's values; False if one of them is
        not finite.
    """
    _check_key(key)
    lines = []
    for k, (code, kind, j) in enumerate(key):
        x = "src[i]" if k == 0 else "v"
        op = _SYMBOL[code]
        rhs = f"a{j}[i]" if kind == _ARRAY else f"c{k}"
        lines.append(f"        v = {rhs} {op} {x}" if kind == _LEFT else f"        v = {x} {op} {rhs}")
    consts = "".join(f"    c{k} = c[{k}]\n" for k, (_, kind, _) in enumerate(key) if kind != _ARRAY)
    body = "\n".join(lines)
    return f'''"""Generated by ltpda_py.core._fuse_codegen (format {_FORMAT}): steps {key!r}."""
import numba
from numba import types

_RO = types.Array(types.float64, 1, "C", readonly=True)
_RW = types.Array(types.float64, 1, "C")


@numba.njit(types.boolean(_RO, _RO, _RO, _RO, _RO, _RW, _RW),
            cache={{cache}}, nogil=True, error_model="numpy", boundscheck=False)
def chain(src, a0, a1, a2, a3, c, out):
    n = src.shape[0]
{consts}    bad = False
    for i in range(n):
{body}
        out[i] = v
        bad |= (v - v) != 0.0  # inf - inf and NaN - NaN are NaN; finite - itself is 0
    return not bad
'''


def _modname(stem: str) -> str:
    return f"ltpda_py_fused_{stem}"


def _write(text: str) -> Path | None:
    """The cached source file of ``text`` (written once, atomically), or None without a folder."""
    folder = cache_dir()
    if folder is None:
        return None
    path = folder / f"chain_{hashlib.sha256(text.encode()).hexdigest()[:24]}.py"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not path.exists():
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.stem}.", suffix=".tmp")
            with os.fdopen(fd, "w") as fh:
                fh.write(text.replace("{cache}", "True"))
            os.replace(tmp, path)
    except OSError:
        return None
    return path


def _compile(key: tuple) -> Callable[..., bool]:
    """Import the kernel's module: numba compiles it, or loads it from its cache."""
    text = source(key)
    path = _write(text)
    if path is None:  # in memory, for this process only
        ns: dict[str, Any] = {"__name__": _modname("memory")}
        exec(compile(text.replace("{cache}", "False"), "<fused chain>", "exec"), ns)
        return ns["chain"]
    name = _modname(path.stem)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # numba's cache finds the module by name
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return mod.chain


def _build(key: tuple) -> None:
    """Build (or load) the kernel in this process."""
    try:
        fn = _compile(key)
    except Exception as exc:  # the general kernel keeps computing this shape
        _fail(key, f"{type(exc).__name__}: {exc}")
        return
    with _lock:
        _ready[key] = fn


def _fail(key: tuple, why: str) -> None:
    with _lock:
        _failed.add(key)
    from .progress import get_logger

    get_logger("fusion").warning("no specialised kernel for the chain %r (%s); the general fused "
                                 "kernel computes it", key, why)


_CHILD = ("import importlib.util, sys; p = sys.argv[1]; n = sys.argv[2]; "
          "s = importlib.util.spec_from_file_location(n, p); m = importlib.util.module_from_spec(s); "
          "sys.modules[n] = m; s.loader.exec_module(m)")


def _start(key: tuple) -> bool:
    """Start the compilation of the kernel's cached module in a child process (numba's
    compiler is not thread-safe for the caller: it swaps the process's warning filters).
    At most :data:`MAX_CHILDREN` at a time: a shape that finds them busy is started by a later
    chain of it."""
    if len(_running) >= MAX_CHILDREN:
        _waiting.add(key)
        return True
    _waiting.discard(key)
    path = _write(source(key))
    if path is None:
        return False
    err = tempfile.TemporaryFile()
    try:
        proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(path), _modname(path.stem)],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)
    except OSError:  # no interpreter to start: compiled in this thread
        err.close()
        return False
    _running[key] = (proc, err)
    return True


def _poll(key: tuple, block: bool = False, timeout: float | None = None) -> None:
    """Load the kernel once its child process has compiled it."""
    proc, err = _running[key]
    try:
        rc = proc.wait(timeout) if block else proc.poll()
    except subprocess.TimeoutExpired:
        return
    if rc is None:
        return
    del _running[key]
    err.seek(0)
    tail = err.read()[-2000:].decode(errors="replace").strip()
    err.close()
    if rc != 0:
        _fail(key, f"the compiling process exited with {rc}: {tail}")
        return
    _build(key)


def kernel_for(key: tuple[tuple[int, int, int], ...]) -> Callable[..., bool] | None:
    """The specialised kernel of a chain shape, or None while it is not built (counts the
    use; the :data:`AFTER`-th use starts the build: see the module notes).  Call from the
    thread that runs the chain; thread-safe."""
    fn = _ready.get(key)
    if fn is not None:
        return fn
    with _lock:
        if key in _failed:
            return None
        if key in _running:
            _poll(key)
            return _ready.get(key)
        if key in _waiting:
            for other in list(_running):  # make room: collect the children that are done
                _poll(other)
            if _start(key):
                return None
        else:
            n = _seen[key] = _seen.get(key, 0) + 1
            if n != AFTER or (not SYNC and _start(key)):
                return None
        _build(key)  # in this thread: SYNC, or no folder to compile into
        return _ready.get(key)


def wait(timeout: float | None = None) -> bool:
    """Wait for the kernels being compiled (and those waiting for a child) and load them;
    True if none is left.  ``timeout`` (s) is per child."""
    with _lock:
        while _running or _waiting:
            for key in list(_running):
                _poll(key, block=True, timeout=timeout)
                if key in _running:
                    return False
            for key in list(_waiting):
                _start(key)
        return True
