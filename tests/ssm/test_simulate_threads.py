"""The parallel lifted simulation (issue 15): results independent of the number of workers
and of the BLAS thread count, equal to scipy's ``dlsim`` to rounding, and the measured
worker choice and task runner behave as documented.

Oracle: :func:`scipy.signal.dlsim` (the plain recursion) and bit-equality across worker
counts; the plain-BLAS path (``workers="blas"``) is the behaviour before issue 15.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sig
from threadpoolctl import threadpool_limits

from ltpda_py.ssm import _simulate
from ltpda_py.ssm._simulate import simulate, simulate_detailed
from ltpda_py.ssm._threads import WorkerChoice, max_workers, run_tasks


def _model(n=9, m=2, p=5, seed=3, radius=0.995):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= radius / np.max(np.abs(np.linalg.eigvals(A)))
    return A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))


def _rel(y, ref):
    return float(np.max(np.abs(y - ref) / np.max(np.abs(ref), axis=1, keepdims=True)))


@pytest.mark.parametrize("states", [False, True])
def test_bits_do_not_depend_on_workers_or_blas_threads(states):
    A, B, C, D = _model()
    N = 16 * (4 * _simulate._ROWS) + 7  # several row chunks, a partial last block
    u = np.random.default_rng(5).standard_normal((2, N))
    x0 = np.linspace(-1.0, 1.0, 9)
    ref = simulate(A, B, C, D, u, x0=x0, return_states=states, block_length=16, workers=1)
    for w in {1, 2, 3, max_workers()}:
        for blas in (1, 2):
            with threadpool_limits(blas, user_api="blas"):
                got = simulate(A, B, C, D, u, x0=x0, return_states=states, block_length=16, workers=w)
            for a, b in zip(np.atleast_3d(got) if not states else got, np.atleast_3d(ref) if not states else ref):
                np.testing.assert_array_equal(a, b)
    y = ref[0] if states else ref
    _, y_ref, x_ref = sig.dlsim((A, B, C, D, 1.0), u.T, x0=x0)
    assert _rel(y, y_ref.T) < 1e-11
    if states:
        assert _rel(ref[1], x_ref.T) < 1e-11


def test_auto_pools_long_records_and_keeps_short_ones_on_the_blas_path():
    A, B, C, D = _model(n=6, m=1, p=3)
    L = 16
    short = np.random.default_rng(1).standard_normal((1, L * (_simulate._POOL_MIN_BLOCKS - 1)))
    np.testing.assert_array_equal(
        simulate(A, B, C, D, short, block_length=L), simulate(A, B, C, D, short, block_length=L, workers="blas")
    )
    long = np.random.default_rng(2).standard_normal((1, L * _simulate._POOL_MIN_BLOCKS + 3))
    auto = simulate(A, B, C, D, long, block_length=L)
    np.testing.assert_array_equal(auto, simulate(A, B, C, D, long, block_length=L, workers=1))
    _, y_ref, _ = sig.dlsim((A, B, C, D, 1.0), long.T)
    assert _rel(auto, y_ref.T) < 1e-11


def test_lifted_check_and_fallback_still_apply_with_workers():
    # strong transient growth: the lifted result fails its check and the loop is used
    n = 12
    A = 0.5 * np.eye(n) + np.diag(np.full(n - 1, 3.0), 1)
    B, C, D = np.ones((n, 1)), np.ones((1, n)), np.zeros((1, 1))
    u = np.random.default_rng(0).standard_normal((1, 16 * 4200))
    y, _, info = simulate_detailed(A, B, C, D, u, block_length=16, workers=2)
    _, y_ref, _ = sig.dlsim((A, B, C, D, 1.0), u.T)
    assert _rel(y, y_ref.T) < 1e-9
    assert info.method in ("lifted", "loop") and (info.fell_back or info.check_error <= 1e-11)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "two"])
def test_bad_workers(bad):
    A, B, C, D = _model(n=2, m=1, p=1)
    with pytest.raises(ValueError, match="workers"):
        simulate(A, B, C, D, np.ones((1, 10)), workers=bad)


def test_run_tasks_runs_each_task_once_and_raises_the_first_error():
    hits = np.zeros(50, dtype=int)

    def mark(k):
        def task():
            hits[k] += 1

        return task

    run_tasks([mark(k) for k in range(50)], 3)
    assert np.all(hits == 1)

    def boom():
        raise RuntimeError("task failed")

    with pytest.raises(RuntimeError, match="task failed"):
        run_tasks([mark(0), boom, mark(1)], 2)


def test_worker_choice_tries_each_then_follows_the_faster(monkeypatch):
    monkeypatch.setattr("ltpda_py.ssm._threads.max_workers", lambda: 2)
    wc = WorkerChoice(explore=4)
    first, second = wc.pick("k"), None
    wc.record("k", first, 1.0 if first == 2 else 0.1)
    second = wc.pick("k")
    assert {first, second} == {1, 2}
    wc.record("k", second, 1.0 if second == 2 else 0.1)
    picks = [wc.pick("k") for _ in range(8)]
    assert picks.count(1) >= 6 and 2 in picks  # mostly the faster, re-measuring the other
    for _ in range(12):  # the load changed: 2 workers became much faster (a forgetting mean)
        wc.record("k", 2, 0.01)
        wc.record("k", 1, 0.1)
    assert [wc.pick("k") for _ in range(3)].count(2) >= 2


def test_blas_threads_restored_after_concurrent_simulations():
    import threading

    from threadpoolctl import threadpool_info

    before = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    A, B, C, D = _model(n=5, m=1, p=2)
    u = np.random.default_rng(3).standard_normal((1, 16 * 4100))
    ref = simulate(A, B, C, D, u, block_length=16, workers=2)
    outs = [None] * 4

    def run(k):
        outs[k] = simulate(A, B, C, D, u, block_length=16, workers=1 + k % 2)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for y in outs:
        np.testing.assert_array_equal(y, ref)
    assert [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"] == before
