"""Benchmark: repository submit and search rates with 10,000 objects, on SQLite and PostgreSQL.

Target (issue 14): a search by metadata in under 50 ms. PostgreSQL is measured when
``LTPDA_TEST_PG_URL`` is set (``bash .ci/postgres.sh start /tmp/pg`` prints it) or ``--pg URL``
is given.

The repository is filled with ``submit_many`` in batches of 100 (one transaction per batch);
the rate of single ``submit`` calls is measured on the first objects. Every object is a scalar
Constant whose history is one node; every submit writes a verified netCDF file, which is most
of its cost. Each search is checked against the answer known from how the objects were made.

Run: ``python benchmarks/bench_repo.py [--n 10000]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

BATCH = 100


def bench(url: str | None, n: int, label: str) -> None:
    import ltpda_py as lp
    from ltpda_py.repo import Repository

    with tempfile.TemporaryDirectory() as tmp:
        if url:
            import sqlalchemy as sa

            from ltpda_py.repo import schema

            engine = sa.create_engine(url)
            schema.metadata.drop_all(engine)
            engine.dispose()
        repo = Repository(tmp, url=url)
        objs = [lp.Constant(float(i), units="K", name=f"c{i}") for i in range(n)]
        meta = [{"experiment": f"exp{i % 50}", "keywords": [f"k{i % 7}"], "author": "bench"} for i in range(n)]
        n_single = min(200, n)
        t = time.perf_counter()
        for o, m in zip(objs[:n_single], meta[:n_single]):
            repo.submit(o, **m)
        t_single = time.perf_counter() - t
        t = time.perf_counter()
        for start in range(n_single, n, BATCH):  # batches share experiment and keywords: group by them
            groups: dict[tuple, list] = {}
            for i in range(start, min(start + BATCH, n)):
                groups.setdefault((meta[i]["experiment"], meta[i]["keywords"][0]), []).append(objs[i])
            for (exp, kw), group in groups.items():
                repo.submit_many(group, experiment=exp, keywords=[kw], author="bench")
        t_batch = time.perf_counter() - t
        assert len(repo) == n
        mid = n // 2
        queries = {
            "experiment": ({"experiment": "exp7"}, n // 50),
            "keyword (limit 100)": ({"keyword": "k3", "limit": 100}, min(100, len(range(3, n, 7)))),
            "name": ({"name": f"c{mid}"}, 1),
            "op + parameter": ({"op": "Constant", "params": {"value": float(mid)}}, 1),
            "experiment + keyword": ({"experiment": "exp7", "keyword": "k0"},
                                     sum(1 for i in range(n) if i % 50 == 7 and i % 7 == 0)),
        }
        times = {}
        for what, (kw, expect) in queries.items():
            found = repo.search(**kw)
            assert len(found) == expect, (what, len(found), expect)
            t = time.perf_counter()
            for _ in range(10):
                repo.search(**kw)
            times[what] = (time.perf_counter() - t) / 10
        got = repo.get(f"c{mid}")
        assert float(got.value) == float(mid)
        repo.close()
        print(f"{label}, {n} objects: submit {n_single / t_single:.0f} objects/s one by one, "
              f"{(n - n_single) / max(t_batch, 1e-9):.0f} objects/s in batches of {BATCH} "
              f"({t_single + t_batch:.0f} s in all)")
        print("  search: " + ", ".join(f"{k} {1e3 * v:.1f} ms" for k, v in times.items())
              + f"  (target < 50 ms: {'PASS' if max(times.values()) < 0.05 else 'MISS'})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--pg", default=os.environ.get("LTPDA_TEST_PG_URL"), help="PostgreSQL URL")
    ap.add_argument("--no-sqlite", action="store_true")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    if not args.no_sqlite:
        bench(None, args.n, "SQLite")
    if args.pg:
        bench(args.pg, args.n, "PostgreSQL")
    else:
        print("PostgreSQL: not measured (set LTPDA_TEST_PG_URL or give --pg URL)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
