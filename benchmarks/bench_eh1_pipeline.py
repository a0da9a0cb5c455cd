"""Benchmark: the EH1 heater-experiment pipeline end to end, warm (numba cache filled; issue 15
target <= 10 s), with where its time goes, against the straightforward method it replaced,
measured in the same run.

Breakdown of the same run (timing wrappers around ``gain_matrix``, the save and the
pipeline's ``figures``): the force gains of both effects, the figures, the save of
``results.nc``; the rest (heaters, thermal model, assembly, discretisation, simulation,
spectra, summary) is the pipeline time minus those.

Straightforward method: the same force gains from a full dense radiosity solve
(``solver="full"``, no symmetry reduction) and the simulation by ``scipy.signal.dlsim``.

Run: ``python benchmarks/bench_eh1_pipeline.py [--mesh 0.012]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from _blas import blas_kernels  # benchmarks/_blas.py

# the on-disk exchange-operator store (lpf/exchange/operator_cache.py) is off unless the caller
# sets LTPDA_OPERATOR_CACHE: what is timed here is the computation, not a read of stored operators
os.environ.setdefault("LTPDA_OPERATOR_CACHE", "off")


def _clear_caches() -> None:
    """Forget in-process caches of gains and exchange operators (cold timings)."""
    from ltpda_py.lpf import exchange, forces

    forces._gains_cached.cache_clear()
    for fn in (exchange.build_mesh, exchange.exchange_operators):
        if hasattr(fn, "cache_clear"):
            fn.cache_clear()


@contextmanager
def _phase_timers() -> Iterator[dict[str, float]]:
    """Seconds spent inside the run in the force gains, the save and the figures (wrappers)."""
    from ltpda_py import pipeline as pipeline_module
    from ltpda_py.lpf import forces

    phases = {"gains": 0.0, "save": 0.0, "figures": 0.0}

    def timed(name, fn):
        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                phases[name] += time.perf_counter() - t
        return wrapper

    saved = (forces.gain_matrix, pipeline_module.save, pipeline_module.load_pipeline)

    def load(path):
        module = saved[2](path)
        module.figures = timed("figures", module.figures)
        return module

    forces.gain_matrix = timed("gains", forces.gain_matrix)
    pipeline_module.save = timed("save", pipeline_module.save)
    pipeline_module.load_pipeline = load
    try:
        yield phases
    finally:
        forces.gain_matrix, pipeline_module.save, pipeline_module.load_pipeline = saved


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--mesh", type=float, default=0.012)
    parser.add_argument("--skip-full", action="store_true", help="skip the slow dense-solve comparator")
    args = parser.parse_args()

    import scipy.signal

    import ltpda_py as lp
    from ltpda_py.lpf import exchange
    from ltpda_py.lpf.geometry import Geometry, SurfaceOptics
    from ltpda_py.pipeline import run_pipeline

    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (shared machine)")
    print(blas_kernels())
    pipeline = Path(__file__).resolve().parents[1] / "pipelines" / "eh1_heater_experiment.py"
    _clear_caches()
    with tempfile.TemporaryDirectory() as tmp:
        with _phase_timers() as phases:
            t = time.perf_counter()
            out = run_pipeline(pipeline, {"mesh": args.mesh}, tmp)
            t_pipeline = time.perf_counter() - t
        _clear_caches()
        t = time.perf_counter()
        outcomes = lp.replay_many(list(lp.load(Path(tmp) / "results.nc")))
        t_replay = time.perf_counter() - t
        assert all(d is None for _, _, d in outcomes)
        res = out["results"]
    t_figures, t_save, t_gains_run = phases["figures"], phases["save"], phases["gains"]

    # components of our method
    _clear_caches()
    t = time.perf_counter()
    lp.lpf.gain_matrix("radiation_pressure", mesh=args.mesh)
    lp.lpf.gain_matrix("radiometer", mesh=args.mesh)
    t_gains = time.perf_counter() - t
    model = res["model"].discretize(dt=1.0)
    u = {"H1": res["H1"], "H2": res["H2"]}
    t = time.perf_counter()
    sim = model.simulate(u)
    t_sim = time.perf_counter() - t

    # straightforward comparators
    t = time.perf_counter()
    _, y_dlsim, _ = scipy.signal.dlsim((model.A, model.B, model.C, model.D, 1.0),
                                        np.column_stack([res["H1"].y, res["H2"].y]))
    t_dlsim = time.perf_counter() - t
    k = model.output_index("F_x")
    diff = np.max(np.abs(y_dlsim[:, k] - sim["F_x"].y)) / np.max(np.abs(y_dlsim[:, k]))
    if args.skip_full:
        t_full = float("nan")
    else:
        geo = Geometry()
        t = time.perf_counter()
        exchange.radiation_pressure_gains(geo, SurfaceOptics(0.02, 0.98), SurfaceOptics(0.05, 0.95),
                                          mesh=args.mesh, solver="full")
        exchange.radiometer_gains(geo, mesh=args.mesh, solver="full")
        t_full = time.perf_counter() - t

    t_rest = t_pipeline - t_gains_run - t_figures - t_save
    rows = [
        ("whole pipeline (run + save + figures), warm", f"{t_pipeline:.2f} s", "<= 10 s",
         f"{t_pipeline / 10:.2f}x the target: " + ("PASS" if t_pipeline <= 10 else "MISS")),
        ("  of which force gains, both effects", f"{t_gains_run:.2f} s", "-", f"{t_gains_run / t_pipeline:.0%}"),
        ("  of which figures (with the matplotlib import)", f"{t_figures:.2f} s", "-",
         f"{t_figures / t_pipeline:.0%}"),
        ("  of which save (results.nc)", f"{t_save:.2f} s", "-", f"{t_save / t_pipeline:.0%}"),
        ("  rest (model, simulate, spectra, summary)", f"{t_rest:.2f} s", "-", f"{t_rest / t_pipeline:.0%}"),
        ("replay of every output from the file (cold)", f"{t_replay:.2f} s", "-", "-"),
        ("force gains, both effects (symmetric solve), again", f"{t_gains:.2f} s", "-", "-"),
        ("  ... same meshes, full dense solve", f"{t_full:.2f} s", "-",
         f"{t_full / t_gains:.1f}x faster" if np.isfinite(t_full) else "skipped"),
        ("simulation, 20000 steps (ltpda_py)", f"{t_sim * 1e3:.1f} ms", "-", "-"),
        ("  ... scipy.signal.dlsim", f"{t_dlsim * 1e3:.1f} ms", "-", f"{t_dlsim / t_sim:.1f}x faster"),
        ("  ... max |F_x difference| / max |F_x|", f"{diff:.1e}", "<= 1e-10", "PASS" if diff <= 1e-10 else "MISS"),
    ]
    print(f"EH1 pipeline benchmark (mesh = {args.mesh} m)")
    for row in rows:
        print(f"  {row[0]:<50} {row[1]:>12}  {row[2]:>9}  {row[3]}")


if __name__ == "__main__":
    main()
