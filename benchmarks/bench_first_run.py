"""Benchmark: the README main job on a first run (empty numba cache) and warm (issue 15).

The main job is the README's ``ltpda run pipelines/eh1_heater_experiment.py --out out &&
ltpda replay out/results.nc``.  Each command runs in a child process, as on the command
line, timed by wall clock:

1. **cold**: numba's cache empty (``NUMBA_CACHE_DIR`` a new temporary directory, or with
   ``--fresh-clone`` a ``git clone`` of this repository, whose in-tree ``__pycache__`` is
   empty: no Python bytecode, no numba cache) and the exchange-operator store empty
   (``LTPDA_OPERATOR_CACHE`` a new temporary folder), the defaults otherwise: the kernels
   with a same-bits fallback are deferred (``LTPDA_DEFER_COMPILE=auto``: compiled by one
   background process while the run takes their fallbacks; the benchmark waits for it after
   the job and reports its compile seconds), the others are compiled in parallel worker
   processes when a CPU is idle (``LTPDA_PRECOMPILE=auto``), else lazily at their first call;
2. **warm**: the same commands again, both caches filled (nothing may be deferred then);
3. **cold peers** (same run, each with its own empty caches; ``--peers``, ``--no-peer``):
   ``compiled in the run`` (``LTPDA_DEFER_COMPILE=0``), ``fallback, no background``
   (``LTPDA_DEFER_COMPILE=fallback``) and ``other precompile mode`` (``LTPDA_PRECOMPILE=0``
   or ``1``, whichever ``auto`` did not choose).

Printed: the seconds of numba compilation in the main process (its ``numba:compile``
events), the seconds it waited for the workers and their compile seconds, the wall and CPU
time of both commands (CPU of the command's process and of the children it reaped: the
background compilation counts there only when it ended during the command; its own figures
are printed from its ``.log``), and the ratios to the targets: ≤ 5 s of compilation on first use, the main job
< 30 s on a fresh clone, the warm pipeline run ≤ 10 s.  Asserted: every replay bit-identical
(exit status 0) and every saved object (node id and data bytes) and ``summary.json`` identical
between the cold and the warm runs.

Run: ``python benchmarks/bench_first_run.py [--fresh-clone] [--peers NAMES | --no-peer]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
from numba.core import event

class _Rec(event.Listener):
    depth, total, cpu, kernels, t0, c0 = 0, 0.0, 0.0, {}, 0.0, 0.0
    def on_start(self, ev):
        if self.depth == 0:
            self.t0, self.c0 = time.perf_counter(), time.thread_time()
        self.depth += 1
    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            dt = time.perf_counter() - self.t0
            self.total += dt
            self.cpu += time.thread_time() - self.c0
            self.kernels[ev.data["dispatcher"].py_func.__qualname__] = dt

rec = _Rec()
event.register("numba:compile", rec)
from ltpda_py.cli import main
rc = main(sys.argv[1:])
print("BENCH " + json.dumps({"rc": rc, "compile": rec.total, "compile_cpu": rec.cpu, "kernels": rec.kernels}))
"""

_WORKERS = re.compile(r"(\d+) kernels ready in (\d+) worker processes, ([\d.]+) s of compilation; "
                      r"waited ([\d.]+) s; worker CPU ([\d.]+) s")


_WAIT = r"""
import json, time
from ltpda_py.exec import deferred
t = time.perf_counter()
kernels = deferred.wait_background(timeout=1800)  # until no background compilation holds a kernel lock
print("BENCH " + json.dumps({"waited": time.perf_counter() - t, "kernels": kernels}))
"""


def _wait_background(env: dict, cwd: Path) -> dict:
    """Wait until no background compilation holds a kernel lock; what it compiled (its log)."""
    p = subprocess.run([sys.executable, "-c", _WAIT], cwd=cwd, env=env, capture_output=True, text=True)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("BENCH ")]
    if p.returncode != 0 or not lines:
        raise SystemExit(f"waiting for the background compilation failed:\n{p.stderr[-3000:]}")
    return json.loads(lines[-1][6:])


