"""Replay through an executor and a result cache.

Nodes whose result is in the cache are not run, nor is anything upstream of them that no other
node needs. The remaining nodes run in topological order: in this process with the serial
executor, or as one task per node on Dask, where independent branches of the history graph run
in parallel. Tasks carry only the node's operation name, version, canonical parameters, blob
arrays and input ids; a worker reads its inputs from the cache (verified), re-creates the
node, checks that its id is the expected one, runs the registered operation and writes the
result to the cache. The stored objects are then compared with the replayed ones exactly as
:func:`ltpda_py.core.replay.replay_many` does (bit-exact by default).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Any

from ..core.errors import ReplayError
from ..core.history import Node
from ..core.progress import get_logger, progress
from ..core.replay import compare, execute_node, select_output
from .cache import ResultCache
from .executor import Executor, blas_threads, get_executor
from .transport import from_payload, to_payload

__all__ = ["replay_with", "plan"]

log = get_logger("replay")


def plan(roots: list[Node], cache: ResultCache | None) -> tuple[list[Node], set[str]]:
    """Nodes to run (topological order) and the node ids read from the cache instead."""
    cached: set[str] = set()
    needed: dict[str, Node] = {}
    stack = list(roots)
    while stack:
        node = stack.pop()
        if node.id in needed or node.id in cached:
            continue
        if cache is not None and node.id in cache:
            cached.add(node.id)
            continue
        needed[node.id] = node
        stack.extend(p for p, _ in node.inputs)
    order = [n for root in roots for n in root.ancestors() if n.id in needed]
    seen: set[str] = set()
    return [n for n in order if not (n.id in seen or seen.add(n.id))], cached


def _compute_on_worker(node_rec: dict[str, Any], blas_threads: int | None, max_elements: float | None,
                       *inputs: Any) -> dict[str, Any]:
    """Task body on a worker: input payloads → run the node → result payload.

    ``inputs`` are the payloads of the selected outputs of the parent nodes (in input order),
    ``blas_threads`` the driver's BLAS thread count: results are bit-identical to serial
    replay only when the BLAS libraries use the same number of threads.
    """
    from threadpoolctl import threadpool_limits

    selected = [from_payload(p) for p in inputs]
    node = Node(node_rec["op"], node_rec["version"], node_rec["params_json"],
                tuple((x.history.node, sel) for x, (_, sel) in zip(selected, node_rec["inputs"])),
                node_rec["blobs"], id=node_rec["id"])
    with threadpool_limits(limits=blas_threads, user_api="blas"):
        result = execute_node(node, selected, max_elements=max_elements)
    if isinstance(result, tuple):
        raise ReplayError(f"node {node.id[:12]} ({node.op}) returns a tuple; replay it with the serial executor")
    return to_payload(result)


def replay_with(objects: Iterable[Any], *, rtol: float = 0.0, atol: float = 0.0, cache: ResultCache | None = None,
                executor: Executor | str | None = None,
                max_elements: float | None = None) -> list[tuple[Any, Any, str | None]]:
    """Replay several objects through ``executor``, reading and filling ``cache``.

    Parameters
    ----------
    objects : iterable of analysis objects
        Typically the members of a loaded results file.
    rtol, atol : float
        Comparison tolerances (0: bit-exact).
    cache : ResultCache, optional
        Results already computed are read from it (verified) instead of recomputed, and new
        results are written to it. A parallel executor needs one (a temporary cache is used
        if none is given).
    executor : Executor, "serial" or "dask", optional
        Default serial.
    max_elements : float, optional
        Replay limit on a node's estimated output size (see :func:`ltpda_py.core.replay.execute_node`).

    Returns
    -------
    list of (stored, new, difference-or-None), in the order given.
    """
    objs = list(objects)
    ex = get_executor(executor)
    try:
        roots = [o.history.node for o in objs]
        order, cached = plan(roots, cache)
        log.info("replay: %d nodes to run, %d from the cache", len(order), len(cached))
        results = (_run_parallel(order, cache, ex, max_elements) if ex.parallel
                   else _run_serial(order, cache, max_elements))
        out = []
        for o in objs:
            node = o.history.node
            whole = results.get(node.id)
            if whole is None:
                whole = cache.get(node.id) if cache is not None else None
            if whole is None:
                raise ReplayError(f"node {node.id[:12]} ({node.op}): no result after replay")
            new = select_output(whole, o.history.selector, node)
            out.append((o, new, compare(o, new, rtol=rtol, atol=atol)))
        return out
    finally:
        if ex is not executor:
            ex.close()


def _run_serial(order: list[Node], cache: ResultCache | None, max_elements: float | None) -> dict[str, Any]:
    results: dict[str, Any] = {}

    def fetch(node: Node) -> Any:
        if node.id not in results:
            got = cache.get(node.id) if cache is not None else None
            if got is None:
                raise ReplayError(f"node {node.id[:12]} ({node.op}): cached result vanished; replay again")
            results[node.id] = got
        return results[node.id]

    for node in progress(order, desc="replay", unit="node"):
        inputs = [select_output(fetch(p), sel, p) for p, sel in node.inputs]
        start = time.perf_counter()
        result = execute_node(node, inputs, max_elements=max_elements)
        results[node.id] = result
        if cache is not None and not isinstance(result, tuple) and time.perf_counter() - start >= cache.min_seconds:
            cache.put(result)
    return results


def _select_on_worker(payload: dict[str, Any], selector: Any) -> dict[str, Any]:
    """Task body: the payload of one output of a multi-output result (so only it travels on)."""
    whole = from_payload(payload)
    return to_payload(select_output(whole, selector, whole.history.node))


def _run_parallel(order: list[Node], cache: ResultCache | None, ex: Executor,
                  max_elements: float | None) -> dict[str, Any]:
    """One task per node; parents' payloads flow between workers; results come back as objects."""
    handles: dict[str, Any] = {}
    selected: dict[tuple[str, str], Any] = {}
    threads = blas_threads()
    needed_out = {p.id for n in order for p, _ in n.inputs}
    for node in order:
        deps = []
        for p, sel in node.inputs:
            if p.id not in handles:  # read from the cache by the driver, shipped as a payload
                got = cache.get(p.id) if cache is not None else None
                if got is None:
                    raise ReplayError(f"node {p.id[:12]} ({p.op}): cached result vanished; replay again")
                handles[p.id] = to_payload(got)
            if sel is None:
                deps.append(handles[p.id])
            else:
                key = (p.id, repr(sel))
                if key not in selected:
                    selected[key] = ex.submit(_select_on_worker, handles[p.id], sel)
                deps.append(selected[key])
        rec = {"id": node.id, "op": node.op, "version": node.version, "params_json": node.params_json,
               "blobs": dict(node.blobs), "inputs": [[p.id, s] for p, s in node.inputs]}
        handles[node.id] = ex.submit(_compute_on_worker, rec, threads, max_elements, *deps)
    results = {}
    for node in progress(order, desc="replay", unit="node"):
        obj = from_payload(ex.result(handles[node.id]))
        results[node.id] = obj
        if cache is not None and node.id not in needed_out:
            cache.put(obj)
    return results
