"""Worker of :mod:`ltpda_py.exec.precompile` (run as a script, not imported by the library).

``python _compile_worker.py '[[module, function, signature], ...]'`` imports each kernel
module *without* executing the ``__init__`` of its packages (kernel modules import only
numpy, numba and the standard library; the whole package costs seconds to import), compiles
the given specialisations into numba's on-disk cache (``Dispatcher.compile``, which first
looks in the cache) and prints one JSON line per kernel (its name, wall and CPU seconds,
whether it came from the cache), then the CPU seconds of the whole worker process.  Same
module names and source files as a normal import, so the cache entries are the ones a normal
import finds.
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


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
