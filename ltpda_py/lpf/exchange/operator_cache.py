"""On-disk, content-keyed store of the symmetric exchange operators, shared by processes and runs.

The optics-independent operators of a radiosity mesh (:func:`~.operators.exchange_operators`)
cost seconds to assemble (≈ 2.6 s of CPU for the three refinement levels of a 24 mm mesh) and
are the same for every member of a sweep that varies optics, pressure or heater settings. The
in-process cache shares them within one process; this store shares them between the worker
processes of a Dask sweep, a serial run and later runs. How it works, in order:

1. **Key.** SHA-256 of everything the operators' bits depend on: the mesh (every array of the
   :class:`~.mesh.RadiosityMesh` and of its face grids, the geometry's half size), the
   assembly parameters (``n_prism``, ``n_general``, ``ng``), the *code* (the source text of
   the modules that assemble them: ``lpf/viewfactors/``, the ``lpf`` kernels, the mesh,
   face-pair, fold and operator modules, and this one), the switches those modules read at run
   time (their ``_USE_*`` and ``HAVE_*`` globals), the numpy / scipy / numba / llvmlite
   versions, the CPU (architecture, numba's target CPU, numpy's enabled SIMD features), the
   BLAS library and its thread count. Any change of any of them is another key: the store
   never needs invalidating by hand.
2. **Read, verified.** An entry is one file ``<key>.ops``: a line with the SHA-256 of the rest,
   a JSON header (format, the key and what it was made of, the array names, dtypes and shapes)
   and the raw bytes of the arrays. Reading re-hashes all of it and checks the header's key;
   an entry that fails any check (truncated, flipped bytes, another key's file) is deleted and
   recomputed, never used. A verified read gives the same bits the assembly gives (the arrays
   are stored raw, in their C order).
3. **Write, atomic.** A new entry is written to a temporary file in the store's folder and
   renamed onto its name (``os.replace``), so concurrent writers and readers never see a
   partial file; the last of two identical writes wins.
4. **Build once.** A process about to assemble an entry takes an exclusive ``flock`` on
   ``<key>.lock``; another process that needs the same entry waits for it and reads the
   result instead of assembling it too. :func:`prefetch` builds the missing entries of
   several meshes largest first and skips those another process is building, so two workers
   that start together split the levels between them.
5. **Bounded.** After each write the least recently used entries (by modification time, which
   a read refreshes) are deleted until the store holds at most ``LTPDA_OPERATOR_CACHE_BYTES``
   (default 4 GiB). Sizes (format 2: ``M`` and ``Q`` of a block in one array): 49 MB for the
   three levels of a 24 mm mesh, 286 MB for the default 12 mm mesh (the blocks grow as the
   square of the patch count).

Where: ``$LTPDA_OPERATOR_CACHE`` if set (``off``, ``0`` or ``none`` switch the store off),
else ``$XDG_CACHE_HOME/ltpda_py/operators`` (``~/.cache/ltpda_py/operators``). Only
``solver="symmetric"`` grid assemblies are stored (the full dense matrix is for checks and far
larger). A store that cannot be read or written (read-only, full disk) costs a warning and the
assembly, never a result.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import sys
import tempfile
import time
import weakref
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...core.progress import get_logger

__all__ = ["cache_dir", "max_bytes", "operator_key", "fetch", "prefetch", "load", "store"]

log = get_logger("lpf.operator_cache")

FORMAT = "ltpda_py.exchange-operators/2"
_MAGIC = b"LTPDA-EXOPS/1 "
ENV_DIR = "LTPDA_OPERATOR_CACHE"
ENV_BYTES = "LTPDA_OPERATOR_CACHE_BYTES"
DEFAULT_MAX_BYTES = 4 * 2**30
_OFF = ("", "0", "off", "none", "false", "no")
#: seconds a process waits for another one's build before it builds the entry itself
WAIT_SECONDS = 900.0
_HEADER_MAX = 1 << 20

_LPF = Path(__file__).resolve().parents[1]
#: the source files whose text is part of the key (the code that assembles the operators)
_SOURCES = ("viewfactors/*.py", "_*.py", "geometry.py", "exchange/operators.py", "exchange/face_pairs.py",
            "exchange/mesh.py", "exchange/symmetry.py", "exchange/_fold_kernel.py", "exchange/operator_cache.py")


def cache_dir() -> Path | None:
    """The store's folder, or None when it is switched off (``LTPDA_OPERATOR_CACHE=off``)."""
    value = os.environ.get(ENV_DIR)
    if value is None:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        return Path(base) / "ltpda_py" / "operators"
    if value.strip().lower() in _OFF:
        return None
    return Path(value).expanduser()


