"""Benchmark: a 20-member EH1 sweep on a 2-worker Dask LocalCluster against serial execution.

Target (issue 14): ≥ 1.7× the serial throughput on this 2-core machine, with bit-identical
results (every member's tabulated results and the sweep table's history id).

What is timed: the ``sweep(...)`` call alone. The serial sweep runs in a fresh subprocess,
timed from after ``from ltpda_py.exec import sweep`` (ltpda_py imported, nothing computed);
the Dask sweep on a new cluster, timed from after the cluster is up and every worker has
imported ltpda_py (``DaskExecutor.ready()``: the same state as the serial process). Cluster
start and imports are reported beside, with the end-to-end ratio that includes them.

The exchange-operator store (``ltpda_py.lpf.exchange.operator_cache``), ``--operators``:
``cold`` (default): each run starts with its own empty store, so the serial process assembles
the view-factor operators once and the two workers share the assembly between them;
``warm``: both runs read a store filled beforehand (a later sweep on the same mesh);
``off``: no store (every process assembles its own operators, as before the store).

Besides the wall times, the script prints the CPU time (user + sys) of the serial process and
of the Dask workers, and the serial run's mean CPU utilisation (CPU time / wall time; 1.0 = one
core busy). ``--repeat N`` runs N serial/Dask pairs, alternating which goes first (on a
shared machine), and prints the median ratio.

Run: ``python benchmarks/bench_sweep.py [--members 20] [--mesh 0.024] [--no-figures]
[--operators cold|warm|off] [--repeat 1]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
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
    i0 = time.perf_counter()
    from ltpda_py.exec import sweep

    imports = time.perf_counter() - i0
    c0, m0, t0 = _cpu_self(), time.thread_time(), time.perf_counter()
    table = sweep(PIPELINE, out=Path(args.out), **sweep_kwargs(args.members, args.mesh, not args.no_figures))
    wall, cpu, main_cpu = time.perf_counter() - t0, _cpu_self() - c0, time.thread_time() - m0
    print(json.dumps({"wall": wall, "cpu": cpu, "main": main_cpu, "imports": imports, "id": table.history.node.id,
                      "bits": {k: table[k].value.tobytes().hex() for k in table.names}}))


def _store_env(mode: str, tmp: Path, run: str) -> str:
    """The LTPDA_OPERATOR_CACHE value of one run."""
    if mode == "off":
        return "off"
    if mode == "warm":
        return str(tmp / "operators-warm")
    return str(tmp / f"operators-{run}")


def _fill_store(path: str, mesh: float, env: dict) -> float:
    """Fill a store with the operators of the benchmark's mesh, in a separate process."""
    code = ("from ltpda_py.lpf.forces import gain_matrix\n"
            f"gain_matrix('radiation_pressure', mesh={mesh!r}); gain_matrix('radiometer', mesh={mesh!r})\n")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], env={**env, "LTPDA_OPERATOR_CACHE": path}, check=True)
    return time.perf_counter() - t0


