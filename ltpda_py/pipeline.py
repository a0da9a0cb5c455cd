"""Running pipelines: load a pipeline module, call its entry function, save its results.

A pipeline is a Python file with

``run(**params) -> Mapping[str, AnalysisObject] | Collection``
    the documented entry function; keyword parameters with defaults are its settings;
``figures(results, outdir) -> list[Path]`` (optional)
    writes PNG figures of the results;
``summary(results) -> dict`` (optional)
    JSON-safe numbers worth printing (written to ``summary.json``).

No library logic lives in pipelines; every number in the results is made by registered
operations, so ``ltpda replay results.nc`` needs only the file.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from .core.collection import Collection
from .core.progress import get_logger
from .io.netcdf import save

__all__ = ["load_pipeline", "parse_settings", "run_pipeline"]

log = get_logger("pipeline")


def load_pipeline(path: str | Path) -> ModuleType:
    """Import a pipeline module from a file path."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"pipeline: {path} is not a file")
    name = f"ltpda_pipeline_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"pipeline: cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    if not callable(getattr(module, "run", None)):
        raise AttributeError(f"pipeline: {path} defines no run(**params) entry function")
    return module


def parse_settings(items: list[str]) -> dict[str, Any]:
    """Parse ``key=value`` strings; values are Python literals where they parse, else strings."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set: expected key=value, got {item!r}")
        key, text = item.split("=", 1)
        key = key.strip()
        if not key.isidentifier():
            raise ValueError(f"--set: {key!r} is not a parameter name")
        try:
            out[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            out[key] = text
    return out


def run_pipeline(path: str | Path, settings: Mapping[str, Any], outdir: str | Path,
                 store: Any = None) -> dict[str, Any]:
    """Run a pipeline and save everything it returns to ``outdir/results.nc``.

    ``store`` (e.g. an :class:`ltpda_py.exec.ResultCache`) is consulted by every recorded call
    of the run: results computed before are read instead of recomputed.

    Returns
    -------
    dict
        ``{"results": Collection, "file": Path, "figures": [...], "summary": {...}}``
    """
    module = load_pipeline(path)
    sig = inspect.signature(module.run)
    unknown = [k for k in settings if k not in sig.parameters]
    if unknown:
        known = [p for p in sig.parameters]
        raise TypeError(f"--set: unknown pipeline parameter(s) {unknown}; the pipeline takes {known}")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    from .core.registry import set_result_store

    previous = set_result_store(store) if store is not None else None
    log.info("pipeline %s: running with %s", Path(path).name, settings or "its defaults")
    try:
        results = module.run(**settings)
    finally:
        if store is not None:
            set_result_store(previous)
    if not isinstance(results, Collection):
        if not isinstance(results, Mapping):
            raise TypeError("pipeline run() must return a Collection or a mapping name -> analysis object")
        from .core.collection import _collection

        objs = []
        for key, obj in results.items():
            objs.append(obj if obj.name == key else obj.with_name(key))
        results = _collection(objs, name=Path(path).stem)
    log.info("pipeline %s: saving %d objects to %s", Path(path).name, len(results), outdir / "results.nc")
    file = save(results, outdir / "results.nc")
    figures = list(module.figures(results, outdir)) if callable(getattr(module, "figures", None)) else []
    summary = module.summary(results) if callable(getattr(module, "summary", None)) else {}
    if summary:
        (outdir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return {"results": results, "file": file, "figures": figures, "summary": summary}