def _command(src: Path, env: dict, argv: list[str], cwd: Path) -> dict:
    """Run ``ltpda ARGV`` (the console script's ``main``) in a child; wall and CPU time, compile data."""
    t, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run([sys.executable, "-c", _CHILD, "-v", *argv], cwd=cwd, env=env, capture_output=True,
                       text=True)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("BENCH ")]
    if p.returncode != 0 or not lines:
        raise SystemExit(f"ltpda {' '.join(argv)} failed (exit {p.returncode}):\n"
                         f"{p.stdout[-2000:]}\n{p.stderr[-3000:]}")
    out = json.loads(lines[-1][6:])
    if out["rc"] != 0:
        raise SystemExit(f"ltpda {' '.join(argv)} returned {out['rc']}:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}")
    m = _WORKERS.search(p.stderr)
    out.update(wall=wall, cpu=cpu, deferred="in a background process" in p.stderr,
               workers=int(m[2]) if m else 0, worker_compile=float(m[3]) if m else 0.0,
               waited=float(m[4]) if m else 0.0, worker_cpu=float(m[5]) if m else 0.0)
    if argv[0] == "replay":
        assert re.search(r"^(\d+) of \1 objects replayed$", p.stdout, re.M), p.stdout[-2000:]
    return out


def _job(src: Path, env: dict, out: Path) -> dict:
    """The README main job: run, then replay; returns both commands' measurements, then waits
    for a background compilation the job started (``background``: seconds waited after the
    job, and the background's own log)."""
    run = _command(src, env, ["run", str(src / "pipelines" / "eh1_heater_experiment.py"), "--out", str(out)], src)
    replay = _command(src, env, ["replay", str(out / "results.nc")], src)
    bg = _wait_background(env, src) if run["deferred"] or replay["deferred"] else None
    return {"run": run, "replay": replay, "background": bg, "fingerprint": _fingerprint(out)}