def max_bytes() -> int:
    """Size bound of the store, bytes (``LTPDA_OPERATOR_CACHE_BYTES``, default 4 GiB)."""
    value = os.environ.get(ENV_BYTES)
    try:
        return int(float(value)) if value else DEFAULT_MAX_BYTES
    except ValueError:
        log.warning("%s=%r is not a number of bytes; using %d", ENV_BYTES, value, DEFAULT_MAX_BYTES)
        return DEFAULT_MAX_BYTES


# ------------------------------------------------------------------------------------ key
_CODE: str | None = None


def _code_digest() -> str:
    """SHA-256 over the path and text of every source file in :data:`_SOURCES` (once per process)."""
    global _CODE
    if _CODE is None:
        h = hashlib.sha256()
        for path in sorted({p for pattern in _SOURCES for p in _LPF.glob(pattern)}):
            h.update(str(path.relative_to(_LPF)).encode() + b"\0" + path.read_bytes() + b"\0")
        _CODE = h.hexdigest()
    return _CODE


def _switches() -> dict[str, Any]:
    """The run-time switches (``_USE_*``, ``HAVE_*`` globals) of the loaded assembly modules."""
    out: dict[str, Any] = {}
    for name, mod in sorted(list(sys.modules.items())):
        if mod is None or not (name.startswith("ltpda_py.lpf.viewfactors") or name.startswith("ltpda_py.lpf._")
                               or name.startswith("ltpda_py.lpf.exchange.")):
            continue
        for attr, value in vars(mod).items():
            if (attr.startswith("_USE_") or attr.startswith("HAVE_")) and isinstance(value, bool | int):
                out[f"{name}.{attr}"] = value
    return out


_STATIC: dict[str, Any] | None = None
_BLAS: Any = None


def _platform() -> dict[str, Any]:
    """Library versions, CPU and BLAS (with its current thread count): what the same code may
    round differently on."""
    global _STATIC, _BLAS
    if _STATIC is None:
        import scipy
        from threadpoolctl import ThreadpoolController

        static: dict[str, Any] = {"python": sys.version.split()[0], "numpy": np.__version__,
                                  "scipy": scipy.__version__, "machine": platform.machine(),
                                  "numba_cpu": os.environ.get("NUMBA_CPU_NAME")}
        try:
            from numpy._core._multiarray_umath import __cpu_features__ as features
        except ImportError:  # pragma: no cover - numpy < 2
            features = {}
        static["numpy_simd"] = sorted(k for k, v in features.items() if v)
        try:
            import llvmlite
            import llvmlite.binding as llvm
            import numba

            static.update(numba=numba.__version__, llvmlite=llvmlite.__version__, cpu=llvm.get_host_cpu_name())
        except ImportError:  # pragma: no cover - without numba the numpy paths run (a switch in the key)
            pass
        _BLAS = ThreadpoolController().select(user_api="blas")
        _STATIC = static
    blas = sorted((i.get("internal_api"), i.get("version"), i.get("architecture"), i.get("num_threads"))
                  for i in _BLAS.info())
    return {**_STATIC, "blas": blas}


