"""LPSD: the recorded operation ``lp.dsp.spectral.lpsd`` against the ``lpsd`` package (C core)
and ``pylpsd``.

Run: ``PYTHONPATH=. python benchmarks/bench_lpsd.py [n_samples] [--reps=3] [--no-pylpsd]`` from the
checkout (without ``PYTHONPATH`` an installed ltpda_py may be imported; the path is printed) (default 1e6 samples;
Jdes = 1000, Kdes = 100, Kaiser window with PSLL 200 dB and its recommended overlap, mean
detrending — the defaults of LTPDA and of the ``lpsd`` package). Needs the ``bench`` extra.
``python benchmarks/bench_lpsd.py --first-call``: the compilation of the LPSD kernels on first
use, in fresh interpreters with an empty numba cache and then with the cache it wrote.

Timings (``--reps`` interleaved pairs, so that load from other processes affects both alike; the
ratio is printed per pair as min and median, of wall-clock and of process CPU time — the CPU
ratio is the steadier one on a busy machine — with the load average before and after; the
issue 15 target, >= 10x, is judged on the median wall-clock ratio with one thread)
    * ``AO lpsd``: ``lp.dsp.spectral.lpsd(ts)`` on a TimeSeries — the whole user call, with
      parameter recording, history node and the frozen FrequencySeries (single-threaded by
      default; ``LTPDA_NUM_THREADS`` opts in to threads), with the compiled kernels of
      ``ltpda_py.dsp._lpsd_numba``; the numpy/BLAS path is timed once beside it and its spectrum
      and standard errors must agree to 1e-12 relative (asserted). On a machine with two or
      more CPUs each pair also times the call with ``LTPDA_NUM_THREADS=2`` (results asserted
      bit-identical).
    * ``lpsd.lpsd``: the package's public call on a pandas Series (its Python driver — window
      and complex exponential per frequency — around the C ``dft`` core).
    * ``C driver``: the same per-frequency loop re-run here in double precision (the package
      returns single-precision complex64), and the time spent inside the C ``dft`` alone.
    * ``pylpsd``: ``pylpsd.lpsd`` (paper grid, Hann window, overlap 0.5) against the AO op
      with ``grid="paper"`` and the same parameters.

Agreement (target: relative difference <= 1e-8 at every frequency where the parameters match)
    Same frequency plan and segment counts are checked first. The C core computes its
    running mean with ``Mr += Qr / j`` for 0-based j — the mean of segments 1..K-1, leaving the
    first segment out whenever K > 1 — while LTPDA's definition (and ours) averages all K.
    Where K = 1 the two estimators are the same and the public results are compared directly;
    for all frequencies the C core's statistic is recomputed from our per-segment DFTs (the
    private kernel) to show that plan, segment positions, detrending, window and DFT agree.
"""

from __future__ import annotations

import ctypes as ct
import os
import sys
import time

import numpy as np

import ltpda_py as lp
from ltpda_py.dsp import _lpsd as ours_mod
from ltpda_py.dsp import _lpsd_kernel as kern
from ltpda_py.dsp.windows import kaiser_alpha, kaiser_rov


def run_c_driver(x: np.ndarray, fs: float, order: int):
    """The lpsd package's per-frequency loop around its C core, in double precision."""
    from lpsd import _helpers as H

    alpha = H._kaiser_alpha(200)
    beta = np.pi * alpha
    olap = H._kaiser_rov(alpha)
    f, _r, m, L, _K = H._ltf_plan(x.size, fs, olap, 1, 0, 1000, 100)
    dft = H._dft()
    pr, pi, vr, vi = ct.c_double(0), ct.c_double(0), ct.c_double(0), ct.c_double(0)
    ns = ct.c_long(0)
    out = np.empty(len(f))
    navs = np.empty(len(f), dtype=np.int64)
    t_c = 0.0
    t0 = time.perf_counter()
    for i in range(len(f)):
        l = int(L[i])
        w = np.kaiser(l + 1, beta)[:-1]
        c = w * np.exp(1j * 2 * np.pi * m[i] / l * np.arange(l))
        cr, ci = np.ascontiguousarray(c.real), np.ascontiguousarray(c.imag)
        t1 = time.perf_counter()
        dft(ct.byref(pr), ct.byref(pi), ct.byref(vr), ct.byref(vi), ct.byref(ns), x, x,
            ct.c_long(x.size), ct.c_long(l), cr, ci, ct.c_double(olap * 100),
            ct.c_int(order), ct.c_bool(False))  # fmt: skip
        t_c += time.perf_counter() - t1
        out[i] = 2.0 * pr.value / fs / np.sum(w * w)
        navs[i] = ns.value
    return np.array(f), out, navs, time.perf_counter() - t0, t_c


