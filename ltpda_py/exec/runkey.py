"""The full specification of a pipeline run, and its key in the result cache's run index.

A run's results are fixed by the code that makes them and by its settings. The specification
written here holds everything of that which can be read before running:

* ``pipeline``: SHA-256 of the pipeline file, and of every local module it imports, followed
  transitively through local modules (a module that is not part of the Python installation,
  found from the file's ``import`` statements without importing it);
* ``library``: SHA-256 of every file of the ``ltpda_py`` package (any change of the library —
  an operation, a default, a helper, a data table — is a different specification);
* ``versions``: Python, numpy, scipy, astropy, numba, and the version of the distribution of
  every installed module the pipeline imports directly;
* ``blas``: the BLAS libraries of this process with their versions and thread counts (the
  thread count changes the bits of BLAS-3 results);
* ``settings``: the run's settings in a typed canonical form (``1``, ``1.0`` and ``True``, or a
  tuple and a list, are different settings; so are two orders of a dict's keys, since a
  pipeline may iterate over them).

Not part of the specification: the environment (variables, files the pipeline opens itself).
Files read with ``lp.load`` or ``lp.read_ltpda`` during the run are tied to the kept run by
their SHA-256 (:mod:`ltpda_py.core.inputs`; checked by the cache at every lookup), and the
pipeline's local modules are imported afresh for every run (:func:`local_modules`), so the
code that runs is the code hashed here.

The key is the SHA-256 of that specification's canonical JSON. :func:`run_spec` returns None —
no key, the run is computed — when something cannot be pinned down: a setting that has no
canonical form, a relative import, a local module that cannot be read.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import json
import os
import sys
import sysconfig
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..core.inputs import file_sha256

__all__ = ["canonical_settings", "forget_local_modules", "library_digest", "local_modules", "run_key", "run_spec"]

FORMAT = 1


def canonical_settings(value: Any) -> Any:
    """A JSON-able, type-tagged form of a run's settings; raises TypeError if there is none.

    Only the exact built-in types are accepted (``None``, ``bool``, ``int``, ``float``,
    ``str``, ``dict`` with string keys, ``list``, ``tuple``): a subclass such as
    ``numpy.float64`` could make a pipeline behave differently, so it has no key.
    """
    kind = type(value)
    if value is None or kind in (bool, str):
        return value
    if kind is int:
        return {"int": str(value)}
    if kind is float:
        return {"float": value.hex()}
    if kind is dict:
        if not all(type(k) is str for k in value):
            raise TypeError("setting keys must be strings")
        return {"dict": [[k, canonical_settings(value[k])] for k in value]}  # in order: a run may depend on it
    if kind is tuple:
        return {"tuple": [canonical_settings(v) for v in value]}
    if kind is list:
        return {"list": [canonical_settings(v) for v in value]}
    raise TypeError(f"a setting of type {kind.__name__} has no canonical form")


@functools.lru_cache(maxsize=1)
def library_digest() -> str:
    """SHA-256 over the relative path and bytes of every file of the ``ltpda_py`` package."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc", ".pyo"):
            rel = p.relative_to(root).as_posix().encode()
            data = p.read_bytes()
            h.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _installed_roots() -> tuple[str, ...]:
    paths = sysconfig.get_paths()
    roots = {paths[k] for k in ("stdlib", "platstdlib", "purelib", "platlib") if k in paths}
    roots |= {sys.prefix, sys.base_prefix, sys.exec_prefix}
    return tuple(str(Path(r).resolve()) for r in roots if r)


