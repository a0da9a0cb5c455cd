"""A content-addressed result cache: node id → the object that node made, verified on read.

History node ids are content hashes of the computation, so a result stored under its node id
is valid forever, for anyone. Entries are ordinary ltpda_py files (``lp.save``), so reading one
verifies every hash inside it (data, metadata, history); an entry that fails verification, or
that holds another node's result, is deleted and reported as a miss, never returned. Writes are
atomic (temporary file + rename), so concurrent writers from several processes are safe: the
last rename wins and every version is a complete, valid file of the same computation. The
cache is size-bounded: after a write, the least recently used entries are evicted until the
total is below ``max_bytes``.

Besides node results, the cache keeps whole pipeline runs (what a second run of the same sweep
member, or of the same ``ltpda run``, needs): the run's saved results file, stored under its
SHA-256 (``runs/``), and an index from the run's full specification (:mod:`.runkey`: the
pipeline's code, the library's code, versions, settings) to that file and to the node ids of
the objects in it (``index/``). Reading a run checks the index's specification, the file's
SHA-256, every hash inside the file and the node ids; anything else is dropped and the run is
recomputed.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..core.errors import FileInUseError, LtpdaError
from ..core.inputs import file_sha256
from ..core.progress import get_logger
from ..io.netcdf import load, save

__all__ = ["ResultCache", "using_cache"]

log = get_logger("cache")


class ResultCache:
    """Content-addressed store of results, keyed by history node id.

    Parameters
    ----------
    root : str or Path
        Folder of the cache (created if missing); may be shared by several processes.
    max_bytes : int
        Size bound; least recently used entries are evicted beyond it (default 10 GiB).
    min_seconds : float
        Serial replay and pipelines store only results that took at least this long to
        compute (default 0.05 s): reading a verified file costs more than redoing cheap
        arithmetic. Parallel executors store every result (the cache is their transport).
    runs : bool
        Also keep and read whole pipeline runs (default True; see :meth:`lookup_run`).
    """

    def __init__(self, root: str | os.PathLike[str], max_bytes: int = 10 * 2**30, min_seconds: float = 0.05,
                 runs: bool = True) -> None:
        if int(max_bytes) <= 0:
            raise ValueError(f"max_bytes: expected a positive size in bytes, got {max_bytes!r}")
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.max_bytes = int(max_bytes)
        self.min_seconds = float(min_seconds)
        self.runs = bool(runs)
        self.hits = 0
        self.misses = 0
        self.run_hits = 0
        self.run_misses = 0

    def __repr__(self) -> str:
        return (f"<ResultCache {self.root} ({len(self._entries())} entries, hits {self.hits}, misses {self.misses}, "
                f"runs {self.run_hits} hits, {self.run_misses} misses)>")

    def path(self, node_id: str) -> Path:
        """File of the entry for ``node_id``."""
        if not isinstance(node_id, str) or not node_id or any(c not in "0123456789abcdef" for c in node_id):
            raise ValueError(f"node_id: expected a hexadecimal node id, got {node_id!r}")
        key = hashlib.sha256(node_id.encode()).hexdigest()
        return self.root / key[:2] / f"{key}.nc"

    def __contains__(self, node_id: str) -> bool:
        return self.path(node_id).is_file()

    def get(self, node_id: str) -> Any | None:
        """The cached result of node ``node_id`` (verified), or None on a miss."""
        path = self.path(node_id)
        if not path.is_file():
            self.misses += 1
            return None
        try:
            obj = load(path)
        except FileInUseError:  # another process holds it right now: a miss, not a damaged entry
            self.misses += 1
            return None
        except (LtpdaError, OSError, KeyError, ValueError) as exc:
            return self._drop(path, node_id, str(exc))
        made_by = obj.history.node.id if obj.history is not None else None
        if made_by != node_id:
            return self._drop(path, node_id, f"entry holds the result of node {str(made_by)[:12]}")
        try:
            os.utime(path)  # recently used
        except OSError:  # pragma: no cover - a concurrent eviction; the object is already read
            pass
        self.hits += 1
        return obj

    def _drop(self, path: Path, node_id: str, why: str) -> None:
        log.warning("cache entry %s for node %s dropped: %s", path.name[:12], node_id[:12], why)
        path.unlink(missing_ok=True)
        self.misses += 1
        return None

    def put(self, obj: Any) -> Path:
        """Store ``obj`` under the id of the node that made it; returns the entry's file."""
        hist = getattr(obj, "history", None)
        if hist is None:
            raise LtpdaError(f"obj: only analysis objects with a history are cached, got {type(obj).__name__}")
        if hist.selector is not None:
            raise LtpdaError("obj: cache the whole output of a multi-output node, not one member")
        path = self.path(hist.node.id)
        path.parent.mkdir(parents=True, exist_ok=True)
        # a private temporary name, then an atomic rename: concurrent writers of the same entry
        # never open the same file, and a reader only ever sees a complete one
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".put.", suffix=".nc")
        os.close(fd)
        try:
            save(obj, tmp)
            os.replace(tmp, path)
        finally:
            Path(tmp).unlink(missing_ok=True)
        self.evict()
        return path

    # the result-store protocol of ltpda_py.core.registry.set_result_store -------------
    def lookup(self, node_id: str) -> Any | None:
        """A recorded call's earlier result, if cached (see :meth:`get`)."""
        return self.get(node_id)

    def offer(self, result: Any, seconds: float) -> None:
        """Keep ``result`` if it took at least ``min_seconds`` (tuples and members are not kept)."""
        if seconds >= self.min_seconds and not isinstance(result, tuple) and getattr(result, "history", None) \
                is not None and result.history.selector is None:
            self.put(result)

    # whole pipeline runs: the run-store protocol of ltpda_py.pipeline.run_pipeline ----------
    def forget_local_modules(self, pipeline: str | os.PathLike[str]) -> list[str]:
        """Drop the pipeline's local modules from ``sys.modules`` before a run, so the run executes
        the code its key hashes (:func:`ltpda_py.exec.runkey.forget_local_modules`)."""
        from .runkey import forget_local_modules

        return forget_local_modules(pipeline)

    def run_token(self, pipeline: str | os.PathLike[str], settings: Mapping[str, Any]) -> tuple[str, dict] | None:
        """``(key, specification)`` of running ``pipeline`` with ``settings`` here
        (:func:`ltpda_py.exec.runkey.run_spec`), or None when the run cannot be pinned down."""
        from .runkey import run_key, run_spec

        spec = run_spec(pipeline, settings) if self.runs else None
        return None if spec is None else (run_key(spec), spec)

    def _index_path(self, key: str) -> Path:
        return self.root / "index" / key[:2] / f"{key}.json"

    def _run_path(self, sha: str) -> Path:
        if not isinstance(sha, str) or len(sha) != 64 or any(c not in "0123456789abcdef" for c in sha):
            raise ValueError(f"expected a SHA-256, got {sha!r}")
        return self.root / "runs" / sha[:2] / f"{sha}.nc"

    def lookup_run(self, token: tuple[str, dict] | None, dest: str | os.PathLike[str]) -> Any | None:
        """The results of an earlier identical run, written (byte for byte) to ``dest`` and
        read back verified; None on a miss (nothing is left at ``dest`` then).

        Checked in turn: the index entry's specification equals ``token``'s; the results
        file's SHA-256 is the one indexed; every hash inside the file (``lp.load``); the names
        and node ids of its objects are the indexed ones. A failed check deletes the entry.
        """
        if token is None:
            self.run_misses += 1
            return None
        key, spec = token
        ipath = self._index_path(key)
        try:
            entry = json.loads(ipath.read_text())
            sha, objects, stored_spec = entry["sha256"], entry["objects"], entry["spec"]
            rpath = self._run_path(sha)
        except FileNotFoundError:
            self.run_misses += 1
            return None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            return self._drop_run(ipath, None, f"unreadable index entry ({exc})")
        if stored_spec != json.loads(json.dumps(spec)):
            return self._drop_run(ipath, None, "index entry of another specification")
        changed = _changed_inputs(entry.get("inputs", []))
        if changed:  # the run read a file that is not what it was: this is another run
            log.info("cache run entry %s not used: input file %s changed", key[:12], changed)
            self.run_misses += 1
            return None
        try:
            data = rpath.read_bytes()
        except OSError:  # evicted (or never completed): the index entry is stale
            return self._drop_run(ipath, None, "results file missing")
        if hashlib.sha256(data).hexdigest() != sha:
            return self._drop_run(ipath, rpath, "results file does not match its SHA-256")
        dest = Path(dest)
        _write_atomic(dest, data)
        try:
            obj = load(dest)
        except FileInUseError:  # pragma: no cover - dest is this run's own file
            dest.unlink(missing_ok=True)
            self.run_misses += 1
            return None
        except (LtpdaError, OSError, KeyError, ValueError) as exc:
            dest.unlink(missing_ok=True)
            return self._drop_run(ipath, rpath, str(exc))
        if _object_ids(obj) != objects:
            dest.unlink(missing_ok=True)
            return self._drop_run(ipath, rpath, "results file holds other objects than indexed")
        for path in (rpath, ipath):
            try:
                os.utime(path)  # recently used
            except OSError:  # pragma: no cover - a concurrent eviction; the run is already read
                pass
        self.run_hits += 1
        return obj

    def _drop_run(self, ipath: Path, rpath: Path | None, why: str) -> None:
        log.warning("cache run entry %s dropped: %s", ipath.stem[:12], why)
        ipath.unlink(missing_ok=True)
        if rpath is not None:
            rpath.unlink(missing_ok=True)
        self.run_misses += 1
        return None

    def keep_run(self, token: tuple[str, dict] | None, file: str | os.PathLike[str], results: Any,
                 inputs: Sequence[str] = ()) -> Path | None:
        """Keep a run: a copy of its saved results ``file`` under the file's SHA-256, and an
        index entry from the run's specification to it; returns the index entry's file.

        ``inputs``: the files the run read with the library's readers
        (:func:`ltpda_py.core.inputs.recording_inputs`); their SHA-256 is kept, and a later
        lookup uses the run only while every one of them still has it. A run whose input can
        no longer be read is not kept."""
        if token is None:
            return None
        try:
            hashed = [[p, file_sha256(p)] for p in inputs]
        except OSError:
            return None
        key, spec = token
        data = Path(file).read_bytes()
        sha = hashlib.sha256(data).hexdigest()
        rpath = self._run_path(sha)
        if not rpath.is_file():
            _write_atomic(rpath, data)
        entry = {"spec": spec, "sha256": sha, "objects": _object_ids(results), "bytes": len(data),
                 "inputs": hashed}
        ipath = self._index_path(key)
        _write_atomic(ipath, json.dumps(entry, sort_keys=True).encode())
        self.evict()
        return ipath

    def _entries(self) -> list[Path]:
        return [p for pattern in ("??/*.nc", "runs/??/*.nc") for p in self.root.glob(pattern)
                if not p.name.startswith(".")]

    def size(self) -> int:
        """Bytes in the cache now."""
        total = 0
        for p in self._entries():
            try:
                total += p.stat().st_size
            except FileNotFoundError:  # evicted meanwhile by another process
                pass
        return total

    def evict(self) -> int:
        """Remove least recently used entries until the cache is within ``max_bytes``; returns how many."""
        stats = []
        for p in self._entries():
            try:
                st = p.stat()
            except FileNotFoundError:
                continue
            stats.append((st.st_mtime, st.st_size, p))
        total = sum(s for _, s, _ in stats)
        removed = 0
        for _, size, p in sorted(stats):
            if total <= self.max_bytes:
                break
            p.unlink(missing_ok=True)
            total -= size
            removed += 1
        return removed

    def clear(self) -> None:
        """Remove every entry (node results, runs and the run index)."""
        for p in [*self._entries(), *self.root.glob("index/??/*.json")]:
            p.unlink(missing_ok=True)


