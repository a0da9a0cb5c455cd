"""Benchmark of the ltpda_py foundation (issue 2), every figure measured in this one run.

1. History overhead: a recorded operation (``a * b``) on 1e6 samples vs the bare numpy call.
1b. A 4-operation chain on 1e6 samples, ``((ts*2.0 + 1.0) * ts) - 3.0``, vs the same expression
   written the natural way in numpy (``((y*2.0 + 1.0) * y) - 3.0``; numpy reuses its
   temporaries in place); ltpda_py fuses chains on series of at least 1 MiB into one pass
   (core/fusion.py, with the kernel written for the chain's shape, core/_fuse_codegen.py,
   built before the timing), and the same chain with fusion off (temporaries reused:
   core/elision.py) is reported beside it;
   bit-identical results asserted. 1c: the same on 1e7 samples (beyond the CPU's caches).
2. Fixed per-operation cost on a 10-sample series (µs), and astropy Quantity's cost for the
   same arithmetic (``a * b``), measured here too.
3. Save + load of a 1e7-sample series vs raw h5py write + read of the same array.
4. Load time of a file holding a 10,000-node history.
5. Replay of a 100-operation pipeline vs the time of the original run.

Times are the best of N repeats (``time.perf_counter``), which suppresses noise from other
processes on a shared machine. Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_foundation.py [--quick]
"""

from __future__ import annotations

import argparse
import gc
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np


def best_of(fn: Callable[[], object], repeats: int, number: int = 1,
            clock: Callable[[], float] = time.perf_counter) -> float:
    """Best time per call of ``fn`` over ``repeats`` rounds of ``number`` calls, in s."""
    best = float("inf")
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            t = clock()
            for _ in range(number):
                fn()
            best = min(best, (clock() - t) / number)
    finally:
        if gc_was:
            gc.enable()
    return best


def bench_overhead(lp, repeats: int) -> dict:
    rng = np.random.default_rng(1)
    ya, yb = rng.standard_normal(1_000_000), rng.standard_normal(1_000_000)
    a = lp.TimeSeries(ya, fs=10.0, units="K", name="a")
    b = lp.TimeSeries(yb, fs=10.0, units="W", name="b")
    ra, rb = a.y, b.y
    t_np = best_of(lambda: np.multiply(ra, rb), repeats)
    t_lp = best_of(lambda: a * b, repeats)
    assert np.array_equal((a * b).y, np.multiply(ra, rb))
    return {"t_np": t_np, "t_lp": t_lp, "ratio": t_lp / t_np}