def _imports(path: Path) -> list[str]:
    """Top-level module names imported by a Python file; raises ValueError on a relative import."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name.split(".")[0] for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise ValueError(f"{path}: relative import (level {node.level})")
            names.append(str(node.module).split(".")[0])
    return sorted(set(names))


@functools.lru_cache(maxsize=1)
def _distributions() -> Mapping[str, list[str]]:
    from importlib.metadata import packages_distributions

    return packages_distributions()


def _dist_version(module: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    for dist in _distributions().get(module, []):
        try:
            return version(dist)
        except PackageNotFoundError:  # pragma: no cover - a broken installation
            continue
    return None


def _code_files(pipeline: Path, local: dict[str, str] | None = None,
                hashes: bool = True) -> tuple[dict[str, str], dict[str, str | None]]:
    """SHA-256 of the pipeline and its local modules (transitively); versions of installed ones.
    ``local``, if given, receives each local module's name and the folder or file it is;
    ``hashes=False`` leaves the SHA-256 out (``""``: only the files are wanted)."""
    files: dict[str, str] = {}
    installed: dict[str, str | None] = {}
    todo, seen = [pipeline.resolve()], set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        files[str(path)] = file_sha256(path) if hashes else ""
        for name in _imports(path):
            if name == "ltpda_py" or name in sys.builtin_module_names or name in sys.stdlib_module_names:
                continue
            spec = importlib.util.find_spec(name)
            if spec is None:
                raise ValueError(f"module {name!r} (imported by {path}) not found")
            origin = spec.origin if spec.origin not in (None, "built-in", "frozen") else None
            locations = list(spec.submodule_search_locations or [])
            where = Path(origin).resolve() if origin else (Path(locations[0]).resolve() if locations else None)
            if where is None:
                raise ValueError(f"module {name!r} has no file")
            if str(where).startswith(_installed_roots()):
                installed[name] = _dist_version(name)
                continue
            if origin is None or not origin.endswith(".py"):
                raise ValueError(f"local module {name!r} is not plain Python source ({where})")
            if local is not None:
                local[name] = str(where.parent if Path(origin).name == "__init__.py" else where)
            if Path(origin).name == "__init__.py":  # a local package: all of its source
                todo += sorted(Path(origin).parent.rglob("*.py"))
            else:
                todo.append(Path(origin).resolve())
    return files, installed


def local_modules(pipeline: str | Path) -> dict[str, str]:
    """The local (not installed) modules the pipeline imports, transitively: ``{name: path}``
    (a package's folder, or a module's file); empty if they cannot be found."""
    found: dict[str, str] = {}
    try:
        _code_files(Path(pipeline), found, hashes=False)
    except (OSError, SyntaxError, ValueError, ImportError):
        pass
    return found


def forget_local_modules(pipeline: str | Path) -> list[str]:
    """Remove the pipeline's local modules (and their submodules) from ``sys.modules``, so that
    the next import reads them from disk: a run then executes the code :func:`run_spec` hashed,
    not an edited file's previous version kept by this process. Returns the names removed."""
    gone = []
    for name, where in local_modules(pipeline).items():
        for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            file = getattr(sys.modules[key], "__file__", None)
            full = str(Path(file).resolve()) if file else ""
            if full and (full == where or full.startswith(where + os.sep)):
                del sys.modules[key]
                gone.append(key)
    return gone


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    import astropy
    import numpy
    import scipy

    out = {"python": sys.version, "numpy": numpy.__version__, "scipy": scipy.__version__,
           "astropy": astropy.__version__}
    try:
        import numba

        out["numba"] = numba.__version__
    except ImportError:  # pragma: no cover - numba is a dependency
        pass
    return out


def _blas() -> list[list[Any]]:
    from threadpoolctl import threadpool_info

    return sorted([str(i.get("internal_api")), str(i.get("version")), int(i.get("num_threads", 0))]
                  for i in threadpool_info() if i.get("user_api") == "blas")


def run_spec(pipeline: str | Path, settings: Mapping[str, Any], entry: str = "run") -> dict[str, Any] | None:
    """The full specification of running ``pipeline`` with ``settings`` here, or None if it
    cannot be pinned down (then the run is not looked up nor kept)."""
    try:
        files, installed = _code_files(Path(pipeline))
        canon = canonical_settings(dict(settings))
    except (OSError, SyntaxError, TypeError, ValueError, ImportError):
        return None
    pipe = str(Path(pipeline).resolve())
    return {"format": FORMAT, "entry": entry, "pipeline": files.pop(pipe),
            "modules": sorted(files.values()), "library": library_digest(),
            "versions": {**_versions(), "imported": dict(sorted(installed.items()))},
            "blas": _blas(), "settings": canon}


def run_key(spec: Mapping[str, Any]) -> str:
    """SHA-256 of a run specification's canonical JSON."""
    return hashlib.sha256(json.dumps(spec, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
