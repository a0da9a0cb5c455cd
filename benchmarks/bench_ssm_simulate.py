"""Benchmark: ltpda_py.ssm simulate vs scipy.signal.dlsim vs control.forced_response.

Model: a seeded, stable, 48-state / 2-input / 30-output continuous system with a mix of
slow thermal-like real poles (time constants 10 s ... 1e5 s) and lightly damped resonant
pairs (Q 20 ... 500), in a non-modal basis (state transform of condition ~30),
discretised with a zero-order hold at dt = 1 s; 2e5 steps of a square-wave-plus-noise
input. "ltpda_py AO simulate" is the same kernel called through the recorded operation
(``StateSpaceModel.simulate`` with TimeSeries inputs: port/unit checks, one TimeSeries per
output, the history node). Every method runs in the same process; times are the best of a
few repeats and peak memory is measured separately with :mod:`tracemalloc` (numpy reports
its buffers).

Two phases, each timing every method side by side: "quiet" (nothing started by the
benchmark; the load average of the shared machine is printed) and "loaded" (the benchmark
starts a busy-looping process pinned to one CPU, the "other core", and stops it after the
phase). "ltpda_py simulate (blas)" is the kernel as before issue 15 (the BLAS with its own
threads), "ltpda_py simulate" the default (BLAS held at one thread, shape-only task split,
workers chosen by measurement). Correctness: every method agrees with dlsim to 1e-10 of each
output's range, and the default result is bit-identical for 1 and 2 workers.

Run from the repository root: ``PYTHONPATH=. python benchmarks/bench_ssm_simulate.py``
(options ``--steps N --repeats R --no-control --phases quiet,loaded``), or after
``pip install -e .``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable

import numpy as np
import scipy.signal as sig
from _blas import blas_kernels  # benchmarks/_blas.py

from ltpda_py.ssm._discretize import discretize
from ltpda_py.ssm._simulate import simulate, simulate_detailed


def benchmark_model(
    seed: int = 20240501,
    n_real: int = 36,
    n_pairs: int = 6,
    n_in: int = 2,
    n_out: int = 30,
    dt: float = 1.0,
):
    """Stable discrete model (Ad, Bd, Cd, Dd) with thermal-like and resonant modes."""
    rng = np.random.default_rng(seed)
    n = n_real + 2 * n_pairs
    Lam = np.zeros((n, n))
    tau = np.logspace(1, 5, n_real) * rng.uniform(0.8, 1.25, n_real)
    Lam[np.arange(n_real), np.arange(n_real)] = -1.0 / tau
    f0 = np.logspace(-3, -1, n_pairs)
    Q = np.logspace(np.log10(20), np.log10(500), n_pairs)
    for k in range(n_pairs):
        i = n_real + 2 * k
        w0 = 2 * np.pi * f0[k]
        sr, si = -w0 / (2 * Q[k]), w0 * np.sqrt(1 - 1 / (4 * Q[k] ** 2))
        Lam[i : i + 2, i : i + 2] = [[sr, si], [-si, sr]]
    Q1, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Q2, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V = Q1 @ np.diag(np.logspace(0, 1.5, n)) @ Q2
    A = V @ Lam @ np.linalg.inv(V)
    B = rng.standard_normal((n, n_in)) / np.sqrt(n)
    C = rng.standard_normal((n_out, n))
    D = 0.01 * rng.standard_normal((n_out, n_in))
    return discretize(A, B, C, D, dt, method="zoh")


def benchmark_input(n_in: int, n_steps: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps)
    square = np.where((t // 2000) % 2 == 0, 1.0, 0.0)
    return np.vstack([square * (k + 1) + 0.1 * rng.standard_normal(n_steps) for k in range(n_in)])


def peak_memory(fn: Callable[[], object]) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def start_busy_core() -> subprocess.Popen | None:
    """A busy-looping process pinned to the last CPU this process may use (None on one CPU)."""
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if len(cpus) < 2:
        return None
    code = f"import os; os.sched_setaffinity(0, {{{cpus[-1]}}})\nwhile True: pass"
    proc = subprocess.Popen([sys.executable, "-c", code])
    time.sleep(0.5)  # let it start spinning
    return proc


def stop(proc: subprocess.Popen | None) -> None:
    if proc is not None:
        proc.terminate()
        proc.wait(timeout=10)


def run_phase(name: str, runs: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Best-of-``repeats`` time of every method, interleaved (one repeat of each in turn)."""
    for fn in runs.values():  # warm-up (the worker choice measures on its first calls)
        fn()
    times = dict.fromkeys(runs, np.inf)
    for _ in range(repeats):
        for key, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            times[key] = min(times[key], time.perf_counter() - t0)
    return times


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-control", action="store_true", help="skip python-control")
    ap.add_argument("--phases", default="quiet,loaded", help="comma-separated: quiet, loaded")
    args = ap.parse_args(argv)

    Ad, Bd, Cd, Dd = benchmark_model()
    u = benchmark_input(Bd.shape[1], args.steps)
    rho = np.max(np.abs(np.linalg.eigvals(Ad)))
    print(
        f"model: n={Ad.shape[0]} m={Bd.shape[1]} p={Cd.shape[0]} steps={args.steps} "
        f"spectral radius={rho:.8f}; {os.cpu_count()} CPUs (shared machine)"
    )

    system = (Ad, Bd, Cd, Dd, 1.0)
    import ltpda_py as lp

    model = lp.StateSpaceModel(Ad, Bd, Cd, Dd, dt=1.0, inputs=["H1", "H2"], input_units="W", output_units="K")
    series = {nm: lp.TimeSeries(u[k], fs=1.0, units="W", name=nm) for k, nm in enumerate(model.inputs)}

    def simulate_ao():
        return model.simulate(series)  # recorded operation: checks, units, 30 TimeSeries, one node

    runs: dict[str, Callable[[], object]] = {
        "ltpda_py simulate": lambda: simulate(Ad, Bd, Cd, Dd, u),
        "ltpda_py AO simulate": simulate_ao,
        "ltpda_py simulate (blas)": lambda: simulate(Ad, Bd, Cd, Dd, u, workers="blas"),
        "scipy dlsim": lambda: sig.dlsim(system, u.T)[1].T,
    }
    if not args.no_control:
        import control

        sys_c = control.ss(Ad, Bd, Cd, Dd, 1.0)
        runs["control forced_response"] = lambda: control.forced_response(sys_c, inputs=u).outputs

    # correctness, outside every timing
    _, _, info = simulate_detailed(Ad, Bd, Cd, Dd, u)
    print(
        f"simulate: method={info.method} L={info.block_length} "
        f"check error={info.check_error:.2e} fallback={info.fell_back}"
    )
    results = {name: fn() for name, fn in runs.items()}
    results["ltpda_py AO simulate"] = np.vstack([ts.y for ts in results["ltpda_py AO simulate"]])
    ref = results["scipy dlsim"]
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    diffs = {name: float(np.max(np.abs(np.asarray(r) - ref) / scale)) for name, r in results.items()}
    assert max(diffs.values()) < 1e-10, diffs
    one, two = (simulate(Ad, Bd, Cd, Dd, u, workers=w) for w in (1, 2))
    assert np.array_equal(one, two) and np.array_equal(one, results["ltpda_py simulate"])
    print("correct: all within 1e-10 of dlsim; default bit-identical for 1 and 2 workers")
    mems = {name: peak_memory(fn) for name, fn in runs.items()}

    out: dict[str, float] = {"max_rel_diff": diffs["ltpda_py simulate"]}
    print(blas_kernels())
    for phase in args.phases.split(","):
        busy = start_busy_core() if phase == "loaded" else None
        try:
            load = os.getloadavg()[0]
            times = run_phase(phase, runs, args.repeats)
        finally:
            stop(busy)
        ours = times["ltpda_py simulate"]
        print(
            f"\n[{phase}] load average {load:.2f}"
            + (" + a busy process pinned to the other core" if busy is not None else "")
        )
        print(f"{'method':26s} {'time [s]':>10s} {'vs ours':>8s} {'peak mem [MB]':>14s} {'max rel diff':>13s}")
        for name in runs:
            print(
                f"{name:26s} {times[name]:10.4f} {times[name] / ours:7.1f}x "
                f"{mems[name] / 2**20:14.1f} {diffs[name]:13.2e}"
            )
            out[f"{phase}:{name}"] = times[name]
    return out


if __name__ == "__main__":
    main()
