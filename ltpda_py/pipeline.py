"""Running pipelines: load a pipeline module, call its entry function, save its results.

A pipeline is a Python file with

``run(**params) -> Mapping[str, AnalysisObject] | Collection``
    the documented entry function; keyword parameters with defaults are its settings;
``figures(results, outdir) -> list[Path]`` (optional)
    writes PNG figures of the results;
``summary(results) -> dict`` (optional)
    JSON-safe numbers worth printing (written to ``summary.json``).
``KERNELS`` (optional)
    names of the compiled-kernel groups the run calls (:data:`ltpda_py.exec.precompile.GROUPS`):
    ``ltpda run`` compiles those not yet in numba's cache in parallel worker processes while
    the run starts, instead of one after the other at their first call.

No library logic lives in pipelines; every number in the results is made by registered
operations, so ``ltpda replay results.nc`` needs only the file.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
import json
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from .core.collection import Collection
from .core.errors import LtpdaError, PipelineError
from .core.progress import get_logger
from .io.netcdf import save

__all__ = ["declared_kernels", "load_pipeline", "parse_settings", "run_pipeline"]

log = get_logger("pipeline")


def load_pipeline(path: str | Path) -> ModuleType:
    """Import a pipeline module from a file path.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    PipelineError
        If the module cannot be imported (syntax error, an exception at import) or defines no
        ``run()``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"pipeline: {path} is not a file")
    name = f"ltpda_pipeline_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PipelineError(f"pipeline: cannot import {path} (not a Python file?)")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        sys.modules.pop(name, None)
        raise PipelineError(f"pipeline: {path} has a syntax error at line {exc.lineno}: {exc.msg}") from exc
    except Exception as exc:
        sys.modules.pop(name, None)
        raise PipelineError(f"pipeline: importing {path} raised {type(exc).__name__}: {exc}") from exc
    if not callable(getattr(module, "run", None)):
        raise PipelineError(f"pipeline: {path} defines no run(**params) entry function")
    return module


_BARE_WORD = re.compile(r"^[A-Za-z_][\w.\-/:+]*$")


_NONFINITE = ("nan", "inf", "+inf", "-inf")


def parse_settings(items: list[str]) -> dict[str, Any]:
    """Parse ``key=value`` strings.

    A value is a Python literal (``0.02``, ``[1, 2]``, ``"text"``, ``True``) or one of
    ``nan``, ``inf``, ``+inf``, ``-inf`` (floats); a key may be given once; a bare word
    (``EH1``, ``out/run1``: letters, digits, ``_ . - / : +``, starting with a letter) is taken
    as a string. Anything else that does not parse (``[1,2``) is an error, never silently a
    string.

    Raises
    ------
    ValueError
        For a malformed item or value.
    """
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set: expected key=value, got {item!r}")
        key, text = item.split("=", 1)
        key = key.strip()
        if not key.isidentifier():
            raise ValueError(f"--set: {key!r} is not a parameter name")
        if key in out:
            raise ValueError(f"--set: {key!r} is given twice")
        if text.strip() in _NONFINITE:  # the float spellings literal_eval does not read
            out[key] = float(text.strip())
            continue
        try:
            out[key] = ast.literal_eval(text.strip())
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError) as exc:
            if not _BARE_WORD.match(text.strip()):
                reason = exc.msg if isinstance(exc, SyntaxError) else type(exc).__name__
                raise ValueError(f"--set {key}: {text!r} is not a Python literal ({reason}); write strings "
                                 f"with quotes, e.g. --set {key}='\"...\"'") from None
            out[key] = text.strip()
    return out


def declared_kernels(path: str | Path) -> tuple[str, ...]:
    """The kernel groups a pipeline file declares (``KERNELS = (...)``), read without importing it.

    Raises
    ------
    PipelineError
        If ``KERNELS`` is not a literal tuple or list of strings.
    """
    try:
        tree = ast.parse(Path(path).read_text(), filename=str(path))
    except SyntaxError:  # reported by load_pipeline with its line number
        return ()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "KERNELS" for t in node.targets):
            try:
                value = ast.literal_eval(node.value)
            except ValueError:
                value = None
            if not isinstance(value, (tuple, list)) or not all(isinstance(v, str) for v in value):
                raise PipelineError(f"pipeline: {path}: KERNELS must be a literal tuple of kernel-group names")
            return tuple(value)
    return ()


