"""Benchmark: LPF radiation-pressure and radiometer gain matrices — time and convergence.

Usage: ``python benchmarks/bench_lpf_gains.py [--no-reference] [--no-baseline] [--no-peer]
[--first-run] [--one-thread N]``

The BLAS kernels: it prints the OpenBLAS kernels it runs (threadpoolctl) and, where the
environment forces them with ``OPENBLAS_CORETYPE`` (the project machine sets ``Haswell`` for
older OpenBLAS builds, and its README says to unset it, with ``OPENBLAS_L2_SIZE``, in a
benchmark command alone), the kernels this CPU gets without it. The figures of
docs/performance.md are measured as a user's machine runs them:
``env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python benchmarks/bench_lpf_gains.py …``
(tests and CI keep the environment: the gains' last bits depend on the BLAS kernels, and the
regression fingerprints were recorded with them).

Prints, for the default 48-facet geometry, with a cold operator cache each time:

1. **Default** (what ``radiation_pressure_gains`` / ``radiometer_gains`` / the pipeline use):
   both effects' 6 × 48 gain matrices, Richardson-extrapolated over the refinements
   M = 2, 3, 4 of the 12 mm graded base mesh; wall and CPU time (operators shared by both
   effects), against the 2 s target.
   **Peer in the same run** (``--no-peer`` skips it): the same gains with the array code of
   0.1.x (shadow split quadrature and block folding in numpy, the compiled split and fold
   kernels switched off), timed alternately with the default (2 rounds each); the gains must
   agree bit for bit (correctness assertion) and the ratio of the best times is printed.
   Also in the same rounds, four times like the default: the scheme of ``lpf.force_block``
   version 3 (every level assembled, ``economy=False``), the default until session 14; its gains must be those of
   ``gain_matrix(version=3)`` bit for bit and differ from the default's by less than 1e-5 of
   the largest entry (docs/performance.md, session 14).
2. **Reference** (``--no-reference`` skips it; a few minutes): the same extrapolation from
   M = 4, 5, 6 (meshes up to 2.25× finer per axis). The convergence of the default is
   ``max|G − G_ref| / max|G_ref|`` over the force rows and over the torque rows, and the
   same in the Frobenius norm of each block. The
   agreement of the two extrapolations, and of the finest single level with both, is
   printed, so that the reference's own uncertainty is visible.
3. **Straightforward method we started from** (``--no-baseline`` skips it): a uniform
   4 mm mesh, pair-by-pair assembly and one dense solve of the full radiosity system per
   effect, its time and its error against the reference.
4. The textbook uniform-radiosity-per-temperature-facet result and its error.
5. **First run** (``--first-run``): in a child process with an empty numba cache
   (``NUMBA_CACHE_DIR`` a fresh temporary directory), the seconds numba spends compiling the
   view-factor kernels the gains need (numba's ``numba:compile`` events) and the wall time of
   the first operators; then the same in a second child with that cache filled.  Both
   children compute the coarse gains and must agree bit for bit (correctness assertion).
6. **One thread** (``--one-thread N``): N alternating runs each of the default (version 4) and
   version 3's scheme with one assembly thread and one solve worker, so that the CPU time is
   the work and not the host's scheduling; both must give their version's gains bit for bit.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from _blas import blas_kernels  # benchmarks/_blas.py

from ltpda_py.lpf import exchange
from ltpda_py.lpf.geometry import Geometry

# the on-disk exchange-operator store (lpf/exchange/operator_cache.py) is off unless the caller
# sets LTPDA_OPERATOR_CACHE: what is timed here is the computation, not a read of stored operators
# (child processes inherit it)
os.environ.setdefault("LTPDA_OPERATOR_CACHE", "off")


def _cold(fn, *a, **k):
    exchange.exchange_operators.cache_clear()
    exchange.build_mesh.cache_clear()
    t = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t


def _default_gains(g, compiled: bool = True, scheme: tuple[str, bool, bool] | None = None):
    """Both effects' default gains, cold operator cache; ``compiled=False``: the 0.1.x array
    code (numpy split quadrature and folding); ``scheme``: ``(grading, edge_crossings,
    economy)`` (:data:`ltpda_py.lpf.forces.SCHEMES`) instead of the defaults.  Returns
    ``(rp, rm), wall, cpu``."""
    from ltpda_py.lpf.exchange import operators
    from ltpda_py.lpf.viewfactors import grid_obstruction

    old = grid_obstruction._USE_SPLIT_KERNEL, operators._USE_FOLD_KERNEL
    grid_obstruction._USE_SPLIT_KERNEL = operators._USE_FOLD_KERNEL = compiled
    try:
        c = time.process_time()
        kw = {} if scheme is None else {"grading": scheme[0], "edge_crossings": scheme[1], "economy": scheme[2]}
        out, wall = _cold(lambda: (exchange.radiation_pressure_gains(g, **kw), exchange.radiometer_gains(g, **kw)))
        return out, wall, time.process_time() - c
    finally:
        grid_obstruction._USE_SPLIT_KERNEL, operators._USE_FOLD_KERNEL = old


def one_thread(g, rounds: int) -> dict[str, float]:
    """Both effects' default gains (version 4) and version 3's, alternating, with one assembly
    thread and one solve worker: the CPU time is the work, whatever the other threads of the
    machine do. Prints the min and median CPU seconds of each; their gains must be
    ``gain_matrix(version=...)``'s bit for bit."""
    from ltpda_py.lpf.exchange import face_pairs, operators, solve
    from ltpda_py.lpf.forces import SCHEMES, gain_matrix

    saved = face_pairs._ASSEMBLY_THREADS, operators.max_workers, solve.max_workers
    face_pairs._ASSEMBLY_THREADS = 1
    operators.max_workers = solve.max_workers = lambda: 1
    cpu: dict[int, list[float]] = {4: [], 3: []}
    try:
        for _ in range(rounds):
            for version in (4, 3):
                (rp, rm), _, c = _default_gains(g, True, SCHEMES[version])
                assert np.array_equal(rp, gain_matrix("radiation_pressure", version=version))
                assert np.array_equal(rm, gain_matrix("radiometer", version=version))
                cpu[version].append(c)
    finally:
        face_pairs._ASSEMBLY_THREADS, operators.max_workers, solve.max_workers = saved
    for version, cs in cpu.items():
        print(f"one thread, version {version}: CPU min {min(cs):.2f} s, median {float(np.median(cs)):.2f} s "
              f"({', '.join(f'{c:.2f}' for c in cs)})")
    print(f"one thread: version 4 / version 3 CPU, min {min(cpu[4]) / min(cpu[3]):.3f}, median "
          f"{float(np.median(cpu[4])) / float(np.median(cpu[3])):.3f}")
    return {"one_thread_v4_cpu": min(cpu[4]), "one_thread_v3_cpu": min(cpu[3])}


