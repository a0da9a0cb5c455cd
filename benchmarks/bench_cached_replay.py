"""Benchmark: replay of the EH1 results file from the result cache against a cold replay.

Run: ``python benchmarks/bench_cached_replay.py [--mesh 0.012]``. Both replays must be
bit-identical to the stored objects.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", type=float, default=0.012)
    args = ap.parse_args()
    import ltpda_py as lp
    from ltpda_py.exec import ResultCache, replay_with
    from ltpda_py.pipeline import run_pipeline

    print(f"load average before: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as tmp:
        out = run_pipeline(ROOT / "pipelines" / "eh1_heater_experiment.py", {"mesh": args.mesh}, Path(tmp) / "run")
        objs = list(lp.load(out["file"]).values())
        from ltpda_py.lpf import exchange, forces

        forces._gains_cached.cache_clear()  # a cold replay recomputes the gains
        for fn in (exchange.build_mesh, exchange.exchange_operators):
            if hasattr(fn, "cache_clear"):
                fn.cache_clear()
        cache = ResultCache(Path(tmp) / "cache")
        t = time.perf_counter()
        cold = replay_with(objs, cache=cache)
        t_cold = time.perf_counter() - t
        t = time.perf_counter()
        warm = replay_with(objs, cache=cache)
        t_warm = time.perf_counter() - t
    bad = [d for _, _, d in cold + warm if d]
    assert not bad, bad[:3]
    print(f"EH1 replay of {len(objs)} objects (mesh {args.mesh} m): cold {t_cold:.2f} s, from the cache "
          f"{t_warm:.2f} s -> {t_cold / t_warm:.1f}x; all bit-identical ({cache.hits} cache hits)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    sys.exit(main())