def run_pipeline(path: str | Path, settings: Mapping[str, Any], outdir: str | Path,
                 store: Any = None, figures: bool = True) -> dict[str, Any]:
    """Run a pipeline and save everything it returns to ``outdir/results.nc``.

    ``store`` (e.g. an :class:`ltpda_py.exec.ResultCache`) is consulted by every recorded call
    of the run: results computed before are read instead of recomputed. A store that also keeps
    whole runs (``run_token``, ``lookup_run``, ``keep_run``) is asked first for the verified
    results file of an identical earlier run (same pipeline code, library code, versions and
    settings); a run is computed, and then kept, only when there is none. A run that draws a
    seed from OS entropy is not kept (it is not repeatable from its settings). ``figures=False``
    skips the pipeline's ``figures()`` (e.g. for the members of a large sweep).

    Returns
    -------
    dict
        ``{"results": Collection, "file": Path, "figures": [...], "summary": {...}}``
    """
    runs = store if store is not None and callable(getattr(store, "lookup_run", None)) else None
    if runs is not None and callable(getattr(runs, "forget_local_modules", None)):
        runs.forget_local_modules(path)  # imported afresh: the code the run key hashes is the code run
    module = load_pipeline(path)
    sig = inspect.signature(module.run)
    unknown = [k for k in settings if k not in sig.parameters]
    if unknown:
        known = [p for p in sig.parameters]
        raise TypeError(f"--set: unknown pipeline parameter(s) {unknown}; the pipeline takes {known}")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    token = runs.run_token(path, settings) if runs is not None else None
    results = runs.lookup_run(token, outdir / "results.nc") if runs is not None else None
    if results is not None:
        log.info("pipeline %s: results of an identical earlier run read from the cache", Path(path).name)
        return _finish(module, path, results, outdir / "results.nc", outdir, figures)
    from .core.inputs import recording_inputs
    from .core.normalize import seeds_drawn
    from .core.registry import set_result_store

    drawn = seeds_drawn()
    previous = set_result_store(store) if store is not None else None
    log.info("pipeline %s: running with %s", Path(path).name, settings or "its defaults")
    try:
        with recording_inputs() as inputs:
            results = module.run(**settings)
    except Exception as exc:
        if isinstance(exc, LtpdaError):
            raise PipelineError(f"pipeline {Path(path).name}: run() failed: {type(exc).__name__}: {exc}") from exc
        raise PipelineError(f"pipeline {Path(path).name}: run() raised {type(exc).__name__}: {exc}") from exc
    finally:
        if store is not None:
            set_result_store(previous)
    if not isinstance(results, Collection):
        if not isinstance(results, Mapping):
            raise PipelineError(f"pipeline {Path(path).name}: run() must return a Collection or a mapping "
                                f"name -> analysis object, got {type(results).__name__}")
        from .core.collection import _collection

        objs = []
        for key, obj in results.items():
            if not isinstance(key, str) or not getattr(type(obj), "_ltpda_ao", False):
                raise PipelineError(f"pipeline {Path(path).name}: run() returned {type(obj).__name__} for "
                                    f"{key!r}; every value must be an analysis object with history")
            objs.append(obj if obj.name == key else obj.with_name(key))
        results = _collection(objs, name=Path(path).stem)
    log.info("pipeline %s: saving %d objects to %s", Path(path).name, len(results), outdir / "results.nc")
    file = save(results, outdir / "results.nc")
    if runs is not None:
        if seeds_drawn() == drawn:
            runs.keep_run(token, file, results, inputs)
        else:
            log.info("pipeline %s: a seed was drawn from OS entropy; the run is not kept in the cache",
                     Path(path).name)
    return _finish(module, path, results, file, outdir, figures)


def _finish(module: ModuleType, path: str | Path, results: Collection, file: Path, outdir: Path,
            figures: bool) -> dict[str, Any]:
    """Figures and summary of a run's (saved) results."""
    try:
        figs = list(module.figures(results, outdir)) \
            if figures and callable(getattr(module, "figures", None)) else []
        summary = module.summary(results) if callable(getattr(module, "summary", None)) else {}
    except Exception as exc:
        raise PipelineError(f"pipeline {Path(path).name}: figures()/summary() raised {type(exc).__name__}: {exc} "
                            f"(the results are saved in {file})") from exc
    if summary:
        (outdir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return {"results": results, "file": file, "figures": figs, "summary": summary}