def run_serial(args: argparse.Namespace, tmp: Path, env: dict, k: int) -> dict:
    cmd = [sys.executable, __file__, "--serial-child", "--members", str(args.members), "--mesh", str(args.mesh),
           "--out", str(tmp / f"serial{k}")] + (["--no-figures"] if args.no_figures else [])
    store = _store_env(args.operators, tmp, f"serial{k}")
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**env, "LTPDA_OPERATOR_CACHE": store},
                          check=False)
    if proc.returncode:
        sys.exit(f"serial sweep failed:\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_dask(args: argparse.Namespace, tmp: Path, k: int) -> dict:
    from ltpda_py.exec import DaskExecutor, sweep

    os.environ["LTPDA_OPERATOR_CACHE"] = _store_env(args.operators, tmp, f"dask{k}")  # the workers inherit it
    s0 = time.perf_counter()
    with DaskExecutor(n_workers=2) as ex:
        up = time.perf_counter() - s0
        ex.ready()  # workers up and ltpda_py imported (their operators are not assembled yet)
        start = time.perf_counter() - s0
        cpu0 = sum(ex.client.run(_cpu_self).values())
        c0, t0 = _cpu_self(), time.perf_counter()
        table = sweep(PIPELINE, out=tmp / f"dask{k}", executor=ex,
                      **sweep_kwargs(args.members, args.mesh, not args.no_figures))
        wall, c_driver = time.perf_counter() - t0, _cpu_self() - c0
        c_workers = sum(ex.client.run(_cpu_self).values()) - cpu0
    return {"wall": wall, "start": start, "imports": start - up, "workers": c_workers,
            "driver": c_driver, "id": table.history.node.id,
            "bits": {k: table[k].value.tobytes().hex() for k in table.names}}


def report(args: argparse.Namespace, serial: dict, dask: dict) -> float:
    same = dask["id"] == serial["id"] and dask["bits"] == serial["bits"]
    assert same, "the Dask sweep differs from the serial one"
    ratio = serial["wall"] / dask["wall"]
    print(f"{args.members}-member EH1 sweep (mesh {args.mesh} m, member figures {not args.no_figures}, "
          f"operator store {args.operators}):")
    print(f"  serial: {serial['wall']:.1f} s wall, {serial['cpu']:.1f} s CPU -> mean CPU utilisation "
          f"{serial['cpu'] / serial['wall']:.2f} cores; {serial['main']:.1f} s of the CPU in the main thread, "
          f"{serial['cpu'] - serial['main']:.1f} s in other threads (BLAS, view-factor assembly)")
    print(f"  Dask, 2 workers: {dask['wall']:.1f} s wall; CPU {dask['workers']:.1f} s in the workers + "
          f"{dask['driver']:.1f} s in the driver")
    # load-independent bound: serial needs at least its main thread's CPU time (and half its total),
    # two workers at least half of theirs; on a quiet machine the wall ratio is near this
    bound = max(serial["main"], serial["cpu"] / 2) / max(dask["workers"] / 2, 1e-9)
    print(f"  CPU-time estimate of the ratio on a quiet machine: {bound:.2f}x "
          f"(max(serial main thread, serial CPU / 2) / (worker CPU / 2))")
    print(f"  throughput ratio {ratio:.2f}x (target >= 1.7x: {'PASS' if ratio >= 1.7 else 'MISS'}); "
          f"bit-identical (table and history id): {same}")
    e2e = (serial["imports"] + serial["wall"]) / (dask["start"] + dask["wall"])
    print(f"  not timed above: serial import of ltpda_py {serial['imports']:.1f} s; cluster start "
          f"{dask['start']:.1f} s (of which waiting for the workers' import of ltpda_py {dask['imports']:.1f} s); "
          f"end-to-end ratio with them {e2e:.2f}x")
    return ratio


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=20)
    ap.add_argument("--mesh", type=float, default=0.024)
    ap.add_argument("--no-figures", action="store_true", help="members write no figures")
    ap.add_argument("--operators", choices=("cold", "warm", "off"), default="cold",
                    help="exchange-operator store of each run: empty, filled beforehand, or none")
    ap.add_argument("--repeat", type=int, default=1, help="serial/Dask pairs, alternating which runs first")
    ap.add_argument("--serial-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serial_child:
        serial_child(args)
        return
    print(f"load average before: {os.getloadavg()}")
    ratios = []
    with tempfile.TemporaryDirectory() as tmpname:
        tmp = Path(tmpname)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
        if args.operators == "warm":
            print(f"  (store filled beforehand in {_fill_store(_store_env('warm', tmp, ''), args.mesh, env):.1f} s)")
        for k in range(args.repeat):
            if k % 2 == 0:
                serial = run_serial(args, tmp, env, k)
                dask = run_dask(args, tmp, k)
            else:
                dask = run_dask(args, tmp, k)
                serial = run_serial(args, tmp, env, k)
            ratios.append(report(args, serial, dask))
            print(f"  load average: {os.getloadavg()}")
    if args.repeat > 1:
        print(f"median throughput ratio over {args.repeat} alternating pairs: {statistics.median(ratios):.2f}x "
              f"(all: {', '.join(f'{r:.2f}' for r in ratios)})")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