def c_statistic_from_our_kernel(x: np.ndarray, fs: float, order: int) -> np.ndarray:
    """Mean of |X_k|² over segments 1..K-1 (K > 1), as the C core computes it."""
    s = ours_mod._setup(x.size, fs, "kaiser", 200.0, None, order, 100, 1000, 0, 1.0,
                        "ltpda", 1, None, None)  # fmt: skip
    out = np.empty(s.plan.f.size)
    work = ours_mod._Work()
    for j in range(s.plan.f.size):
        L = int(s.plan.L[j])
        starts = ours_mod._segment_starts(x.size, L, s.olap, s.grid)
        col = ours_mod._columns(float(s.plan.m[j]), L, s.win, s.psll, s.order, work)
        p = np.abs(ours_mod._dft_segments(x, starts, col)) ** 2
        out[j] = (p[0] if p.size == 1 else p[1:].mean()) * 2.0 / (fs * col.s2)
    return out


def timed(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` and its (wall, process cpu) seconds."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, (time.perf_counter() - t0, time.process_time() - c0)


def load() -> str:
    return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


_FIRST_CALL = """
import time, numpy as np
from ltpda_py.dsp import _lpsd
x = np.random.default_rng(1).standard_normal(5000)
t = []
for _ in range(2):
    t0, c0 = time.perf_counter(), time.process_time()
    _lpsd.lpsd(x, 10.0)
    t.append((time.perf_counter() - t0, time.process_time() - c0))
print(t[0][0], t[0][1], t[1][0], t[1][1])
"""


def first_call() -> None:
    """Compilation of the LPSD kernels on first use: a fresh interpreter with an empty numba cache
    (compile and write the cache), then another one reading that cache."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("empty numba cache", "cache written by the run above"):
            out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()  # fmt: skip
            w0, c0, w1, c1 = map(float, out)
            print(f"first lpsd call of 5000 samples, {label}: wall {w0:.2f} s, cpu {c0:.2f} s "
                  f"(second call {w1 * 1e3:.0f} ms): compilation/loading about {c0 - c1:.2f} s cpu ({load()})")


def main() -> None:
    if "--first-call" in sys.argv:
        first_call()
        return
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(float(args[0])) if args else 1_000_000
    reps = next((int(a.split("=")[1]) for a in sys.argv if a.startswith("--reps=")), 3)
    fs = 10.0
    ts = lp.noise.white(fs=fs, nsecs=n / fs, sigma=1.0, seed=0, units="m", name="x")
    x = np.array(ts.y)
    print(f"{n} samples, Jdes=1000, Kdes=100, Kaiser PSLL 200 dB, olap {kaiser_rov(kaiser_alpha(200)):.4f}, "
          f"detrend order 0, LTPDA_NUM_THREADS={os.environ.get('LTPDA_NUM_THREADS', '1 (default)')}, "
          f"compiled kernels: {kern._use_numba()}")
    print(f"ltpda_py imported from {os.path.dirname(lp.__file__)} (run with PYTHONPATH=. from a checkout)")
    print(f"start: {load()} ({os.cpu_count()} CPUs)")
    lp.dsp.spectral.lpsd(lp.noise.white(fs=fs, nsecs=100.0, seed=1, units="m"))  # compile / load the cache
    try:
        import pandas as pd
        from lpsd import lpsd as pkg_lpsd
    except ImportError:
        print("the 'lpsd' package is not importable: pip install 'ltpda_py[bench]'")
        t0 = time.perf_counter()
        res = lp.dsp.spectral.lpsd(ts)
        print(f"AO lpsd: {time.perf_counter() - t0:.2f} s ({res.f.size} frequencies)")
        return
    series = pd.Series(x, index=np.arange(n) / fs)
    two = (os.cpu_count() or 1) >= 2 and "LTPDA_NUM_THREADS" not in os.environ
    t_ao, t_pkg, t_ao2 = [], [], []  # (wall, cpu) of each call
    for _ in range(reps):  # interleaved, so that load from other processes affects all alike
        res, t = timed(lp.dsp.spectral.lpsd, ts)
        t_ao.append(t)
        pkg, t = timed(pkg_lpsd, series, sample_rate=fs)
        t_pkg.append(t)
        if two:  # the same call with the frequency loop shared by two threads (opt-in)
            os.environ["LTPDA_NUM_THREADS"] = "2"
            res2, t = timed(lp.dsp.spectral.lpsd, ts)
            del os.environ["LTPDA_NUM_THREADS"]
            t_ao2.append(t)
            assert np.array_equal(res2.y, res.y) and np.array_equal(res2.dy, res.dy), "threads changed bits"
    ao, pk = np.array(t_ao), np.array(t_pkg)
    ratio, ratio_cpu = pk[:, 0] / ao[:, 0], pk[:, 1] / ao[:, 1]
    print(f"after the interleaved runs: {load()}")
    # the numpy/BLAS path (the arithmetic of version 1), once, for the spectrum comparison and its speed
    kern._USE_NUMBA = False
    res_np, (t_np, _) = timed(lp.dsp.spectral.lpsd, ts)
    kern._USE_NUMBA = True
    f_c, p_c, navs_c, t_drv, t_c = run_c_driver(x, fs, 0)
    print(f"\n{'':34}{'wall min':>9} {'median':>7} {'cpu min':>8} {'median':>7}  [s]")
    rows = [("AO lpsd (lp.dsp.spectral)", ao), ("lpsd.lpsd (public call, C core)", pk)]
    if t_ao2:
        rows.append(("AO lpsd, LTPDA_NUM_THREADS=2", np.array(t_ao2)))
    for name, t in rows:
        print(f"{name:34}{t[:, 0].min():9.2f} {np.median(t[:, 0]):7.2f} {t[:, 1].min():8.2f} {np.median(t[:, 1]):7.2f}")
    print(f"ratio lpsd.lpsd / AO lpsd per interleaved pair ({reps} pairs), one thread: wall min {ratio.min():.2f}, "
          f"median {np.median(ratio):.2f}; cpu min {ratio_cpu.min():.2f}, median {np.median(ratio_cpu):.2f}")
    verdict = "met" if np.median(ratio) >= 10.0 else "NOT met"
    print(f"issue 15 target >= 10x (median wall ratio, one thread): {verdict}")
    if t_ao2:
        r2 = pk[:, 0] / np.array(t_ao2)[:, 0]
        print(f"ratio with two threads (wall): min {r2.min():.2f}, median {np.median(r2):.2f}")
    print(f"once each: numpy path {t_np:.2f} s, lpsd C driver (double) {t_drv:.2f} s "
          f"(of which C dft calls {t_c:.2f} s)")
    print(f"end: {load()}")
    rel_y = np.max(np.abs(res.y - res_np.y) / res_np.y)
    rel_dy = np.max(np.abs(res.dy - res_np.dy) / res_np.dy)
    print(f"\nmax rel diff compiled vs numpy path: y {rel_y:.2e}, dy {rel_dy:.2e}")
    assert rel_y <= 1e-12 and rel_dy <= 1e-12, "compiled and numpy paths disagree"
    print(f"{res.f.size} frequencies")
    same_plan = np.array_equal(f_c, res.f) and np.array_equal(navs_c, res.navs)
    print(f"same frequencies and navs as the C core: {same_plan}")
    assert same_plan
    k1 = res.navs == 1
    rel_k1 = np.max(np.abs(res.y[k1] - p_c[k1]) / p_c[k1])
    print(f"max rel diff AO lpsd vs C core where K = 1 ({int(k1.sum())} freqs): {rel_k1:.2e}")
    ref = c_statistic_from_our_kernel(x, fs, 0)
    rel_all = np.max(np.abs(ref - p_c) / p_c)
    print(f"max rel diff vs C core, all {res.f.size} freqs (C's mean of segments 1..K-1 from our kernel): "
          f"{rel_all:.2e}")
    assert rel_k1 <= 1e-8 and rel_all <= 1e-8, "spectrum disagrees with the C core"
    pk = np.asarray(pkg["psd"], dtype=float)
    print(f"max rel diff AO lpsd vs lpsd.lpsd (complex64 output) where K = 1: "
          f"{np.max(np.abs(res.y[k1] - pk[k1]) / pk[k1]):.2e}")
    print(f"(where K > 1 the C core leaves out the first segment: max rel diff "
          f"{np.max(np.abs(res.y[~k1] - p_c[~k1]) / p_c[~k1]):.2e}, a different estimator)")

    if "--no-pylpsd" in sys.argv:
        return
    try:
        import pylpsd
    except ImportError:
        print("pylpsd is not importable")
        return
    t0 = time.perf_counter()
    res_p = lp.dsp.spectral.lpsd(ts, window="hanning", olap=0.5, grid="paper", Jdes=1000, Kdes=100)
    t_ours_p = time.perf_counter() - t0
    t0 = time.perf_counter()
    _f_p, p_p = pylpsd.lpsd(x, fs, window="hann", Jdes=1000, Kdes=100, xi=0.5)
    t_p = time.perf_counter() - t0
    print(f"\n{'AO lpsd, paper grid, Hann':28}{t_ours_p:9.2f}")
    print(f"{'pylpsd':28}{t_p:9.2f} {t_p / t_ours_p:15.2f}")
    print(f"max rel diff vs pylpsd: {np.max(np.abs(res_p.y - p_p) / p_p):.2e}")


if __name__ == "__main__":
    main()