def _object_ids(results: Any) -> list[list[Any]]:
    """``[name, node id, selector]`` of every object of a results Collection."""
    out = []
    for name in results.names:
        h = results[name].history
        out.append([name, h.node.id, None if h.selector is None else repr(h.selector)])
    return out


def _write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a private temporary file beside ``path``, then rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".put.", suffix=path.suffix)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


class using_cache:
    """Every recorded call in the ``with`` block reads and fills ``cache``.

    >>> import tempfile, ltpda_py as lp
    >>> from ltpda_py.exec import ResultCache, using_cache
    >>> c = ResultCache(tempfile.mkdtemp(), min_seconds=0.0)
    >>> with using_cache(c):
    ...     a = lp.noise.white(fs=1.0, nsecs=8, sigma=1.0, seed=1)
    ...     b = lp.noise.white(fs=1.0, nsecs=8, sigma=1.0, seed=1)   # read from the cache
    >>> c.hits, bool((a.y == b.y).all())
    (1, True)
    """

    def __init__(self, cache: ResultCache | str | os.PathLike[str]) -> None:
        self.cache = cache if isinstance(cache, ResultCache) else ResultCache(cache)

    def __enter__(self) -> ResultCache:
        from ..core.registry import set_result_store

        self._previous = set_result_store(self.cache)
        return self.cache

    def __exit__(self, *exc: Any) -> None:
        from ..core.registry import set_result_store

        set_result_store(self._previous)


def _changed_inputs(inputs: Any) -> str | None:
    """The first input file of a kept run whose SHA-256 is not the kept one (or that is gone)."""
    for item in inputs if isinstance(inputs, list) else [None]:
        try:
            path, sha = item
            if file_sha256(path) != sha:
                return str(path)
        except (OSError, TypeError, ValueError):
            return str(item)
    return None
