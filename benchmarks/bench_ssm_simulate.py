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

Run from the repository root: ``PYTHONPATH=. python benchmarks/bench_ssm_simulate.py``
(options ``--steps N --repeats R --no-control``), or after ``pip install -e .``.
"""

from __future__ import annotations

import argparse
import os
import time
import tracemalloc
from collections.abc import Callable

import numpy as np
import scipy.signal as sig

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


def best_time(fn: Callable[[], object], repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def peak_memory(fn: Callable[[], object]) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-control", action="store_true", help="skip python-control")
    args = ap.parse_args(argv)

    Ad, Bd, Cd, Dd = benchmark_model()
    u = benchmark_input(Bd.shape[1], args.steps)
    rho = np.max(np.abs(np.linalg.eigvals(Ad)))
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (shared machine)")
    print(
        f"model: n={Ad.shape[0]} m={Bd.shape[1]} p={Cd.shape[0]} steps={args.steps} "
        f"spectral radius={rho:.8f}"
    )

    system = (Ad, Bd, Cd, Dd, 1.0)
    import ltpda_py as lp

    model = lp.StateSpaceModel(
        Ad, Bd, Cd, Dd, dt=1.0, inputs=["H1", "H2"], input_units="W", output_units="K"
    )
    series = {
        nm: lp.TimeSeries(u[k], fs=1.0, units="W", name=nm) for k, nm in enumerate(model.inputs)
    }

    def simulate_ao():
        return model.simulate(series)  # recorded operation: checks, units, 30 TimeSeries, one node

    runs: dict[str, Callable[[], np.ndarray]] = {
        "ltpda_py simulate": lambda: simulate(Ad, Bd, Cd, Dd, u),
        "ltpda_py AO simulate": simulate_ao,
        "scipy dlsim": lambda: sig.dlsim(system, u.T)[1].T,
    }
    if not args.no_control:
        import control

        sys_c = control.ss(Ad, Bd, Cd, Dd, 1.0)
        runs["control forced_response"] = lambda: control.forced_response(sys_c, inputs=u).outputs

    _, _, info = simulate_detailed(Ad, Bd, Cd, Dd, u)
    print(
        f"simulate: method={info.method} L={info.block_length} "
        f"check error={info.check_error:.2e} fallback={info.fell_back}"
    )

    results = {name: fn() for name, fn in runs.items()}
    # the AO result is a Collection of TimeSeries; stacked here, outside every timing
    results["ltpda_py AO simulate"] = np.vstack([ts.y for ts in results["ltpda_py AO simulate"]])
    ref = results["scipy dlsim"]
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    times, mems = {}, {}
    for name, fn in runs.items():
        times[name] = best_time(fn, args.repeats)  # same repeats for every method
        mems[name] = peak_memory(fn)
    ours = times["ltpda_py simulate"]
    print(
        f"{'method':26s} {'time [s]':>10s} {'speed-up':>9s} {'peak mem [MB]':>14s} "
        f"{'max rel diff':>13s}"
    )
    out = {}
    for name in runs:
        diff = float(np.max(np.abs(np.asarray(results[name]) - ref) / scale))
        print(
            f"{name:26s} {times[name]:10.4f} {times[name] / ours:8.1f}x "
            f"{mems[name] / 2**20:14.1f} {diff:13.2e}"
        )
        out[name] = times[name]
    out["max_rel_diff"] = float(np.max(np.abs(results["ltpda_py simulate"] - ref) / scale))
    return out


if __name__ == "__main__":
    main()