def _both_estimates(g, h, levels):
    return (exchange.gain_estimate("radiation_pressure", g, h, levels=levels),
            exchange.gain_estimate("radiometer", g, h, levels=levels))


_FIRST_RUN_CHILD = r"""
import json, time
import numpy as np
from numba.core import event
from ltpda_py.lpf import exchange
from ltpda_py.lpf.geometry import Geometry
with event.install_recorder("numba:compile") as rec:
    t = time.perf_counter()
    g = exchange.radiation_pressure_gains(Geometry(), extrapolate=False)
    wall = time.perf_counter() - t
depth, total = 0, 0.0
for ts, ev in rec.buffer:  # top-level compile intervals only (nested ones are inside them)
    if ev.is_start:
        depth += 1
        if depth == 1:
            t0 = ts
    else:
        depth -= 1
        if depth == 0:
            total += ts - t0
print(json.dumps({"compile": total, "wall": wall, "gains": g.tobytes().hex()}))
"""


def first_run() -> dict[str, float]:
    """Numba compile seconds of the gains' kernels with an empty cache, then a filled one."""
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    res = []
    with tempfile.TemporaryDirectory() as cache:
        env["NUMBA_CACHE_DIR"] = cache
        for _ in range(2):
            p = subprocess.run([sys.executable, "-c", _FIRST_RUN_CHILD], env=env, check=True,
                               capture_output=True, text=True)
            res.append(json.loads(p.stdout.strip().splitlines()[-1]))
    assert res[0]["gains"] == res[1]["gains"], "gains differ between cold and warm numba cache"
    print(f"first run (empty numba cache): {res[0]['compile']:.2f} s of compilation, first "
          f"gains (M = 1) {res[0]['wall']:.2f} s; with the cache filled: "
          f"{res[1]['compile']:.2f} s, {res[1]['wall']:.2f} s   target <= 5 s of compilation")
    return {"compile_cold": res[0]["compile"], "compile_warm": res[1]["compile"]}


