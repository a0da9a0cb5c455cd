"""Benchmark: a 20-member EH1 sweep on a 2-worker Dask LocalCluster against serial execution.

Target (issue 14): ≥ 1.7× the serial throughput on this 2-core machine, with bit-identical
results (every member's tabulated results and the sweep table's history id).

Both runs start cold in fresh processes (no gains or view factors cached yet): the serial sweep
in a subprocess, the Dask sweep on a new cluster. Besides the wall times, the script prints the
CPU time (user + sys) of the serial process and of the Dask workers, and the serial run's mean
CPU utilisation (CPU time / wall time; 1.0 = one core busy): a serial member that already kept
both cores busy would bound the ratio near 1 whatever the executor does.

Run: ``python benchmarks/bench_sweep.py [--members 20] [--mesh 0.024] [--no-figures]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PIPELINE = ROOT / "pipelines" / "eh1_heater_experiment.py"


def sweep_kwargs(members: int, mesh: float, figures: bool) -> dict:
    return {"samples": members, "seed": 7, "base": {"mesh": mesh},
            "vary": {"amplitude": "uniform:0.005:0.015", "optics.eps_eh": "uniform:0.03:0.05"},
            "keys": ["snr_a_x", "P_for_snr"], "member_figures": figures}


def _cpu_self() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def serial_child(args: argparse.Namespace) -> None:
    """In a fresh process: the serial sweep; prints wall and CPU time and the table's bits as JSON."""
    from ltpda_py.exec import sweep

    c0, m0, t0 = _cpu_self(), time.thread_time(), time.perf_counter()
    table = sweep(PIPELINE, out=Path(args.out), **sweep_kwargs(args.members, args.mesh, not args.no_figures))
    wall, cpu, main_cpu = time.perf_counter() - t0, _cpu_self() - c0, time.thread_time() - m0
    print(json.dumps({"wall": wall, "cpu": cpu, "main": main_cpu, "id": table.history.node.id,
                      "bits": {k: table[k].value.tobytes().hex() for k in table.names}}))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=20)
    ap.add_argument("--mesh", type=float, default=0.024)
    ap.add_argument("--no-figures", action="store_true", help="members write no figures")
    ap.add_argument("--serial-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serial_child:
        serial_child(args)
        return
    from ltpda_py.exec import DaskExecutor, sweep

    print(f"load average before: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
        cmd = [sys.executable, __file__, "--serial-child", "--members", str(args.members), "--mesh", str(args.mesh),
               "--out", str(Path(tmp) / "serial")] + (["--no-figures"] if args.no_figures else [])
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
        if proc.returncode:
            sys.exit(f"serial sweep failed:\n{proc.stderr[-4000:]}")
        serial = json.loads(proc.stdout.strip().splitlines()[-1])
        with DaskExecutor(n_workers=2) as ex:
            ex.map(abs, [1, 2])  # worker processes up before timing (their caches are still cold)
            cpu0 = sum(ex.client.run(_cpu_self).values())
            c0, t0 = _cpu_self(), time.perf_counter()
            table = sweep(PIPELINE, out=Path(tmp) / "dask", executor=ex,
                          **sweep_kwargs(args.members, args.mesh, not args.no_figures))
            t_dask, c_driver = time.perf_counter() - t0, _cpu_self() - c0
            c_workers = sum(ex.client.run(_cpu_self).values()) - cpu0
    same = table.history.node.id == serial["id"] and all(
        table[k].value.tobytes().hex() == serial["bits"][k] for k in table.names)
    assert same, "the Dask sweep differs from the serial one"
    ratio = serial["wall"] / t_dask
    print(f"{args.members}-member EH1 sweep (mesh {args.mesh} m, member figures {not args.no_figures}):")
    print(f"  serial: {serial['wall']:.1f} s wall, {serial['cpu']:.1f} s CPU -> mean CPU utilisation "
          f"{serial['cpu'] / serial['wall']:.2f} cores; {serial['main']:.1f} s of the CPU in the main thread, "
          f"{serial['cpu'] - serial['main']:.1f} s in other threads (BLAS, view-factor assembly)")
    print(f"  Dask, 2 workers: {t_dask:.1f} s wall; CPU {c_workers:.1f} s in the workers + {c_driver:.1f} s in "
          f"the driver")
    # load-independent bound: serial needs at least its main thread's CPU time (and half its total),
    # two workers at least half of theirs; on a quiet machine the wall ratio is near this
    bound = max(serial["main"], serial["cpu"] / 2) / max(c_workers / 2, 1e-9)
    print(f"  CPU-time estimate of the ratio on a quiet machine: {bound:.2f}x "
          f"(max(serial main thread, serial CPU / 2) / (worker CPU / 2))")
    print(f"  throughput ratio {ratio:.2f}x (target >= 1.7x: {'PASS' if ratio >= 1.7 else 'MISS'}); "
          f"bit-identical (table and history id): {same}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
