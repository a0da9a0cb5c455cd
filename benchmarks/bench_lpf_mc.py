"""Benchmark: Monte-Carlo check of the LPF gains, compiled (numba) engine vs the numpy engine.

For the default 48-facet geometry (mirror symmetry on: 6 facets traced, the others by mirroring)
and both effects — radiation pressure with the paper's Table-2 optics (ρ_EH = 0.95,
ρ_TM = 0.98, ≈ 27 surface hits per ray) and the radiometer effect (ρ = 0.8, ≈ 5 hits):

1. the JIT cost of the numba kernel: the first call in this process (loads numba's on-disk
   cache, or compiles if there is none) and a fresh compile of the same kernel without cache;
2. the numba engine at ``--rays`` rays per emitting facet (default 1e6);
3. the numpy engine ("the straightforward method we started from") at ``--numpy-rays`` rays
   per facet (default 1e5) on the same traced facets, extrapolated linearly to ``--rays``
   (time is proportional to the number of rays), and the ratio of the two;
4. the agreement of the two engines (different random streams): max |Δ| / combined standard
   error over all gain entries of the traced facets.

``--no-symmetry`` also times the numba engine tracing all 48 facets individually.

Run from the repository root: ``python benchmarks/bench_lpf_mc.py`` (options ``--rays N
--numpy-rays N --no-symmetry --no-compile``), after ``pip install -e .``.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

from ltpda_py.lpf import exchange
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.lpf.montecarlo import MonteCarloGains, radiation_pressure_gains_mc, radiometer_gains_mc


def _timed(fn: Callable[[], MonteCarloGains]) -> tuple[MonteCarloGains, float]:
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def _fresh_compile_seconds() -> float:
    """Compile the transport kernel from scratch (no cache) and run it on 2 rays."""
    import numba

    from ltpda_py.lpf import _mc_kernel as kern

    fresh = numba.njit(parallel=True, fastmath=False, error_model="numpy", cache=False)(kern.trace_facets.py_func)
    g = Geometry()
    t = g.facets()
    lo, hi = t.corners()
    t0 = time.perf_counter()
    fresh(lo[:1].copy(), hi[:1].copy(), t.axis[:1].astype(np.int64), t.normal[:1, t.axis[0]].copy(),
          np.array([False]), 2, np.zeros(1, np.int64), np.zeros(1, np.int64), kern.chunk_states(0, 0, 1),
          np.asarray(g.eh_half, float), g.half, 0.5, 0.5, 10)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=float, default=1e6, help="rays per emitting facet, numba engine")
    ap.add_argument("--numpy-rays", type=float, default=1e5, help="rays per facet, numpy engine")
    ap.add_argument("--no-symmetry", action="store_true", help="also trace all 48 facets (numba)")
    ap.add_argument("--no-compile", action="store_true", help="skip the fresh (uncached) compile")
    args = ap.parse_args(argv)
    rays, np_rays = int(args.rays), int(args.numpy_rays)
    g = Geometry()
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (shared machine)")

    t0 = time.perf_counter()
    import numba

    t_import = time.perf_counter() - t0
    _, t_first = _timed(lambda: radiometer_gains_mc(g, n_rays=2, facets=[0], engine="numba"))
    from ltpda_py.lpf import _mc_kernel as kern

    st = kern.trace_facets.stats
    how = "cache load" if st.cache_hits else "compile (no cache yet)"
    print(f"numba {numba.__version__}, {numba.get_num_threads()} threads, chunks of {kern.CHUNK} rays")
    print(f"JIT: import numba {t_import:.2f} s; first call {t_first:.2f} s ({how})", end="")
    if args.no_compile:
        print()
    else:
        print(f"; fresh compile without cache {_fresh_compile_seconds():.1f} s")

    effects = {
        "radiation pressure": lambda **k: radiation_pressure_gains_mc(g, seed=2024, **k),
        "radiometer": lambda **k: radiometer_gains_mc(g, seed=2024, **k),
    }
    rows = []
    out: dict[str, float] = {}
    for name, fn in effects.items():
        fast, t_fast = _timed(lambda fn=fn: fn(n_rays=rays, engine="numba"))
        slow, t_slow = _timed(lambda fn=fn: fn(n_rays=np_rays, engine="numpy"))
        t_slow_x = t_slow * rays / np_rays
        cols = fast.traced
        sig = np.hypot(fast.stderr[:, cols], slow.stderr[:, cols])
        z = float(np.max(np.abs(fast.gains[:, cols] - slow.gains[:, cols]) / sig))
        hits = fast.mean_bounces * rays * cols.size
        ns_hit = t_fast * numba.get_num_threads() / hits * 1e9
        rows.append((name, "numba", rays, cols.size, t_fast, fast.mean_bounces, f"{ns_hit:.0f}", ""))
        rows.append((name, "numpy", np_rays, cols.size, t_slow, slow.mean_bounces, "", ""))
        rows.append((name, f"numpy -> {rays:.0e} (x{rays / np_rays:g}, extrapolated)", rays, cols.size,
                     t_slow_x, slow.mean_bounces, "", f"{t_slow_x / t_fast:.1f}x"))
        out[f"{name} numba"] = t_fast
        out[f"{name} numpy extrapolated"] = t_slow_x
        out[f"{name} z"] = z
        if args.no_symmetry:
            full, t_full = _timed(lambda fn=fn: fn(n_rays=rays, engine="numba", symmetry=False))
            ns_full = t_full * numba.get_num_threads() / (full.mean_bounces * rays * full.traced.size) * 1e9
            rows.append((name, "numba, symmetry=False", rays, full.traced.size, t_full, full.mean_bounces,
                         f"{ns_full:.0f}", ""))
            out[f"{name} numba all traced"] = t_full
        rows.append(None)
        print(f"{name}: numba vs numpy engine, max |diff| / combined stderr over all entries = {z:.2f}")

    print()
    print(f"Monte-Carlo check, 48 facets, gains for all of them ({rays:.0e} rays per emitting facet)")
    head = (f"{'effect':19s} {'engine':36s} {'rays/facet':>10s} {'traced':>6s} {'time [s]':>9s} "
            f"{'hits/ray':>8s} {'ns/hit/thread':>13s} {'numpy/numba':>11s}")
    print(head)
    print("-" * len(head))
    for r in rows:
        if r is None:
            continue
        print(f"{r[0]:19s} {r[1]:36s} {r[2]:>10.0e} {r[3]:>6d} {r[4]:>9.2f} {r[5]:>8.2f} {r[6]:>13s} {r[7]:>11s}")
    total = out["radiation pressure numba"] + out["radiometer numba"]
    total_np = out["radiation pressure numpy extrapolated"] + out["radiometer numpy extrapolated"]
    print("-" * len(head))
    print(f"both effects, numba: {total:.2f} s (target < 60 s); numpy (extrapolated): {total_np:.1f} s; "
          f"ratio {total_np / total:.1f}x")
    out["both numba"] = total
    # the purpose of the check: the deterministic default gains within the statistical error
    print()
    print(f"against the deterministic default gains (exchange.py), {rays:.0e} rays per facet:")
    for name, det in (("radiation pressure", exchange.radiation_pressure_gains(g)),
                      ("radiometer", exchange.radiometer_gains(g))):
        mc = effects[name](n_rays=rays, engine="numba")
        cols = mc.traced
        z = (mc.gains[:, cols] - det[:, cols]) / mc.stderr[:, cols]
        dom = np.argmax(np.abs(det[:3, cols]), axis=0)
        rel = [mc.gains[d, i] / det[d, i] - 1 for d, i in zip(dom, cols, strict=True)]
        err = [mc.stderr[d, i] / abs(det[d, i]) for d, i in zip(dom, cols, strict=True)]
        print(f"  {name}: max |MC - det| / stderr over the 36 traced entries = {np.max(np.abs(z)):.2f}; "
              f"dominant force MC/det - 1 = {', '.join(f'{r:+.1e}' for r in rel)} "
              f"(stderr {', '.join(f'{e:.0e}' for e in err)})")
        out[f"{name} z vs det"] = float(np.max(np.abs(z)))
    return out


if __name__ == "__main__":
    main()