def _fmt(rel):
    return f"forces {rel[0]:.1e}, torques {rel[1]:.1e}"


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-reference", action="store_true")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--no-peer", action="store_true",
                    help="skip the same-run timing of the 0.1.x array code")
    ap.add_argument("--one-thread", type=int, default=0, metavar="N",
                    help="also N alternating runs each of versions 4 and 3 on one thread (CPU time = work)")
    ap.add_argument("--first-run", action="store_true",
                    help="also measure numba compilation with an empty cache (child processes)")
    args = ap.parse_args(argv)
    g = Geometry()
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (shared machine)")
    print(blas_kernels())
    out: dict[str, float] = {}
    if args.first_run:
        out.update(first_run())
    if args.one_thread:
        out.update(one_thread(g, args.one_thread))

    exchange.radiation_pressure_gains(g, mesh=0.024, extrapolate=False)  # compile / load kernels
    # the first full run of the process (its first large allocations; "warm" is from the second)
    (rp, rm), t_first, _ = _default_gains(g)
    print(f"first full run in this process: {t_first:.2f} s wall")
    (rp, rm), t_def, c_def = _default_gains(g)
    sizes = [exchange.build_mesh(g, exchange.DEFAULT_H, refine=k).size for k in exchange.DEFAULT_LEVELS]
    if not args.no_peer:
        from ltpda_py.lpf.forces import SCHEMES, gain_matrix

        walls, cpus = {True: [t_def], False: [], "v3": []}, {True: [c_def], False: [], "v3": []}
        v3 = None
        for mode in (False, "v3", True, False, "v3", True, "v3", True, "v3"):  # 4 runs each of v4, v3
            if mode == "v3":
                v3, t, c = _default_gains(g, True, SCHEMES[3])
            else:
                (p_rp, p_rm), t, c = _default_gains(g, mode)
                assert np.array_equal(p_rp, rp) and np.array_equal(p_rm, rm), \
                    "compiled and array code give different gains"
            walls[mode].append(t)
            cpus[mode].append(c)
        t_def, c_def = min(walls[True]), min(cpus[True])
        print(f"default runs (wall): {', '.join(f'{t:.2f}' for t in walls[True])} s; median "
              f"{float(np.median(walls[True])):.2f} s")
        t_peer, c_peer = min(walls[False]), min(cpus[False])
        print(f"0.1.x array code (peer, same run): {t_peer:.1f} s wall, {c_peer:.1f} s CPU; the "
              f"same gains bit for bit")
        assert np.array_equal(v3[0], gain_matrix("radiation_pressure", version=3)), "not version 3's gains"
        assert np.array_equal(v3[1], gain_matrix("radiometer", version=3)), "not version 3's gains"
        d_v3 = max(float(np.abs(a - b).max() / np.abs(a).max()) for a, b in zip(v3, (rp, rm), strict=True))
        assert d_v3 < 1e-5, d_v3
        print(f"scheme of lpf.force_block version 3 (every level assembled; same run): runs "
              f"{', '.join(f'{t:.2f}' for t in walls['v3'])} s wall, best {min(cpus['v3']):.1f} s CPU; its "
              f"gains differ from the default's by {d_v3:.1e} of the largest entry")
        out["peer_seconds"] = t_peer
        out["v3_seconds"] = min(walls["v3"])
    print(f"default, both effects: {t_def:.1f} s wall, {c_def:.1f} s CPU (levels M = "
          f"{exchange.DEFAULT_LEVELS} of h = {exchange.DEFAULT_H * 1e3:.0f} mm: {sizes} sub-patches; "
          f"load {os.getloadavg()[0]:.1f})   target <= 2 s warm: {t_def / 2.0:.1f}x the target")
    if not args.no_peer:
        print(f"  speed-up vs the array code: {t_peer / t_def:.2f}x wall, {c_peer / c_def:.2f}x CPU; "
              f"vs version 3's scheme {out['v3_seconds'] / t_def:.2f}x wall")
    out["default_seconds"] = t_def

    if not args.no_reference:
        (ref_rp, ref_rm), t_ref = _cold(_both_estimates, g, exchange.DEFAULT_H, (4, 5, 6))
        (d_rp, d_rm), _ = _cold(_both_estimates, g, exchange.DEFAULT_H, exchange.DEFAULT_LEVELS)
        assert np.array_equal(d_rp.gains, rp) and np.array_equal(d_rm.gains, rm)
        print(f"reference M = (4, 5, 6): {t_ref:.0f} s ({[int(n) for n in ref_rp.sizes]} sub-patches)")
        for name, dflt, ref in (("radiation pressure", d_rp, ref_rp), ("radiometer", d_rm, ref_rm)):
            conv = exchange._rel(dflt.gains - ref.gains, ref.gains)
            finest = exchange._rel(ref.levels[-1] - ref.gains, ref.gains)
            d = dflt.gains - ref.gains
            fro = (np.linalg.norm(d[:3]) / np.linalg.norm(ref.gains[:3]),
                   np.linalg.norm(d[3:]) / np.linalg.norm(ref.gains[3:]))
            print(f"  {name}: default vs reference, max entry error / max entry: {_fmt(conv)}; "
                  f"Frobenius: {_fmt(fro)}   (target 1e-4)")
            print(f"    finest single level (M = 6) vs reference: {_fmt(finest)}; observed order "
                  f"{ref.order:.2f}; conservative estimate of the default: {_fmt(dflt.rel_error)}")
            out[f"{name}_forces"], out[f"{name}_torques"] = conv
        i0 = g.facets().index("EH+X_00")
        print(f"  F_x(EH+X_00) radiation pressure: default {rp[0, i0]:.6e}, reference "
              f"{ref_rp.gains[0, i0]:.6e} N/K")
    else:
        ref_rp = ref_rm = None

    if not args.no_baseline:
        def straightforward():
            m = exchange.build_mesh(g, 4e-3, "uniform")
            ops = exchange.exchange_operators(m, "full", assembly="pairwise")
            return (exchange.exchange_gains(ops, *exchange._rp_params()),
                    exchange.exchange_gains(ops, *exchange._rm_params()))

        (b_rp, b_rm), t_base = _cold(straightforward)
        n_base = exchange.build_mesh(g, 4e-3, "uniform").size
        print(f"straightforward (uniform 4 mm mesh, {n_base} sub-patches, pairwise assembly, dense "
              f"solve): {t_base:.1f} s = {t_base / t_def:.1f}x the default's time")
        if ref_rp is not None:
            print(f"  radiation pressure vs reference: {_fmt(exchange._rel(b_rp - ref_rp.gains, ref_rp.gains))}; "
                  f"radiometer: {_fmt(exchange._rel(b_rm - ref_rm.gains, ref_rm.gains))}")
        out["baseline_seconds"] = t_base

    uni, t_uni = _cold(exchange.radiation_pressure_gains, g, mesh=8e-3, grading="uniform", uniform_facets=True)
    target = ref_rp.gains if ref_rp is not None else rp
    print(f"textbook uniform radiosity per temperature facet: {t_uni:.1f} s, error "
          f"{_fmt(exchange._rel(uni - target, target))}")
    return out


if __name__ == "__main__":
    main()
