"""Worker of :mod:`ltpda_py.exec.precompile` (run as a script, not imported by the library).

``python _compile_worker.py '[[module, function, signature], ...]'`` imports each kernel
module *without* executing the ``__init__`` of its packages (kernel modules import only
numpy, numba and the standard library; the whole package costs seconds to import), compiles
the given specialisations into numba's on-disk cache (``Dispatcher.compile``, which first
looks in the cache) and prints one JSON line per kernel (its name, wall and CPU seconds,
whether it came from the cache), then the CPU seconds of the whole worker process.  Same
module names and source files as a normal import, so the cache entries are the ones a normal
import finds.

``python _compile_worker.py --background SPEC`` is the deferred compilation of
:mod:`ltpda_py.exec.deferred`: at the lowest CPU priority (``nice`` 19) it compiles each
kernel of ``SPEC`` (``[module, function, signature, fd, lock]``) into numba's cache, unless
the cache has it already.  ``fd`` is the kernel's lock (``flock``), taken by the run that
started this process and inherited; it is closed, releasing the lock, when the kernel is
done (and by the kernel when the process ends, killed or not).  A failure is written beside
the lock (``.err``, removed by a later success) so that later runs stop deferring the kernel,
a success as one JSON line (``.log``: wall and CPU seconds, the process's CPU so far).
"""

from __future__ import annotations

import importlib
import json
import sys
import time
import types
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[2]  # the directory that holds the ltpda_py package


def _leaf_import(module: str) -> types.ModuleType:
    """Import ``module`` with empty stand-ins for its parent packages (real paths)."""
    parts = module.split(".")
    for i in range(1, len(parts)):
        pkg = ".".join(parts[:i])
        if pkg not in sys.modules:
            stub = types.ModuleType(pkg)
            stub.__path__ = [str(_ROOT.joinpath(*parts[:i]))]
            sys.modules[pkg] = stub
    try:
        return importlib.import_module(module)
    except ImportError:  # the module needs its package: import it the normal way
        for name in [m for m in sys.modules if m == parts[0] or m.startswith(parts[0] + ".")]:
            del sys.modules[name]
        return importlib.import_module(module)


def main(spec: str) -> int:
    """Compile every ``[module, function, signature]`` of the JSON list ``spec``."""
    parse_signature = _leaf_import("ltpda_py.exec.precompile").parse_signature
    for module, function, signature in json.loads(spec):
        disp = getattr(_leaf_import(module), function)
        sig = parse_signature(signature)
        hits = sum(disp.stats.cache_hits.values())
        t, c = time.perf_counter(), time.process_time()
        disp.compile(sig)
        seconds, cpu = time.perf_counter() - t, time.process_time() - c
        cached = sum(disp.stats.cache_hits.values()) > hits
        print(json.dumps({"kernel": f"{module}:{function}", "seconds": seconds, "cpu": cpu, "cached": cached}),
              flush=True)
    print(json.dumps({"process_cpu": time.process_time()}), flush=True)
    return 0


def background(spec: str) -> int:
    """Compile ``[module, function, signature, fd, lock]`` items at low priority (see above).

    ``fd`` is the kernel's lock, taken by the starting run and inherited; closing it releases
    the lock.  Any error is written to the lock's ``.err`` (also one that stops the process
    before a kernel's turn), a success to its ``.log``.
    """
    import os

    items = json.loads(spec)
    try:
        os.nice(19)
    except OSError:  # not permitted: compile at the normal priority
        pass
    try:
        pc = _leaf_import("ltpda_py.exec.precompile")
        for i, (module, function, signature, fd, lock) in enumerate(items):
            lock = Path(lock)
            try:
                k = pc.Kernel(module, function, signature)
                if pc.is_cached(k):
                    continue
                t, c = time.perf_counter(), time.process_time()
                try:
                    getattr(_leaf_import(module), function).compile(pc.parse_signature(signature))
                except Exception as exc:  # recorded: later runs compile it in-process instead
                    lock.with_suffix(".err").write_text(f"{type(exc).__name__}: {exc}"[:2000])
                    continue
                lock.with_suffix(".err").unlink(missing_ok=True)
                lock.with_suffix(".log").write_text(json.dumps({
                    "kernel": k.name, "seconds": time.perf_counter() - t, "cpu": time.process_time() - c,
                    "process_cpu": time.process_time(), "pid": os.getpid(), "end": time.time()}) + "\n")
            finally:
                items[i] = None
                os.close(fd)  # releases this kernel's lock
    except BaseException as exc:  # the kernels not reached get the error too
        for item in items:
            if item is not None:
                Path(item[4]).with_suffix(".err").write_text(f"{type(exc).__name__}: {exc}"[:2000])
        raise
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "--background":
        sys.exit(background(sys.argv[2]))
    sys.exit(main(sys.argv[1]))
