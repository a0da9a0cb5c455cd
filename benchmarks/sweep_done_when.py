"""Issue 14's "done when", end to end: a 100-member Monte-Carlo sweep of the EH1 pipeline on Dask.

1. The sweep runs serially and on a 2-worker Dask LocalCluster (or ``--scheduler tcp://…``);
   the Dask table has the same bits and the same history id as the serial one, and so does
   every member's tabulated result.
2. The Dask run submits every member's results (``--submit-all``; by default its tabulated
   results and the force ``F_x``, each a file with its whole history) to a repository (SQLite in a temporary folder,
   or ``--db URL``, e.g. PostgreSQL); each member is then found by its parameters — the heater
   amplitude (an argument of ``lpf.heater_inputs``) and the EH emissivity (of
   ``lpf.force_block``) — and only that member, and the stored value equals the serial one.
3. A second run of the same sweep with the same result cache is served from it: every member's
   run is read whole (its verified results file, found by the member's full specification), no
   member's pipeline runs, nothing new is written to the cache, and the table has the same bits
   (check 4).

The first (Dask) run keeps one results file per member in the cache and only the node results
that took at least ``--min-seconds`` (default: the cache's 0.05 s); ``--node-cache-only
--min-seconds 0`` is the cache of session 4 (every recorded result, no whole runs) for
comparison. Wall times, the driver's CPU time and the Dask workers' CPU time of each phase are
printed, with the load average.

Each check prints PASS or FAIL; the exit status is 0 only when all pass. The members write no
figures (``member_figures=False``) to keep the run short; the rest is the pipeline as it is.

Run: ``python benchmarks/sweep_done_when.py [--members 100] [--mesh 0.024] [--total 20000] [--db URL]``
(``--mesh 0.046 --total 4000`` for a quicker run: coarser gains, a shorter record).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PIPELINE = ROOT / "pipelines" / "eh1_heater_experiment.py"
VARY = {"amplitude": "uniform:0.005:0.015", "optics.eps_eh": "uniform:0.03:0.05"}
KEYS = ["snr_a_x", "P_for_snr"]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=100)
    ap.add_argument("--mesh", type=float, default=0.024)
    ap.add_argument("--total", type=float, default=20000.0, help="record length, s (heating for half of it)")
    ap.add_argument("--seed", type=int, default=14)
    ap.add_argument("--db", help="repository database URL (default: SQLite in a temporary folder)")
    ap.add_argument("--scheduler", help="Dask scheduler address (default: a 2-worker LocalCluster)")
    ap.add_argument("--min-seconds", type=float, default=None,
                    help="node results kept only if they took this long (default: the cache's 0.05 s)")
    ap.add_argument("--node-cache-only", action="store_true",
                    help="no whole runs in the cache (session 4's cache; with --min-seconds 0: every node)")
    ap.add_argument("--submit-all", action="store_true",
                    help="submit all 65 results of every member (default: the tabulated ones and F_x)")
    args = ap.parse_args()
    from ltpda_py.exec import DaskExecutor, ResultCache, member_settings, sweep
    from ltpda_py.repo import Repository

    print(f"load average before: {os.getloadavg()}")
    base = {"mesh": args.mesh, "total": args.total, "duration": min(4000.0, args.total / 2)}
    kw = {"samples": args.members, "seed": args.seed, "vary": VARY, "base": base, "keys": KEYS,
          "member_figures": False, "name": "eh1_mc"}
    checks: list[tuple[str, bool]] = []

    def check(what: str, ok: bool) -> None:
        checks.append((what, bool(ok)))
        print(f"  [{'PASS' if ok else 'FAIL'}] {what}", flush=True)

    def same(a, b) -> bool:
        return a.names == b.names and a.history.node.id == b.history.node.id and all(
            a[k].value.tobytes() == b[k].value.tobytes() for k in a.names)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t_chain = time.perf_counter()
        t, c = time.perf_counter(), time.process_time()
        serial = sweep(PIPELINE, out=tmp / "serial", **kw)
        t_serial, c_serial = time.perf_counter() - t, time.process_time() - c
        print(f"serial sweep: {args.members} members ({base}) in {t_serial:.1f} s, {c_serial:.1f} s CPU; "
              f"load {os.getloadavg()[0]:.1f}", flush=True)
        repo = Repository(tmp / "repo", url=args.db)
        cache = ResultCache(tmp / "cache", runs=not args.node_cache_only,
                            **({} if args.min_seconds is None else {"min_seconds": args.min_seconds}))
        with DaskExecutor(args.scheduler, n_workers=2) as ex:

            def worker_cpu() -> float:
                return sum(ex.client.run(time.process_time).values())

            t, c, w = time.perf_counter(), time.process_time(), worker_cpu()
            dask = sweep(PIPELINE, out=tmp / "dask", executor=ex, repository=repo, cache=cache,
                         submit=None if args.submit_all else [*KEYS, "F_x"], **kw)
            t_dask, c_dask, w_dask = time.perf_counter() - t, time.process_time() - c, worker_cpu() - w
            runs_kept = len(list((tmp / "cache").glob("runs/*/*.nc")))
            nodes_kept = len(list((tmp / "cache").glob("??/*.nc")))
            print(f"Dask sweep ({ex!r}), submitting to {repo!r}, filling the cache ({runs_kept} runs, "
                  f"{nodes_kept} node results kept): {t_dask:.1f} s, CPU {c_dask:.1f} s driver + {w_dask:.1f} s "
                  f"workers; load {os.getloadavg()[0]:.1f}", flush=True)
            check(f"Dask table == serial table, bit for bit, same history id ({len(serial.names)} columns)",
                  same(dask, serial))

            t = time.perf_counter()
            found_ok = 0
            settings = member_settings(samples=args.members, seed=args.seed, vary=VARY)
            for i, s in enumerate(settings):
                hits = repo.search(experiment="eh1_mc", nodes=[
                    {"op": "lpf.heater_inputs", "params": {"amplitude": s["amplitude"]}},
                    {"op": "lpf.force_block", "params": {"optics.eps_eh": s["optics.eps_eh"]}}], name="snr_a_x")
                if (len(hits) == 1 and hits[0].keywords == ("sweep", f"member_{i:04d}")
                        and json.loads(hits[0].description) == s
                        and float(repo.get(hits[0].id).value) == serial["snr_a_x"].value[i]):
                    found_ok += 1
            t_search = time.perf_counter() - t
            check(f"every member found in the repository by its parameters, and only it: {found_ok}/{args.members} "
                  f"({len(repo)} objects stored; {1e3 * t_search / args.members:.1f} ms per member: search + "
                  f"retrieve + verify)", found_ok == args.members)

            entries = sorted(p.relative_to(tmp / "cache") for p in (tmp / "cache").rglob("*") if p.is_file())
            t, c, w = time.perf_counter(), time.process_time(), worker_cpu()
            again = sweep(PIPELINE, out=tmp / "again", executor=ex, cache=cache, **kw)
            t_again, c_again, w_again = time.perf_counter() - t, time.process_time() - c, worker_cpu() - w
        t_chain = time.perf_counter() - t_chain
        stats = [m["cache"] for m in json.loads((tmp / "again" / "sweep.json").read_text())["members"]]
        n_runs = sum(c["run"] == "hit" for c in stats)
        print(f"second run of the same sweep with the cache: {t_again:.1f} s, CPU {c_again:.1f} s driver + "
              f"{w_again:.1f} s workers; load {os.getloadavg()[0]:.1f}", flush=True)
        new = sorted(p.relative_to(tmp / "cache") for p in (tmp / "cache").rglob("*") if p.is_file())
        if args.node_cache_only:
            check(f"second run from the cache: every member had node hits ({sum(c['hits'] for c in stats)} in all, "
                  f"{sum(c['misses'] for c in stats)} misses), no new cache entries ({len(entries)})",
                  all(c["hits"] > 0 for c in stats) and new == entries)
        else:
            check(f"second run from the cache: {n_runs}/{args.members} member runs read whole (verified), "
                  f"{sum(c['hits'] + c['misses'] for c in stats)} node look-ups, no new cache entries "
                  f"({len(entries)} files)", n_runs == args.members and new == entries)
        check("second run == serial table, bit for bit, same history id", same(again, serial))
        repo.close()
    print(f"times: serial {t_serial:.1f} s, Dask {t_dask:.1f} s ({t_serial / t_dask:.2f}x, with repository "
          f"submits and cache writes), repository checks {t_search:.1f} s, cached rerun on Dask {t_again:.1f} s "
          f"({t_serial / t_again:.2f}x serial); whole chain {t_chain:.1f} s")
    print(f"load average after: {os.getloadavg()}")
    ok = all(c for _, c in checks)
    print("ALL CHECKS PASS" if ok else "SOME CHECKS FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
