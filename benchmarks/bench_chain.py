"""Arithmetic chains on series of several sizes: fused, with fusion off, and numpy (one run).

``((ts*2.0 + 1.0) * ts) - 3.0`` on ``n`` samples, for each ``n`` of ``--sizes``: the library
with fused chains forced on (``fusion.MIN_BYTES`` lowered for the run, so that every size is
fused), the library with fusion off (temporaries reused, core/elision.py) and numpy's natural
expression, in alternating rounds; ratios of the best rounds (and of the medians) to numpy.
Every result is asserted to be numpy's bits with the same history id both ways.  The default
threshold of fusion (3/8 of the last-level cache) is printed with the sizes it fuses.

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

    def unfused():
        fusion._ON = False
        try:
            return lp_chain()
        finally:
            fusion._ON = True

    ref, a, b = numpy_chain(), fused(), unfused()
    assert a.y.tobytes() == ref.tobytes() and b.y.tobytes() == ref.tobytes(), "not numpy's bits"
    assert a.history.node.id == b.history.node.id, "fused and unfused histories differ"
    del ref, a, b
    number = max(2, 10_000_000 // n)
    times: dict[str, list[float]] = {"numpy": [], "fused": [], "fusion off": []}
    for _ in range(rounds):
        for key, fn in (("numpy", numpy_chain), ("fused", fused), ("fusion off", unfused)):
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
              f"{r['numpy_ms']:.2f} ms; fused {r['fused'][0]:.3f}x / {r['fused'][1]:.3f}x; "
              f"fusion off {r['fusion off'][0]:.3f}x / {r['fusion off'][1]:.3f}x")


if __name__ == "__main__":
    main()
