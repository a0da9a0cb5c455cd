"""Benchmark: repository submit and search rates with 10,000 objects, on SQLite and PostgreSQL.

Target (issue 14): a search by metadata in under 50 ms. PostgreSQL is measured when
``LTPDA_TEST_PG_URL`` is set (``bash .ci/postgres.sh start /tmp/pg`` prints it).

Run: ``python benchmarks/bench_repo.py [--n 10000]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time


def bench(url: str | None, n: int, label: str) -> None:
    import ltpda_py as lp
    from ltpda_py.repo import Repository

    with tempfile.TemporaryDirectory() as tmp:
        if url:
            import sqlalchemy as sa

            from ltpda_py.repo import schema

            schema.metadata.drop_all(sa.create_engine(url))
        repo = Repository(tmp, url=url)
        objs = [lp.Constant(float(i), units="K", name=f"c{i}") for i in range(n)]
        t = time.perf_counter()
        for i, o in enumerate(objs):
            repo.submit(o, experiment=f"exp{i % 50}", keywords=[f"k{i % 7}"], author="bench")
        t_submit = time.perf_counter() - t
        times = {}
        mid = n // 2
        queries = {"experiment": {"experiment": "exp7"}, "keyword": {"keyword": "k3", "limit": 100},
                   "name": {"name": f"c{mid}"}, "op+param": {"op": "Constant", "params": {"value": float(mid)}}}
        for what, kw in queries.items():
            repo.search(**kw)
            t = time.perf_counter()
            for _ in range(10):
                found = repo.search(**kw)
            times[what] = (time.perf_counter() - t) / 10
            assert found, what
        print(f"{label}: submit {n / t_submit:.0f} objects/s ({t_submit:.1f} s for {n}); search "
              + ", ".join(f"{k} {1e3 * v:.1f} ms" for k, v in times.items())
              + f"  (target < 50 ms: {'PASS' if max(times.values()) < 0.05 else 'MISS'})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000)
    args = ap.parse_args()
    print(f"load average: {os.getloadavg()}")
    bench(None, args.n, "SQLite")
    if os.environ.get("LTPDA_TEST_PG_URL"):
        bench(os.environ["LTPDA_TEST_PG_URL"], args.n, "PostgreSQL")


if __name__ == "__main__":
    main()
