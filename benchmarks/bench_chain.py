"""Arithmetic chains on series of several sizes: fused, with fusion off, and numpy (one run).

``((ts*2.0 + 1.0) * ts) - 3.0`` on ``n`` samples, for each ``n`` of ``--sizes``: the library
with fused chains forced on (``fusion.MIN_BYTES`` lowered for the run, so that every size is
fused) with the kernel written for the chain's shape (core/_fuse_codegen.py, built before the
timing) and with the general block kernel (core/_fuse_kernel.py), the library with fusion off
(temporaries reused, core/elision.py) and numpy's natural expression, in alternating rounds;
ratios of the best rounds (and of the medians) to numpy.  Every result is asserted to be
numpy's bits with the same history id every way.  The default threshold of fusion (1 MiB) is
printed with the sizes it fuses.

Run: ``PYTHONPATH=. python benchmarks/bench_chain.py [--sizes 1e6 4e6 1e7] [--rounds 15]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _time(fn, number: int) -> float:
    t = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t) / number


def bench(lp, fusion, n: int, rounds: int) -> dict:
    y = np.random.default_rng(4).standard_normal(n)
    ts = lp.TimeSeries(y, fs=10.0, units="", name="ts")

    def numpy_chain():
        return ((y * 2.0 + 1.0) * y) - 3.0

    def lp_chain():
        return ((ts * 2.0 + 1.0) * ts) - 3.0

    def fused():
        old, fusion.MIN_BYTES = fusion.MIN_BYTES, 0
        try:
            return lp_chain()
        finally:
            fusion.MIN_BYTES = old

    def general():
        fusion._SPECIALISE = False
        try:
            return fused()
        finally:
            fusion._SPECIALISE = True

    def unfused():
        fusion._ON = False
        try:
            return lp_chain()
        finally:
            fusion._ON = True

    from ltpda_py.core import _fuse_codegen

    fused()
    fused()
    assert _fuse_codegen.wait(), "the shape's kernel was not built"
    ref, a, b, c = numpy_chain(), fused(), unfused(), general()
    for r in (a, b, c):
        assert r.y.tobytes() == ref.tobytes(), "not numpy's bits"
        assert r.history.node.id == a.history.node.id, "the histories differ"
    del ref, a, b, c
    number = max(2, 10_000_000 // n)
    times: dict[str, list[float]] = {"numpy": [], "fused": [], "general kernel": [], "fusion off": []}
    for _ in range(rounds):
        for key, fn in (("numpy", numpy_chain), ("fused", fused), ("general kernel", general),
                        ("fusion off", unfused)):
            times[key].append(_time(fn, number))
    best, med = min(times["numpy"]), float(np.median(times["numpy"]))
    return {"n": n, "numpy_ms": best * 1e3,
            **{k: (min(v) / best, float(np.median(v)) / med) for k, v in times.items() if k != "numpy"}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[1e6, 2e6, 4e6, 1e7])
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    import ltpda_py as lp
    from ltpda_py.core import fusion

    print(f"chains (best rounds / medians, ratio to numpy; load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}); fusion threshold "
          f"{fusion.MIN_BYTES / 2**20:.1f} MiB = {fusion.MIN_BYTES // 8:,} samples")
    for size in args.sizes:
        r = bench(lp, fusion, int(size), args.rounds)
        default = "fused" if r["n"] * 8 >= fusion.MIN_BYTES else "not fused"
        print(f"  n = {r['n']:.2g} ({r['n'] * 8 / 2**20:.0f} MiB, {default} by default): numpy "
              f"{r['numpy_ms']:.2f} ms; fused {r['fused'][0]:.3f}x / {r['fused'][1]:.3f}x "
              f"(general kernel {r['general kernel'][0]:.3f}x / {r['general kernel'][1]:.3f}x); "
              f"fusion off {r['fusion off'][0]:.3f}x / {r['fusion off'][1]:.3f}x")


if __name__ == "__main__":
    main()
