"""Benchmark: a 20-member EH1 sweep on a 2-worker Dask LocalCluster against serial execution.

Target (issue 14): ≥ 1.7× the serial throughput on this 2-core machine, with bit-identical
results (every member's tabulated results and the sweep table's history id).

Run: ``python benchmarks/bench_sweep.py [--members 20] [--mesh 0.024]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

PIPELINE = Path(__file__).resolve().parents[1] / "pipelines" / "eh1_heater_experiment.py"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=20)
    ap.add_argument("--mesh", type=float, default=0.024)
    args = ap.parse_args()
    from ltpda_py.exec import DaskExecutor, sweep

    kw = {"samples": args.members, "seed": 7, "base": {"mesh": args.mesh},
          "vary": {"amplitude": "uniform:0.005:0.015", "optics.eps_eh": "uniform:0.03:0.05"},
          "keys": ["snr_a_x", "P_for_snr"]}
    print(f"load average before: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        serial = sweep(PIPELINE, out=Path(tmp) / "serial", **kw)
        t_serial = time.perf_counter() - t
        with DaskExecutor(n_workers=2) as ex:
            ex.map(abs, [1, 2])  # workers up before timing
            t = time.perf_counter()
            parallel = sweep(PIPELINE, out=Path(tmp) / "dask", executor=ex, **kw)
            t_dask = time.perf_counter() - t
    same = all(serial[k].value.tobytes() == parallel[k].value.tobytes() for k in serial.names)
    assert same and serial.history.node.id == parallel.history.node.id, "Dask sweep differs from serial"
    print(f"{args.members}-member EH1 sweep (mesh {args.mesh} m): serial {t_serial:.1f} s, "
          f"Dask 2 workers {t_dask:.1f} s -> {t_serial / t_dask:.2f}x (target >= 1.7x); bit-identical: {same}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