_MESH_DIGESTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _mesh_digest(mesh: Any) -> str:
    """SHA-256 of every array of the mesh and of its face grids (once per mesh object: they
    are read-only)."""
    hit = _MESH_DIGESTS.get(mesh)
    if hit is not None:
        return hit
    h = hashlib.sha256()

    def add(label: str, arr: Any) -> None:
        a = np.ascontiguousarray(arr)
        h.update(f"{label}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())

    add("half", np.float64(mesh.geometry.half))
    for name in ("lo", "hi", "normal", "centre", "area", "is_tm", "facet", "mirror", "reps", "face_start"):
        add(name, getattr(mesh, name))
    for k, g in enumerate(mesh.grids):
        add(f"grid{k}", np.array([g.axis, g.plane, g.nsign], dtype=np.float64))
        add(f"grid{k}.bu", g.bu)
        add(f"grid{k}.bv", g.bv)
    _MESH_DIGESTS[mesh] = out = h.hexdigest()
    return out


def operator_key(mesh: Any, n_prism: int, n_general: int, ng: int,
                 edge_crossings: bool = False, opposite_once: bool = False) -> tuple[str, dict[str, Any]]:
    """The store key of the symmetric operators of ``mesh`` and what it was made of."""
    made_of = {"format": FORMAT, "solver": "symmetric", "n_prism": int(n_prism), "n_general": int(n_general),
               "edge_crossings": bool(edge_crossings), "opposite_once": bool(opposite_once),
               "ng": int(ng), "mesh": _mesh_digest(mesh), "mesh_size": int(mesh.size),
               "mesh_params": [float(mesh.h), mesh.grading, int(mesh.level), int(mesh.refine)],
               "code": _code_digest(), "switches": _switches(), "platform": _platform()}
    key = hashlib.sha256(json.dumps(made_of, sort_keys=True).encode()).hexdigest()
    return key, made_of


# ------------------------------------------------------------------------- read / write
def _arrays(ops: Any) -> dict[str, np.ndarray]:
    arrays = {"W": ops.W, "AE": ops.blocks["AE"], "AT": ops.blocks["AT"], "cT": ops.blocks["cT"]}
    for c, blk in ops.blocks.items():
        if isinstance(blk, dict):
            for name, arr in blk.items():
                arrays[f"{name}{c}"] = arr
    return arrays


def store(root: Path, key: str, made_of: dict[str, Any], ops: Any) -> Path | None:
    """Write the operators as entry ``key`` (atomic); returns its path, or None if not stored."""
    arrays = _arrays(ops)
    if not all(a.flags.c_contiguous and a.dtype == np.float64 for a in arrays.values()):
        log.warning("operator store: arrays not float64 in C order; entry %s not written", key[:12])
        return None
    header = {"format": FORMAT, "key": key, "made_of": made_of, "raw_closure_error": float(ops.raw_closure_error).hex(),
              "chis": [c for c in ops.blocks if not isinstance(c, str)], "timings": dict(ops.timings),
              "arrays": [[name, a.dtype.str, list(a.shape)] for name, a in arrays.items()]}
    head = json.dumps(header, sort_keys=True).encode() + b"\n"
    size = len(head) + sum(a.nbytes for a in arrays.values())
    if size > max_bytes():
        return None
    h = hashlib.sha256(head)
    for a in arrays.values():
        h.update(memoryview(a).cast("B"))
    root.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=root, prefix=".tmp-", suffix=".ops")
    try:
        with contextlib.suppress(OSError):
            os.fchmod(fd, 0o644)  # readable by whoever shares the folder (mkstemp gives 0600)
        with os.fdopen(fd, "wb") as f:
            f.write(_MAGIC + h.hexdigest().encode() + b"\n" + head)
            for a in arrays.values():
                f.write(memoryview(a).cast("B"))
        path = root / f"{key}.ops"
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _evict(root, keep=path)
    return path


class _Damaged(Exception):
    pass