def bench_chain(lp, repeats: int, n: int = 1_000_000) -> dict:
    """``((ts*2.0 + 1.0) * ts) - 3.0`` (4 recorded operations) vs numpy's natural expression.

    ``n`` samples. Chains on series of at least ``fusion.MIN_BYTES`` (1 MiB) are fused
    (core/fusion.py; the chain's own kernel is built before the timing: it is after the second
    chain of a shape); the same chain with fusion off is timed beside it.
    Rounds alternate between them (10 calls each); the figure of each is its best round, in
    wall-clock time (the target) and in CPU time (``time.process_time``, steadier when other
    processes share the machine). The results must be the same bits, and the recorded history
    must replay bit-exactly.
    """
    y = np.random.default_rng(4).standard_normal(n)
    ts = lp.TimeSeries(y, fs=10.0, units="", name="ts")

    def with_numpy():
        return ((y * 2.0 + 1.0) * y) - 3.0

    def with_lp():
        return ((ts * 2.0 + 1.0) * ts) - 3.0

    from ltpda_py.core import fusion

    def unfused():
        fusion._ON = False
        try:
            return with_lp()
        finally:
            fusion._ON = True

    from ltpda_py.core import _fuse_codegen

    with_lp()
    _fuse_codegen.wait()  # the shape's kernel, compiled by a child process after two chains
    ref, out, off = with_numpy(), with_lp(), unfused()
    assert out.y.dtype == ref.dtype and out.y.tobytes() == ref.tobytes(), "chain: not bit-identical to numpy"
    assert len(out.history) == 5 and lp.replay(out).y.tobytes() == ref.tobytes()
    assert off.y.tobytes() == ref.tobytes() and off.history.node.id == out.history.node.id
    del ref, out, off
    t_np, t_lp, t_off, c_np, c_lp, ratios = [], [], [], [], [], []
    number = max(2, 10_000_000 // n)
    for _ in range(repeats):
        t_np.append(best_of(with_numpy, 1, number=number))
        t_lp.append(best_of(with_lp, 1, number=number))
        t_off.append(best_of(unfused, 1, number=number))
        c_np.append(best_of(with_numpy, 1, number=number, clock=time.process_time))
        c_lp.append(best_of(with_lp, 1, number=number, clock=time.process_time))
        ratios.append(t_lp[-1] / t_np[-1])
    return {"t_np": min(t_np), "t_lp": min(t_lp), "ratio": min(t_lp) / min(t_np),
            "ratio_median": float(np.median(ratios)), "cpu_ratio": min(c_lp) / min(c_np),
            "ratio_unfused": min(t_off) / min(t_np), "fused": ts.y.nbytes >= fusion.MIN_BYTES}


def bench_fixed_cost(lp, repeats: int) -> dict:
    import astropy.units as u

    a = lp.TimeSeries(np.arange(1.0, 11.0), fs=1.0, units="K", name="a")
    b = lp.TimeSeries(np.arange(2.0, 12.0), fs=1.0, units="W", name="b")
    qa, qb = np.arange(1.0, 11.0) * u.K, np.arange(2.0, 12.0) * u.W
    a * b, qa * qb  # warm caches (unit products are cached by both)
    t_lp = best_of(lambda: a * b, repeats, number=2000)
    t_q = best_of(lambda: qa * qb, repeats, number=2000)
    t_lp_add = best_of(lambda: a + a, repeats, number=2000)
    t_q_add = best_of(lambda: qa + qa, repeats, number=2000)
    ya, yb = a.y, b.y
    t_np = best_of(lambda: np.multiply(ya, yb), repeats, number=2000)
    return {
        "np_us": t_np * 1e6,
        "us": t_lp * 1e6,
        "q_us": t_q * 1e6,
        "ratio": t_lp / t_q,
        "add_us": t_lp_add * 1e6,
        "q_add_us": t_q_add * 1e6,
    }


def bench_io(lp, tmp: Path, repeats: int, n: int) -> dict:
    import h5py

    y = np.random.default_rng(2).standard_normal(n)
    ts = lp.TimeSeries(y, fs=10.0, units="m", name="big")
    path = tmp / "big.nc"
    raw = tmp / "raw.h5"

    def lib():
        lp.save(ts, path)
        back = lp.load(path)
        assert back.y.shape == (n,)

    def h5():
        with h5py.File(raw, "w") as f:
            f.create_dataset("y", data=y)
        with h5py.File(raw, "r") as f:
            out = f["y"][()]
        assert out.shape == (n,)

    lib(), h5()
    t_lib = best_of(lib, repeats)
    t_h5 = best_of(h5, repeats)
    mb = y.nbytes / 1e6
    return {
        "n": n,
        "t_lib": t_lib,
        "t_h5": t_h5,
        "mbps_lib": mb / t_lib,
        "mbps_h5": mb / t_h5,
        "ratio": t_h5 / t_lib,
        "size_lib": path.stat().st_size / 1e6,
        "size_h5": raw.stat().st_size / 1e6,
    }


def bench_big_history(lp, tmp: Path, repeats: int, nodes: int) -> dict:
    x = lp.TimeSeries(np.arange(8.0), fs=1.0, units="K", name="x")
    one = lp.Constant(1.0, units="K", name="one")
    t = time.perf_counter()
    for _ in range(nodes - 2):
        x = x + one
    t_build = time.perf_counter() - t
    assert len(x.history) == nodes
    path = tmp / "hist.nc"
    t = time.perf_counter()
    lp.save(x, path)
    t_save = time.perf_counter() - t
    t_load = best_of(lambda: lp.load(path), repeats)
    assert len(lp.load(path).history) == nodes
    return {"nodes": nodes, "t_build": t_build, "t_save": t_save, "t_load": t_load}


def _pipeline(lp, n: int):
    """A 100-operation pipeline: a seeded noise leaf, 98 arithmetic steps and a rename."""
    x = lp.noise.white(fs=10.0, nsecs=n / 10.0, sigma=1.0, units="K", seed=3, name="x")
    k = lp.Constant(0.999, name="k")
    c = lp.Constant(0.5, units="K", name="c")
    for i in range(98):
        step = i % 4
        if step == 0:
            x = x * k
        elif step == 1:
            x = abs(x)
        elif step == 2:
            x = x - c
        else:
            x = -x
    return x.with_name("out")


def bench_replay(lp, repeats: int, n: int) -> dict:
    out = _pipeline(lp, n)
    n_ops = sum(1 for node in out.history.nodes() if node.op != "Constant")
    t_run = best_of(lambda: _pipeline(lp, n), repeats)
    t_replay = best_of(lambda: lp.replay(out), repeats)
    import tracemalloc

    tracemalloc.start()
    _pipeline(lp, n)
    peak_run = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    tracemalloc.start()
    lp.replay(out)
    peak_replay = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {
        "ops": n_ops,
        "nodes": len(out.history),
        "t_run": t_run,
        "t_replay": t_replay,
        "ratio": t_replay / t_run,
        "mb_run": peak_run / 1e6,
        "mb_replay": peak_replay / 1e6,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a 1e6-sample I/O test")
    args = ap.parse_args()
    import ltpda_py as lp

    r = 3 if args.quick else 7
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        o = bench_overhead(lp, 5 * r)
        c = bench_chain(lp, 5 * r)
        c7 = bench_chain(lp, 2 * r, 10_000_000)
        f = bench_fixed_cost(lp, r)
        io = bench_io(lp, tmp, 2 if args.quick else 3, 1_000_000 if args.quick else 10_000_000)
        h = bench_big_history(lp, tmp, 3, 10_000)
        rp = bench_replay(lp, r, 100_000)

    print(f"ltpda_py foundation benchmark (best of N; all measured in this run; load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())})")
    print(
        f"  1. a*b on 1e6 samples: numpy {o['t_np'] * 1e3:.3f} ms, "
        f"ltpda_py {o['t_lp'] * 1e3:.3f} ms"
    )
    print(
        f"  1b. ((ts*2.0 + 1.0) * ts) - 3.0 on 1e6 samples: numpy {c['t_np'] * 1e3:.3f} ms, "
        f"ltpda_py {c['t_lp'] * 1e3:.3f} ms (4 recorded operations; same bits)"
    )
    print(
        f"  1c. the same on 1e7 samples: numpy {c7['t_np'] * 1e3:.2f} ms, ltpda_py {c7['t_lp'] * 1e3:.2f} ms "
        f"({'fused' if c7['fused'] else 'not fused'}; fusion off {c7['ratio_unfused']:.3f}x numpy)"
    )
    print(
        f"  2. a*b on 10 samples: ltpda_py {f['us']:.1f} µs, astropy Quantity {f['q_us']:.1f} µs, "
        f"bare numpy {f['np_us']:.2f} µs; a+a: {f['add_us']:.1f} µs vs {f['q_add_us']:.1f} µs"
    )
    print(
        f"  3. save+load {io['n']:.0e}-sample series: ltpda_py {io['t_lib']:.3f} s "
        f"({io['mbps_lib']:.0f} MB/s, file {io['size_lib']:.1f} MB), raw h5py {io['t_h5']:.3f} s "
        f"({io['mbps_h5']:.0f} MB/s, file {io['size_h5']:.1f} MB)"
    )
    print(
        f"  4. {h['nodes']}-node history: build {h['t_build']:.2f} s, save {h['t_save']:.2f} s, "
        f"load {h['t_load']:.3f} s"
    )
    print(
        f"  5. pipeline of {rp['ops']} operations ({rp['nodes']} nodes) on 1e5 samples: run "
        f"{rp['t_run'] * 1e3:.1f} ms, replay {rp['t_replay'] * 1e3:.1f} ms; peak memory run "
        f"{rp['mb_run']:.1f} MB, replay {rp['mb_replay']:.1f} MB"
    )
    rows = [
        (
            "history overhead, 1e6 samples (lp / numpy)",
            f"{o['ratio']:.3f}x",
            "<= 1.05x",
            o["ratio"] <= 1.05,
        ),
        (
            "4-op chain, 1e6 samples (lp / numpy)",
            f"{c['ratio']:.3f}x",
            "<= 1.05x",
            c["ratio"] <= 1.05,
        ),
        ("  ... median of the alternating rounds", f"{c['ratio_median']:.3f}x", "(reported)", None),
        ("  ... in CPU time (best rounds)", f"{c['cpu_ratio']:.3f}x", "(reported)", None),
        ("  ... with fusion off (LTPDA_NO_FUSION)", f"{c['ratio_unfused']:.3f}x", "(reported)", None),
        (f"4-op chain, 1e7 samples, {'fused' if c7['fused'] else 'not fused'} (lp / numpy)", f"{c7['ratio']:.3f}x",
         "(reported)", None),
        ("  ... with fusion off (LTPDA_NO_FUSION)", f"{c7['ratio_unfused']:.3f}x", "(reported)", None),
        ("fixed per-op cost a*b, 10 samples", f"{f['us']:.1f} us", "<= 15 us", f["us"] <= 15.0),
        ("fixed per-op cost a+a, 10 samples", f"{f['add_us']:.1f} us", "<= 15 us", f["add_us"] <= 15.0),
        ("  ... vs astropy Quantity (lp / Quantity)", f"{f['ratio']:.2f}x", "(reported)", None),
        (
            "save+load throughput (lp / raw h5py)",
            f"{io['ratio']:.2f}x",
            ">= 0.5x",
            io["ratio"] >= 0.5,
        ),
        ("load of a 10,000-node history", f"{h['t_load']:.3f} s", "< 1 s", h["t_load"] < 1.0),
        (
            "replay of 100-op pipeline (replay / run)",
            f"{rp['ratio']:.3f}x",
            "<= 1.1x",
            rp["ratio"] <= 1.1,
        ),
    ]
    w = max(len(r[0]) for r in rows)
    print()
    print(f"{'measure':<{w}}  {'value':>10}  {'target':>10}  result")
    print(f"{'-' * w}  {'-' * 10}  {'-' * 10}  ------")
    for name, value, target, ok in rows:
        status = "-" if ok is None else ("PASS" if ok else "MISS")
        print(f"{name:<{w}}  {value:>10}  {target:>10}  {status}")


if __name__ == "__main__":
    main()