def _fingerprint(out: Path) -> str:
    """SHA-256 over every saved object's node id and data bytes, and summary.json."""
    import numpy as np

    import ltpda_py as lp
    from ltpda_py.core.collection import Collection

    h = hashlib.sha256((out / "summary.json").read_bytes())
    res = lp.load(out / "results.nc")
    assert isinstance(res, Collection)
    for key, obj in res.items():
        h.update(key.encode() + obj.history.node.id.encode())
        for name, arr in sorted(obj._data_arrays().items()):
            h.update(name.encode() + np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def _row(label: str, job: dict) -> str:
    r, p = job["run"], job["replay"]
    first_use = r["compile"] + r["waited"] + p["compile"]
    workers = (f"; {r['workers']} workers compiled {r['worker_compile']:.2f} s using {r['worker_cpu']:.2f} s "
               f"CPU in all, run waited {r['waited']:.2f} s" if r["workers"] else
               f"; {r['compile_cpu'] + p['compile_cpu']:.2f} s CPU")
    bg = job["background"]
    deferred = ""
    if bg:
        ks = [k for k in bg["kernels"] if "seconds" in k]
        names = ", ".join(k["kernel"].split(":")[1] for k in ks)
        deferred = (f"\n  {'':<22} deferred to a background process: {names} "
                    f"compiled in {sum(k['seconds'] for k in ks):.2f} s wall, {sum(k['cpu'] for k in ks):.2f} s CPU "
                    f"(process CPU {max([k['process_cpu'] for k in ks] or [0.0]):.2f} s); finished "
                    f"{bg['waited']:.2f} s after the job; all cached: {all(k['cached'] for k in ks)}"
                    + "".join(f"; not asked for by the job: {k['kernel'].split(':')[1]}" for k in bg["kernels"]
                              if "seconds" not in k and not k["cached"]))
    return (f"  {label:<22} run {r['wall']:6.2f} s + replay {p['wall']:6.2f} s = {r['wall'] + p['wall']:6.2f} s "
            f"(CPU {r['cpu']:.2f} + {p['cpu']:.2f} s); "
            f"compilation on first use {first_use:5.2f} s (in-process {r['compile']:.2f} + {p['compile']:.2f}"
            f"{workers}){deferred}")


_PEERS = {
    "compiled in the run": {"LTPDA_DEFER_COMPILE": "0"},
    "fallback, no background": {"LTPDA_DEFER_COMPILE": "fallback"},
    "other precompile mode": None,
}


def _first_use(job: dict) -> float:
    return job["run"]["compile"] + job["run"]["waited"] + job["replay"]["compile"]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fresh-clone", action="store_true",
                    help="git clone this repository (committed HEAD) and run the clone's code")
    ap.add_argument("--peers", default="compiled in the run,fallback, no background",
                    help=f"comma-separated first-run peers in the same run, of: {', '.join(_PEERS)}; '' for none")
    ap.add_argument("--no-peer", action="store_true", help="no peer (the same as --peers '')")
    args = ap.parse_args(argv)
    peers = [] if args.no_peer else [p.strip() for p in args.peers.split(",") if p.strip()]
    # "fallback, no background" contains a comma: re-join the known names
    peers = [n for n in _PEERS if n in ", ".join(peers)]
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (shared machine)")
    print("every cold case: empty numba cache (NUMBA_CACHE_DIR or a fresh clone) and an empty exchange-operator "
          "store (LTPDA_OPERATOR_CACHE = a new temporary folder); the warm run reuses the cold run's caches")
    res: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cases: list[tuple[str, dict | None]] = [("cold", {}), *((f"cold, {n}", _PEERS[n]) for n in peers)]
        for i, (label, extra) in enumerate(cases):
            if extra is None:  # the other compilation mode than the one "auto" chose
                used = res["cold"]["run"]["workers"] > 0
                label, extra = ("cold, lazy workers off", {"LTPDA_PRECOMPILE": "0"}) if used else (
                    "cold, 2 compile workers", {"LTPDA_PRECOMPILE": "1"})
            env = {k: v for k, v in os.environ.items()
                   if k not in ("NUMBA_CACHE_DIR", "LTPDA_PRECOMPILE", "LTPDA_DEFER_COMPILE", "LTPDA_OPERATOR_CACHE")}
            env.update(extra)
            # a fresh environment has an empty exchange-operator store too (the warm run reuses it)
            env["LTPDA_OPERATOR_CACHE"] = str(tmp / f"operators{i}")
            if args.fresh_clone:
                src = tmp / f"clone{i}"
                subprocess.run(["git", "clone", "-q", str(ROOT), str(src)], check=True)
            else:
                src = ROOT
                env["NUMBA_CACHE_DIR"] = str(tmp / f"numba{i}")
            env["PYTHONPATH"] = os.pathsep.join(p for p in (str(src), env.get("PYTHONPATH")) if p)
            res[label] = _job(src, env, tmp / f"out{i}")
            print(_row(label, res[label]), flush=True)
            if i == 0:
                res["warm"] = _job(src, env, tmp / "out_warm")
                print(_row("warm (cache filled)", res["warm"]), flush=True)
                assert res["warm"]["background"] is None, "the warm run deferred a kernel: the cache was not filled"
    prints = {k: v["fingerprint"] for k, v in res.items()}
    assert len(set(prints.values())) == 1, f"saved results differ between the runs: {prints}"
    cold, warm = res["cold"], res["warm"]
    first_use = _first_use(cold)
    total = cold["run"]["wall"] + cold["replay"]["wall"]
    print("results (ids, data, summary.json) identical in every run; every replay bit-identical")
    print(f"first use: {first_use:.2f} s of compilation in the main job (target <= 5 s): "
          f"{first_use / 5:.2f}x the target -> {'MET' if first_use <= 5 else 'NOT MET'}")
    warm_total = warm["run"]["wall"] + warm["replay"]["wall"]
    print(f"main job on a first run: {total:.2f} s (target < 30 s): {total / 30:.2f}x the target -> "
          f"{'MET' if total < 30 else 'NOT MET'}  (first run - warm run: {total - warm_total:.2f} s)")
    mode = "parallel workers" if cold["run"]["workers"] else "lazy, in-process"
    print(f"compilation mode chosen by LTPDA_PRECOMPILE=auto on the cold run: {mode}; deferred kernels: "
          f"{'yes' if cold['background'] else 'none'} (load now {os.getloadavg()[0]:.1f})")
    for label, peer in res.items():
        if label.startswith("cold, "):
            pw, pt = _first_use(peer), peer["run"]["wall"] + peer["replay"]["wall"]
            pc = peer["run"]["cpu"] + peer["replay"]["cpu"]
            ct = cold["run"]["cpu"] + cold["replay"]["cpu"]
            print(f"peer '{label[6:]}', same run: {pw:.2f} s of compilation on first use, main job {pt:.2f} s "
                  f"(CPU {pc:.2f} s); cold / peer: compilation {first_use / max(pw, 1e-9):.2f}, "
                  f"main job {total / pt:.2f}, CPU {ct / pc:.2f}")
    print(f"warm pipeline run (ltpda run, cache filled): {warm['run']['wall']:.2f} s (target <= 10 s): "
          f"{warm['run']['wall'] / 10:.2f}x the target -> {'MET' if warm['run']['wall'] <= 10 else 'NOT MET'}")
    return res


if __name__ == "__main__":
    main()