def _read(path: Path, key: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    with open(path, "rb") as f:
        first = f.readline(len(_MAGIC) + 66)
        if not (first.startswith(_MAGIC) and first.endswith(b"\n") and len(first) == len(_MAGIC) + 65):
            raise _Damaged("not an operator-store entry")
        digest = first[len(_MAGIC):-1].decode("ascii", "replace")
        head = f.readline(_HEADER_MAX)
        if not head.endswith(b"\n"):
            raise _Damaged("truncated header")
        h = hashlib.sha256(head)
        header = json.loads(head)
        if header.get("format") != FORMAT or header.get("key") != key:
            raise _Damaged(f"holds {str(header.get('key'))[:12]}, not {key[:12]}")
        specs = [(name, np.dtype(dtype), tuple(int(n) for n in shape)) for name, dtype, shape in header["arrays"]]
        if any(dtype != np.float64 or min(shape, default=0) < 0 for _, dtype, shape in specs):
            raise _Damaged("unexpected array type")
        expected = len(first) + len(head) + sum(8 * int(np.prod(shape)) for _, _, shape in specs)
        if os.fstat(f.fileno()).st_size != expected:
            raise _Damaged("wrong size")
        arrays = {}
        for name, dtype, shape in specs:
            a = np.empty(shape, dtype=dtype)
            view = memoryview(a).cast("B")
            if a.nbytes and f.readinto(view) != a.nbytes:
                raise _Damaged("truncated")
            h.update(view)
            arrays[name] = a
        if f.read(1):
            raise _Damaged("trailing bytes")
    if h.hexdigest() != digest:
        raise _Damaged("content hash mismatch")
    return header, arrays


def load(root: Path, key: str, mesh: Any) -> Any:
    """The verified operators of entry ``key`` on ``mesh``, or None (missing or damaged: deleted)."""
    from .operators import ExchangeOperators

    path = root / f"{key}.ops"
    t0 = time.perf_counter()
    try:
        header, arrays = _read(path, key)
    except FileNotFoundError:
        return None
    except (_Damaged, OSError, ValueError, KeyError, TypeError) as exc:
        log.warning("operator store: entry %s is damaged (%s); deleted, recomputing", key[:12], exc)
        with contextlib.suppress(OSError):
            path.unlink()
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: evicted last
    # the read-only flags of the assembly: W and the per-character blocks (AE, AT, cT are not)
    arrays["W"].flags.writeable = False
    blocks: dict[Any, Any] = {"AE": arrays["AE"], "AT": arrays["AT"], "cT": arrays["cT"]}
    for c in header["chis"]:
        blocks[c] = {name: arrays[f"{name}{c}"] for name in ("MQ", "Qd", "P")}
        for arr in blocks[c].values():
            arr.flags.writeable = False
    timings = {**header["timings"], "load": time.perf_counter() - t0}
    return ExchangeOperators(mesh=mesh, rows=mesh.reps[: mesh.n_rep_eh], F=None, W=arrays["W"],
                             raw_closure_error=float.fromhex(header["raw_closure_error"]), solver="symmetric",
                             blocks=blocks, timings=timings)


def _evict(root: Path, keep: Path) -> None:
    """Delete the least recently used entries until the store is within :func:`max_bytes`
    (and temporary files of writers that died more than an hour ago)."""
    entries = []
    now = time.time()
    for p in root.iterdir():
        try:
            st = p.stat()
        except OSError:
            continue
        if p.name.startswith(".tmp-") and now - st.st_mtime > 3600:
            with contextlib.suppress(OSError):
                p.unlink()
        elif p.suffix == ".ops" and not p.name.startswith("."):
            entries.append((st.st_mtime, st.st_size, p))
    total, limit = sum(e[1] for e in entries), max_bytes()
    for _, size, p in sorted(entries, key=lambda e: e[0]):
        if total <= limit:
            break
        if p != keep:
            with contextlib.suppress(OSError):
                p.unlink()
                total -= size


# ------------------------------------------------------------------------------- claims
@contextlib.contextmanager
def _claim(root: Path, key: str, wait: bool) -> Iterator[bool]:
    """Hold the exclusive build claim of ``key`` (``flock`` on ``<key>.lock``); yields whether
    it is held. ``wait``: wait up to :data:`WAIT_SECONDS` for another holder (then yield False).
    Where file locks do not work, yields True at once (every process builds for itself)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on POSIX
        yield True
        return
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd = os.open(root / f"{key}.lock", os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield True
        return
    held = False
    try:
        deadline = time.monotonic() + (WAIT_SECONDS if wait else 0.0)
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                held = True
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    break
                time.sleep(0.05)
            except OSError:  # locking not supported here (some network file systems)
                held = True
                break
        yield held
    finally:
        if held:
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def fetch(mesh: Any, n_prism: int, n_general: int, ng: int, build: Callable[[], Any], *,
          edge_crossings: bool = False, opposite_once: bool = False) -> Any:
    """The symmetric operators of ``mesh``: from the store, else ``build()`` (once across
    processes) and stored. Without a store (switched off), just ``build()``."""
    root = cache_dir()
    if root is None:
        return build()
    try:
        key, made_of = operator_key(mesh, n_prism, n_general, ng, edge_crossings, opposite_once)
        ops = load(root, key, mesh)
        if ops is not None:
            return ops
        with _claim(root, key, wait=True) as held:
            ops = load(root, key, mesh) if held else None  # built by another process meanwhile
            if ops is None:
                ops = build()
                store(root, key, made_of, ops)
        return ops
    except OSError as exc:
        log.warning("operator store %s unusable (%s); assembling in this process", root, exc)
        return build()


def prefetch(meshes: Sequence[Any], solver: str = "symmetric", edge_crossings: bool = False,
             **assembly: Any) -> None:
    """Make sure the store holds the symmetric operators of every mesh that
    ``exchange_operators(mesh, solver, edge_crossings=edge_crossings, **assembly)`` returns
    (``assembly``: its ``ng`` and ``opposite_once``, else their defaults): the missing
    ones are assembled here, largest first, except those another process is assembling right
    now (it stores them; :func:`fetch` then waits for them). Two processes that start together
    thus split the work. No-op without a store or for another solver."""
    import inspect

    from .operators import exchange_operators

    unknown = sorted(set(assembly) - {"ng", "opposite_once"})
    if unknown:
        raise TypeError(f"prefetch: unknown assembly keywords {unknown}; expected 'ng', 'opposite_once'")
    root = cache_dir()
    if root is None or solver != "symmetric":
        return
    defaults = inspect.signature(exchange_operators).parameters
    n_prism, n_general = (defaults[k].default for k in ("n_prism", "n_general"))
    ng = assembly.get("ng", defaults["ng"].default)
    opposite_once = assembly.get("opposite_once", defaults["opposite_once"].default)
    try:
        for mesh in sorted(meshes, key=lambda m: m.size, reverse=True):
            key, _ = operator_key(mesh, n_prism, n_general, ng, edge_crossings, opposite_once)
            if (root / f"{key}.ops").exists():
                continue
            with _claim(root, key, wait=False) as free:
                pass
            if free:  # nobody is building it: build it now (fetch claims it again)
                # the caller's very call: one in-process cache entry
                exchange_operators(mesh, solver, edge_crossings=edge_crossings, **assembly)
    except OSError as exc:
        log.warning("operator store %s unusable (%s)", root, exc)
